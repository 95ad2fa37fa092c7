"""Scoring of one dynamic-positioning run (spec section 6, Tables 4 and 6 of the paper).

Pure core: numpy only, no rclpy. Everything works on plain arrays so the same code scores the
in-memory closed loop (``scenario.run_core``) and a replayed bag (``score.py``).

Definitions (authoritative text: shared/design/rafc-spec.md section 6). For every waypoint
step k >= 1 and every earth axis a in {x, y} with ``|r_k,a - r_k-1,a| >= min_step_m``, over
the window ``W_k = [t_k, t_k+1)``:

- ``y0`` is eta at the first sample of W_k (the sample at t_k);
- ``yss`` is the mean of eta over the last ``settle_window_s`` (60 s) of W_k;
- response time: time of the last sample of W_k with ``|eta - yss| > settle_frac |yss - y0|``,
  minus t_k (0 when no sample is outside the band);
- overshoot: ``max(0, max_W_k sign(step) (eta - r_k))`` against the raw waypoint r_k;
- fluctuation: half the peak-to-peak of eta over ``[t_k + fluct_start_s, t_k+1)``;
- steady-state error: ``|yss - r_k|``.

Choices where the spec is silent (kept deliberately simple, and reported per step):

- Path times are on the same clock as ``t``. Row k of the path is active from ``time_s[k]``
  until ``time_s[k+1]``; the last row until ``end_time`` (or ``t[-1]`` when not given). Rows
  at or after ``end_time`` are not scored.
- A window is scored only if it holds at least ``settle_window_s`` of data (sample count times
  dt). This covers windows truncated by the end of the data (they are scored on the samples
  that exist) as well as windows that are shorter than 60 s by design. Windows that begin
  before the first sample are not scored either (no y0). Unscored step-axis pairs are listed
  under ``"skipped"`` with a reason; they never enter the aggregates.
- If the fluctuation interval holds no sample (window shorter than ``fluct_start_s``), the
  step's ``fluctuation_m`` is None and the step is left out of the fluctuation aggregate only.
- Aggregates are ``{"mean", "max", "n"}`` over scored step-axis pairs; with n = 0 the mean and
  max are None (JSON null) rather than NaN.
- ``dt`` is the median sample spacing; it is used for the coverage test and as a time
  tolerance (1e-6 dt) when comparing sample times with waypoint times. The sampling is
  assumed uniform but small jitter does no harm.
- Yaw: heading error ``wrap(psi - psi_k)`` against the raw waypoint heading active at each
  sample, wrapped to (-pi, pi], over the samples with ``t >= t[0] + yaw_skip_s`` (and after
  the first path row). Saturation fractions use every sample. Neither is cut at end_time.
"""
from __future__ import annotations

import math
from typing import Any, Mapping, Sequence

import numpy as np

from dps_common.marine import wrap_angle

__all__ = [
    "AXES",
    "METRIC_KEYS",
    "PAPER_TABLES",
    "compute_metrics",
    "markdown_table",
    "comparison_table",
    "wrap_angle",
]

AXES = ("x", "y")
#: per-step metrics aggregated over step-axis pairs, in report order
METRIC_KEYS = ("response_time_s", "fluctuation_m", "overshoot_m", "steady_state_error_m")

#: Paper values: Table 4 (case 1) and Table 6 (case 2). Table 6 has no RAFC overshoot; the
#: text implies about 0.20 m, kept as None so it is never mistaken for a printed number.
PAPER_TABLES: dict[str, dict[str, dict[str, float | None]]] = {
    "case1": {
        "fuzzy": {"response_time_s": 24.0, "fluctuation_m": 0.28, "overshoot_m": 0.31},
        "mcf": {"response_time_s": 22.0, "fluctuation_m": 0.26, "overshoot_m": 0.27},
        "afc": {"response_time_s": 20.0, "fluctuation_m": 0.25, "overshoot_m": 0.25},
        "rafc": {"response_time_s": 21.0, "fluctuation_m": 0.21, "overshoot_m": 0.22},
    },
    "case2": {
        "fuzzy": {"response_time_s": 21.0, "fluctuation_m": 0.26, "overshoot_m": 0.27},
        "mcf": {"response_time_s": 19.0, "fluctuation_m": 0.25, "overshoot_m": 0.24},
        "afc": {"response_time_s": 18.0, "fluctuation_m": 0.23, "overshoot_m": 0.22},
        "rafc": {"response_time_s": 20.0, "fluctuation_m": 0.21, "overshoot_m": None},
    },
}

