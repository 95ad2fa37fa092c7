"""Figures of one dynamic-positioning run (matplotlib, Agg canvas, no pyplot, no display).

Every function takes plain arrays and an output path, writes one PNG and returns the path
(``pathlib.Path``); ``label`` (e.g. "case 1, rafc, seed 0") is the title's second line.
Figures are built on ``matplotlib.figure.Figure`` with an explicit Agg canvas, so no global
pyplot state or GUI backend is touched and nothing leaks between calls. ``pose_error`` gives
the data of the error figure. Figures comparing runs are in dps_eval.plots_compare.

Conventions: time in minutes on the horizontal axis; positions in metres, heading in degrees;
forces in MN and moments in MN*m. Headings are drawn continuous (unwrapped; waypoint headings
unwrapped along the table, i.e. shortest turn between rows; each vessel signal shifted by whole
turns to start within 180 deg of the active waypoint), so a heading near +-180 deg does not
jump by 360 deg.
"""
from __future__ import annotations

import os
from pathlib import Path
import numpy as np
from dps_common.marine import saturate, wrap_angle
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

__all__ = ["plot_pose", "plot_error", "pose_error", "plot_xy", "plot_tau", "plot_adaptive",
           "plot_steps", "plot_thrusters", "plot_estimate"]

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
    axes = fig.subplots(rows, cols, sharex="col", squeeze=False)
    return fig, axes


def _save(fig, out) -> Path:
    if out is None:
        raise TypeError("out: output path is required")
    out = Path(os.fspath(out))
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, format="png", dpi=_DPI)
    return out


def _title(fig, text, label=None, **kw):
    """Set the figure title: ``text``, and the run's ``label`` on a second line if given."""
    fig.suptitle(text if not label else f"{text}\n{label}", **kw)


def _finish_time_plot(fig, axes, tm, title, out, legend_loc="best", label=None):
    """Legend (if anything is labelled), time axis (min) and title of time plots; save."""
    if axes[0, 0].get_legend_handles_labels()[0]:
        axes[0, 0].legend(loc=legend_loc, fontsize=8)
    axes[-1, 0].set_xlabel("time (min)")
    axes[-1, 0].set_xlim(tm[0], tm[-1])
    _title(fig, title, label)
    fig.tight_layout()
    return _save(fig, out)


def _waypoint_steps(path, t_stop, t_start=None):
    """(time, values (K, 3)) of the raw waypoint table as a step signal up to t_stop.

    Only the rows active in [t_start, t_stop) (every row from the first when t_start is
    None): rows the run never reached would stretch the axes' limits to the whole path.
    """
    p = _arr("path", path, 4)
    vals = p[:, 1:4].copy()
    vals[:, 2] = np.unwrap(vals[:, 2])  # shortest turn between successive waypoint headings
    first = 0 if t_start is None else max(int(np.searchsorted(p[:, 0], t_start, "right")) - 1, 0)
    last = max(int(np.searchsorted(p[:, 0], t_stop, "left")), first + 1)   # rows < t_stop
    tt = np.append(p[first:last, 0], max(float(t_stop), float(p[last - 1, 0])))
    return tt, np.vstack([vals[first:last], vals[last - 1:last]])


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


def _settled_window(t, path, settle_s=120.0, min_s=60.0):
    """(t0, t1) of the latest waypoint hold's settled part holding min_s of data, or None.

    The part of a row's window after its first ``settle_s`` (the fluctuation window of
    dps_eval.metrics), half-open; None for a single-waypoint path (its whole run is one
    hold).
    """
    p = np.asarray(path, dtype=float)
    if p.shape[0] < 2:
        return None
    ends = np.append(p[1:, 0], np.inf)
    for k in range(p.shape[0] - 1, -1, -1):
        t0, t1 = p[k, 0] + settle_s, min(ends[k], t[-1])
        if t1 - t0 >= min_s and np.count_nonzero((t >= t0) & (t < t1)) > 1:
            return float(t0), float(t1)
    return None


