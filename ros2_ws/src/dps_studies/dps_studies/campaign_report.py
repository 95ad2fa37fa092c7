"""campaign_report: the analysis of a campaign's rows (dps_studies.campaign writes them).

Writes into the campaign's output directory:

- ``results.parquet``: every row of the campaign's current runs, one table;
- ``summary.md``: per controller and quantity, runs, mean, median, 95th percentile and
  worst over the runs, the paired comparisons and the worst cases;
- ``distributions.png``: box plots of the main quantities per controller;
- ``paired.json`` / ``paired.png``: paired differences a - b between controllers over the
  same conditions (case, sea, faults, uncertainty and seed: identical seas),
  dps_eval.paired.paired_differences (mean, Student-t interval, seeds where a is better);
- ``worst.json``: the worst runs per quantity, each with the scripts/run_case.sh command
  (and ``repro/<key>.yaml``, the plant_node parameters of its sea state) that reproduces it
  as a recorded ROS lockstep run (same scenario and seed; tests/test_campaign.py runs one
  and compares its metrics with the row's).
"""
from __future__ import annotations

import json
import math
import os
import shlex
import socket
import time
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
from dps_common import yamlio
from dps_common.cli import repo_dir
from dps_common.provenance import code_version
from dps_eval import plots_compare
from dps_eval.metrics import LABELS, compared_values
from dps_eval.paired import paired_differences

from dps_studies.campaign import RowStore, expand, observer_of
from dps_studies.compare import CASE3_KEYS

#: the quantities summarised and plotted (lower is better for each)
MAIN = ("fluctuation_m", "overshoot_m", "response_time_s", "steady_state_error_m",
        "yaw_rms_deg")
#: what makes two runs of different controllers a pair (same seas and model)
PAIR_KEYS = ("case", "duration_s", "raw_steps", "measurement", "actuation", "sea",
             "faults", "uncertainty", "seed")


def quantities(rows):
    """{key: (getter of a metrics dict, label)} the report covers (lower is better for each).

    The main quantities, plus the station-keeping and thruster quantities of case 3
    (dps_studies.compare.CASE3_KEYS) when a row ran with thrusters.
    """
    out = {k: ((lambda m, k=k: compared_values(m)[k]), LABELS[k]) for k in MAIN}
    if any(r["actuation"] == "thrusters" for r in rows):
        out.update(CASE3_KEYS)
    return out


def _values(row, quantity):
    m = json.loads(row["metrics_json"])
    return {k: get(m) for k, (get, _) in quantity.items()}


def _stats(vals):
    v = np.array([x for x in vals if x is not None], dtype=float)
    if not v.size:
        return None
    return {"n": int(v.size), "mean": float(v.mean()), "median": float(np.median(v)),
            "p95": float(np.percentile(v, 95)), "max": float(v.max())}


def reproduce_command(row, out):
    """Return the argv of the scripts/run_case.sh run that reproduces a row as a ROS run.

    The row's case, controller, seed, duration, uncertainty and reference mode, with
    ``--observer`` (measurement ``observer``), ``--thrusters`` (actuation ``thrusters`` on
    cases 1 and 2; cases 3 and 4 have them) and ``--faults`` (its fault set; on cases 3
    and 4 always, '' for intact, since run_case's case 3 otherwise fails its worst thruster
    and case 4 crashes controller a). Writes
    ``out/repro/<key>.yaml`` (plant_node's environment.* parameters, and with the observer
    observer_node's wave model tuned to that sea, campaign.observer_of) when the row's
    sea state changes the case's seas, named relative to the repository (DPS_REPO, else
    the working directory) when it lies inside it, as the command runs from there, else by
    its absolute path.
    """
    params = json.loads(row["params_json"])
    case = params["case"][4:]
    observer = params["measurement"] == "observer"
    argv = ["scripts/run_case.sh", "--case", case, "--controller",
            params["controller"], "--seed", str(params["seed"]), "--duration",
            f"{params['duration_s']:g}", "--uncertainty", repr(float(params["uncertainty"]))]
    if params["raw_steps"]:
        argv.append("--raw-steps")
    if observer:
        argv.append("--observer")
    if params["actuation"] == "thrusters" and case not in ("3", "4"):
        argv.append("--thrusters")
    if params["fault_list"] or case in ("3", "4"):
        argv += ["--faults", "; ".join(params["fault_list"])]
    if params["sea_changes"]:
        repro = Path(out) / "repro"
        repro.mkdir(parents=True, exist_ok=True)
        f = repro / f"{row['key']}.yaml"
        plant = {f"environment.{k}": v for k, v in params["sea_changes"].items()}
        nodes = {"plant_node": {"ros__parameters": plant}}
        if observer:
            tuned = observer_of(params)
            nodes["observer_node"] = {"ros__parameters": {
                f"observer.{k}": list(getattr(tuned, k))
                for k in ("wave_frequency", "wave_motion_std")}}
        f.write_text(yamlio.dump(nodes))
        path, repo = f.resolve(), repo_dir().resolve()
        argv += ["--params", str(path.relative_to(repo) if path.is_relative_to(repo) else path)]
    return argv


