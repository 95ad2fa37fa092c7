"""Metrics of an observer run (pure numpy): estimation errors and thrust variation.

``estimation_metrics(t, eta, nu, eta_hat, nu_hat, dropouts)``: the error of the observer's
estimate (``state_estimate``: the low-frequency eta_hat, nu_hat) against the true state of
the same steps (``state``), RMS and max of

- position: the horizontal distance |(x_hat - x, y_hat - y)| (m) and per axis x, y (m),
- heading: wrap(psi_hat - psi) (deg),
- velocity: u, v (m/s) and r (deg/s), body frame,

over the whole run and during each sensor dropout window. The true state includes the
first-order wave motion the observer filters out on purpose, so the errors include it: they
are what the controller is fed relative to the truth.

``thrust_variation(tau)``: sum over the steps of |tau_k+1 - tau_k| per DOF (N, N, N*m), the
thruster wear and fuel spent on changing the command; compared with and without the
observer on identical seas (same seed).
"""
from __future__ import annotations

import numpy as np
from dps_bag.reader import arrays_from_messages
from dps_common.marine import wrap_angle

__all__ = ["thrust_variation", "flag_windows", "estimation_metrics"]


def thrust_variation(tau):
    """Sum over the steps of |tau_k+1 - tau_k| per DOF of a (n, 3) thrust history."""
    tau = np.asarray(tau, dtype=float)
    if tau.ndim != 2 or tau.shape[1] != 3:
        raise ValueError(f"tau: expected an (n, 3) array, got shape {tau.shape}")
    if len(tau) < 2:
        return [0.0, 0.0, 0.0]
    return [float(v) for v in np.abs(np.diff(tau, axis=0)).sum(axis=0)]


def flag_windows(t, flags):
    """Return [(start_s, end_s)]: the runs of True in per-step ``flags`` (end excluded)."""
    t = np.asarray(t, dtype=float)
    f = np.asarray(flags, dtype=bool)
    out = []
    i, n = 0, len(f)
    while i < n:
        if f[i]:
            j = i
            while j < n and f[j]:
                j += 1
            end = float(t[j]) if j < n else float(t[-1] + (t[-1] - t[-2] if n > 1 else 0.0))
            out.append((float(t[i]), end))
            i = j
        else:
            i += 1
    return out


def _stats(values):
    values = np.asarray(values, dtype=float)
    if values.size == 0:
        return {"rms": None, "max": None}
    return {"rms": float(np.sqrt(np.mean(values ** 2))), "max": float(np.max(np.abs(values)))}


def _errors(eta, nu, eta_hat, nu_hat, mask):
    dx = eta_hat[mask, 0] - eta[mask, 0]
    dy = eta_hat[mask, 1] - eta[mask, 1]
    dpsi = np.degrees(wrap_angle(eta_hat[mask, 2] - eta[mask, 2]))
    dnu = nu_hat[mask] - nu[mask]
    return {"n": int(np.count_nonzero(mask)),
            "position_m": _stats(np.hypot(dx, dy)), "x_m": _stats(dx), "y_m": _stats(dy),
            "heading_deg": _stats(dpsi), "u_m_s": _stats(dnu[:, 0]),
            "v_m_s": _stats(dnu[:, 1]), "r_deg_s": _stats(np.degrees(dnu[:, 2]))}


def estimation_metrics(t, eta, nu, eta_hat, nu_hat, dropouts=None):
    """Estimation errors of an observer run (see the module docstring).

    ``t`` (n,), ``eta``, ``nu`` the true state and ``eta_hat``, ``nu_hat`` the estimate of
    the same n steps, (n, 3) each (NaN rows of the estimate are left out); ``dropouts``:
    {sensor: [(start_s, end_s)]}. Returns {"whole_run": {...}, "dropouts": [{"sensor",
    "start_s", "end_s", ...errors}]}.
    """
    t = np.asarray(t, dtype=float)
    arrays = [np.asarray(a, dtype=float) for a in (eta, nu, eta_hat, nu_hat)]
    for name, a in zip(("eta", "nu", "eta_hat", "nu_hat"), arrays):
        if a.shape != (len(t), 3):
            raise ValueError(f"{name}: expected shape ({len(t)}, 3), got {a.shape}")
    eta, nu, eta_hat, nu_hat = arrays
    ok = np.all(np.isfinite(eta_hat), axis=1) & np.all(np.isfinite(nu_hat), axis=1)
    out = {"whole_run": _errors(eta, nu, eta_hat, nu_hat, ok), "dropouts": []}
    for sensor, windows in sorted((dropouts or {}).items()):
        for start, end in windows:
            mask = ok & (t >= start) & (t < end)
            row = {"sensor": sensor, "start_s": float(start), "end_s": float(end)}
            row.update(_errors(eta, nu, eta_hat, nu_hat, mask))
            out["dropouts"].append(row)
    return out


