"""Scoring of one dynamic-positioning run (spec section 6, Tables 4 and 6 of the paper).

Pure core: numpy, no rclpy. Everything works on plain arrays so the same code scores the
in-memory closed loop (``dps_loop.core.run_core``) and a replayed bag (``score.py``). It
also holds what the comparisons share: the paper's tables, the compared value of each run
(``compared_values``) and the number format; the paired statistics are in dps_eval.paired,
the comparison tables in dps_eval.comparison.

``compute_metrics(t, eta, path, ...)``: per waypoint step k and earth axis with
``|r_k - r_k-1| >= min_step_m``, over ``W_k = [t_k, t_k+1)`` with ``yss`` the mean of the
last ``settle_window_s`` (60 s): the response time (last leaving of the
``settle_frac |yss - y0|`` band), the overshoot against yss (textbook) and against the raw
waypoint, the signed settled offset, the fluctuation (half the peak-to-peak from
``t_k + fluct_start_s``), the steady-state error, in m and s; the yaw error RMS (deg, from
``yaw_skip_s``); the saturation fractions; and the disturbance L2 gain per body DOF from
the load the plant applied, ``d = tau_wave + tau_wind + D_true nu_c`` (m/N, m/N,
rad/(N*m)). Aggregates are ``{"mean", "max", "n"}``, unscored pairs listed under
``"skipped"`` with a reason. Also the comparison tables and the paired statistics
(``paired_differences``) of compare, results and campaigns. Definitions and the choices
where the spec is silent: docs/comparing.md ("How a run is scored").
"""
from __future__ import annotations

import math
from typing import Any, Mapping, Sequence

import numpy as np
from dps_common.marine import rotation, saturate, wrap_angle
from dps_control.laws import LAWS

__all__ = [
    "AXES",
    "DOFS",
    "METRIC_KEYS",
    "GAIN_UNITS",
    "GAIN_DEFINITION",
    "LABELS",
    "PAIRED_KEYS",
    "PAPER_TABLES",
    "PAPER_ORDER",
    "compute_metrics",
    "disturbance_gain",
    "markdown_table",
    "wrap_angle",
    "compared_values",
]

AXES = ("x", "y")
#: body-frame degrees of freedom of the disturbance gain
DOFS = ("surge", "sway", "yaw")
#: per-step metrics aggregated over step-axis pairs, in report order
METRIC_KEYS = ("response_time_s", "fluctuation_m", "overshoot_m", "overshoot_waypoint_m",
               "settled_offset_m", "steady_state_error_m")
#: SI units of disturbance_gain per DOF
GAIN_UNITS = {"surge": "m/N", "sway": "m/N", "yaw": "rad/(N*m)"}
GAIN_DEFINITION = (
    "empirical L2 gain sqrt(sum e_i^2 / sum d_i^2) per body DOF i over the settled windows "
    "[t_k + 120 s, end of W_k) of the scored waypoint steps (union over steps); "
    "e = J(psi)^T (eta - r_k) the body-frame error against the raw waypoint, heading wrapped; "
    "d = tau_wave + tau_wind + D_true nu_c the load the plant applied (M nu_dot + D nu = tau + d)")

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

#: Order in which the paper ranks its controllers (best first in Tables 4 and 6, roughly);
#: pairs (a, b) of the paired statistics take a before b. PID is the project's extra.
PAPER_ORDER = tuple(LAWS)

#: table labels of the compared quantities
LABELS = {
    "response_time_s": "Response time (s)",
    "fluctuation_m": "Fluctuation (m)",
    "overshoot_m": "Overshoot vs settled value (m)",
    "overshoot_waypoint_m": "Overshoot vs waypoint (m)",
    "settled_offset_m": "Settled offset, signed (m)",
    "steady_state_error_m": "Steady-state error (m)",
    "disturbance_gain_surge": "L2 gain surge (m/MN)",
    "disturbance_gain_sway": "L2 gain sway (m/MN)",
    "disturbance_gain_yaw": "L2 gain yaw (mrad/(MN m))",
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
        kind = "non-negative" if allow_zero else "positive"
        raise ValueError(f"{name}: must be a finite {kind} number, got {value!r}")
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
        _, sat = saturate(tau, -tmax, tmax)       # the suite's one saturation rule
        return [float(f) for f in sat.mean(axis=0)]
    return None


# ----------------------------------------------------------------------------- metrics
def _aggregate(values: Sequence[float | None], with_min: bool = False) -> dict[str, Any]:
    vals = [float(v) for v in values if v is not None]
    if not vals:
        out = {"mean": None, "max": None, "n": 0}
        return {**out, "min": None} if with_min else out
    out = {"mean": float(np.mean(vals)), "max": float(np.max(vals)), "n": len(vals)}
    return {**out, "min": float(np.min(vals))} if with_min else out


def _disturbance(value, n: int) -> np.ndarray:
    """(N, 3) disturbance rows; NaN rows mean "unknown" (inf is an error)."""
    try:
        d = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"disturbance: cannot convert to a float array ({exc})") from None
    if d.shape != (n, 3):
        raise ValueError(f"disturbance: expected shape ({n}, 3), got {d.shape}")
    if np.any(np.isinf(d)):
        raise ValueError("disturbance: contains inf (use NaN rows for unknown samples)")
    return d


