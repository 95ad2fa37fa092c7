"""Benchmark of the in-memory closed loop (dps_loop.core.run_core) against its goals.

Measures, in one run, case 1 with full seas: microseconds per step of the whole closed loop
(compiled: dps_loop.loop_kernels) for one vessel and per vessel-step for a batch, for RAFC
and PID; the same loop stepped object by object (``engine="steps"``, as the ROS nodes step
it); case 3 with thrusters, allocation and the wave-filtering observer; a full case 1
(87,000 steps) once; and, as the floor of what remains, the plant step alone (with and
without the environment) and the controller update alone, each called from Python once per
step. A loop's figure is its cost per step without the run's fixed setup (the time of a
run of n steps less that of a run of 1 step, over n - 1); the setup of a run and the full
case 1 all included are rows of their own. The goals of the compiled-engine issue are
printed beside the figures (paper loop <= 10 us/step for one vessel, <= 2 us per
vessel-step in a batch of 64, thrusters + observer <= 30 us/step). Each figure is the
fastest of ``--repeat`` runs; wall and process CPU time both reported. Prints a table and
one line ``BENCH_JSON {...}``.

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

GOAL_SINGLE_US = 10.0      # paper loop, one vessel (us/step)
GOAL_BATCH_US = 2.0        # paper loop, batch of 64 (us per vessel-step)
GOAL_OBSERVER_US = 30.0    # case 3 with thrusters and the observer (us/step)


def best_of(fn, repeat):
    """Return (wall s, cpu s) of the fastest of `repeat` calls of fn()."""
    best_w = best_c = math.inf
    for _ in range(max(repeat, 1)):
        w0, c0 = time.perf_counter(), time.process_time()
        fn()
        best_w = min(best_w, time.perf_counter() - w0)
        best_c = min(best_c, time.process_time() - c0)
    return best_w, best_c


def loop_us(controller, batch, n, repeat, sc=None, engine="auto"):
    """Time a closed loop (default case 1): (wall, cpu) us per vessel-step, n steps x batch.

    The per-step cost without the run's fixed setup (configs validated, seas realised,
    gains laid out): (T(n steps) - T(1 step)) / (n - 1), each the fastest of `repeat`.
    """
    sc = scenario(1) if sc is None else sc
    seeds = list(range(batch))
    run_core(sc, controller, seeds, n_steps=20, engine=engine)        # warm-up
    w, c = best_of(lambda: run_core(sc, controller, seeds, n_steps=n, engine=engine), repeat)
    w1, c1 = setup_s(sc, controller, seeds, repeat, engine)
    per = 1e6 / max(n - 1, 1) / batch
    return (w - w1) * per, (c - c1) * per


def setup_s(sc, controller, seeds, repeat, engine="auto"):
    """(wall, cpu) s of a run of one step: the run's fixed setup, fastest of `repeat`."""
    return best_of(lambda: run_core(sc, controller, seeds, n_steps=1, engine=engine),
                   max(repeat, 5))


def full_case1_s():
    """Wall and CPU seconds of one whole case 1 with RAFC (87,000 steps), compiled."""
    sc = scenario(1)
    return best_of(lambda: run_core(sc, "rafc", [0]), 1)


def plant_us(n, repeat, environment=True):
    """Time the plant step alone, one vessel: (wall, cpu) us per step (bench_sim.timed)."""
    env = EnvironmentConfig() if environment else EnvironmentConfig(enabled=False)
    plant = Plant(PlantConfig(environment=env), seeds=[1])
    plant.step(TAU)
    w, c = timed(lambda: plant.step(TAU), n, blocks=max(repeat, 1))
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
        "loop rafc, 1 vessel, stepped objects": loop_us("rafc", 1, nb, args.repeat,
                                                        engine="steps"),
        "case 3 + observer, rafc, 1 vessel": loop_us(
            "rafc", 1, n1, args.repeat, sc=scenario(3, measurement="observer")),
        "plant step, full environment": plant_us(n1, args.repeat),
        "plant step, environment off": plant_us(n1, args.repeat, environment=False),
        "rafc update alone": controller_us("rafc", n1, args.repeat),
        "pid update alone": controller_us("pid", n1, args.repeat),
    }
    print(f"in-memory closed loop, case 1 full seas, best of {args.repeat} "
          f"(numpy {np.__version__}, Python {platform.python_version()})")
    print(f"{'what':<36} {'wall us':>9} {'cpu us':>9}")
    for k, (w, c) in rows.items():
        print(f"{k:<36} {w:9.1f} {c:9.1f}")
    set_w, set_c = setup_s(scenario(1), "rafc", [0], args.repeat)
    print(f"{'run setup, rafc, 1 vessel, ms':<36} {1e3 * set_w:9.2f} {1e3 * set_c:9.2f}")
    full_w, full_c = full_case1_s()
    print(f"{'full case 1, rafc (87,000 steps), s':<36} {full_w:9.2f} {full_c:9.2f}")
    print(f"{'  the same per step, all included, us':<36} {full_w / 87e-3:9.1f} "
          f"{full_c / 87e-3:9.1f}")
    single = rows["loop rafc, 1 vessel"][0]
    batch = rows[f"loop rafc, batch {args.batch}, per vessel"][0]
    observed = rows["case 3 + observer, rafc, 1 vessel"][0]

    def verdict(value, goal, ok=True):
        return f"{value:.1f} ({'met' if value <= goal and ok else 'not met'})"
    print(f"goals: paper loop 1 vessel <= {GOAL_SINGLE_US:g} us/step: "
          f"{verdict(single, GOAL_SINGLE_US)}; batch 64 <= {GOAL_BATCH_US:g} us per "
          f"vessel-step: {verdict(batch, GOAL_BATCH_US, args.batch == 64)}; thrusters + "
          f"observer <= {GOAL_OBSERVER_US:g} us/step: {verdict(observed, GOAL_OBSERVER_US)}")
    result = {"bench": "core_loop", "steps": n1, "batch": args.batch, "repeat": args.repeat,
              "wall_us": {k: v[0] for k, v in rows.items()},
              "cpu_us": {k: v[1] for k, v in rows.items()},
              "full_case1_s": {"wall": full_w, "cpu": full_c},
              "setup_ms": {"wall": 1e3 * set_w, "cpu": 1e3 * set_c},
              "goal_single_us": GOAL_SINGLE_US, "goal_batch_us": GOAL_BATCH_US,
              "goal_observer_us": GOAL_OBSERVER_US,
              "load_average_1min": os.getloadavg()[0]}
    print("BENCH_JSON " + json.dumps(result, sort_keys=True))
    return result


if __name__ == "__main__":
    main()