def paired(rows, quantity=None):
    """paired_differences over conditions: runs of two controllers pair on PAIR_KEYS.

    The conditions are taken in the order of their pairing keys, not of the rows (whose
    keys hash the code version), so a regenerated campaign sums in the same order.
    """
    quantity = quantities(rows) if quantity is None else quantity
    results = {}
    keyed = sorted(((json.dumps([r[k] for k in PAIR_KEYS]), r) for r in rows),
                   key=lambda kr: (kr[0], kr[1]["controller"]))
    for condition, r in keyed:
        m = json.loads(r["metrics_json"])
        m["seed"] = condition                                # the pairing key
        results.setdefault(r["controller"], []).append(m)
    return paired_differences(results, getters={k: g for k, (g, _) in quantity.items()})


def worst_cases(rows, out, n=3, quantity=None):
    """Return the n worst runs per quantity (all controllers), each with its command."""
    quantity = quantities(rows) if quantity is None else quantity
    cases = []
    for key in quantity:
        scored = [(v, r) for r in rows if (v := _values(r, quantity)[key]) is not None]
        scored.sort(key=lambda vr: (-vr[0], vr[1]["key"]))
        for value, r in scored[:n]:
            entry = {"quantity": key, "value": value, "key": r["key"],
                     "controller": r["controller"], "case": r["case"], "sea": r["sea"],
                     "uncertainty": r["uncertainty"], "faults": r["faults"],
                     "seed": r["seed"], "duration_s": r["duration_s"],
                     "command": reproduce_command(r, out)}
            cases.append(entry)
    return cases


def _fmt(v, digits=3):
    return "-" if v is None or (isinstance(v, float) and not math.isfinite(v)) else \
        f"{v:.{digits}f}"


def _ci(row):
    if row["mean"] is None:
        return "-"
    text = _fmt(row["mean"])
    if row["ci"] is not None:
        text += f" [{_fmt(row['ci'][0])}, {_fmt(row['ci'][1])}]"
    return text + f" ({row['a_better']}/{row['n']})"


