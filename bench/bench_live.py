"""The live view's cost: a lockstep run with and without foxglove_node, unpaced and at pace 1.

Each variant runs plant_node, waypoint_node, rafc_node and recorder_node (what a run_case run
records) on case 1 in lockstep, alternately `--repeat` times: (a) unpaced, (b) unpaced with
foxglove_node and tests/live_client/client.mjs in count mode subscribed to every channel
(the scene too), (c) paced at 1 x real time (plant_node pace:=1), (d) paced with the viewer
and the client. Reports per variant the plant's wall time per step and what the viewer
adds against its baseline (us/step), the viewer process's CPU time per step (/proc, from
the plant's start to its end), and
whether anything was dropped: what the viewer forwarded per topic against what the recorder
recorded (both subscribe transient local, so both get every message), and, for the topics
stamped once per step, whether the client's messages run without a gap from its first to its
last (count = (last - first) / dt + 1). The machine is shared with other work (noisy).
usage: python bench/bench_live.py [--steps N] [--paced-steps N] [--repeat R]
"""
import argparse
import ast
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from bench_loop import exe, start_ready
from dps_bag import message_counts
from dps_common.domain import claim_domain, ros_env

REPO = Path(__file__).resolve().parents[1]
CLIENT = REPO / "tests" / "live_client"
DT_NS = 100_000_000
#: topics the suite stamps once per step (the client's counts must have no gap)
PER_STEP = ("/state", "/tau", "/reference", "/controller/status", "/clock", "/odom",
            "/tau_wrench", "/environment/force", "/scene/errors")


