"""Comparison of controllers over seeds beside the paper's Tables 4 and 6.

- ``comparison_data(results, case, reference)``: per controller and compared quantity
  (dps_eval.metrics.compared_values) mean, std, min, max over the seeds beside the paper's
  value, the rankings of the means and, under ``paired``, dps_eval.paired's statistics;
- ``comparison_markdown(data)``: its tables as markdown;
- ``comparison_table(results, case, reference)``: both, (markdown, data).

Splitting the two lets a page of several comparisons adjust the verdicts of all of them as
one family (dps_eval.paired.holm_verdicts) before they are written. Units: SI in the data;
gains shown in m/MN and mrad/(MN m).
"""
from __future__ import annotations

from typing import Any, Mapping, Sequence

import numpy as np

from dps_eval.metrics import (
    _COMPARE,
    _PAPER_KEY,
    DOFS,
    GAIN_DEFINITION,
    GAIN_UNITS,
    LABELS,
    PAPER_TABLES,
    _case_key,
    _fmt,
    _ordered,
    _show,
)
from dps_eval.paired import paired_differences, paired_markdown

__all__ = ["comparison_data", "comparison_markdown", "comparison_table"]

#: columns of the main table: (quantity, with the paper's column beside it)
_MAIN = (("response_time_s", True), ("fluctuation_m", True), ("overshoot_m", False),
         ("overshoot_waypoint_m", True), ("settled_offset_m", False),
         ("steady_state_error_m", False), ("yaw_rms_deg", False))
_TITLE = {"case1": "Case 1 (paper Table 4)", "case2": "Case 2 (paper Table 6)"}


def _spread(values: Sequence[float | None]) -> dict[str, Any]:
    vals = np.array([v for v in values if v is not None], dtype=float)
    if vals.size == 0:
        return {"mean": None, "std": None, "min": None, "max": None, "n": 0}
    std = float(np.std(vals, ddof=1)) if vals.size > 1 else 0.0
    return {"mean": float(vals.mean()), "std": std, "min": float(vals.min()),
            "max": float(vals.max()), "n": int(vals.size)}


def _controller_entry(runs, paper):
    entry = {"n_seeds": len(runs), "metrics": {}}
    for key, get in _COMPARE:
        s = _spread([get(m) for m in runs])
        s["paper"] = paper.get(_PAPER_KEY[key]) if key in _PAPER_KEY else None
        entry["metrics"][key] = s
    sats = [m.get("saturation_fraction") for m in runs
            if m.get("saturation_fraction") is not None]
    entry["saturation_fraction_mean"] = (
        [float(v) for v in np.mean(np.array(sats, dtype=float), axis=0)] if sats else None)
    return entry


def comparison_data(results: Mapping[str, Sequence[Mapping[str, Any]]], case,
                    reference: str | None = None) -> dict[str, Any]:
    """Compare controllers over seeds beside the paper's values (json-able dict).

    ``results`` maps controller name -> list of ``compute_metrics``/``score_arrays`` dicts
    (one per seed, with ``seed`` for the pairing). For each quantity the per-run value is
    the run's mean over step-axis pairs (yaw: the run's RMS; gains: the run's gain); the
    data give mean, std, min, max over seeds (sample std, 0 for a single seed) and the
    paper's number for the case (None where the paper has none, e.g. PID), a ranking (best
    first) of ours and the paper's per ranked metric and, under ``paired``, the paired
    statistics (dps_eval.paired.paired_differences, adjusted over this comparison).
    ``reference`` names the reference mode for the title.
    """
    ck = _case_key(case)
    paper_case = PAPER_TABLES[ck]
    if not results:
        raise ValueError("results: empty (no controllers)")
    data: dict[str, Any] = {"case": ck, "reference": reference, "controllers": {},
                            "ranking": {}}
    for name in _ordered(results):
        runs = list(results[name])
        if not runs:
            raise ValueError(f"results[{name!r}]: no runs")
        data["controllers"][str(name)] = _controller_entry(
            runs, paper_case.get(str(name).lower(), {}))
    data["disturbance_gain_units"] = dict(GAIN_UNITS)
    data["disturbance_gain_definition"] = GAIN_DEFINITION
    for key in _PAPER_KEY:
        ours = [(c, e["metrics"][key]["mean"]) for c, e in data["controllers"].items()
                if e["metrics"][key]["mean"] is not None]
        theirs = [(c, e["metrics"][key]["paper"]) for c, e in data["controllers"].items()
                  if e["metrics"][key]["paper"] is not None]
        data["ranking"][key] = {"ours": [c for c, _ in sorted(ours, key=lambda p: p[1])],
                                "paper": [c for c, _ in sorted(theirs, key=lambda p: p[1])]}
    data["paired"] = paired_differences(results, ck)
    return data


