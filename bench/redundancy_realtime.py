"""Realtime changeover of the redundant pair: steps held, position deviation, tau jump.

Runs scripts/run_case.sh --case 4 --realtime FACTOR --duration D --fail-at F (case 3's
station keeping with the pair; controller a crashes at F s) --repeat times and reports,
from each run's metrics.json and bag:

- the changeover (time, reason) and the steps the plant held the last tau of the crashed
  controller (the selector's held_steps, checked against the gaps in the recorded `tau`);
- the largest horizontal deviation from the held position in the 60 s after the crash's
  changeover against the 60 s before it;
- the machine's load and the plant's watchdog lines (a tau older than tau_timeout_s: the
  loop not keeping realtime), and any earlier changeover (a member late under load);
- the tau jump at the changeover (|tau of the first step from b - the last tau from a| per
  DOF, as a fraction of tau_max) against the step-to-step change of tau over the run (its
  median and 99th percentile): a bumpless changeover jumps no more than tau usually moves.

usage: python bench/redundancy_realtime.py [--factor F] [--duration D] [--fail-at S]
                                           [--repeat R] [--out DIR]
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
from dps_bag import read_topic_arrays
from dps_common.marine import VesselConfig

REPO = Path(__file__).resolve().parents[1]


def one_run(out, factor, duration, fail_at):
    """Run case 4 in realtime; return its numbers (dict)."""
    res = subprocess.run([str(REPO / "scripts" / "run_case.sh"), "--case", "4", "--realtime",
                          f"{factor:g}", "--duration", f"{duration:g}", "--fail-at",
                          f"{fail_at:g}", "--out", str(out)], capture_output=True, text=True)
    if res.returncode != 0:
        raise RuntimeError(f"run_case failed ({res.returncode}): {res.stderr[-600:]}")
    c = json.loads((out / "metrics.json").read_text())["changeover"]
    load = os.getloadavg()[0]
    crash = [e for e in c["all"] if e["from"] == "a" and e["time_s"] >= fail_at - 1e-6]
    earlier = [e for e in c["all"] if e["time_s"] < fail_at - 1e-6]
    watchdog = (out / "logs" / "plant.log").read_text(errors="replace").count("watchdog:")
    base = {"load_1min": load, "earlier_changeovers": earlier, "plant_watchdog_lines": watchdog}
    if not crash:      # a was not online at its crash: an earlier (load) changeover
        return {**base, "time_s": None}
    tau = read_topic_arrays(out / "bag", "tau")
    steps, values = tau["step"], tau["tau"]
    _, first = np.unique(steps, return_index=True)
    steps, values = steps[first], values[first]
    k = int(np.searchsorted(steps, int(round(crash[0]["time_s"] / 0.1))))
    gap = int(steps[k] - steps[k - 1] - 1)
    u = np.asarray(VesselConfig().tau_max)
    jump = np.abs(values[k] - values[k - 1]) / u
    moves = np.abs(np.diff(values, axis=0)) / u
    t = tau["t"][first]
    state = read_topic_arrays(out / "bag", "state")
    dist = np.hypot(state["eta"][:, 0], state["eta"][:, 1])      # case 4 holds (0, 0)
    t0 = crash[0]["time_s"]

    def dev(lo, hi):
        return float(dist[(state["t"] >= lo) & (state["t"] <= hi)].max())
    return {**base, "time_s": t0, "reason": crash[0]["reason"],
            "held_steps": crash[0]["held_steps"], "gap_in_recorded_tau": gap,
            "tau_gap_s": float(t[k] - t[k - 1]),
            "max_deviation_after_m": dev(t0, t0 + 60.0),
            "max_deviation_before_m": dev(t0 - 60.0, t0 - 1e-9),
            "tau_jump_frac": jump.tolist(),
            "tau_step_change_median_frac": np.median(moves, axis=0).tolist(),
            "tau_step_change_p99_frac": np.percentile(moves, 99, axis=0).tolist()}


def main():
    """Run and print the table and the BENCH_JSON line."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--factor", type=float, default=1.0)
    ap.add_argument("--duration", type=float, default=150.0)
    ap.add_argument("--fail-at", type=float, default=75.0, dest="fail_at")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--out")
    args = ap.parse_args()
    base = Path(args.out or tempfile.mkdtemp(prefix="changeover_"))
    runs = [one_run(base / f"run{i}", args.factor, args.duration, args.fail_at)
            for i in range(args.repeat)]
    print(f"case 4 realtime x{args.factor:g}, {args.duration:g} s, controller a crashing at "
          f"{args.fail_at:g} s; {args.repeat} runs\n")
    print("| run | reason | steps held (selector / recorded tau gap) | max deviation 60 s "
          "after / before (m) | tau jump X, Y, N (fraction of tau_max) | step-to-step "
          "change median / p99 (fraction) | load, watchdog lines, earlier changeovers |")
    print("|---|---|---|---|---|---|---|")
    for i, r in enumerate(runs):
        if r["time_s"] is None:
            print(f"| {i} | a was not online at its crash: earlier changeover(s) "
                  f"{r['earlier_changeovers']} (load {r['load_1min']:.1f}, plant watchdog "
                  f"lines {r['plant_watchdog_lines']}) | | | | |")
            continue
        jump = ", ".join(f"{v:.4f}" for v in r["tau_jump_frac"])
        med = ", ".join(f"{v:.4f}" for v in r["tau_step_change_median_frac"])
        p99 = ", ".join(f"{v:.4f}" for v in r["tau_step_change_p99_frac"])
        print(f"| {i} | {r['reason']} | {r['held_steps']} / {r['gap_in_recorded_tau']} | "
              f"{r['max_deviation_after_m']:.3f} / {r['max_deviation_before_m']:.3f} | "
              f"{jump} | {med} / {p99} | {r['load_1min']:.1f}, {r['plant_watchdog_lines']}, "
              f"{len(r['earlier_changeovers'])} |")
    print("BENCH_JSON " + json.dumps({"changeover_realtime": {"factor": args.factor,
                                                              "runs": runs}}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