def summary_markdown(name, rows, stats, pairs, worst, rate=None):
    """Return the summary.md text (``rate``: the campaign's throughput.json, if any)."""
    labels = {k: label for k, (_, label) in quantities(rows).items()}
    keys = list(stats)
    ctrls = sorted({r["controller"] for r in rows})
    commits = sorted({f"{r.get('git_commit')}{' (dirty)' if r.get('git_dirty') else ''}"
                      for r in rows})
    lines = [f"# Campaign {name}: {len(rows)} runs", "",
             f"Generated {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())} on "
             f"{socket.gethostname()} ({os.cpu_count()} CPUs) from the rows of git commit "
             f"{', '.join(commits)}.", ""]
    if rate:
        lines += [f"Throughput of the last computing run ({rate['date_utc']}, `"
                  f"{rate['command']}`, {rate['executor']}, {rate['workers']} worker(s), "
                  f"batch_size {rate['batch_size']}): {rate['runs']} runs "
                  f"({rate['vessel_steps']} vessel-steps) in {rate['wall_s']:.0f} s: "
                  f"{rate['runs_per_min']:.1f} runs/min, "
                  f"{rate['runs_per_min_per_worker']:.1f} runs/min per worker, "
                  f"{rate['vessel_steps_per_s']:.0f} vessel-steps/s "
                  f"({rate['vessel_steps_per_s_per_worker']:.0f} per worker).", ""]
    n_conditions = len({tuple(r[k] for k in PAIR_KEYS) for r in rows})
    lines += [f"Controllers {', '.join(ctrls)}; conditions (case, sea, faults, uncertainty, "
              f"seed): {n_conditions}; code version "
              f"{', '.join(sorted({r['code_version'] for r in rows}))}.", "",
              "## Distributions over the runs (n, mean, median, 95th percentile, worst)", "",
              "| Quantity | controller | n | mean | median | p95 | worst |",
              "|---|---|---|---|---|---|---|"]
    for key in keys:
        for c in ctrls:
            s = stats[key].get(c)
            if s is None:
                lines.append(f"| {labels[key]} | {c} | 0 | - | - | - | - |")
            else:
                lines.append(f"| {labels[key]} | {c} | {s['n']} | {_fmt(s['mean'])} | "
                             f"{_fmt(s['median'])} | {_fmt(s['p95'])} | {_fmt(s['max'])} |")
    lines += ["", "## Paired differences a - b over the same conditions", "",
              "Mean [95 % Student-t interval, each on its own: not adjusted for the number "
              "of pairs] (conditions where a is better / pairs); lower is better, so a "
              "negative interval means a is better.", "",
              "| Quantity | " + " | ".join(f"{r['a']} - {r['b']}" for r in
                                           pairs["metrics"][keys[0]]) + " |",
              "|---|" + "---|" * len(pairs["metrics"][keys[0]])]
    for key in keys:
        lines.append(f"| {labels[key]} | " + " | ".join(_ci(r) for r in pairs["metrics"][key])
                     + " |")
    lines += ["", "## Worst cases and the commands that reproduce them (recorded ROS runs)",
              ""]
    for w in worst:
        cmd = shlex.join(w["command"])
        lines.append(f"- {labels[w['quantity']]} = {_fmt(w['value'])}: {w['controller']}, "
                     f"{w['case']}, sea {w['sea']}, u = {w['uncertainty']:g}, faults "
                     f"{w['faults']}, seed {w['seed']}: `{cmd}`")
    return "\n".join(lines) + "\n"


def write_report(out, campaign=None, worst_n=3):
    """Write the analysis of DIR/rows (only the campaign's current runs when given)."""
    out = Path(out)
    rows = RowStore(out).read()
    name = "campaign"
    if campaign is not None:
        keys = {r.key for r in expand(campaign, code_version())}
        rows = [r for r in rows if r["key"] in keys]
        name = campaign.name
    if not rows:
        raise ValueError(f"{out / 'rows'}: no rows of this campaign")
    pq.write_table(pa.Table.from_pylist(rows), out / "results.parquet")
    ctrls = sorted({r["controller"] for r in rows})
    quantity = quantities(rows)
    keys, labels = list(quantity), [label for _, label in quantity.values()]
    values = [(r["controller"], _values(r, quantity)) for r in rows]
    stats = {key: {c: _stats([v[key] for cc, v in values if cc == c]) for c in ctrls}
             for key in keys}
    pairs = paired(rows, quantity)
    (out / "paired.json").write_text(json.dumps(pairs, indent=2, allow_nan=False) + "\n")
    worst = worst_cases(rows, out, worst_n, quantity)
    (out / "worst.json").write_text(json.dumps(worst, indent=2, allow_nan=False) + "\n")
    data = {key: {c: [v[key] for cc, v in values if cc == c and v[key] is not None]
                  for c in ctrls} for key in keys}
    plots_compare.plot_distributions(data, keys, labels, out / "distributions.png",
                             title=f"Campaign {name}: {len(rows)} runs")
    if len(ctrls) > 1:
        plots_compare.plot_paired(pairs, keys, labels, out / "paired.png")
    rate_file = out / "throughput.json"
    rate = json.loads(rate_file.read_text()) if rate_file.is_file() else None
    text = summary_markdown(name, rows, stats, pairs, worst, rate)
    (out / "summary.md").write_text(text)
    print(text, flush=True)
    return text
