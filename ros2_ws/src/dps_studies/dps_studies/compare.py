"""compare: every controller on identical seas, our numbers beside the paper's tables.

The tables of a comparison (scripts/compare.sh runs it: dps_tools.compare_runs):
``core_results`` runs the in-memory closed loop (dps_loop.core.run_core, batched over the
seeds; a recorded lockstep run scores identically); ``ros_results`` collects the
metrics.json of finished ROS runs (run_case, one per controller and seed); ``write_outputs``
writes DIR/table.md, DIR/table.json (means, spreads, rankings, the paired statistics under
"paired"), DIR/overlay.png, DIR/gains.png and DIR/paired.png; case 3: the failure and
thruster metrics (CASE3_KEYS) and their paired statistics (dps_eval.paired). Manual:
docs/comparing.md.
"""
import json
import time
from pathlib import Path

import numpy as np
from dps_common.cli import UsageError, positive_number
from dps_eval import plots_compare
from dps_eval.comparison import comparison_data, comparison_markdown
from dps_eval.metrics import LABELS, _ordered
from dps_eval.observer_compare import observer_comparison
from dps_eval.paired import ci_cell, paired_differences
from dps_eval.score import load_run, score_core_run
from dps_loop.core import run_core
from dps_loop.observation import measurement_kinds
from dps_loop.scenario import scenario

#: reference modes: name -> (raw_steps, label for the tables)
#: case 3 (single-failure station keeping): quantities compared, lower is better for each
CASE3_KEYS = {
    "max_deviation_m": (lambda m: m["failure"]["max_deviation_m"], "max deviation after "
                        "the failure (m)"),
    "time_outside_s": (lambda m: m["failure"]["time_outside_m"]["seconds"],
                       "time beyond the footprint radius after the failure (s)"),
    "max_heading_error_deg": (lambda m: m["failure"]["max_heading_error_deg"],
                              "max heading error after the failure (deg)"),
    "power_proxy": (lambda m: m["thrusters"]["power_proxy"], "power proxy, mean "
                    "sum (T/T_max)^1.5"),
    "thrust_variation_MN": (lambda m: m["thrusters"]["thrust_variation_N"]["total"] / 1e6,
                            "thrust variation sum abs(dT) (MN)"),
    "utilisation": (lambda m: m["thrusters"]["utilisation"]["mean"],
                    "mean thrust utilisation"),
}

REFERENCES = {"model": (False, "reference model (speed-limited 3rd-order filter)"),
              "raw_steps": (True, "raw waypoint steps (the paper's mode)")}


def reference_mode(raw_steps):
    """'raw_steps' or 'model'."""
    return "raw_steps" if raw_steps else "model"


def core_results(case, controllers, seeds, n_steps=None, raw_steps=False, observer="off"):
    """Return {controller: [metrics per seed]}, {controller: (t, eta of seed 0)} from run_core.

    ``observer``: "off" (the true state), "on" (sensors and observer, measurement
    "observer", results under "<controller>+observer") or "both".
    """
    results, traces = {}, {}
    for name, kind in [(c, k) for c in controllers for k in measurement_kinds(observer)]:
        sc = scenario(case, raw_steps=bool(raw_steps), measurement=kind)
        start = time.perf_counter()
        run = run_core(sc, name, seeds, n_steps=n_steps)
        label = name if kind == "true" else f"{name}+{kind}"
        wall = time.perf_counter() - start
        results[label] = []
        for b, seed in enumerate(seeds):
            results[label].append(score_core_run(run, b, sc, case=int(case),
                                                 controller=name, seed=int(seed),
                                                 reference=reference_mode(raw_steps),
                                                 wall_time_s=wall / len(seeds)))
        traces[label] = (run["t"], run["eta"][0])
        print(f"compare: case {case} {label} ({reference_mode(raw_steps)}): {len(seeds)} "
              f"seed(s) in {wall:.1f} s", flush=True)
    return results, traces