def _per_step(state_steps, steps, values):
    """Rows of ``values`` placed at the state steps (NaN where none; first duplicate kept)."""
    values = np.asarray(values, dtype=float)
    shape = (len(state_steps),) + values.shape[1:]
    out = np.full(shape, np.nan)
    _, first = np.unique(steps, return_index=True)
    index = {int(k): i for i, k in enumerate(state_steps)}
    for k, row in zip(np.asarray(steps)[first], values[first]):
        if int(k) in index:
            out[index[int(k)]] = row
    return out


def observer_run(data, state_steps):
    """Arrays of the observer topics of a bag, per state step (score.load_run adds them).

    ``data``: {topic: [(log_time, msg)]} as read_bag gives it. Returns eta_hat, nu_hat
    (N, 3) from ``state_estimate`` (None without it), gnss (N, 2), gnss_dropout,
    gyro_dropout (N,) bool from ``sensors/measurement`` (None without it).
    """
    out = {"eta_hat": None, "nu_hat": None, "gnss": None, "dropout_flags": None}
    if data.get("state_estimate"):
        est = arrays_from_messages(data["state_estimate"])
        out["eta_hat"] = _per_step(state_steps, est["step"], est["eta"])
        out["nu_hat"] = _per_step(state_steps, est["step"], est["nu"])
    if data.get("sensors/measurement"):
        ms = arrays_from_messages(data["sensors/measurement"])
        out["gnss"] = _per_step(state_steps, ms["step"], ms["position"])
        out["dropout_flags"] = {
            s: _per_step(state_steps, ms["step"], ms[f"{s}_dropout"].astype(float)) == 1.0
            for s in ("gnss", "gyro")}
    return out


def add_observer_metrics(run, metrics):
    """Add ``thrust_variation`` (always) and ``estimation`` (with an estimate) to metrics.

    ``run``: score.load_run's arrays (tau per answered step; eta_hat etc. when recorded), or
    a vessel of an in-memory run (add_core_observer_metrics). Both are
    scored on the n steps the plant integrated: the commands of states 0..n-1 and the
    estimates of those states (a recorded run's controller also answers the last state,
    a command never applied; the in-memory core has neither).
    """
    n = min(len(run["tau"]), len(run["t"]) - 1)
    metrics["thrust_variation"] = {
        "sum_abs_dtau": thrust_variation(run["tau"][:n]), "unit": "N, N, N*m",
        "steps": int(max(0, n - 1))}
    if run.get("eta_hat") is None:
        return metrics
    metrics["observer"] = True
    t = run["t"][:n]
    flags = run.get("dropout_flags") or {}
    dropouts = {s: flag_windows(t, np.asarray(f)[:n]) for s, f in flags.items()}
    metrics["estimation"] = estimation_metrics(t, run["eta"][:n], run["nu"][:n],
                                               run["eta_hat"][:n], run["nu_hat"][:n], dropouts)
    return metrics


def add_core_observer_metrics(run, b, metrics):
    """Add thrust_variation (and for an observer run: observer, estimation) for vessel b.

    The same quantities, by the same function, as score.score_bag adds for a recorded run
    (add_observer_metrics).
    """
    observed = "eta_hat" in run
    vessel = {"t": run["t"], "eta": run["eta"][b], "nu": run["nu"][b], "tau": run["tau"][b],
              "eta_hat": run["eta_hat"][b] if observed else None,
              "nu_hat": run["nu_hat"][b] if observed else None,
              "dropout_flags": {s: run[f"{s}_dropout"] for s in ("gnss", "gyro")}
              if observed else None}
    return add_observer_metrics(vessel, metrics)


def estimation_markdown(metrics):
    """Markdown lines of the observer metrics (thrust variation, estimation errors) or ''."""
    lines = []
    tv = metrics.get("thrust_variation")
    if tv:
        x, y, n = tv["sum_abs_dtau"]
        lines += ["", f"Thrust variation sum |d tau| over {tv['steps']} steps: "
                  f"X {x:.4g} N, Y {y:.4g} N, N {n:.4g} N m"]
    est = metrics.get("estimation")
    if est:
        lines += ["", "| Estimation error (estimate - truth) | RMS | max |", "|---|---|---|"]
        rows = [(est["whole_run"], "whole run")] + [
            (d, f"{d['sensor']} dropout {d['start_s']:g}-{d['end_s']:g} s")
            for d in est["dropouts"]]
        for e, where in rows:
            for key, label in (("position_m", "position (m)"), ("heading_deg", "heading (deg)"),
                               ("u_m_s", "u (m/s)"), ("v_m_s", "v (m/s)"),
                               ("r_deg_s", "r (deg/s)")):
                s = e[key]
                if s["rms"] is not None:
                    lines.append(f"| {label}, {where} | {s['rms']:.4g} | {s['max']:.4g} |")
    return "\n".join(lines)
