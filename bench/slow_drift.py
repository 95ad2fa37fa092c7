"""Size of the slowly varying wave drift in the Level 1 table's seas (beam-on and head-on).

    python bench/slow_drift.py [--dp 2 4 6 8] [--seed 0] [--duration 900]

For each DP number's sea (dps_studies.dnv_level3.sea_state: the table's Hs, Tp = 1.4077 Tz,
waves from 90 or 0 deg relative to the bow) it evaluates, at rest at the origin with heading
0, the drift load (wave loads with the drift minus without) every 0.5 s of ``--duration``
seconds, with the slowly varying drift (Newman) and with the mean drift, and prints a
Markdown table of the mean, standard deviation and largest |value| of the force across the
waves (sway beam-on, surge head-on), with the date, machine and command. docs/capability.md
quotes it.
"""
import argparse
import platform
import time
from dataclasses import replace

import numpy as np
from dps_common.cli import command_line
from dps_sim.environment import Environment, EnvironmentConfig
from dps_studies.dnv_capability import LEVEL1_TABLE
from dps_studies.dnv_level3 import sea_state


def drift_series(cfg, seed, times):
    """Drift force (len(times), 3) at rest at the origin: loads with the drift minus without."""
    on = Environment(cfg, [seed])
    off = Environment(replace(cfg, wave_drift_enabled=False, wave_drift_slowly_varying=False),
                      [seed])
    eta = np.zeros(3)
    return np.array([(on.loads(t, eta)[0] - off.loads(t, eta)[0])[0] for t in times])


def main(argv=None):
    """Print the table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dp", type=int, nargs="+", default=[2, 4, 6, 8])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--duration", type=float, default=900.0)
    args = ap.parse_args(argv)
    times = np.arange(0.0, args.duration, 0.5)
    base = EnvironmentConfig(wave_drift_enabled=True)
    print(f"# slowly varying drift, {time.strftime('%Y-%m-%d %H:%M', time.gmtime())} UTC on "
          f"{platform.node()} ({platform.machine()}), "
          f"`{command_line('python bench/slow_drift.py', argv)}`, seed {args.seed}, "
          f"{args.duration:g} s at rest, heading 0")
    print("| DP | Hs (m) | waves from (deg) | force | mean drift (kN) | slowly varying: mean "
          "(kN) | std (kN) | largest abs (kN) |")
    print("|---|---|---|---|---|---|---|---|")
    for dp in args.dp:
        cond = next(c for c in LEVEL1_TABLE if c.dp_number == dp)
        for theta, dof, name in ((90.0, 1, "sway"), (0.0, 0, "surge")):
            cfg = sea_state(base, cond, theta, 300.0)
            mean = drift_series(cfg, args.seed, times[:1])[0, dof]
            slow = drift_series(replace(cfg, wave_drift_slowly_varying=True), args.seed,
                                times)[:, dof]
            print(f"| {dp} | {cond.hs:g} | {theta:g} | {name} | {mean / 1e3:.1f} | "
                  f"{slow.mean() / 1e3:.1f} | {slow.std() / 1e3:.1f} | "
                  f"{np.abs(slow).max() / 1e3:.1f} |")


if __name__ == "__main__":
    main()