def disturbance_gain(t, eta, path, disturbance, windows, *, t_tol: float = 0.0):
    """Empirical L2 gain from the applied disturbance d to the body-frame error, per DOF.

    t (N,) s; eta (N, 3) earth NED; path (M, 4) rows (time_s, x_m, y_m, psi_rad);
    disturbance (N, 3) body frame N, N, N*m (NaN rows: unknown, left out); windows: list of
    (t_start, t_end) half-open intervals, united. e = J(psi)^T (eta - r) with r the path row
    active at each sample and the heading error wrapped. Returns None when no sample with a
    known d lies in the windows, else {"surge", "sway", "yaw": gain (None where sum d_i^2 = 0),
    "e_rms", "d_rms" (lists per DOF), "n_samples", "units", "definition"}.
    """
    t = np.asarray(t, dtype=float)
    eta = np.asarray(eta, dtype=float)
    path = np.asarray(path, dtype=float)
    d = _disturbance(disturbance, t.size)
    inside = np.zeros(t.size, dtype=bool)
    for a, b in windows:
        inside |= (t >= a - t_tol) & (t < b - t_tol)
    inside &= np.all(np.isfinite(d), axis=1)
    if not np.any(inside):
        return None
    row = np.searchsorted(path[:, 0], t[inside] + t_tol, side="right") - 1
    r = path[np.maximum(row, 0), 1:4]
    delta = eta[inside] - r
    delta[:, 2] = wrap_angle(delta[:, 2])
    e = np.einsum("nji,nj->ni", rotation(eta[inside, 2]), delta)   # J(psi)^T (eta - r)
    dd = d[inside]
    se, sd = np.sum(e ** 2, axis=0), np.sum(dd ** 2, axis=0)
    n = int(np.count_nonzero(inside))
    out: dict[str, Any] = {dof: (float(math.sqrt(se[i] / sd[i])) if sd[i] > 0 else None)
                           for i, dof in enumerate(DOFS)}
    out["e_rms"] = [float(v) for v in np.sqrt(se / n)]
    out["d_rms"] = [float(v) for v in np.sqrt(sd / n)]
    out["n_samples"] = n
    out["units"] = dict(GAIN_UNITS)
    out["definition"] = GAIN_DEFINITION
    return out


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
    disturbance=None,
) -> dict[str, Any]:
    """Score one run. See the module docstring for the definitions and edge cases.

    t (N,) s; eta (N, 3) earth NED (x m, y m, psi rad); path (M, 4) rows
    (time_s, x_m, y_m, psi_rad). Optional ``saturated`` (N, 3) bool, or ``tau`` (N, 3) with
    ``tau_max`` (3,) for the saturation fractions; optional ``disturbance`` (N, 3), the load
    d the plant applied at each sample (body frame N, N, N*m; NaN rows unknown) for
    ``disturbance_gain`` (None without it). Raises ValueError (one line) on bad input.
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
    if disturbance is not None:
        disturbance = _disturbance(disturbance, t.size)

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
            sgn = float(np.sign(step))
            overshoot = max(0.0, float(np.max(sgn * (yw - yss))))
            overshoot_wp = max(0.0, float(np.max(sgn * (yw - r_k))))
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
                "overshoot_waypoint_m": overshoot_wp,
                "settled_offset_m": sgn * (yss - r_k),
                "fluctuation_m": fluct,
                "steady_state_error_m": abs(yss - r_k),
            })

    out: dict[str, Any] = {key: _aggregate([s[key] for s in per_step],
                                           with_min=key == "settled_offset_m")
                           for key in METRIC_KEYS}
    out["per_step"] = per_step
    out["skipped"] = skipped

    # disturbance attenuation over the settled windows, one per row with a scored pair
    windows = {}
    for s in per_step:
        windows[s["k"]] = (s["t_k"] + fluct_start_s, s["t_end"])
    out["disturbance_gain"] = (
        None if disturbance is None else
        disturbance_gain(t, eta, path, disturbance, list(windows.values()), t_tol=eps))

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


def _mean_of(key):
    return lambda m: (m.get(key) or {}).get("mean")


def _gain_of(dof):
    return lambda m: (m.get("disturbance_gain") or {}).get(dof)


def _largest_offset(m):
    return (m.get("settled_offset_m") or {}).get("max")


#: quantities compared across controllers: (name, value of one run's metrics dict). Per run:
#: the mean over step-axis pairs; yaw: the run's RMS; gains: the run's gain; the signed
#: settled offset: the run's largest (its mean over steps in opposite directions cancels a
#: constant offset such as the current's, which is what it is there to show).
_COMPARE = (
    ("response_time_s", _mean_of("response_time_s")),
    ("fluctuation_m", _mean_of("fluctuation_m")),
    ("overshoot_m", _mean_of("overshoot_m")),
    ("overshoot_waypoint_m", _mean_of("overshoot_waypoint_m")),
    ("settled_offset_m", _largest_offset),
    ("steady_state_error_m", _mean_of("steady_state_error_m")),
    ("yaw_rms_deg", lambda m: m.get("yaw_rms_deg")),
    ("disturbance_gain_surge", _gain_of("surge")),
    ("disturbance_gain_sway", _gain_of("sway")),
    ("disturbance_gain_yaw", _gain_of("yaw")),
)
_GETTERS = dict(_COMPARE)
#: display scale (SI value times this) and decimals in the tables
_SHOW = {"response_time_s": (1.0, 1), "disturbance_gain_surge": (1e6, 3),
         "disturbance_gain_sway": (1e6, 3), "disturbance_gain_yaw": (1e9, 3)}
#: the paper's column each quantity is ranked against. The paper does not define its
#: overshoot, so both overshoot variants are held against it.
_PAPER_KEY = {"response_time_s": "response_time_s", "fluctuation_m": "fluctuation_m",
              "overshoot_m": "overshoot_m", "overshoot_waypoint_m": "overshoot_m"}
#: quantities with a direction (lower is better), hence in the paired statistics
PAIRED_KEYS = tuple(k for k, _ in _COMPARE if k != "settled_offset_m")


def _show(key, v, digits=None):
    scale, d = _SHOW.get(key, (1.0, 3))
    return _fmt(None if v is None else v * scale, d if digits is None else digits)


def markdown_table(metrics: Mapping[str, Any],
                   paper: Mapping[str, float | None] | None = None) -> str:
    """Format one run's metrics as a markdown table.

    With ``paper`` (e.g. PAPER_TABLES["case1"]["rafc"]) a "paper" column is added, placed on
    the mean rows (the paper prints one number per metric; its overshoot, which it does not
    define, stands beside both overshoot rows).
    """
    head = ["Metric", "mean", "max", "n"] + (["paper"] if paper is not None else [])
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for key in METRIC_KEYS:
        agg = metrics.get(key) or {}
        d = 1 if key == "response_time_s" else 3
        peak = _fmt(agg.get("max"), d)
        if key == "settled_offset_m":
            peak += f" (min {_fmt(agg.get('min'), d)})"
        row = [LABELS[key], _fmt(agg.get("mean"), d), peak, str(agg.get("n", 0))]
        if paper is not None:
            pk = _PAPER_KEY.get(key)
            row.append(_fmt(paper.get(pk), 0 if key == "response_time_s" else 2) if pk else "-")
        lines.append("| " + " | ".join(row) + " |")
    extra = ["-"] if paper is not None else []
    yaw = ["Yaw error (deg), RMS / max", _fmt(metrics.get("yaw_rms_deg")),
           _fmt(metrics.get("yaw_max_deg")), str(metrics.get("yaw_n", "-"))]
    lines.append("| " + " | ".join(yaw + extra) + " |")
    gain = metrics.get("disturbance_gain")
    for dof in DOFS:
        key = f"disturbance_gain_{dof}"
        value = None if not gain else gain.get(dof)
        n = "-" if not gain else str(gain.get("n_samples"))
        lines.append("| " + " | ".join([LABELS[key], _show(key, value), "", n] + extra) + " |")
    sat = metrics.get("saturation_fraction")
    sat_s = "-" if sat is None else " / ".join(f"{100 * f:.1f} %" for f in sat)
    lines.append("| " + " | ".join(["Saturated time X / Y / N", sat_s, "", ""] + extra) + " |")
    row = ["Simulated time (s)", _fmt(metrics.get("sim_time_s"), 1), "", ""] + extra
    lines.append("| " + " | ".join(row) + " |")
    if gain:
        lines.append("")
        lines.append("L2 gain: " + gain.get("definition", GAIN_DEFINITION) +
                     ". Shown in m/MN (surge, sway) and mrad/(MN m) (yaw).")
    return "\n".join(lines) + "\n"


def _case_key(case) -> str:
    s = str(case).strip().lower().replace(" ", "").replace("_", "")
    if s in ("1", "case1"):
        return "case1"
    if s in ("2", "case2"):
        return "case2"
    raise ValueError(f"case: expected 1, 2, 'case1' or 'case2', got {case!r}")


def _ordered(names) -> list[str]:
    """Order controller names as PAPER_ORDER, any others after them in the given order."""
    names = [str(n) for n in names]
    return [n for n in PAPER_ORDER if n in names] + [n for n in names if n not in PAPER_ORDER]


def compared_values(metrics: Mapping[str, Any]) -> dict[str, Any]:
    """Return the compared quantities of one run's metrics dict ({name: value or None}).

    The values the comparison tables and paired statistics use: per-step metrics as the
    run's mean over step-axis pairs (the signed settled offset as the run's largest), yaw as
    the run's RMS, the disturbance gains per DOF.
    """
    return {key: get(metrics) for key, get in _COMPARE}