def _pose_series(i, t, eta, eta_d, path, wv):
    """(waypoint steps, vessel, desired or None) of DOF i as drawn (m, or deg continuous)."""
    if i < 2:
        return wv[:, i], eta[:, i], None if eta_d is None else eta_d[:, i]
    return (np.degrees(wv[:, 2]), _heading_deg(eta[:, 2], t, path),
            None if eta_d is None else _heading_deg(eta_d[:, 2], t, path))


def _zoom_to(ax, t, series, window):
    """Limit ax to the time window (min) and scale y to the series' values in it."""
    m = (t >= window[0]) & (t < window[1])
    vals = np.concatenate([np.asarray(v)[m] for v in series if v is not None])
    vals = vals[np.isfinite(vals)]
    lo, hi = float(vals.min()), float(vals.max())
    pad = 0.08 * (hi - lo) if hi > lo else max(1e-3, 1e-3 * abs(hi))
    ax.set_xlim(window[0] / 60.0, window[1] / 60.0)
    ax.set_ylim(lo - pad, hi + pad)


def plot_pose(t, eta, eta_d, path, out, failure_s=None, label=None) -> Path:
    """x, y, psi versus time (min), as the paper's Figures 3 and 4.

    eta (N, 3) measured pose; eta_d (N, 3) desired (reference-model) path, drawn dashed, or
    None; path (M, 4) raw waypoints (time_s, x_m, y_m, psi_rad) drawn as steps;
    ``failure_s``: a thruster failure's time (s), marked. With several waypoints a right
    column zooms on the settled part of the latest hold (``_settled_window``), its axes
    scaled to the motion there: the whole path's limits would flatten it to a line.
    """
    t = _arr("t", t)
    eta = _arr("eta", eta, 3, t.size)
    eta_d = None if eta_d is None else _arr("eta_d", eta_d, 3, t.size)
    tw, wv = _waypoint_steps(path, t[-1], t[0])
    tm = t / 60.0
    zoom = _settled_window(t, path)
    fig, axes = _figure(3, 1 if zoom is None else 2,
                        size=(10.0, 8.5) if zoom is None else (14.0, 8.5))
    for i, (name, unit) in enumerate(_DOF_POSE):
        wp, y, yd = _pose_series(i, t, eta, eta_d, path, wv)
        for c in range(axes.shape[1]):
            ax = axes[i, c]
            ax.step(tw / 60.0, wp, where="post", color="0.55", lw=1.0, label="waypoints (raw)")
            if yd is not None:
                ax.plot(tm, yd, "--", color="tab:orange", lw=1.3, label="desired path")
            ax.plot(tm, y, color="tab:blue", lw=1.0, label="vessel")
            if failure_s is not None:
                ax.axvline(failure_s / 60.0, color="k", ls=":", lw=1.2,
                           label="thruster failure" if i == 0 else None)
            ax.grid(True, alpha=0.3)
        axes[i, 0].set_ylabel(f"{name} ({unit})")
        if zoom is not None:
            # the waypoint step value at each sample, so its line counts in the zoom's scale
            wpt = wp[np.clip(np.searchsorted(tw, t, side="right") - 1, 0, len(wp) - 1)]
            _zoom_to(axes[i, 1], t, (y, yd, wpt), zoom)
    if zoom is not None:
        axes[0, 1].set_title(f"zoom: settled part of the latest hold, {zoom[0] / 60:.1f} - "
                             f"{zoom[1] / 60:.1f} min", fontsize=9)
        axes[-1, 1].set_xlabel("time (min)")
    return _finish_time_plot(fig, axes, tm, "Vessel pose versus time", out, label=label)


