"""DP capability Level 1 with a uniform thrust loss: how much loss the DP numbers 8 / 7 stand.

    python bench/level1_thrust_loss.py [--losses 0 0.02 0.023 0.024 0.03 0.037 0.038 0.05]

dps_studies.dnv_capability.level1 (the code of ``scripts/capability.sh --level1``, with the
mean wave drift, 10 deg grid) on the suite's thruster layout with every thruster's T_max
multiplied by (1 - loss) (its K scaled; n_max kept). Level 1 itself models no thrust loss.
Prints, per loss, the smallest DP number over the directions intact and with the worst
single thruster failure; then, from the loss-free margins, the smallest holding margin of
the DP number that decides each (intact: over directions; failure: over directions and
thrusters) and the loss above which that DP number is lost, 1 - 1 / margin (the margins
scale with T_max exactly: the attainable set is a linear program's). The sweep checks that
prediction with the Level 1 code itself. The README and docs/capability.md quote it.
"""
import argparse
import platform
import time
from dataclasses import replace

from dps_common.cli import command_line
from dps_common.thrusters import ThrusterLayout
from dps_common.vessel import default_vessel
from dps_studies.dnv_capability import LEVEL1_TABLE, directions, level1_direction, level1
from dps_sim.environment import EnvironmentConfig


def with_loss(layout, loss):
    """Return the layout with every thruster's largest thrust K n_max^2 times (1 - loss)."""
    kept = 1.0 - float(loss)
    return ThrusterLayout([replace(c, K=c.K * kept) for c in layout.thrusters],
                          name=f"{layout.name} ({100 * loss:g} % thrust loss)",
                          source=layout.source)


def deciding_margins(layout, intact_n, failure_n):
    """Smallest loss-free margin at DP intact_n (intact) and failure_n (any single failure).

    Returns ((margin, theta), (margin, theta, thruster name)).
    """
    env = EnvironmentConfig()
    best_i, best_f = (float("inf"), None), (float("inf"), None, None)
    for theta in directions():
        _, lam, fails = level1_direction(layout, env, theta, LEVEL1_TABLE)
        best_i = min(best_i, (lam[intact_n - 1], float(theta)))
        for _, i, lam_i in fails:
            if lam_i[failure_n - 1] < best_f[0]:
                best_f = (lam_i[failure_n - 1], float(theta), layout.names[i])
    return best_i, best_f


def main(argv=None):
    """Run the sweep and print it."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--losses", type=float, nargs="+",
                    default=[0.0, 0.02, 0.023, 0.024, 0.03, 0.037, 0.038, 0.05])
    args = ap.parse_args(argv)
    bad = [v for v in args.losses if not 0.0 <= v < 1.0]
    if bad:
        ap.error(f"--losses {bad[0]!r}: a thrust loss must be in [0, 1)")
    layout = default_vessel().layout
    t0 = time.perf_counter()
    print(f"# Level 1 with a uniform thrust loss, {time.strftime('%Y-%m-%d %H:%M', time.gmtime())}"
          f" UTC on {platform.node()} ({platform.machine()}), "
          f"`{command_line('python bench/level1_thrust_loss.py', argv)}`; layout: {layout.name}")
    print("| thrust loss | smallest DP number intact | with the worst single failure |")
    print("|---|---|---|")
    for loss in args.losses:
        s = level1(with_loss(layout, loss))["summary"]
        print(f"| {100 * loss:g} % | {s['intact_min_dp_number']} | "
              f"{s['failure_min_dp_number']} |")
    base = level1(layout)["summary"]
    ni, nf = base["intact_min_dp_number"], base["failure_min_dp_number"]
    (mi, ti), (mf, tf, name) = deciding_margins(layout, ni, nf)
    print(f"\nloss-free: intact DP {ni}, smallest margin at DP {ni} {mi:.4f} (theta {ti:g} deg):"
          f" lost above {100 * (1 - 1 / mi):.2f} % thrust loss")
    print(f"loss-free: worst single failure DP {nf}, smallest margin at DP {nf} {mf:.4f} "
          f"(theta {tf:g} deg, {name} failed): lost above {100 * (1 - 1 / mf):.2f} % "
          "thrust loss")
    print(f"({time.perf_counter() - t0:.0f} s wall)")


if __name__ == "__main__":
    main()