def _cell(key, s):
    if s["mean"] is None:
        return "-"
    return (f"{_show(key, s['mean'])} +- {_show(key, s['std'])} "
            f"[{_show(key, s['min'])}, {_show(key, s['max'])}]")


def _main_table(data):
    head = ["Controller", "seeds"]
    for key, with_paper in _MAIN:
        head.append("Largest settled offset, signed (m)" if key == "settled_offset_m"
                    else LABELS[key])
        if with_paper:
            head.append("paper overshoot" if key == "overshoot_waypoint_m" else "paper")
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for name, entry in data["controllers"].items():
        row = [name, str(entry["n_seeds"])]
        for key, with_paper in _MAIN:
            s = entry["metrics"][key]
            row.append(_cell(key, s))
            if with_paper:
                row.append(_fmt(s["paper"], 0 if key == "response_time_s" else 2))
        lines.append("| " + " | ".join(row) + " |")
    return lines


def _gain_table(data):
    lines = ["| Controller | " + " | ".join(LABELS[f"disturbance_gain_{d}"] for d in DOFS)
             + " | Saturated X / Y / N |", "|---|---|---|---|---|"]
    for name, entry in data["controllers"].items():
        sat = entry["saturation_fraction_mean"]
        sat_s = "-" if sat is None else " / ".join(f"{100 * f:.2f} %" for f in sat)
        lines.append(f"| {name} | " + " | ".join(
            _cell(f"disturbance_gain_{d}", entry["metrics"][f"disturbance_gain_{d}"])
            for d in DOFS) + f" | {sat_s} |")
    return lines


def comparison_markdown(data: Mapping[str, Any]) -> str:
    """Return the markdown of a comparison_data dict: main table, gains, rankings, paired."""
    ck = data["case"]
    title = _TITLE[ck] + (f", {data['reference']}" if data.get("reference") else "")
    lines = [f"**{title}**: ours = mean +- std [min, max] over seeds of each run's mean over "
             "step-axis pairs (settled offset: of each run's largest, > 0 beyond the "
             "waypoint); paper = published value (the paper does not define its "
             "overshoot: it stands beside the waypoint variant).", "", *_main_table(data),
             "", "Disturbance attenuation: empirical L2 gain from the applied load d to the "
             "body-frame error over the settled windows (definition in docs/results.md), "
             "mean +- std [min, max] over seeds; saturated time per DOF (mean over seeds).",
             "", *_gain_table(data), ""]
    for key in _PAPER_KEY:
        r = data["ranking"][key]
        lines.append(f"- {LABELS[key]} ranking of the means, best first: ours "
                     f"{', '.join(r['ours']) or '-'}; paper {', '.join(r['paper']) or '-'}")
    if ck == "case2":
        lines.append("- The paper's Table 6 has no RAFC overshoot "
                     "(its text implies about 0.20 m).")
    lines += ["", paired_markdown(data["paired"])]
    return "\n".join(lines)


def comparison_table(results: Mapping[str, Sequence[Mapping[str, Any]]], case,
                     reference: str | None = None) -> tuple[str, dict]:
    """Return (markdown, data) of comparison_data (see there) and comparison_markdown."""
    data = comparison_data(results, case, reference)
    return comparison_markdown(data), data
