"""Figures for a dynamic-positioning run (matplotlib, Agg canvas, no pyplot, no display).

Every function takes plain arrays and an output path, writes one PNG and returns the path
(``pathlib.Path``). Figures are built on ``matplotlib.figure.Figure`` with an explicit Agg
canvas, so no global pyplot state or GUI backend is touched and nothing leaks between calls.

Conventions: time in minutes on the horizontal axis; positions in metres, heading in degrees;
forces in MN and moments in MN*m. Headings are drawn continuous (unwrapped; waypoint headings
unwrapped along the table, i.e. shortest turn between rows; each vessel signal shifted by whole
turns to start within 180 deg of the active waypoint), so a heading near +-180 deg does not
jump by 360 deg.
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import Mapping

import numpy as np
from dps_common.marine import saturate
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

__all__ = ["plot_pose", "plot_xy", "plot_tau", "plot_adaptive", "plot_overlay", "plot_steps",
           "plot_paired", "plot_gains"]

_DOF_POSE = (("x, north", "m"), ("y, east", "m"), ("psi, heading", "deg"))
_DOF_FORCE = (("X, surge force", "MN"), ("Y, sway force", "MN"), ("N, yaw moment", "MN m"))
_DPI = 120


def _arr(name, value, cols=None, n=None):
    a = np.asarray(value, dtype=float)
    if cols is not None and (a.ndim != 2 or a.shape[1] != cols):
        raise ValueError(f"{name}: expected shape (N, {cols}), got {a.shape}")
    if cols is None and a.ndim != 1:
        raise ValueError(f"{name}: expected shape (N,), got {a.shape}")
    if a.shape[0] == 0:
        raise ValueError(f"{name}: empty")
    if n is not None and a.shape[0] != n:
        raise ValueError(f"{name}: {a.shape[0]} rows but t has {n} samples")
    return a


def _figure(rows, cols=1, size=(10.0, 8.0)):
    fig = Figure(figsize=size, dpi=_DPI)
    FigureCanvasAgg(fig)
    axes = fig.subplots(rows, cols, sharex=True, squeeze=False)
    return fig, axes


def _save(fig, out) -> Path:
    if out is None:
        raise TypeError("out: output path is required")
    out = Path(os.fspath(out))
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, format="png", dpi=_DPI)
    return out


def _finish_time_plot(fig, axes, tm, title, out, legend_loc="best"):
    """Legend, time axis (minutes) and title of a stack of time plots; save the figure."""
    axes[0, 0].legend(loc=legend_loc, fontsize=8)
    axes[-1, 0].set_xlabel("time (min)")
    axes[-1, 0].set_xlim(tm[0], tm[-1])
    fig.suptitle(title)
    fig.tight_layout()
    return _save(fig, out)


def _waypoint_steps(path, t_stop):
    """(time, values (K, 3)) of the raw waypoint table as a step signal up to t_stop."""
    p = _arr("path", path, 4)
    tt = np.append(p[:, 0], max(float(t_stop), float(p[-1, 0])))
    vals = np.vstack([p[:, 1:4], p[-1:, 1:4]])
    vals[:, 2] = np.unwrap(vals[:, 2])  # shortest turn between successive waypoint headings
    return tt, vals


def _psi_ref_at(path, t):
    """Unwrapped raw waypoint heading (rad) active at each time t."""
    p = np.asarray(path, dtype=float)
    row = np.clip(np.searchsorted(p[:, 0], t, side="right") - 1, 0, p.shape[0] - 1)
    return np.unwrap(p[:, 3])[row]


def _heading_deg(psi, t, path):
    """Return the continuous heading (deg).

    The unwrapped signal, shifted by whole turns so that its first sample lies within 180 deg
    of the (unwrapped) waypoint heading active then.
    """
    u = np.unwrap(np.asarray(psi, dtype=float))
    ref0 = _psi_ref_at(path, np.asarray(t[:1], dtype=float))[0]
    u = u - 2.0 * np.pi * np.round((u[0] - ref0) / (2.0 * np.pi))
    return np.degrees(u)


def plot_pose(t, eta, eta_d, path, out, failure_s=None) -> Path:
    """x, y, psi versus time (min), as the paper's Figures 3 and 4.

    eta (N, 3) measured pose; eta_d (N, 3) desired (reference-model) path, drawn dashed, or
    None; path (M, 4) raw waypoints (time_s, x_m, y_m, psi_rad) drawn as steps;
    ``failure_s``: a thruster failure's time (s), marked.
    """
    t = _arr("t", t)
    eta = _arr("eta", eta, 3, t.size)
    eta_d = None if eta_d is None else _arr("eta_d", eta_d, 3, t.size)
    tw, wv = _waypoint_steps(path, t[-1])
    tm = t / 60.0
    fig, axes = _figure(3, size=(10.0, 8.5))
    for i, (name, unit) in enumerate(_DOF_POSE):
        ax = axes[i, 0]
        if i < 2:
            wp, y, yd = wv[:, i], eta[:, i], None if eta_d is None else eta_d[:, i]
        else:
            wp = np.degrees(wv[:, 2])
            y = _heading_deg(eta[:, 2], t, path)
            yd = None if eta_d is None else _heading_deg(eta_d[:, 2], t, path)
        ax.step(tw / 60.0, wp, where="post", color="0.55", lw=1.0, label="waypoints (raw)")
        if yd is not None:
            ax.plot(tm, yd, "--", color="tab:orange", lw=1.3, label="desired path")
        ax.plot(tm, y, color="tab:blue", lw=1.0, label="vessel")
        if failure_s is not None:
            ax.axvline(failure_s / 60.0, color="k", ls=":", lw=1.2,
                       label="thruster failure" if i == 0 else None)
        ax.set_ylabel(f"{name} ({unit})")
        ax.grid(True, alpha=0.3)
    return _finish_time_plot(fig, axes, tm, "Vessel pose versus time", out)


def plot_xy(eta, eta_d, path, out, footprint=None, failure_index=None) -> Path:
    """Track in the horizontal plane: y east horizontal, x north vertical, equal aspect.

    ``footprint`` (x_m, y_m, radius_m): a circle about the held position (case 3's
    footprint); ``failure_index``: the sample of a thruster failure, marked.
    """
    eta = _arr("eta", eta, 3)
    eta_d = None if eta_d is None else _arr("eta_d", eta_d, 3)
    p = _arr("path", path, 4)
    fig = Figure(figsize=(8.0, 8.0), dpi=_DPI)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    ax.plot(p[:, 2], p[:, 1], "s", color="0.4", ms=5, mfc="none", label="waypoints")
    if eta_d is not None:
        ax.plot(eta_d[:, 1], eta_d[:, 0], "--", color="tab:orange", lw=1.3, label="desired path")
    ax.plot(eta[:, 1], eta[:, 0], color="tab:blue", lw=1.0, label="vessel")
    ax.plot(eta[0, 1], eta[0, 0], "o", color="tab:green", ms=7, label="start")
    ax.plot(eta[-1, 1], eta[-1, 0], "X", color="tab:red", ms=8, label="end")
    if footprint is not None:
        x0, y0, radius = footprint
        a = np.linspace(0.0, 2.0 * np.pi, 181)
        ax.plot(y0 + radius * np.sin(a), x0 + radius * np.cos(a), ":", color="k", lw=1.0,
                label=f"footprint {radius:g} m")
    if failure_index is not None:
        ax.plot(eta[failure_index, 1], eta[failure_index, 0], "D", color="k", ms=6,
                label="thruster failure")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("y, east (m)")
    ax.set_ylabel("x, north (m)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    ax.set_title("Vessel track (north-east plane)")
    fig.tight_layout()
    return _save(fig, out)


def plot_tau(t, tau, tau_max, out) -> Path:
    """Control forces X, Y, N versus time with the +-saturation limits as dashed lines."""
    t = _arr("t", t)
    tau = _arr("tau", tau, 3, t.size)
    tmax = np.broadcast_to(np.asarray(tau_max, dtype=float), (3,))
    tm = t / 60.0
    fig, axes = _figure(3, size=(10.0, 8.0))
    for i, (name, unit) in enumerate(_DOF_FORCE):
        ax = axes[i, 0]
        ax.plot(tm, tau[:, i] / 1e6, color="tab:blue", lw=0.8, label="tau")
        for sgn in (1, -1):
            ax.axhline(sgn * tmax[i] / 1e6, color="tab:red", ls="--", lw=1.0,
                       label="limit +-tau_max" if sgn == 1 else None)
        ax.set_ylabel(f"{name} ({unit})")
        ax.grid(True, alpha=0.3)
        sat = np.mean(saturate(tau[:, i], -tmax[i], tmax[i])[1])    # the suite's one rule
        ax.set_title(f"saturated {100 * sat:.1f} % of the time", fontsize=9, loc="right")
    return _finish_time_plot(fig, axes, tm, "Control forces (body frame)", out, "upper left")


def plot_adaptive(t, theta_min, theta_max, theta_norm, bounds=None, out=None) -> Path:
    """Plot the adaptive fuzzy consequents per DOF.

    Min and max over the 25 rules (left, with the projection bounds dashed when given) and the
    norm ||theta_i|| (right).

    bounds: None or (delta_min, delta_max), each a scalar or (3,) per DOF, in N / N*m.
    ``out`` may also be passed as the fifth positional argument when there are no bounds.
    """
    if out is None and isinstance(bounds, (str, os.PathLike)):
        bounds, out = None, bounds
    if out is None:
        raise TypeError("plot_adaptive: out (output path) is required")
    t = _arr("t", t)
    lo = _arr("theta_min", theta_min, 3, t.size)
    hi = _arr("theta_max", theta_max, 3, t.size)
    nm = _arr("theta_norm", theta_norm, 3, t.size)
    if bounds is not None:
        bmin = np.broadcast_to(np.asarray(bounds[0], dtype=float), (3,))
        bmax = np.broadcast_to(np.asarray(bounds[1], dtype=float), (3,))
    tm = t / 60.0
    fig, axes = _figure(3, 2, size=(12.0, 8.5))
    for i, (name, unit) in enumerate(_DOF_FORCE):
        a0, a1 = axes[i, 0], axes[i, 1]
        a0.fill_between(tm, lo[:, i] / 1e6, hi[:, i] / 1e6, color="tab:blue", alpha=0.15)
        a0.plot(tm, hi[:, i] / 1e6, color="tab:blue", lw=1.0, label="max over rules")
        a0.plot(tm, lo[:, i] / 1e6, color="tab:purple", lw=1.0, label="min over rules")
        if bounds is not None:
            a0.axhline(bmax[i] / 1e6, color="tab:red", ls="--", lw=1.0, label="projection bounds")
            a0.axhline(bmin[i] / 1e6, color="tab:red", ls="--", lw=1.0)
        a0.set_ylabel(f"theta, {name.split(',')[0]} ({unit})")
        a0.grid(True, alpha=0.3)
        a1.plot(tm, nm[:, i] / 1e6, color="tab:green", lw=1.0)
        a1.set_ylabel(f"||theta||, {name.split(',')[0]} ({unit})")
        a1.grid(True, alpha=0.3)
    axes[0, 0].legend(loc="best", fontsize=8)
    axes[0, 0].set_title("consequent range")
    axes[0, 1].set_title("consequent vector norm")
    for ax in axes[-1]:
        ax.set_xlabel("time (min)")
        ax.set_xlim(tm[0], tm[-1])
    fig.suptitle("Adaptive fuzzy parameters per DOF")
    fig.tight_layout()
    return _save(fig, out)


def plot_overlay(runs: Mapping[str, tuple], path, out) -> Path:
    """Comparison figure: x, y, psi versus time (min) of several runs over the raw waypoints.

    runs maps label -> (t (N,), eta (N, 3)); the runs may have different lengths.
    """
    if not runs:
        raise ValueError("runs: empty")
    data = {}
    t_stop = -np.inf
    t_start = np.inf
    for label, (t, eta) in runs.items():
        t = _arr(f"runs[{label!r}] t", t)
        eta = _arr(f"runs[{label!r}] eta", eta, 3, t.size)
        data[label] = (t, eta)
        t_stop, t_start = max(t_stop, t[-1]), min(t_start, t[0])
    tw, wv = _waypoint_steps(path, t_stop)
    fig, axes = _figure(3, size=(11.0, 8.5))
    for i, (name, unit) in enumerate(_DOF_POSE):
        ax = axes[i, 0]
        wp = wv[:, i] if i < 2 else np.degrees(wv[:, 2])
        ax.step(tw / 60.0, wp, where="post", color="k", ls="--", lw=1.0, label="waypoints (raw)")
        for label, (t, eta) in data.items():
            y = eta[:, i] if i < 2 else _heading_deg(eta[:, 2], t, path)
            ax.plot(t / 60.0, y, lw=0.9, label=str(label))
        ax.set_ylabel(f"{name} ({unit})")
        ax.grid(True, alpha=0.3)
    axes[0, 0].legend(loc="best", fontsize=8, ncol=min(len(data) + 1, 6))
    axes[-1, 0].set_xlabel("time (min)")
    axes[-1, 0].set_xlim(t_start / 60.0, t_stop / 60.0)
    fig.suptitle("Controller comparison: vessel pose versus time")
    fig.tight_layout()
    return _save(fig, out)


def plot_steps(per_step, out) -> Path:
    """Plot the step metrics per waypoint step k and earth axis (x top, y bottom), in m.

    Overshoot against the settled value (spec section 6), overshoot against the raw waypoint,
    and the signed settled offset sign(step) (yss - r_k). ``per_step``: the list of
    compute_metrics.
    """
    rows = list(per_step)
    if not rows:
        raise ValueError("per_step: no scored step-axis pair to plot")
    fig, axes = _figure(2, size=(11.0, 7.0))
    for i, axis in enumerate(("x", "y")):
        ax = axes[i, 0]
        sel = [r for r in rows if r["axis"] == axis]
        if not sel:
            ax.text(0.5, 0.5, f"no scored {axis} step", ha="center", transform=ax.transAxes)
            continue
        k = np.array([r["k"] for r in sel], dtype=float)
        w = 0.38
        ax.bar(k - w / 2, [r["overshoot_m"] for r in sel], w, color="tab:blue",
               label="overshoot vs settled value")
        ax.bar(k + w / 2, [r["overshoot_waypoint_m"] for r in sel], w, color="tab:orange",
               label="overshoot vs waypoint")
        ax.plot(k, [r["settled_offset_m"] for r in sel], "kD", ms=4,
                label="settled offset sign(step)(yss - r)")
        ax.axhline(0.0, color="0.3", lw=0.8)
        ax.set_ylabel(f"{axis} steps (m)")
        ax.grid(True, alpha=0.3)
    axes[0, 0].legend(loc="best", fontsize=8)
    axes[-1, 0].set_xlabel("waypoint step k")
    fig.suptitle("Overshoot per step: textbook (settled) against the raw-waypoint variant")
    fig.tight_layout()
    return _save(fig, out)


_VERDICT_COLOURS = {"reproduces": "tab:green", "reversed": "tab:red"}


def plot_paired(paired, keys, labels, out, scales=None) -> Path:
    """Draw a forest plot of paired differences a - b with their confidence intervals.

    One panel per quantity of ``keys`` (titles ``labels``); green where the paper's ranking
    reproduces, red where it is reversed, grey otherwise. ``paired``:
    metrics.paired_differences output; ``scales``: optional display factor per key.
    """
    keys = list(keys)
    if not keys:
        raise ValueError("keys: empty")
    fig = Figure(figsize=(4.0 * len(keys), 0.45 * 12 + 1.5), dpi=_DPI)
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, len(keys), squeeze=False)[0]
    for ax, key, label in zip(axes, keys, labels):
        rows = [r for r in paired["metrics"].get(key, []) if r["mean"] is not None]
        scale = (scales or {}).get(key, 1.0)
        for j, r in enumerate(rows):
            colour = _VERDICT_COLOURS.get(r.get("verdict"), "0.45")
            m = r["mean"] * scale
            if r["ci"] is not None:
                lo, hi = (v * scale for v in r["ci"])
                ax.errorbar([m], [j], xerr=[[m - lo], [hi - m]], fmt="o", color=colour,
                            capsize=3, ms=4)
            else:
                ax.plot([m], [j], "o", color=colour, ms=4)
        ax.axvline(0.0, color="k", lw=0.8)
        ax.set_yticks(range(len(rows)))
        ax.set_yticklabels([f"{r['a']} - {r['b']}" for r in rows], fontsize=8)
        ax.invert_yaxis()
        ax.set_title(label, fontsize=9)
        ax.grid(True, axis="x", alpha=0.3)
    fig.suptitle("Paired differences over seeds (95 % t intervals; green: the paper's ranking "
                 "reproduces, red: reversed)", fontsize=10)
    fig.tight_layout()
    return _save(fig, out)


def plot_gains(table, out) -> Path:
    """Plot the disturbance L2 gain per controller and DOF (mean over seeds, error bars min..max).

    From a comparison_table json dict; surge and sway in m/MN, yaw in mrad/(MN m).
    """
    ctrls = list(table["controllers"])
    if not ctrls:
        raise ValueError("table: no controllers")
    fig, axes = _figure(1, 3, size=(12.0, 4.0))
    for i, (dof, unit, scale) in enumerate((("surge", "m/MN", 1e6), ("sway", "m/MN", 1e6),
                                            ("yaw", "mrad/(MN m)", 1e9))):
        ax = axes[0, i]
        for j, c in enumerate(ctrls):
            s = table["controllers"][c]["metrics"][f"disturbance_gain_{dof}"]
            if s["mean"] is None:
                continue
            m = s["mean"] * scale
            ax.bar([j], [m], color=f"C{j}")
            ax.errorbar([j], [m], yerr=[[m - s["min"] * scale], [s["max"] * scale - m]],
                        color="k", capsize=3)
        ax.set_xticks(range(len(ctrls)))
        ax.set_xticklabels(ctrls)
        ax.set_title(f"{dof} ({unit})", fontsize=9)
        ax.grid(True, axis="y", alpha=0.3)
    fig.suptitle("Empirical L2 gain from the applied load to the body-frame error "
                 "(settled windows)", fontsize=10)
    fig.tight_layout()
    return _save(fig, out)


def plot_thrusters(t, thrust, T_max, names, out, failure_s=None, t_alloc=None,
                   tau_demand=None, tau_allocated=None) -> Path:
    """Plot the thrust of each thruster (kN, +-T_max dashed), the failure marked.

    With the allocation given, also allocation.png: demanded and allocated X, Y, N.
    """
    t = _arr("t", t)
    thrust = np.asarray(thrust, dtype=float)
    m = thrust.shape[1]
    T_max = np.asarray(T_max, dtype=float)
    tm = t / 60.0
    fig, axes = _figure(m, 1, size=(10.0, 1.6 * m + 1.5))
    for i in range(m):
        ax = axes[i, 0]
        ax.plot(tm, thrust[:, i] / 1e3, color="tab:blue", lw=0.8, label="thrust")
        for sgn in (1, -1):
            ax.axhline(sgn * T_max[i] / 1e3, color="tab:red", ls="--", lw=0.8,
                       label="+-T_max" if sgn == 1 else None)
        if failure_s is not None:
            ax.axvline(failure_s / 60.0, color="k", ls=":", lw=1.2,
                       label="failure" if i == 0 else None)
        ax.set_ylabel(f"#{i} (kN)", fontsize=8)
        ax.set_title(str(names[i]), fontsize=8, loc="right")
        ax.grid(True, alpha=0.3)
    out = _finish_time_plot(fig, axes, tm, "Thrust per thruster (thrusters/state)", out,
                            "upper left")
    if tau_demand is None or tau_allocated is None:
        return out
    ta = _arr("t_alloc", t_alloc) / 60.0
    fig, axes = _figure(3, size=(10.0, 8.0))
    for i, (name, unit) in enumerate(_DOF_FORCE):
        ax = axes[i, 0]
        ax.plot(ta, np.asarray(tau_demand)[:, i] / 1e6, color="tab:gray", lw=0.8,
                label="demand (tau)")
        ax.plot(ta, np.asarray(tau_allocated)[:, i] / 1e6, color="tab:blue", lw=0.8,
                label="allocated")
        if failure_s is not None:
            ax.axvline(failure_s / 60.0, color="k", ls=":", lw=1.2)
        ax.set_ylabel(f"{name} ({unit})")
        ax.grid(True, alpha=0.3)
    _finish_time_plot(fig, axes, ta, "Thrust allocation: demanded and attained force",
                      Path(out).with_name("allocation.png"), "upper left")
    return out


def plot_distributions(data, keys, labels, out, title="") -> Path:
    """Draw box plots of quantities per controller (one panel per quantity).

    ``data``: {key: {controller: [value per run]}}; boxes show the quartiles, whiskers
    1.5 IQR, every run beyond them as a point; n per controller under its box. A panel
    without values says so.
    """
    keys = list(keys)
    if not keys:
        raise ValueError("keys: empty")
    fig = Figure(figsize=(3.6 * len(keys), 4.2), dpi=_DPI)
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, len(keys), squeeze=False)[0]
    for ax, key, label in zip(axes, keys, labels):
        series = {c: v for c, v in data[key].items()}
        names = list(series)
        if not any(series.values()):
            ax.text(0.5, 0.5, "no scored values", ha="center", va="center",
                    transform=ax.transAxes)
        else:
            ax.boxplot([series[c] if series[c] else [np.nan] for c in names])
            ax.set_xticks(range(1, len(names) + 1))
            ax.set_xticklabels([f"{c}\nn={len(series[c])}" for c in names], fontsize=8)
        ax.set_title(label, fontsize=9)
        ax.grid(True, axis="y", alpha=0.3)
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return _save(fig, out)


def plot_estimate(t, eta, eta_hat, out, gnss=None, window=None) -> Path:
    """Observer estimate beside the truth: x, y, psi, and their errors.

    eta (N, 3) true pose, eta_hat (N, 3) the observer's LF estimate (state_estimate), gnss
    (N, 2) the DGNSS fixes (NaN between fixes) or None; window (t0, t1) s: the span drawn
    (default: the last 10 min, where the wave motion is visible), errors below each DOF.
    """
    t = _arr("t", t)
    eta = _arr("eta", eta, 3, t.size)
    eta_hat = _arr("eta_hat", eta_hat, 3, t.size)
    t0, t1 = window if window is not None else (max(t[0], t[-1] - 600.0), t[-1])
    m = (t >= t0) & (t <= t1)
    tm = t[m] / 60.0
    fig, axes = _figure(6, size=(10.0, 11.0))
    for i, (name, unit) in enumerate(_DOF_POSE):
        ax, ae = axes[2 * i, 0], axes[2 * i + 1, 0]
        if i < 2:
            y, yh = eta[m, i], eta_hat[m, i]
            e = yh - y
            if gnss is not None:
                g = np.asarray(gnss, dtype=float)[m, i]
                ok = np.isfinite(g)
                ax.plot(tm[ok], g[ok], ".", ms=2.5, color="0.6", label="DGNSS fixes")
        else:
            y, yh = np.degrees(eta[m, 2]), np.degrees(eta_hat[m, 2])
            e = np.degrees(np.angle(np.exp(1j * (eta_hat[m, 2] - eta[m, 2]))))
        ax.plot(tm, y, color="tab:blue", lw=0.9, label="truth (with wave motion)")
        ax.plot(tm, yh, color="tab:red", lw=1.2, label="estimate (low-frequency)")
        ax.set_ylabel(f"{name} ({unit})")
        ae.plot(tm, e, color="tab:purple", lw=0.9)
        ae.set_ylabel(f"error ({unit})")
        for a in (ax, ae):
            a.grid(True, alpha=0.3)
    return _finish_time_plot(fig, axes, tm, "Observer estimate beside the truth", out)
