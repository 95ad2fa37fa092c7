"""Figures that compare runs (matplotlib, Agg canvas, no pyplot, no display).

``plot_overlay`` (x, y, psi of several runs over the waypoints), ``plot_paired`` (forest plot
of paired differences and the paper's verdicts), ``plot_gains`` (disturbance L2 gains per
controller), ``plot_distributions`` (box plots per controller). Each writes one PNG and
returns its path; ``label`` (e.g. "case 1, reference model, 5 seeds") is the title's second
line. The conventions are dps_eval.plots' (time in minutes, positions in m, headings in deg
drawn continuous, gains in m/MN and mrad/(MN m)).
"""
from __future__ import annotations

from pathlib import Path
from typing import Mapping

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from dps_eval.plots import (
    _DOF_POSE,
    _DPI,
    _arr,
    _figure,
    _heading_deg,
    _save,
    _title,
    _waypoint_steps,
)

__all__ = ["plot_overlay", "plot_paired", "plot_gains", "plot_distributions"]


def plot_overlay(runs: Mapping[str, tuple], path, out, label=None) -> Path:
    """Comparison figure: x, y, psi versus time (min) of several runs over the raw waypoints.

    runs maps label -> (t (N,), eta (N, 3)); the runs may have different lengths.
    """
    if not runs:
        raise ValueError("runs: empty")
    data = {}
    t_stop = -np.inf
    t_start = np.inf
    for name, (t, eta) in runs.items():
        t = _arr(f"runs[{name!r}] t", t)
        eta = _arr(f"runs[{name!r}] eta", eta, 3, t.size)
        data[name] = (t, eta)
        t_stop, t_start = max(t_stop, t[-1]), min(t_start, t[0])
    tw, wv = _waypoint_steps(path, t_stop, t_start)
    fig, axes = _figure(3, size=(11.0, 8.5))
    for i, (name, unit) in enumerate(_DOF_POSE):
        ax = axes[i, 0]
        wp = wv[:, i] if i < 2 else np.degrees(wv[:, 2])
        ax.step(tw / 60.0, wp, where="post", color="k", ls="--", lw=1.0, label="waypoints (raw)")
        for run, (t, eta) in data.items():
            y = eta[:, i] if i < 2 else _heading_deg(eta[:, 2], t, path)
            ax.plot(t / 60.0, y, lw=0.9, label=str(run))
        ax.set_ylabel(f"{name} ({unit})")
        ax.grid(True, alpha=0.3)
    axes[0, 0].legend(loc="best", fontsize=8, ncol=min(len(data) + 1, 6))
    axes[-1, 0].set_xlabel("time (min)")
    axes[-1, 0].set_xlim(t_start / 60.0, t_stop / 60.0)
    _title(fig, "Controller comparison: vessel pose versus time", label)
    fig.tight_layout()
    return _save(fig, out)


#: forest-plot colour per verdict (after the Holm adjustment); a pair that reproduces only
#: on its unadjusted interval is drawn pale green
_VERDICT_COLOURS = {"reproduces": "tab:green", "reversed": "tab:red"}
_UNADJUSTED_ONLY = "#9fd89f"


def _colour(row):
    if row.get("verdict") in _VERDICT_COLOURS:
        return _VERDICT_COLOURS[row["verdict"]]
    if row.get("verdict_unadjusted") == "reproduces":
        return _UNADJUSTED_ONLY
    return "0.45"


def plot_paired(paired, keys, labels, out, scales=None, label=None) -> Path:
    """Draw a forest plot of paired differences a - b with their unadjusted intervals.

    One panel per quantity of ``keys`` (titles ``labels``); green where the paper's ranking
    reproduces after the Holm adjustment, pale green where it reproduces only on the
    unadjusted interval, red where it is reversed, grey otherwise. ``paired``:
    dps_eval.paired.paired_differences output; ``scales``: optional display factor per key.
    """
    keys = list(keys)
    if not keys:
        raise ValueError("keys: empty")
    fig = Figure(figsize=(4.0 * len(keys), 0.45 * 12 + 1.5), dpi=_DPI)
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, len(keys), squeeze=False)[0]
    for ax, key, name in zip(axes, keys, labels):
        rows = [r for r in paired["metrics"].get(key, []) if r["mean"] is not None]
        scale = (scales or {}).get(key, 1.0)
        for j, r in enumerate(rows):
            colour = _colour(r)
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
        ax.set_title(name, fontsize=9)
        ax.grid(True, axis="x", alpha=0.3)
    level = 100 * paired.get("level", 0.95)
    _title(fig, f"Paired differences over seeds ({level:g} % t intervals, unadjusted; green: "
                "the paper's ranking reproduces after the Holm adjustment, pale green: "
                "unadjusted only, red: reversed)", label, fontsize=10)
    fig.tight_layout()
    return _save(fig, out)


def plot_gains(table, out, label=None) -> Path:
    """Plot the disturbance L2 gain per controller and DOF (mean over seeds, error bars min..max).

    From a comparison_data json dict; surge and sway in m/MN, yaw in mrad/(MN m).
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
    _title(fig, "Empirical L2 gain from the applied load to the body-frame error "
                "(settled windows)", label, fontsize=10)
    fig.tight_layout()
    return _save(fig, out)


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
    for ax, key, name in zip(axes, keys, labels):
        series = {c: v for c, v in data[key].items()}
        names = list(series)
        if not any(series.values()):
            ax.text(0.5, 0.5, "no scored values", ha="center", va="center",
                    transform=ax.transAxes)
        else:
            ax.boxplot([series[c] if series[c] else [np.nan] for c in names])
            ax.set_xticks(range(1, len(names) + 1))
            ax.set_xticklabels([f"{c}\nn={len(series[c])}" for c in names], fontsize=8)
        ax.set_title(name, fontsize=9)
        ax.grid(True, axis="y", alpha=0.3)
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return _save(fig, out)
