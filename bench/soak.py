"""Soak: case 2 repeated to 24 h of simulated time through ROS, recorded (a benchmark).

Runs run_case's nodes (dps_tools.run_case.node_commands, lockstep, the redundant pair by
default) on case 2's path repeated back to back (each repetition shifted by case 2's
length) for --hours of simulated time, recorded, and reports:

- every node's RSS (VmRSS of its process, MiB), sampled every minute; the table gives it at
  10 % and 100 % of the simulated time reached (the last sample before the plant ended)
  and the growth between them (a run stopped by Ctrl-C reports what it reached);
- the adaptive parameters: the recorded controller/status theta_min / theta_max of every
  step against the projection bounds delta_min / delta_max (RAFC's defaults);
- messages in the bag per topic against what each node says it published (their logs), and
  states in the bag against the plant's steps (every step k = 0..n once, none missing);
- disk: the bag's bytes per simulated hour; the wall time and steps per second.

usage: python bench/soak.py [--hours H] [--out DIR] [--single] [--seed N]
Prints a table and a 'BENCH_JSON {...}' line; scripts/bench.sh --soak runs it niced.
"""
import argparse
import ast
import json
import math
import os
import re
import sys
import time
from pathlib import Path

import numpy as np
from dps_bag import message_counts, verify
from dps_bag.typestore import typestore
from dps_control.controllers import PAPER_DELTA_MAX
from dps_control.paths import case_duration, case_path, save_path
from dps_common.topics import SUITE_TOPICS
from dps_tools import run_case

REPO = Path(__file__).resolve().parents[1]
SAMPLE_S = 60.0       # RSS of every process every this many wall seconds
PROGRESS_S = 600.0    # a progress line every this many wall seconds


def repeated_path(hours, out):
    """Case 2's table repeated to cover ``hours``; written to out/soak_path.csv."""
    table, length = case_path("case2"), case_duration("case2")
    reps = math.ceil(hours * 3600.0 / length)
    rows = np.concatenate([table + [[r * length, 0, 0, 0]] for r in range(reps)])
    path = Path(out) / "soak_path.csv"
    save_path(rows, path)
    return path, reps


def commands(args, out, path_file):
    """run_case's node commands for a case-2 run, the waypoint node on the repeated path."""
    argv = ["--case", "2", "--seed", str(args.seed), "--duration", f"{args.hours * 3600:g}"]
    rc_args = run_case.parse_args(argv + ([] if args.single else ["--redundant"]))
    cmds = run_case.process_commands(rc_args, out)
    out_cmds = []
    for label, names, cmd in cmds:
        if label == "waypoint":
            cmd = _replace_path(cmd, path_file)
        out_cmds.append((label, names, cmd))
    return rc_args, out_cmds


def _replace_path(cmd, path_file):
    """Return the waypoint command with ``-p path:=...`` replaced by the path file."""
    out = []
    skip = False
    for i, c in enumerate(cmd):
        if skip:
            skip = False
            continue
        if c == "-p" and i + 1 < len(cmd) and cmd[i + 1].startswith("path:="):
            skip = True
            continue
        out.append(c)
    return out + ["-p", "path:=file", "-p", f"path_file:={path_file}"]


def rss_mib(pid):
    """VmRSS of a process (MiB), or None when it is gone."""
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    except OSError:
        return None
    return None


