"""Benchmark of the in-memory closed loop (dps_loop.core.run_core) against its goals.

Measures, in one run, case 1 with full seas: microseconds per step of the whole closed loop
(plant with environment, reference generator, controller, bookkeeping) for one vessel and
per vessel-step for a batch, for RAFC and PID; and, as the breakdown of that cost, the plant
step alone with and without the environment, the environment's wave sines alone (4 RK4
stages x one np.sin of its 6 x n_components argument block) and the controller update
alone. The goals of
the fast-lockstep issue are printed beside the figures (one vessel <= 100 us/step, batch 64
<= 20 us per vessel-step). Each figure is the fastest of ``--repeat`` runs; wall and process
CPU time both reported. Prints a table and one line ``BENCH_JSON {...}``.

usage: python bench/bench_core.py [--steps N] [--batch B] [--repeat R]
"""
import argparse
import json
import math
import os
import platform
import time

import numpy as np
from bench_control import time_updates
from bench_sim import TAU, timed
from dps_loop.core import run_core
from dps_loop.scenario import scenario
from dps_sim.environment import EnvironmentConfig
from dps_sim.plant import Plant, PlantConfig

GOAL_SINGLE_US = 100.0
GOAL_BATCH_US = 20.0


def best_of(fn, repeat):
    """Return (wall s, cpu s) of the fastest of `repeat` calls of fn()."""
    best_w = best_c = math.inf
    for _ in range(max(repeat, 1)):
        w0, c0 = time.perf_counter(), time.process_time()
        fn()
        best_w = min(best_w, time.perf_counter() - w0)
        best_c = min(best_c, time.process_time() - c0)
    return best_w, best_c


def loop_us(controller, batch, n, repeat):
    """Time case 1's closed loop: (wall, cpu) us per vessel-step, n steps of `batch` vessels."""
    sc = scenario(1)
    seeds = list(range(batch))
    run_core(sc, controller, seeds, n_steps=20)                      # warm-up
    w, c = best_of(lambda: run_core(sc, controller, seeds, n_steps=n), repeat)
    return 1e6 * w / n / batch, 1e6 * c / n / batch


def plant_us(n, repeat, environment=True):
    """Time the plant step alone, one vessel: (wall, cpu) us per step (bench_sim.timed)."""
    env = EnvironmentConfig() if environment else EnvironmentConfig(enabled=False)
    plant = Plant(PlantConfig(environment=env), seeds=[1])
    plant.step(TAU)
    w, c = timed(lambda: plant.step(TAU), n, blocks=max(repeat, 1))
    return 1e6 * w / n, 1e6 * c / n


def sines_us(n, repeat):
    """Time the sines alone of one plant step, one vessel: (wall, cpu) us per step.

    The environment evaluates its wave loads at the 4 RK4 stages, each one ``np.sin`` of its
    (6, n_components) argument block (sin and cos of the two transfer arguments and of the
    phase): the transcendental arithmetic no restructuring of the numpy code removes.
    """
    plant = Plant(PlantConfig(), seeds=[1])
    work = plant.environment._work
    args, sines = work.args.copy(), work.sines

    def step():
        for _ in range(4):
            np.sin(args, out=sines)
    w, c = timed(step, n, blocks=max(repeat, 1))
    return 1e6 * w / n, 1e6 * c / n


def controller_us(name, n, repeat):
    """Time a controller update alone, one vessel (bench_control.time_updates): (wall, cpu) us."""
    return time_updates(name, 1, n, repeat, cpu=True)


def main(argv=None):
    """Time the closed loop and its parts; print the table, the goals and BENCH_JSON."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=2000, help="one-vessel steps (batch: /10)")
    ap.add_argument("--batch", type=int, default=64)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    for name, v in (("--steps", args.steps), ("--batch", args.batch),
                    ("--repeat", args.repeat)):
        if v < 1:
            ap.error(f"{name} {v}: must be >= 1")
    n1, nb = max(args.steps, 20), max(args.steps // 10, 20)
    rows = {
        "loop rafc, 1 vessel": loop_us("rafc", 1, n1, args.repeat),
        "loop pid, 1 vessel": loop_us("pid", 1, n1, args.repeat),
        f"loop rafc, batch {args.batch}, per vessel": loop_us("rafc", args.batch, nb,
                                                               args.repeat),
        "plant step, full environment": plant_us(n1, args.repeat),
        "plant step, environment off": plant_us(n1, args.repeat, environment=False),
        "wave sines alone (4 RK4 stages)": sines_us(n1, args.repeat),
        "rafc update alone": controller_us("rafc", n1, args.repeat),
        "pid update alone": controller_us("pid", n1, args.repeat),
    }
    print(f"in-memory closed loop, case 1 full seas, best of {args.repeat} "
          f"(numpy {np.__version__}, Python {platform.python_version()})")
    print(f"{'what':<36} {'wall us':>9} {'cpu us':>9}")
    for k, (w, c) in rows.items():
        print(f"{k:<36} {w:9.1f} {c:9.1f}")
    single = rows["loop rafc, 1 vessel"][0]
    batch = rows[f"loop rafc, batch {args.batch}, per vessel"][0]
    print(f"goals: 1 vessel <= {GOAL_SINGLE_US:.0f} us/step: {single:.0f} "
          f"({'met' if single <= GOAL_SINGLE_US else 'not met'}); batch 64 <= "
          f"{GOAL_BATCH_US:.0f} us per vessel-step: {batch:.0f} "
          f"({'met' if batch <= GOAL_BATCH_US and args.batch == 64 else 'not met'})")
    result = {"bench": "core_loop", "steps": n1, "batch": args.batch, "repeat": args.repeat,
              "wall_us": {k: v[0] for k, v in rows.items()},
              "cpu_us": {k: v[1] for k, v in rows.items()},
              "goal_single_us": GOAL_SINGLE_US, "goal_batch_us": GOAL_BATCH_US,
              "load_average_1min": os.getloadavg()[0]}
    print("BENCH_JSON " + json.dumps(result, sort_keys=True))
    return result


if __name__ == "__main__":
    main()
