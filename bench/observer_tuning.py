"""Observer tuning sweep: thrust variation and tracking against RAFC on the true state.

    python bench/observer_tuning.py [--steps 8000] [--seeds 0 1] [--skip 1000]
                                    [--bias 0.8 1.0 1.4 2.4] [--force 1.0 3.2]

For each scale of the bias drive (``bias_noise`` times the factor) and of the unmodelled
force (``force_noise`` times the factor) it runs case 1 with RAFC on sensors and observer
(run_core, measurement "observer") and prints, beside RAFC on the true state on the same
seas, the thrust-variation factor true / observer per DOF (sum |d tau| after ``--skip``
steps), the tracking RMS |eta - eta_d| per DOF and the estimation RMS, means over the
seeds. Not run by the tests (minutes of CPU); docs/observer.md quotes its output.
"""
import argparse
import platform
import time
from dataclasses import replace

import numpy as np
from dps_control.observer import ObserverConfig
from dps_loop.core import run_core
from dps_loop.scenario import scenario


def _summary(run, skip, n):
    """Per-DOF (thrust variation, tracking RMS, estimation RMS or None), mean over seeds."""
    tv = np.abs(np.diff(run["tau"][:, skip:], axis=1)).sum(axis=1).mean(axis=0)
    err = run["eta"][:, skip:n] - run["eta_d"][skip:]
    track = np.sqrt((err ** 2).mean(axis=1)).mean(axis=0)
    est = None
    if "eta_hat" in run:
        e = run["eta_hat"][:, skip:] - run["eta"][:, skip:n]
        est = np.sqrt((e ** 2).mean(axis=1)).mean(axis=0)
    return tv, track, est


def main(argv=None):
    """Run the sweep and print its table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=8000)
    ap.add_argument("--skip", type=int, default=1000)
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    ap.add_argument("--bias", type=float, nargs="+", default=[0.8, 1.0, 1.4, 2.4])
    ap.add_argument("--force", type=float, nargs="+", default=[1.0, 3.2])
    args = ap.parse_args(argv)
    n = args.steps
    print(f"# observer tuning sweep, {time.strftime('%Y-%m-%d %H:%M')} on "
          f"{platform.node()} ({platform.machine()}), case 1, RAFC, seeds {args.seeds}, "
          f"steps {args.skip}..{n}")
    tv0, track0, _ = _summary(run_core(scenario("case1"), "rafc", args.seeds, n_steps=n),
                              args.skip, n)
    print(f"true state: tracking RMS x, y, psi = {track0[0]:.4f} m, {track0[1]:.4f} m, "
          f"{np.degrees(track0[2]):.4f} deg")
    print("| bias x | force x | factor X | factor Y | factor N | track x (m) | track y (m) "
          "| track psi (deg) | est x (m) | est psi (deg) |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    base = ObserverConfig()
    for b in args.bias:
        for f in args.force:
            cfg = replace(base, bias_noise=tuple(b * v for v in base.bias_noise),
                          force_noise=tuple(f * v for v in base.force_noise))
            sc = scenario("case1", measurement="observer", observer=cfg)
            tv, track, est = _summary(run_core(sc, "rafc", args.seeds, n_steps=n), args.skip,
                                      n)
            fac = tv0 / tv
            print(f"| {b:g} | {f:g} | {fac[0]:.2f} | {fac[1]:.2f} | {fac[2]:.2f} | "
                  f"{track[0]:.4f} | {track[1]:.4f} | {np.degrees(track[2]):.4f} | "
                  f"{est[0]:.4f} | {np.degrees(est[2]):.4f} |", flush=True)


if __name__ == "__main__":
    main()
