"""Benchmark of the studies against the compiled-engine goals, side by side in one run.

Runs, one after the other, each into a fresh directory and from nothing (no cache, no kept
directions or rows): ``scripts/results.sh --seeds S --cases '1 2' --jobs 2 --no-cache``,
``scripts/capability.sh --level3`` on the ``--step-deg`` grid with RAFC on 2 workers, and
``scripts/campaign.sh FILE --workers 2 --no-analysis`` for each ``--campaign`` file (the
12-run example and the 240-run throughput probe by default). Reports each command's wall
time and the CPU time of its processes, the wall time of Level 3's search (its level3.json)
and each campaign's runs per minute (the throughput.json it writes), beside the goals
(results.sh and Level 3 <= 60 s, a campaign >= 1,000 runs/min). Prints a table and one line
``BENCH_JSON {...}``; the outputs stay in ``--out`` (default: a temporary directory).

usage: python bench/bench_studies.py [--seeds S] [--step-deg D] [--steps N]
       [--campaign FILE ...] [--out DIR]
"""
import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
GOAL_RESULTS_S = 60.0       # scripts/results.sh --seeds 5
GOAL_LEVEL3_S = 60.0        # Level 3, 10 deg grid, RAFC, 2 workers
GOAL_RUNS_PER_MIN = 1000.0  # a campaign
CAMPAIGNS = ("campaigns/example.yaml", "campaigns/throughput.yaml")


def _children_cpu():
    """CPU seconds (user + system) of this process's finished children so far."""
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def timed_command(argv):
    """Run ``argv`` from the checkout; (wall s, children's CPU s); exit on a failure."""
    c0, w0 = _children_cpu(), time.perf_counter()
    proc = subprocess.run(argv, cwd=REPO, capture_output=True, text=True)
    wall, cpu = time.perf_counter() - w0, _children_cpu() - c0
    if proc.returncode != 0:
        sys.exit(f"bench_studies: {' '.join(argv)} failed (exit {proc.returncode}): "
                 f"{(proc.stderr or proc.stdout).strip().splitlines()[-1:]}")
    return wall, cpu


def studies(out, seeds, step_deg, steps, campaigns):
    """Run every study into ``out``; list of row dicts (what, wall_s, cpu_s, extra, goal)."""
    rows = []
    results = ["scripts/results.sh", "--seeds", str(seeds), "--cases", "1 2", "--jobs", "2",
               "--no-cache", "--out", str(out / "results")]
    results += ["--steps", str(steps)] if steps else []
    wall, cpu = timed_command(results)
    rows.append({"what": f"results.sh --seeds {seeds}" + (f" --steps {steps}" if steps else ""),
                 "wall_s": wall, "cpu_s": cpu, "goal": f"<= {GOAL_RESULTS_S:g} s",
                 "met": wall <= GOAL_RESULTS_S if not steps else None})
    level3 = out / "level3"
    wall, cpu = timed_command(["scripts/capability.sh", "--level3", "--step-deg", str(step_deg),
                               "--controller", "rafc", "--workers", "2", "--out", str(level3)])
    cost = json.loads((level3 / "level3.json").read_text())["cost"]
    rows.append({"what": f"Level 3, {step_deg} deg grid, rafc, 2 workers", "wall_s": wall,
                 "cpu_s": cpu, "runs": cost["runs"], "run_wall_s": cost["wall_s"],
                 "goal": f"<= {GOAL_LEVEL3_S:g} s",
                 "met": wall <= GOAL_LEVEL3_S if str(step_deg) == "10" else None})
    for f in campaigns:
        d = out / f"campaign_{Path(f).stem}"
        wall, cpu = timed_command(["scripts/campaign.sh", f, "--workers", "2", "--out", str(d),
                                   "--no-analysis"])
        rate = json.loads((d / "throughput.json").read_text())
        rows.append({"what": f"campaign {f} ({rate['runs']} runs, 2 workers)", "wall_s": wall,
                     "cpu_s": cpu, "runs": rate["runs"], "run_wall_s": rate["wall_s"],
                     "runs_per_min": rate["runs_per_min"],
                     "goal": f">= {GOAL_RUNS_PER_MIN:g} runs/min",
                     "met": rate["runs_per_min"] >= GOAL_RUNS_PER_MIN})
    return rows


def _row_text(r):
    """One table line of a study row."""
    inside = ""
    if "runs_per_min" in r:
        inside = f"{r['runs_per_min']:.0f} runs/min ({r['run_wall_s']:.1f} s)"
    elif "run_wall_s" in r:
        inside = f"{r['runs']} runs in {r['run_wall_s']:.1f} s wall"
    met = {True: "yes", False: "no", None: "-"}[r["met"]]
    return (f"{r['what']:<52} {r['wall_s']:>7.1f} {r['cpu_s']:>7.1f}  {inside:<26} "
            f"{r['goal']:<20} {met}")


def main(argv=None):
    """Command line (see the module docstring)."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--step-deg", default="10")
    ap.add_argument("--steps", type=int, default=None,
                    help="results.sh --steps N (a smoke run; its goal is then not judged)")
    ap.add_argument("--campaign", nargs="+", default=list(CAMPAIGNS), metavar="FILE")
    ap.add_argument("--out", default=None, metavar="DIR")
    args = ap.parse_args(argv)
    out = Path(args.out or tempfile.mkdtemp(prefix="dps-bench-studies-"))
    out.mkdir(parents=True, exist_ok=True)
    if any(out.iterdir()):
        sys.exit(f"bench_studies: --out {out}: not empty (each study starts from nothing)")
    load = os.getloadavg()[0]
    rows = studies(out, args.seeds, args.step_deg, args.steps, args.campaign)
    print(f"studies from nothing, one after the other (load average {load:.2f} at the start; "
          f"outputs in {out})")
    print(f"{'what':<52} {'wall s':>7} {'cpu s':>7}  {'inside the runs':<26} {'goal':<20} met")
    for r in rows:
        print(_row_text(r))
    print("BENCH_JSON " + json.dumps({"bench": "studies", "load_average_1min": load,
                                      "out": str(out), "rows": rows}, sort_keys=True))
    return 0


if __name__ == "__main__":
    sys.exit(main())