def pose_error(t, eta, eta_d, path) -> np.ndarray:
    """Pose error against the desired pose, (N, 3): north m, east m, heading rad (wrapped).

    The desired pose is eta_d (the reference model's output) where its row is finite, else
    the raw waypoint active at t (the path row with time_s <= t; the first before it); the
    heading error is wrapped to (-pi, pi] by the suite's one wrap (dps_common.marine).
    """
    t = _arr("t", t)
    eta = _arr("eta", eta, 3, t.size)
    p = _arr("path", path, 4)
    row = np.clip(np.searchsorted(p[:, 0], t, side="right") - 1, 0, p.shape[0] - 1)
    desired = p[row, 1:4].copy()
    if eta_d is not None:
        eta_d = _arr("eta_d", eta_d, 3, t.size)
        ok = np.all(np.isfinite(eta_d), axis=1)
        desired[ok] = eta_d[ok]
    err = eta - desired
    err[:, 2] = wrap_angle(err[:, 2])
    return err


def plot_error(t, eta, eta_d, path, out, footprint=None, failure_s=None, label=None) -> Path:
    """Position and heading error against the desired pose versus time (min).

    Panels: north and east error (m), horizontal distance from the desired position (m),
    heading error (deg); data from ``pose_error``. ``footprint``: a radius (m) marked on the
    distance panel (station keeping; ``_mark_footprint``); ``failure_s``: a thruster
    failure's time (s), marked. Each panel is scaled to its error.
    """
    err = pose_error(t, eta, eta_d, path)
    t = np.asarray(t, dtype=float)
    tm = t / 60.0
    fig, axes = _figure(4, size=(10.0, 9.5))
    series = ((err[:, 0], "north error", "m", "tab:blue"),
              (err[:, 1], "east error", "m", "tab:green"),
              (np.hypot(err[:, 0], err[:, 1]), "distance", "m", "tab:purple"),
              (np.degrees(err[:, 2]), "heading error", "deg", "tab:red"))
    for ax, (y, name, unit, colour) in zip(axes[:, 0], series):
        ax.plot(tm, y, color=colour, lw=0.9)
        if name != "distance":
            ax.axhline(0.0, color="0.3", lw=0.8)
        ax.set_ylabel(f"{name} ({unit})")
        ax.grid(True, alpha=0.3)
        if failure_s is not None:
            ax.axvline(failure_s / 60.0, color="k", ls=":", lw=1.2,
                       label="thruster failure")
    if footprint is not None:
        _mark_footprint(axes[2, 0], float(footprint), float(np.nanmax(series[2][0])))
    what = "eta_d, the reference tracked" if eta_d is not None else "the raw waypoints"
    return _finish_time_plot(fig, axes, tm, f"Pose error against the desired pose ({what})",
                             out, label=label)


def _mark_footprint(ax, radius, largest):
    """Mark the footprint radius on the distance panel: a line, or a note far above the data.

    A line at a radius more than three times the largest distance would flatten the
    distance to the bottom of the panel; the note gives the radius and the margin instead.
    """
    if largest >= radius / 3.0:
        ax.axhline(radius, color="k", ls="--", lw=1.0, label=f"footprint radius {radius:g} m")
        ax.legend(loc="best", fontsize=8)
        return
    ax.text(0.99, 0.95, f"footprint radius {radius:g} m (off scale): largest distance "
                        f"{largest:.2f} m, {100 * largest / radius:.0f} % of it",
            transform=ax.transAxes, ha="right", va="top", fontsize=8,
            bbox={"facecolor": "white", "alpha": 0.8, "edgecolor": "0.6"})


def _circle(ax, centres, radius, name):
    a = np.linspace(0.0, 2.0 * np.pi, 181)
    for j, (x0, y0) in enumerate(centres):
        ax.plot(y0 + radius * np.sin(a), x0 + radius * np.cos(a), ":", color="k", lw=1.0,
                label=name if j == 0 else None)