def case3_table(results):
    """Markdown and data of the case-3 comparison: means per controller, paired statistics."""
    names = _ordered(results)
    getters = {k: g for k, (g, _) in CASE3_KEYS.items()}
    data = {"case": 3, "controllers": names, "means": {}, "per_seed": {},
            "failed_thruster": sorted({m["failure"]["name"] for r in results.values()
                                       for m in r if m["failure"]["name"]})}
    for c in names:
        rows = [{k: g(m) for k, g in getters.items()} for m in results[c]]
        data["per_seed"][c] = rows
        data["means"][c] = {k: (float(np.mean([r[k] for r in rows if r[k] is not None]))
                                if any(r[k] is not None for r in rows) else None)
                            for k in getters}
    data["paired"] = paired_differences(results, None, getters=getters)
    lines = [f"# Case 3: single-failure station keeping "
             f"({', '.join(data['failed_thruster']) or 'no'} failure)", "",
             "| quantity (lower is better) | " + " | ".join(names) + " |",
             "|---|" + "---|" * len(names)]
    for k, (_, label) in CASE3_KEYS.items():
        cells = [("-" if data["means"][c][k] is None else f"{data['means'][c][k]:.4g}")
                 for c in names]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    lines += ["", "Paired differences a - b over the same seeds (mean [95 % CI] (seeds a "
              "better / n)):", "", "| quantity | a - b | difference |", "|---|---|---|"]
    for k, (_, label) in CASE3_KEYS.items():
        for row in data["paired"]["metrics"][k]:
            lines.append(f"| {label} | {row['a']} - {row['b']} | {ci_cell(k, row)} |")
    return "\n".join(lines), data


def ros_results(run_dirs, raw_steps=False):
    """Return the same from finished run directories (metrics.json + bag/)."""
    results, traces = {}, {}
    for d in map(Path, run_dirs):
        m = json.loads((d / "metrics.json").read_text())
        m["reference"] = reference_mode(raw_steps)
        name = m["controller"] + ("+observer" if m.get("observer") else "")
        results.setdefault(name, []).append(m)
        if name not in traces or m.get("seed") == 0:
            run = load_run(d / "bag")
            traces[name] = (run["t"], run["eta"])
    return results, traces


def comparison(results, case, raw_steps=False):
    """dps_eval.comparison.comparison_data of case 1 or 2 in a reference mode."""
    data = comparison_data(results, case, REFERENCES[reference_mode(raw_steps)][1])
    data["reference_mode"] = reference_mode(raw_steps)
    return data


def figure_label(case, raw_steps, seeds):
    """Return what a comparison figure's title says of its runs: case, mode, seeds."""
    n = len(seeds)
    return (f"case {case}, {REFERENCES[reference_mode(raw_steps)][1].split(' (')[0]}, "
            f"{n} seed{'s' if n != 1 else ''}")


def write_outputs(results, traces, case, out, raw_steps=False, data=None):
    """table.md, table.json, overlay.png, gains.png, paired.png in ``out``; the markdown.

    ``data``: the comparison (``comparison``) when the caller has already made it, e.g.
    with its verdicts adjusted over a larger family (dps_studies.results).
    """
    out.mkdir(parents=True, exist_ok=True)
    seeds = sorted({m["seed"] for runs in results.values() for m in runs
                    if m.get("seed") is not None})
    label = figure_label(case, raw_steps, seeds)
    shown = "seed 0 of each shown" if seeds and seeds[0] == 0 else "one seed of each shown"
    if int(case) == 3:
        markdown, data = case3_table(results)
        (out / "table.md").write_text(markdown + "\n")
        (out / "table.json").write_text(json.dumps(data, indent=2, allow_nan=False) + "\n")
        plots_compare.plot_overlay(traces, scenario(3).path, out / "overlay.png",
                           label=f"{label}; {shown}")
        return markdown
    data = comparison(results, case, raw_steps) if data is None else data
    markdown = comparison_markdown(data)
    (out / "table.md").write_text(markdown + "\n")
    (out / "table.json").write_text(json.dumps(data, indent=2, allow_nan=False) + "\n")
    sc = scenario(case)
    plots_compare.plot_overlay(traces, sc.path, out / "overlay.png",
                       label=f"{label}; {shown}")
    plots_compare.plot_gains(data, out / "gains.png", label=label)
    keys = ("response_time_s", "fluctuation_m", "overshoot_m", "overshoot_waypoint_m")
    plots_compare.plot_paired(data["paired"], keys, [LABELS[k] for k in keys],
                              out / "paired.png", label=label)
    extra, obs = observer_comparison(results)
    if obs is not None:
        data["observer"] = obs
        markdown += extra
        (out / "table.md").write_text(markdown + "\n")
        (out / "table.json").write_text(json.dumps(data, indent=2, allow_nan=False) + "\n")
    return markdown


def horizon_steps(steps, duration, case=1):
    """Return the steps to simulate: ``--steps``, or ``--duration`` S in the case's dt.

    None when neither is given (the whole path); UsageError for a bad duration or both.
    """
    if duration is None:
        return steps
    if steps is not None:
        raise UsageError("--steps and --duration: give one")
    return scenario(case, duration_s=positive_number(duration, "--duration")).n_steps