def cpu_s(pid):
    """User + system CPU time of a process so far (s), or None when it is gone."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, IndexError, ValueError):
        return None


def follow(sup, duration, samples, cpus):
    """Spin until the plant ends; every process's RSS every SAMPLE_S of wall time.

    ``samples`` gets {t, label: MiB} rows, the last one taken just before the plant ended
    (or the run was interrupted); ``cpus`` every process's CPU time (s) at the first sample
    ("start") and the last ("end").
    """
    plant = sup.procs[-1][2]
    shown = sampled = time.monotonic()
    last = None
    try:
        while plant.poll() is None:
            sup.spin(0.5)
            now = time.monotonic()
            if now - shown > PROGRESS_S:
                shown = now
                print(f"soak: t = {sup.sim_t:.0f} s of {duration:.0f} s", flush=True)
            gone = sup.dead()
            if gone is not None and gone[0] != "plant":
                raise RuntimeError(f"{gone[0]} exited ({gone[2]}) at t = {sup.sim_t:.1f} s")
            if sup.pair is not None and sup.pair.check() is not None:
                raise RuntimeError("both controllers of the pair are down")
            rss = {label: rss_mib(p.pid) for label, _, p, _ in sup.procs}
            cpu = {label: cpu_s(p.pid) for label, _, p, _ in sup.procs}
            if any(v is None for v in [*rss.values(), *cpu.values()]):
                continue
            if not cpus:
                cpus["start"] = {"t": sup.sim_t, **cpu}
            cpus["end"] = {"t": sup.sim_t, **cpu}
            last = {"t": sup.sim_t, **rss}
            if not samples or now - sampled > SAMPLE_S:
                samples.append(last)
                sampled = now
    finally:
        if last is not None and (not samples or last["t"] > samples[-1]["t"]):
            samples.append(last)


def at_fraction(samples, fraction):
    """Return the sample nearest to ``fraction`` of the simulated time reached."""
    end = samples[-1]["t"]
    return min(samples, key=lambda s: abs(s["t"] - fraction * end))


def published(logs):
    """{topic: count} from the 'published:' lines the nodes log on exit."""
    counts = {}
    for log in Path(logs).glob("*.log"):
        for m in re.finditer(r"published: (\{.*\})", log.read_text(errors="replace")):
            for topic, n in ast.literal_eval(m.group(1)).items():
                counts[topic] = counts.get(topic, 0) + n
    return counts


def theta_check(bag):
    """Return the status steps and the extremes of theta_min / theta_max (streamed)."""
    from mcap.reader import make_reader
    store = typestore()
    lo, hi, steps = np.full(3, np.inf), np.full(3, -np.inf), set()
    for f in sorted(Path(bag).glob("*.mcap")):
        with open(f, "rb") as handle:
            for _, channel, message in make_reader(handle).iter_messages(
                    topics=["/controller/status"]):
                m = store.deserialize_cdr(message.data, "dps_msgs/msg/ControllerStatus")
                lo = np.minimum(lo, m.theta_min)
                hi = np.maximum(hi, m.theta_max)
                steps.add(int(m.step))
    return steps, lo, hi


def state_steps(bag):
    """Return the distinct steps of the recorded states and the number of messages."""
    from mcap.reader import make_reader
    store = typestore()
    steps, n = set(), 0
    for f in sorted(Path(bag).glob("*.mcap")):
        with open(f, "rb") as handle:
            for _, _, message in make_reader(handle).iter_messages(topics=["/state"]):
                steps.add(int(store.deserialize_cdr(message.data,
                                                    "dps_msgs/msg/VesselState").step))
                n += 1
    return steps, n


def main():
    """Run the soak; print the table and the BENCH_JSON line."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hours", type=float, default=24.0)
    ap.add_argument("--out", default=None)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--single", action="store_true", help="one controller, no pair")
    args = ap.parse_args()
    out = Path(args.out or REPO / "runs" / f"soak_{time.strftime('%Y%m%d-%H%M%S')}")
    (out / "logs").mkdir(parents=True, exist_ok=False)
    out = out.resolve()
    path_file, reps = repeated_path(args.hours, out)
    rc_args, cmds = commands(args, out, path_file)
    sup = run_case.Supervisor(rc_args, out)
    duration = args.hours * 3600.0
    print(f"soak: case 2 repeated {reps} times, {duration:g} s simulated, "
          f"{'one controller' if args.single else 'the redundant pair'}, lockstep, "
          f"recorded to {out / 'bag'}", flush=True)
    samples, cpus, t0, interrupted = [], {}, time.monotonic(), False
    try:
        sup.open_ros()
        for label, names, cmd in cmds:
            sup._start(label, names, cmd)
        gone = sup.wait_ready()
        if gone is not None:
            raise RuntimeError(f"{gone[0]} exited ({gone[2]}) before the run")
        follow(sup, duration, samples, cpus)
    except KeyboardInterrupt:   # stopped by hand: report what was run and recorded
        interrupted = True
        print(f"soak: interrupted at t = {sup.sim_t:.0f} s; stopping and reporting that",
              flush=True)
    finally:
        sup.close_ros()
        sup.stop_all()
    wall = time.monotonic() - t0
    bag = out / "bag"
    counts, pub = message_counts(bag), published(out / "logs")
    report = verify(bag)
    states, n_state_msgs = state_steps(bag)
    n = max(states) if interrupted else int(round(duration / 0.1))
    args.hours = n * 0.1 / 3600.0
    status_steps, lo, hi = theta_check(bag)
    size = sum(f.stat().st_size for f in bag.glob("*.mcap"))
    first, last = at_fraction(samples, 0.1), samples[-1]
    a, b = cpus["start"], cpus["end"]
    per_step = {k: 1e3 * (b[k] - a[k]) / max(1.0, (b["t"] - a["t"]) / 0.1)
                for k in b if k != "t"}
    result = {
        "hours": round(args.hours, 4), "steps": n, "interrupted": interrupted,
        "wall_s": round(wall, 1),
        "steps_per_s": round(n / wall, 1), "pair": not args.single,
        "rss_mib_10pct": first, "rss_mib_end": last, "rss_samples": len(samples),
        "cpu_ms_per_step": per_step,
        "theta_min": lo.tolist(), "theta_max": hi.tolist(),
        "delta_max": list(PAPER_DELTA_MAX),
        "theta_within_bounds": bool(np.all(lo >= -np.array(PAPER_DELTA_MAX))
                                    and np.all(hi <= np.array(PAPER_DELTA_MAX))),
        "status_steps": len(status_steps),
        "bag_counts": counts, "published": pub,
        # every suite topic published: all of it in the bag
        "bag_equals_published": all(counts.get(t) == c for t, c in pub.items()
                                    if t.lstrip("/") in SUITE_TOPICS and c),
        "state_steps": len(states), "state_messages": n_state_msgs,
        "state_steps_complete": states == set(range(n + 1)),
        "verify_problems": report["problems"],
        "bag_bytes": size, "bag_mib_per_sim_hour": round(size / 2**20 / args.hours, 2),
        "files": len(report["files"]),
    }
    print(f"\n| node | RSS at t = {first['t']:.0f} s (MiB) | at t = {last['t']:.0f} s "
          f"(MiB) | growth (MiB) |")
    print("|---|---|---|---|")
    for k in first:
        if k != "t" and first[k] is not None and last.get(k) is not None:
            print(f"| {k} | {first[k]:.1f} | {last[k]:.1f} | {last[k] - first[k]:+.1f} |")
    print("CPU per step after the start (ms): " + ", ".join(f"{k} {v:.2f}"
                                                           for k, v in per_step.items()))
    print(f"\nsteps {n} in {wall:.0f} s wall ({n / wall:.0f} steps/s); states in the bag: "
          f"{n_state_msgs} messages, {len(states)} distinct steps, every step 0..{n} once: "
          f"{result['state_steps_complete']}")
    print(f"theta within the projection bounds: {result['theta_within_bounds']} (min "
          f"{lo.tolist()}, max {hi.tolist()}, bounds +-{list(PAPER_DELTA_MAX)})")
    for t in sorted(pub):
        print(f"  {t}: published {pub[t]}, in the bag {counts.get(t, '-')}")
    print(f"bag: {size / 2**20:.1f} MiB in {result['files']} files, "
          f"{result['bag_mib_per_sim_hour']} MiB per simulated hour; verify problems: "
          f"{report['problems'] or 'none'}")
    print("BENCH_JSON " + json.dumps({"soak": result}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