def plot_xy(eta, eta_d, path, out, footprint=None, failure_index=None, label=None) -> Path:
    """Track in the horizontal plane: y east horizontal, x north vertical, equal aspect.

    ``footprint``: a radius (m) drawn as a circle about every waypoint (the positions held;
    case 3's one held position); a single-waypoint run also gets an inset zoomed on its
    track. ``failure_index``: the sample of a thruster failure, marked.
    """
    eta = _arr("eta", eta, 3)
    eta_d = None if eta_d is None else _arr("eta_d", eta_d, 3)
    p = _arr("path", path, 4)
    fig = Figure(figsize=(8.0, 8.0), dpi=_DPI)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    axes = [ax]
    if footprint is not None and p.shape[0] == 1:
        axes.append(ax.inset_axes([0.06, 0.06, 0.34, 0.34]))
    for a in axes:
        a.plot(p[:, 2], p[:, 1], "s", color="0.4", ms=5, mfc="none", label="waypoints")
        if eta_d is not None:
            a.plot(eta_d[:, 1], eta_d[:, 0], "--", color="tab:orange", lw=1.3,
                   label="desired path")
        a.plot(eta[:, 1], eta[:, 0], color="tab:blue", lw=1.0, label="vessel")
        a.plot(eta[0, 1], eta[0, 0], "o", color="tab:green", ms=7, label="start")
        a.plot(eta[-1, 1], eta[-1, 0], "X", color="tab:red", ms=8, label="end")
        if failure_index is not None:
            a.plot(eta[failure_index, 1], eta[failure_index, 0], "D", color="k", ms=6,
                   label="thruster failure")
        a.set_aspect("equal", adjustable="datalim")
        a.grid(True, alpha=0.3)
    if footprint is not None:
        where = "the held position" if p.shape[0] == 1 else "each waypoint"
        _circle(ax, p[:, 1:3], float(footprint), f"footprint {float(footprint):g} m about "
                                                 f"{where}")
    if len(axes) > 1:
        axes[1].set_title("zoom on the track", fontsize=8)
        axes[1].tick_params(labelsize=7)
    ax.set_xlabel("y, east (m)")
    ax.set_ylabel("x, north (m)")
    ax.legend(loc="upper right", fontsize=8)
    _title(fig, "Vessel track (north-east plane)", label)
    fig.tight_layout()
    return _save(fig, out)


def plot_tau(t, tau, tau_max, out, label=None) -> Path:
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
    return _finish_time_plot(fig, axes, tm, "Control forces (body frame)", out, "upper left",
                             label)


def plot_adaptive(t, theta_min, theta_max, theta_norm, bounds=None, out=None,
                  label=None) -> Path:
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
    _title(fig, "Adaptive fuzzy parameters per DOF", label)
    fig.tight_layout()
    return _save(fig, out)


def plot_steps(per_step, out, label=None) -> Path:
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
    _title(fig, "Overshoot per step: textbook (settled) against the raw-waypoint variant",
           label)
    fig.tight_layout()
    return _save(fig, out)


def plot_thrusters(t, thrust, T_max, names, out, failure_s=None, t_alloc=None,
                   tau_demand=None, tau_allocated=None, label=None) -> Path:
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
                            "upper left", label)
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
                      Path(out).with_name("allocation.png"), "upper left", label)
    return out


def plot_estimate(t, eta, eta_hat, out, gnss=None, window=None, label=None) -> Path:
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
            e = np.degrees(wrap_angle(eta_hat[m, 2] - eta[m, 2]))
        ax.plot(tm, y, color="tab:blue", lw=0.9, label="truth (with wave motion)")
        ax.plot(tm, yh, color="tab:red", lw=1.2, label="estimate (low-frequency)")
        ax.set_ylabel(f"{name} ({unit})")
        ae.plot(tm, e, color="tab:purple", lw=0.9)
        ae.set_ylabel(f"error ({unit})")
        for a in (ax, ae):
            a.grid(True, alpha=0.3)
    return _finish_time_plot(fig, axes, tm, "Observer estimate beside the truth", out,
                             label=label)
