"""Benchmark: a plugin law against the built-in laws, microseconds per update, side by side.

The example plugin (examples/dps_example_law, a saturated PD, interpreted numpy) and every
registered law, timed by the same function in the same run (bench/bench_control.py's
time_updates: random states around the reference, best of the repetitions), at B = 1 (a ROS
node) and B = 64 (a batched campaign), with the ratio to PID. Prints a table and one line
``BENCH_JSON {...}``.

Usage: python bench/bench_plugin.py [--steps N] [--repeat R]
"""
from __future__ import annotations

import argparse
import json
import platform
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "examples" / "dps_example_law"))
sys.path.insert(0, str(ROOT / "bench"))

from bench_control import time_updates  # noqa: E402
from dps_control.controllers import CONTROLLERS  # noqa: E402

PLUGIN = "dps_example_law.saturated_pd:SaturatedPD"


def main(argv=None):
    """Time the plugin and every registered law at B = 1 and B = 64; print the table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5, help="repetitions; the best is kept")
    ap.add_argument("--steps", type=int, default=3000, help="updates per repetition (B = 1)")
    args = ap.parse_args(argv)
    if args.steps < 1 or args.repeat < 1:
        ap.error("--steps and --repeat must be >= 1")
    n64 = max(args.steps // 3, 100)
    rows = {}
    for name in (PLUGIN, *CONTROLLERS):
        rows[name] = {"us_per_update_b1": round(time_updates(name, 1, args.steps,
                                                             args.repeat), 2),
                      "us_per_update_b64": round(time_updates(name, 64, n64, args.repeat), 2)}
    pid = rows["pid"]
    print(f"{'law':<42} {'B=1 us':>8} {'/pid':>6} {'B=64 us':>8} {'/pid':>6}")
    for name, r in rows.items():
        print(f"{name:<42} {r['us_per_update_b1']:>8.1f} "
              f"{r['us_per_update_b1'] / pid['us_per_update_b1']:>6.2f} "
              f"{r['us_per_update_b64']:>8.1f} "
              f"{r['us_per_update_b64'] / pid['us_per_update_b64']:>6.2f}")
    print("BENCH_JSON " + json.dumps({"bench": "plugin", "laws": rows, "steps": args.steps,
                                      "repeat": args.repeat,
                                      "python": platform.python_version()}, sort_keys=True))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
