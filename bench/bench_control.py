"""Benchmark of the dps_control core: microseconds per controller update.

For every controller: B = 1 (one vessel, the ROS node case) and B = 64 (batched Monte Carlo;
reported per call and per vessel). Also times one ReferenceModel step. Inputs are random
states around the reference so every branch (saturation, projection, adaptation) runs.
Prints a table and one line ``BENCH_JSON {...}``.

Usage: python bench/bench_control.py [--steps N] [--repeat R] [--quick]
  --steps N   updates per repetition for B = 1 (B = 64 uses N/3, at least 100); default 3000
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
for _pkg in ("dps_control", "dps_common"):
    sys.path.insert(0, str(ROOT / "ros2_ws" / "src" / _pkg))

from dps_common.vessel import default_vessel  # noqa: E402
from dps_control.controllers import CONTROLLERS, make_controller  # noqa: E402
from dps_control.reference import ReferenceModel  # noqa: E402

VESSEL = default_vessel()


def time_updates(name, batch, n, repeat, cpu=False):
    """Return microseconds per update of controller `name` for `batch` vessels.

    Random states around a zero reference (64 of them, cycled), 50 warm-up updates, then
    the best of `repeat` runs of n updates. ``cpu``: return (wall us, process CPU us).
    """
    rng = np.random.default_rng(0)
    c = make_controller(name, VESSEL.M, VESSEL.D, VESSEL.tau_max, batch=batch)
    eta = rng.normal(0, [3.0, 3.0, 0.05], (64, batch, 3))
    nu = rng.normal(0, [0.2, 0.2, 0.003], (64, batch, 3))
    eta_d = np.zeros(3)
    eta_d_dot = np.zeros(3)
    if batch == 1:
        eta, nu = eta[:, 0], nu[:, 0]
    for i in range(50):                                   # warm-up
        c.update(eta[i % 64], nu[i % 64], eta_d, eta_d_dot)
    best = best_cpu = float("inf")
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        for i in range(n):
            c.update(eta[i % 64], nu[i % 64], eta_d, eta_d_dot)
        best = min(best, (time.perf_counter() - t0) / n)
        best_cpu = min(best_cpu, (time.process_time() - c0) / n)
    return (best * 1e6, best_cpu * 1e6) if cpu else best * 1e6


def time_reference(n, repeat):
    """Return microseconds per ReferenceModel step: the best of `repeat` runs of n steps."""
    ref = ReferenceModel()
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        for i in range(n):
            ref.step((10.0 * (i // 3000), -10.0, 0.35))
        best = min(best, (time.perf_counter() - t0) / n)
    return best * 1e6


def main(argv=None):
    """Time every controller at B = 1 and B = 64 and the reference model; print the table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5, help="repetitions; the best is kept")
    ap.add_argument("--steps", type=int, default=3000,
                    help="updates per repetition for B = 1 (B = 64 uses steps/3)")
    ap.add_argument("--quick", action="store_true", help="300 steps (smoke test)")
    args = ap.parse_args(argv)
    if args.steps < 1 or args.repeat < 1:
        ap.error("--steps and --repeat must be >= 1")
    n1 = 300 if args.quick else args.steps
    n64 = max(n1 // 3, 100)
    rows = {}
    for name in CONTROLLERS:
        us1 = time_updates(name, 1, n1, args.repeat)
        us64 = time_updates(name, 64, n64, args.repeat)
        rows[name] = {"us_per_update_b1": round(us1, 2), "us_per_update_b64": round(us64, 2),
                      "us_per_vessel_b64": round(us64 / 64, 3)}
    ref_us = time_reference(n1 * 3, args.repeat)

    print(f"dps_control bench (python {platform.python_version()}, numpy {np.__version__}, "
          f"{os.cpu_count()} cpu)")
    print(f"{'controller':<10} {'B=1 us/update':>14} {'B=64 us/update':>15} "
          f"{'B=64 us/vessel':>15}")
    for name, r in rows.items():
        print(f"{name:<10} {r['us_per_update_b1']:>14.1f} {r['us_per_update_b64']:>15.1f} "
              f"{r['us_per_vessel_b64']:>15.2f}")
    print(f"{'reference':<10} {ref_us:>14.1f}")
    out = {"bench": "dps_control", "controllers": rows, "reference_step_us": round(ref_us, 2),
           "steps_b1": n1, "steps_b64": n64, "repeat": args.repeat,
           "python": platform.python_version(), "numpy": np.__version__}
    print("BENCH_JSON " + json.dumps(out, sort_keys=True))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