_LABELS = {
    "response_time_s": "Response time (s)",
    "fluctuation_m": "Fluctuation (m)",
    "overshoot_m": "Overshoot (m)",
    "steady_state_error_m": "Steady-state error (m)",
    "yaw_rms_deg": "Yaw error RMS (deg)",
    "yaw_max_deg": "Yaw error max (deg)",
}


# ----------------------------------------------------------------------------- validation
def _array(name: str, value, ndim: int, cols: int | None = None, *, dtype=float) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=dtype)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: cannot convert to a {dtype.__name__} array ({exc})") from None
    if arr.ndim != ndim or (cols is not None and arr.shape[-1] != cols):
        want = "(N,)" if ndim == 1 else f"(N, {cols})"
        raise ValueError(f"{name}: expected shape {want}, got {arr.shape}")
    if arr.shape[0] == 0:
        raise ValueError(f"{name}: empty")
    if dtype is float and not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: contains NaN or inf")
    return arr


def _positive(name: str, value: float, *, allow_zero: bool = False) -> float:
    v = float(value)
    if not math.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        raise ValueError(f"{name}: must be a finite {'non-negative' if allow_zero else 'positive'} number, got {value!r}")
    return v


def _validate(t, eta, path):
    t = _array("t", t, 1)
    if t.size < 2:
        raise ValueError(f"t: need at least 2 samples, got {t.size}")
    if np.any(np.diff(t) <= 0):
        i = int(np.argmax(np.diff(t) <= 0))
        raise ValueError(f"t: not strictly increasing at index {i + 1} ({t[i]!r} -> {t[i + 1]!r})")
    eta = _array("eta", eta, 2, 3)
    if eta.shape[0] != t.size:
        raise ValueError(f"eta: {eta.shape[0]} rows but t has {t.size} samples")
    path = _array("path", path, 2, 4)
    if path.shape[0] > 1 and np.any(np.diff(path[:, 0]) <= 0):
        i = int(np.argmax(np.diff(path[:, 0]) <= 0))
        raise ValueError(f"path: time_s not strictly increasing at row {i + 1}")
    return t, eta, path


def _saturation(t, tau, saturated, tau_max):
    n = t.size
    if saturated is not None:
        sat = np.asarray(saturated)
        if sat.shape != (n, 3):
            raise ValueError(f"saturated: expected shape ({n}, 3), got {sat.shape}")
        if sat.dtype != bool:
            if not np.all(np.isin(sat, (0, 1))):
                raise ValueError("saturated: must be boolean (or 0/1)")
            sat = sat.astype(bool)
        return [float(f) for f in sat.mean(axis=0)]
    if tau is not None and tau_max is not None:
        tau = _array("tau", tau, 2, 3)
        if tau.shape[0] != n:
            raise ValueError(f"tau: {tau.shape[0]} rows but t has {n} samples")
        tmax = np.broadcast_to(np.asarray(tau_max, dtype=float), (3,)) if np.ndim(tau_max) == 0 \
            else np.asarray(tau_max, dtype=float)
        if tmax.shape != (3,) or not np.all(np.isfinite(tmax)) or np.any(tmax <= 0):
            raise ValueError(f"tau_max: expected 3 positive finite limits, got {tau_max!r}")
        sat = np.abs(tau) >= tmax * (1.0 - 1e-9)
        return [float(f) for f in sat.mean(axis=0)]
    return None


# ----------------------------------------------------------------------------- metrics
def _aggregate(values: Sequence[float | None]) -> dict[str, Any]:
    vals = [float(v) for v in values if v is not None]
    if not vals:
        return {"mean": None, "max": None, "n": 0}
    return {"mean": float(np.mean(vals)), "max": float(np.max(vals)), "n": len(vals)}


