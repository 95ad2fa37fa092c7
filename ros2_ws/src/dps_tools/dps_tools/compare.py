"""compare: every controller on identical seas, our numbers beside the paper's tables.

    python -m dps_tools.compare --case 1 --seeds 3 --out DIR [--core] [--controllers ...]
                                [--runs DIR ...]

Default: collect the metrics.json of finished ROS runs (scripts/compare.sh starts them with
scripts/run_case.sh, one per controller and seed, all recorded) given with --runs.
--core: run the in-memory closed loop instead (dps_tools.scenario.run_core, batched over
the seeds; a recorded lockstep run scores identically, tests/test_pipeline.py checks it).
Writes DIR/table.md, DIR/table.json and DIR/overlay.png (seed 0 of each controller).
"""
import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from dps_control.controllers import CONTROLLERS
from dps_tools.metrics import comparison_table
from dps_tools.scenario import run_core, scenario
from dps_tools.score import load_run, score_arrays


def core_results(case, controllers, seeds, n_steps=None):
    """{controller: [metrics per seed]}, {controller: (t, eta of seed 0)} from run_core."""
    sc = scenario(case)
    results, traces = {}, {}
    for name in controllers:
        start = time.perf_counter()
        run = run_core(sc, name, seeds, n_steps=n_steps)
        wall = time.perf_counter() - start
        results[name] = []
        for b, seed in enumerate(seeds):
            sat = np.zeros((len(run["t"]), 3), dtype=bool)
            sat[:-1] = run["saturated"][b]
            results[name].append(score_arrays(run["t"], run["eta"][b], sc.path, saturated=sat,
                                              case=int(case), controller=name, seed=int(seed),
                                              wall_time_s=wall / len(seeds)))
        traces[name] = (run["t"], run["eta"][0])
        print(f"compare: case {case} {name}: {len(seeds)} seed(s) in {wall:.1f} s", flush=True)
    return results, traces


def ros_results(run_dirs):
    """Same from finished run directories (metrics.json + bag/)."""
    results, traces = {}, {}
    for d in map(Path, run_dirs):
        m = json.loads((d / "metrics.json").read_text())
        results.setdefault(m["controller"], []).append(m)
        if m["controller"] not in traces or m.get("seed") == 0:
            run = load_run(d / "bag")
            traces[m["controller"]] = (run["t"], run["eta"])
    return results, traces


def write_outputs(results, traces, case, out):
    from dps_tools import plots
    out.mkdir(parents=True, exist_ok=True)
    markdown, data = comparison_table(results, case)
    (out / "table.md").write_text(markdown + "\n")
    (out / "table.json").write_text(json.dumps(data, indent=2, allow_nan=False) + "\n")
    plots.plot_overlay(traces, scenario(case).path, out / "overlay.png")
    return markdown


def main(argv=None):
    ap = argparse.ArgumentParser(prog="compare", description=__doc__.splitlines()[0])
    ap.add_argument("--case", type=int, choices=(1, 2), default=1)
    ap.add_argument("--seeds", type=int, default=1)
    ap.add_argument("--controllers", nargs="+", default=list(CONTROLLERS))
    ap.add_argument("--core", action="store_true")
    ap.add_argument("--steps", type=int, help="core: simulate only this many steps")
    ap.add_argument("--runs", nargs="*", default=[])
    ap.add_argument("--out", required=True)
    args = ap.parse_args(argv)
    bad = [c for c in args.controllers if c not in CONTROLLERS]
    if bad or args.seeds < 1:
        print(f"compare: bad --controllers {bad} or --seeds {args.seeds}", file=sys.stderr)
        return 2
    if args.core:
        results, traces = core_results(args.case, args.controllers, list(range(args.seeds)),
                                       args.steps)
    else:
        if not args.runs:
            print("compare: give --runs DIR ... or --core", file=sys.stderr)
            return 2
        try:
            results, traces = ros_results(args.runs)
        except (OSError, ValueError, KeyError) as exc:
            print(f"compare: {' '.join(str(exc).split())}", file=sys.stderr)
            return 2
    print(write_outputs(results, traces, args.case, Path(args.out)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
