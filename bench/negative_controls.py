"""Negative controls of the measured disturbance attenuation: broken RAFC laws on one sea.

    python bench/negative_controls.py [--steps 15000] [--seed 0]

Case 1 (the first ``--steps`` steps of 0.1 s, default 1500 s: four waypoint steps), one
seed, identical seas for every law: RAFC intact; the adaptation's sign flipped (positive
feedback); the adaptation off (a fuzzy PD plus the robust term, no integral action); and
K = 0 (theta(0) = 0: the PD part removed, to be learned from scratch, leakage toward 0).
Prints a Markdown table of the empirical L2 gain per DOF (dps_eval.metrics
disturbance_gain) and the mean textbook overshoot, with the date, machine and command;
docs/departures.md quotes it. tests/test_control_core.py asserts the ranking of the first
three (the negative control); this script only measures.
"""
import argparse
import platform
import time

import numpy as np
from dps_common.cli import command_line
from dps_common.vessel import default_vessel
from dps_control.controllers import make_controller
from dps_eval.metrics import compute_metrics
from dps_loop.core import run_core
from dps_loop.scenario import scenario

VESSEL = default_vessel()


def _scores(run, b, sc, n):
    """(gain surge, sway, yaw; mean overshoot m) of vessel b of a run_core result."""
    d = np.full((n + 1, 3), np.nan)
    d[:-1] = run["disturbance"][b]
    m = compute_metrics(run["t"], run["eta"][b], sc.path, disturbance=d)
    g = m["disturbance_gain"]
    if g is None or g["surge"] is None:
        raise SystemExit(f"negative_controls: --steps {n} covers no settled window of a "
                         "waypoint step (the default 15000 covers four)")
    # metrics gives m/N and rad/(N m): here m/MN and mrad/(MN m)
    return 1e6 * g["surge"], 1e6 * g["sway"], 1e9 * g["yaw"], m["overshoot_m"]["mean"]


def main(argv=None):
    """Run the four laws and print the table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=15000)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    sc, n = scenario(1), args.steps
    t0 = time.perf_counter()
    c = make_controller("rafc", VESSEL.M, VESSEL.D, VESSEL.tau_max, batch=3)
    g = np.asarray(c.gamma, dtype=float)
    c.gamma = np.stack([g, -g, 0.0 * g])          # (B, 3): broadcast in the update
    run = run_core(sc, c, seeds=[args.seed] * 3, n_steps=n)
    rows = [(name, *_scores(run, b, sc, n)) for b, name in
            enumerate(("intact", "adaptation sign flipped", "adaptation off"))]
    k0 = make_controller("rafc", VESSEL.M, VESSEL.D, VESSEL.tau_max)
    k0.theta0 = np.zeros_like(k0.theta0)
    k0.reset()
    run0 = run_core(sc, k0, seeds=[args.seed], n_steps=n)
    rows.append(("K = 0 (theta(0) = 0)", *_scores(run0, 0, sc, n)))
    wall = time.perf_counter() - t0
    ref = rows[0]
    print(f"# negative controls, {time.strftime('%Y-%m-%d %H:%M', time.gmtime())} UTC on "
          f"{platform.node()} ({platform.machine()}), "
          f"`{command_line('python bench/negative_controls.py', argv)}`, case 1, seed "
          f"{args.seed}, {n} steps ({n * 0.1:g} s), {wall:.0f} s wall")
    print("| RAFC law | gain surge (m/MN) | gain sway (m/MN) | gain yaw (mrad/(MN m)) | "
          "x intact (surge / sway / yaw) | mean overshoot (m) |")
    print("|---|---|---|---|---|---|")
    for name, gs, gw, gy, ov in rows:
        ratio = " / ".join(f"{v / r:.2f}" for v, r in zip((gs, gw, gy), ref[1:4]))
        ov_text = "-" if ov is None else f"{ov:.3f}"
        print(f"| {name} | {gs:.3f} | {gw:.3f} | {gy:.2f} | {ratio} | {ov_text} |")


if __name__ == "__main__":
    main()