def compute_metrics(
    t,
    eta,
    path,
    *,
    tau=None,
    saturated=None,
    tau_max=None,
    yaw_skip_s: float = 900.0,
    min_step_m: float = 1.0,
    settle_frac: float = 0.05,
    settle_window_s: float = 60.0,
    fluct_start_s: float = 120.0,
    end_time: float | None = None,
) -> dict[str, Any]:
    """Score one run. See the module docstring for the definitions and edge cases.

    t (N,) s; eta (N, 3) earth NED (x m, y m, psi rad); path (M, 4) rows
    (time_s, x_m, y_m, psi_rad). Optional ``saturated`` (N, 3) bool, or ``tau`` (N, 3) with
    ``tau_max`` (3,) for the saturation fractions. Raises ValueError (one line) on bad input.
    """
    t, eta, path = _validate(t, eta, path)
    yaw_skip_s = _positive("yaw_skip_s", yaw_skip_s, allow_zero=True)
    min_step_m = _positive("min_step_m", min_step_m)
    settle_frac = _positive("settle_frac", settle_frac)
    settle_window_s = _positive("settle_window_s", settle_window_s)
    fluct_start_s = _positive("fluct_start_s", fluct_start_s, allow_zero=True)
    if end_time is not None:
        end_time = float(end_time)
        if not math.isfinite(end_time):
            raise ValueError(f"end_time: must be finite, got {end_time!r}")
    sat_frac = _saturation(t, tau, saturated, tau_max)

    dt = float(np.median(np.diff(t)))
    eps = 1e-6 * dt
    t_end = float(t[-1]) if end_time is None else end_time
    n_settle_s = settle_window_s - eps

    per_step: list[dict[str, Any]] = []
    skipped: list[dict[str, Any]] = []
    n_rows = path.shape[0]
    for k in range(1, n_rows):
        t_k = float(path[k, 0])
        if t_k >= t_end - eps:
            break  # this row and all later rows start after the scored horizon
        t_next = float(path[k + 1, 0]) if k + 1 < n_rows else t_end
        t_next = min(t_next, t_end)
        for a, axis in enumerate(AXES):
            step = float(path[k, 1 + a] - path[k - 1, 1 + a])
            if abs(step) < min_step_m - 1e-9:
                continue
            base = {"k": k, "axis": axis, "t_k": t_k, "step_m": step}
            if t_k < t[0] - eps:
                skipped.append({**base, "reason": "window starts before the first sample"})
                continue
            i0 = int(np.searchsorted(t, t_k - eps, side="left"))
            i1 = int(np.searchsorted(t, t_next - eps, side="left"))  # half-open [t_k, t_next)
            n = i1 - i0
            if n * dt < n_settle_s:
                skipped.append({**base, "reason": f"window holds {n * dt:.1f} s of data "
                                                  f"(< settle_window_s = {settle_window_s:g} s)"})
                continue
            tw = t[i0:i1]
            yw = eta[i0:i1, a]
            r_k = float(path[k, 1 + a])
            w_end = min(t_next, float(tw[-1]) + dt)  # effective end of the window's data
            last = tw >= w_end - settle_window_s - eps
            y0 = float(yw[0])
            yss = float(np.mean(yw[last]))
            outside = np.abs(yw - yss) > settle_frac * abs(yss - y0)
            if np.any(outside):
                i_last = int(np.flatnonzero(outside)[-1])
                response = float(tw[i_last] - t_k)
            else:
                response = 0.0
            overshoot = max(0.0, float(np.max(np.sign(step) * (yw - r_k))))
            fl = tw >= t_k + fluct_start_s - eps
            fluct = 0.5 * float(np.ptp(yw[fl])) if np.any(fl) else None
            per_step.append({
                **base,
                "t_end": w_end,
                "truncated": bool(w_end < t_next - eps),
                "r_m": r_k,
                "y0_m": y0,
                "yss_m": yss,
                "response_time_s": response,
                "overshoot_m": overshoot,
                "fluctuation_m": fluct,
                "steady_state_error_m": abs(yss - r_k),
            })

    out: dict[str, Any] = {key: _aggregate([s[key] for s in per_step]) for key in METRIC_KEYS}
    out["per_step"] = per_step
    out["skipped"] = skipped

    # yaw against the raw waypoint heading active at each sample
    row = np.searchsorted(path[:, 0], t + eps, side="right") - 1
    mask = (row >= 0) & (t >= t[0] + yaw_skip_s - eps)
    if np.any(mask):
        err = np.degrees(np.abs(wrap_angle(eta[mask, 2] - path[row[mask], 3])))
        out["yaw_rms_deg"] = float(np.sqrt(np.mean(err ** 2)))
        out["yaw_max_deg"] = float(np.max(err))
    else:
        out["yaw_rms_deg"] = None
        out["yaw_max_deg"] = None
    out["yaw_n"] = int(np.count_nonzero(mask))
    out["saturation_fraction"] = sat_frac
    out["sim_time_s"] = float(t[-1] - t[0])
    out["dt_s"] = dt
    return out