def _cpu_s(pid):
    """User + system CPU time (s) of a live process, from /proc."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _free_port():
    import socket
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def run(n, domain, pace, viewer):
    """One lockstep run of n steps; a dict of its measurements."""
    env = ros_env(domain)
    tmp = Path(tempfile.mkdtemp(prefix="dps-bench-live-"))
    procs, client, fox, port = [], None, None, _free_port()
    try:
        procs.append(start_ready([exe("dps_tools", "recorder_node"), "--ros-args", "-p",
                                  f"output:={tmp}/bag"], env, "recorder ready"))
        for pkg, name in (("dps_control", "rafc_node"), ("dps_control", "waypoint_node")):
            procs.append(subprocess.Popen([exe(pkg, name)], env=env, stdout=subprocess.DEVNULL,
                                          stderr=subprocess.DEVNULL))
        if viewer:
            fox = _start_logged([exe("dps_tools", "foxglove_node"), "--ros-args", "-p",
                                 f"port:={port}"], env, tmp / "foxglove.log",
                                "foxglove_node ready")
            client = subprocess.Popen(["node", str(CLIENT / "client.mjs"), "count",
                                       f"ws://127.0.0.1:{port}", str(tmp / "count.json"),
                                       "7200"], cwd=CLIENT, stdout=subprocess.PIPE,
                                      stderr=subprocess.DEVNULL, text=True)
            for line in client.stdout:          # subscribed to the scene: it is in
                if line.startswith("count: subscribed"):
                    break
        cpu0 = _cpu_s(fox.pid) if viewer else 0.0    # the viewer's start-up excluded
        plant = subprocess.Popen([exe("dps_sim", "plant_node"), "--ros-args", "-p",
                                  f"duration_s:={n * 0.1}", "-p", f"pace:={pace}", "-p",
                                  f"wait_for_subscribers:={4 if viewer else 3}"], env=env,
                                 stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        _, err = plant.communicate(timeout=7200)
        m = re.search(r"run complete: \d+ steps, t = [0-9.]+ s, wall ([0-9.]+) s", err)
        if not m:
            raise RuntimeError(f"run failed: {err[-400:]}")
        out = {"wall_s": float(m.group(1))}
        if viewer:
            out["viewer_cpu_s"] = _cpu_s(fox.pid) - cpu0
            time.sleep(1.0)                      # the last messages reach the client
            client.send_signal(signal.SIGTERM)
            client.communicate(timeout=120)
            fox.send_signal(signal.SIGINT)
            fox.wait(timeout=120)
        for p in procs:
            p.send_signal(signal.SIGINT)
            p.wait(timeout=120)
        if viewer:
            out.update(_drops(tmp, (tmp / "foxglove.log").read_text(errors="replace")))
        return out
    finally:
        for p in procs + [q for q in (client, fox) if q is not None]:
            if p.poll() is None:
                p.kill()
        shutil.rmtree(tmp, ignore_errors=True)


def _start_logged(cmd, env, log, marker, timeout=600.0):
    """Start cmd with its output in file ``log``; return it once a line holds ``marker``."""
    with open(log, "wb") as handle:
        proc = subprocess.Popen(cmd, env=env, stdout=handle, stderr=subprocess.STDOUT)
    deadline = time.monotonic() + timeout
    while marker not in log.read_text(errors="replace"):
        if proc.poll() is not None or time.monotonic() > deadline:
            proc.kill()
            raise RuntimeError(f"{Path(cmd[0]).name} not ready: {log.read_text()[-400:]}")
        time.sleep(0.1)
    return proc


def _drops(tmp, text):
    """Compare forwarded (the viewer's log ``text``) and recorded; find the client's gaps."""
    recorded = message_counts(tmp / "bag")
    m = re.search(r"forwarded: (\{.*?\});", text)
    forwarded = ast.literal_eval(m.group(1)) if m else {}
    suite = {t: n for t, n in forwarded.items() if not t.startswith("/scene/")}
    counts = json.loads((tmp / "count.json").read_text())["counts"]
    gaps = {}
    for topic in PER_STEP:
        c = counts.get(topic)
        if not c or not c["n"]:
            gaps[topic] = "none received"
            continue
        expect = (c["last_ns"] - c["first_ns"]) // DT_NS + 1
        if c["n"] != expect:
            gaps[topic] = f"{c['n']} of {expect}"
    return {"forwarded_equals_recorded": suite == recorded,
            "forward_mismatch": {t: (suite.get(t), recorded.get(t)) for t in
                                 set(suite) | set(recorded) if suite.get(t) != recorded.get(t)},
            "client_messages": sum(c["n"] for c in counts.values()),
            "client_gaps": gaps, "scene_forwarded": sum(n for t, n in forwarded.items()
                                                        if t.startswith("/scene/"))}


def main():
    """Alternate the four variants `--repeat` times; print the best wall of each."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=5000, help="steps of the unpaced runs")
    ap.add_argument("--paced-steps", type=int, default=300, help="steps of the paced runs")
    ap.add_argument("--repeat", type=int, default=2)
    args = ap.parse_args()
    if shutil.which("node") is None or not (CLIENT / "node_modules").is_dir():
        print("bench_live: skipped: Node.js or tests/live_client/node_modules missing "
              "(scripts/setup.sh installs the client when npm exists)")
        return
    claims = [claim_domain() for _ in range(4)]
    variants = {"unpaced": (args.steps, 0.0, False), "unpaced + viewer": (args.steps, 0.0, True),
                "pace 1": (args.paced_steps, 1.0, False),
                "pace 1 + viewer": (args.paced_steps, 1.0, True)}
    rows = {k: [] for k in variants}
    for _ in range(args.repeat):
        for (name, (n, pace, viewer)), claim in zip(variants.items(), claims):
            rows[name].append(run(n, claim.domain, pace, viewer))
    best = {k: min(v, key=lambda r: r["wall_s"]) for k, v in rows.items()}
    print(f"live view cost: lockstep case 1 with recorder, best of {args.repeat} "
          f"({args.steps} unpaced steps, {args.paced_steps} paced steps)")
    print(f"{'variant':<18} {'steps':>6} {'wall s':>8} {'us/step':>9} {'added us/step':>14} "
          f"{'viewer CPU us/step':>19}")
    result = {"bench": "live", "steps": args.steps, "paced_steps": args.paced_steps}
    for name, (n, _, viewer) in variants.items():
        r = best[name]
        base = best[name.replace(" + viewer", "")]
        added = 1e6 * (r["wall_s"] - base["wall_s"]) / n if viewer else 0.0
        cpu = 1e6 * r["viewer_cpu_s"] / n if viewer else float("nan")
        print(f"{name:<18} {n:>6} {r['wall_s']:8.2f} {1e6 * r['wall_s'] / n:9.0f} "
              f"{added:14.0f} {cpu:19.0f}")
        result[name] = {"wall_s": r["wall_s"], "us_per_step": 1e6 * r["wall_s"] / n,
                        "added_us_per_step": added, "viewer_cpu_us_per_step": cpu}
    for name in ("unpaced + viewer", "pace 1 + viewer"):
        worst = rows[name]
        ok = all(r["forwarded_equals_recorded"] for r in worst)
        gaps = [r["client_gaps"] for r in worst if r["client_gaps"]]
        print(f"{name}: forwarded == recorded on every topic in every run: "
              f"{'yes' if ok else 'NO ' + str([r['forward_mismatch'] for r in worst])}; "
              f"client gaps on per-step topics: {gaps or 'none'}; client received "
              f"{[r['client_messages'] for r in worst]} messages, scene forwarded "
              f"{[r['scene_forwarded'] for r in worst]}")
        result[name].update({"forwarded_equals_recorded": ok, "client_gaps": gaps})
    print("BENCH_JSON " + json.dumps(result))


if __name__ == "__main__":
    sys.exit(main())