# ----------------------------------------------------------------------------- tables
def _fmt(v, digits: int = 3) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    a = abs(v)
    if a != 0 and (a >= 1e4 or a < 10 ** -digits):
        return f"{v:.{digits}g}"
    return f"{v:.{digits}f}"


def markdown_table(metrics: Mapping[str, Any], paper: Mapping[str, float | None] | None = None) -> str:
    """One run's metrics as a markdown table; with ``paper`` (e.g. PAPER_TABLES["case1"]["rafc"])
    a "paper" column is added, placed on the mean rows (the paper prints one number per metric)."""
    head = ["Metric", "mean", "max", "n"] + (["paper"] if paper is not None else [])
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for key in METRIC_KEYS:
        agg = metrics.get(key) or {}
        d = 1 if key == "response_time_s" else 3
        row = [_LABELS[key], _fmt(agg.get("mean"), d), _fmt(agg.get("max"), d), str(agg.get("n", 0))]
        if paper is not None:
            row.append(_fmt(paper.get(key), 0 if key == "response_time_s" else 2))
        lines.append("| " + " | ".join(row) + " |")
    yaw = ["Yaw error (deg), RMS / max", _fmt(metrics.get("yaw_rms_deg")),
           _fmt(metrics.get("yaw_max_deg")), str(metrics.get("yaw_n", "-"))]
    if paper is not None:
        yaw.append("-")
    lines.append("| " + " | ".join(yaw) + " |")
    sat = metrics.get("saturation_fraction")
    sat_s = "-" if sat is None else " / ".join(f"{100 * f:.1f} %" for f in sat)
    row = ["Saturated time X / Y / N", sat_s, "", ""] + (["-"] if paper is not None else [])
    lines.append("| " + " | ".join(row) + " |")
    row = ["Simulated time (s)", _fmt(metrics.get("sim_time_s"), 1), "", ""] + (["-"] if paper is not None else [])
    lines.append("| " + " | ".join(row) + " |")
    return "\n".join(lines) + "\n"


def _case_key(case) -> str:
    s = str(case).strip().lower().replace(" ", "").replace("_", "")
    if s in ("1", "case1"):
        return "case1"
    if s in ("2", "case2"):
        return "case2"
    raise ValueError(f"case: expected 1, 2, 'case1' or 'case2', got {case!r}")


def _spread(values: Sequence[float | None]) -> dict[str, Any]:
    vals = np.array([v for v in values if v is not None], dtype=float)
    if vals.size == 0:
        return {"mean": None, "std": None, "min": None, "max": None, "n": 0}
    std = float(np.std(vals, ddof=1)) if vals.size > 1 else 0.0
    return {"mean": float(vals.mean()), "std": std, "min": float(vals.min()),
            "max": float(vals.max()), "n": int(vals.size)}


#: quantities compared across controllers: (name, function of one run's metrics dict)
_COMPARE = (
    ("response_time_s", lambda m: (m.get("response_time_s") or {}).get("mean")),
    ("fluctuation_m", lambda m: (m.get("fluctuation_m") or {}).get("mean")),
    ("overshoot_m", lambda m: (m.get("overshoot_m") or {}).get("mean")),
    ("steady_state_error_m", lambda m: (m.get("steady_state_error_m") or {}).get("mean")),
    ("yaw_rms_deg", lambda m: m.get("yaw_rms_deg")),
)


def comparison_table(results: Mapping[str, Sequence[Mapping[str, Any]]], case) -> tuple[str, dict]:
    """Compare controllers over seeds beside the paper's values.

    ``results`` maps controller name -> list of ``compute_metrics`` dicts (one per seed). For
    each quantity the per-run value is the run's mean over step-axis pairs (yaw: the run's RMS);
    the table gives mean +- std [min, max] over seeds (sample std, 0 for a single seed) and the
    paper's number for the case (``-`` where the paper has none, e.g. PID). Returns
    (markdown, json-able dict) with a ranking (best first) of ours and the paper's per metric.
    """
    ck = _case_key(case)
    paper_case = PAPER_TABLES[ck]
    if not results:
        raise ValueError("results: empty (no controllers)")
    data: dict[str, Any] = {"case": ck, "controllers": {}, "ranking": {}}
    for name, runs in results.items():
        runs = list(runs)
        if not runs:
            raise ValueError(f"results[{name!r}]: no runs")
        paper = paper_case.get(str(name).lower(), {})
        entry = {"n_seeds": len(runs), "metrics": {}}
        for key, get in _COMPARE:
            s = _spread([get(m) for m in runs])
            s["paper"] = paper.get(key)
            entry["metrics"][key] = s
        sats = [m.get("saturation_fraction") for m in runs if m.get("saturation_fraction") is not None]
        entry["saturation_fraction_mean"] = (
            [float(v) for v in np.mean(np.array(sats, dtype=float), axis=0)] if sats else None)
        data["controllers"][str(name)] = entry

    for key, _ in _COMPARE:
        ours = [(c, e["metrics"][key]["mean"]) for c, e in data["controllers"].items()
                if e["metrics"][key]["mean"] is not None]
        theirs = [(c, e["metrics"][key]["paper"]) for c, e in data["controllers"].items()
                  if e["metrics"][key]["paper"] is not None]
        data["ranking"][key] = {"ours": [c for c, _ in sorted(ours, key=lambda p: p[1])],
                                "paper": [c for c, _ in sorted(theirs, key=lambda p: p[1])]}

    title = {"case1": "Case 1 (paper Table 4)", "case2": "Case 2 (paper Table 6)"}[ck]
    head = ["Controller", "seeds"]
    for key, _ in _COMPARE:
        head.append(_LABELS[key] if key != "yaw_rms_deg" else "Yaw RMS (deg)")
        if key in ("response_time_s", "fluctuation_m", "overshoot_m"):
            head.append("paper")
    lines = [f"**{title}**: ours = mean +- std [min, max] over seeds of each run's mean over "
             "step-axis pairs; paper = published value.", "",
             "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for name, entry in data["controllers"].items():
        row = [name, str(entry["n_seeds"])]
        for key, _ in _COMPARE:
            s = entry["metrics"][key]
            d = 1 if key == "response_time_s" else 3
            if s["mean"] is None:
                row.append("-")
            else:
                row.append(f"{_fmt(s['mean'], d)} +- {_fmt(s['std'], d)} "
                           f"[{_fmt(s['min'], d)}, {_fmt(s['max'], d)}]")
            if key in ("response_time_s", "fluctuation_m", "overshoot_m"):
                row.append(_fmt(s["paper"], 0 if key == "response_time_s" else 2))
        lines.append("| " + " | ".join(row) + " |")
    lines.append("")
    for key in ("response_time_s", "fluctuation_m", "overshoot_m"):
        r = data["ranking"][key]
        lines.append(f"- {_LABELS[key]} ranking, best first: ours {', '.join(r['ours']) or '-'}; "
                     f"paper {', '.join(r['paper']) or '-'}")
    if ck == "case2":
        lines.append("- The paper's Table 6 has no RAFC overshoot (its text implies about 0.20 m).")
    return "\n".join(lines) + "\n", data
