"""The report card's benchmark: a fixed, versioned list of items, each run in memory.

``BENCHMARK_VERSION`` names the set; ``ITEMS`` lists it (name -> function). Each item runs
the controller under test and its baselines on identical seas (the in-memory core,
dps_loop.core.run_core) and returns a JSON-ready dict; its figures go to ``item_dir``:

- ``case1``, ``case2``: the paper's cases, paired over the seeds (dps_studies.compare);
- ``case3``: single-thruster failure station keeping (thrusters in the loop);
- ``case4``: the same with a redundant controller pair whose online member crashes;
- ``level3``: DNV-ST-0111 Level 3 capability, intact and worst single failure, per
  controller (dps_studies.dnv_level3; its directions kept, so an interrupted item resumes);
- ``campaign``: a small sea-state campaign (dps_studies.campaign, resumable by rows).

``Settings`` holds what the quick and full forms differ in (seeds, durations, grid).
Durations are s, forces N, positions m.
"""
from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass, replace

import numpy as np
from dps_common.faults import format_fault
from dps_control.laws import LAWS
from dps_eval import plots_compare
from dps_eval.metrics import PAIRED_KEYS, compared_values
from dps_eval.paired import paired_differences
from dps_eval.score import score_core_run
from dps_loop.core import run_core
from dps_loop.scenario import scenario
from dps_studies import campaign_report
from dps_studies.campaign import run_campaign
from dps_studies.campaign_file import parse_campaign
from dps_studies.compare import CASE3_KEYS, case3_table, core_results, write_outputs
from dps_studies.dnv_capability import LEVEL1_TABLE, plot_capability
from dps_studies.dnv_level3 import Level3Criteria, level3, plot_level3

#: version of the benchmark set: change it whenever an item's definition changes
BENCHMARK_VERSION = "1"

#: case 4: quantities compared (lower is better for each)
CASE4_KEYS = {
    "changeover_max_deviation_m": (lambda m: (m["changeover"] or {}).get("max_deviation_m"),
                                   "max deviation after the changeover (m)"),
    "max_deviation_before_m": (lambda m: m["failure"]["max_deviation_before_m"],
                               "max deviation before the crash (m)"),
    "time_outside_s": CASE3_KEYS["time_outside_s"],
    "power_proxy": CASE3_KEYS["power_proxy"],
}
#: the campaign's sea states (the case's own and two harsher ones, EnvironmentConfig)
SEAS = ({"name": "paper"},
        {"name": "moderate", "hs": 1.5, "tp": 7.0, "wave_direction_deg": 150,
         "wind_speed": 8.0, "wind_direction_deg": 140, "current_speed": 0.8,
         "current_direction_deg": 170},
        {"name": "rough", "hs": 2.5, "tp": 8.0, "wave_direction_deg": 120,
         "wind_speed": 12.0, "wind_direction_deg": 100, "current_speed": 0.7,
         "current_direction_deg": 200})


@dataclass(frozen=True)
class Settings:
    """What a benchmark run covers (the quick form shortens runs, coarsens the grid)."""

    seeds: int = 5
    case12_s: float | None = None      # None: the whole path
    case34_s: float | None = None      # None: 3600 s, the failure at half time
    level3_step_deg: float = 30.0
    level3_s: float = 900.0
    campaign_seeds: int = 3
    campaign_s: float = 1500.0
    workers: int = 2


def quick_settings(seeds=None, workers=2):
    """Return the quick form: a few seeds, short runs, a coarse Level 3 grid."""
    return Settings(seeds=seeds or 3, case12_s=1500.0, case34_s=900.0, level3_step_deg=90.0,
                    level3_s=300.0, campaign_seeds=2, campaign_s=700.0, workers=workers)


def full_settings(seeds=None, workers=2):
    """Return the full form: every case's whole path, the 30 deg Level 3 grid."""
    return Settings(seeds=seeds or 5, workers=workers)


def item_settings(name, s):
    """Return the settings an item depends on (its key: a change reruns it)."""
    d = asdict(s)
    d.pop("workers")
    own = {"case1": ("seeds", "case12_s"), "case2": ("seeds", "case12_s"),
           "case3": ("seeds", "case34_s"), "case4": ("seeds", "case34_s"),
           "level3": ("level3_step_deg", "level3_s"),
           "campaign": ("campaign_seeds", "campaign_s")}[name]
    return {k: d[k] for k in own}


# ----------------------------------------------------------------------------- helpers
def _seeds(s):
    return list(range(s.seeds))


def _repro(case, controller, seed, duration, faults=None):
    """Return the run_case.sh command reproducing one run over ROS (None if none)."""
    args = ["scripts/run_case.sh", "--case", str(case), "--seed", str(seed)]
    if duration is not None:
        args += ["--duration", f"{duration:g}"]
    if faults:
        args += ["--faults", "'" + "; ".join(format_fault(f) for f in faults) + "'"]
    if controller in LAWS:
        return " ".join(args[:3] + ["--controller", controller] + args[3:])
    if case == 4:
        return None          # the ROS pair runs two of the suite's registered laws
    node = ("ros2_ws/install/dps_control/lib/dps_control/control_node --ros-args "
            f"-p controller:={controller}" + (" -p actuation:=thrusters" if case == 3 else ""))
    return (" ".join(args[:3] + ["--controller", "external"] + args[3:])
            + f"  # and, in its ROS_DOMAIN_ID: {node}")


def _worst(case, controller, per_seed, duration, faults=None):
    """Per quantity, the seed where ``controller`` did worst, with its command."""
    out = []
    rows = per_seed[controller]
    for key in rows[0]["values"]:
        scored = [(r["values"][key], r["seed"]) for r in rows if r["values"][key] is not None]
        if not scored:
            continue
        value, seed = max(scored, key=lambda vs: (vs[0], -vs[1]))
        out.append({"case": case, "quantity": key, "controller": controller, "seed": seed,
                    "value": value, "command": _repro(case, controller, seed, duration,
                                                      faults)})
    return out


def _per_seed(results, getters):
    return {c: [{"seed": m["seed"], "values": {k: g(m) for k, g in getters.items()}}
                for m in runs] for c, runs in results.items()}


def _walls(results):
    return {c: float(sum(m.get("wall_time_s", 0.0) for m in runs))
            for c, runs in results.items()}


# ----------------------------------------------------------------------------- items
def _paper_case(case, controllers, s, out):
    seeds = _seeds(s)
    n = None if s.case12_s is None else scenario(case, duration_s=s.case12_s).n_steps
    results, traces = core_results(case, controllers, seeds, n_steps=n)
    write_outputs(results, traces, case, out)
    table = json.loads((out / "table.json").read_text())
    getters = {k: (lambda m, k=k: compared_values(m)[k]) for k in PAIRED_KEYS}
    per_seed = _per_seed(results, getters)
    duration = s.case12_s
    return {"case": case, "controllers": controllers, "seeds": seeds,
            "duration_s": duration or scenario(case).duration_s, "keys": list(PAIRED_KEYS),
            "comparison": table, "per_seed": per_seed, "wall_s": _walls(results),
            "worst": _worst(case, controllers[0], per_seed, duration),
            "images": ["overlay.png", "gains.png", "paired.png"]}


def case1(controllers, s, out):
    """Case 1 (paper Table 3 path), paired over the seeds."""
    return _paper_case(1, controllers, s, out)


def case2(controllers, s, out):
    """Case 2 (paper Table 5 path, 20 % model uncertainty), paired over the seeds."""
    return _paper_case(2, controllers, s, out)


def _station_scenario(case, s):
    """Case 3 or 4; the quick form shortens it and moves the failure to half time."""
    sc = scenario(case)
    if s.case34_s is None:
        return sc
    faults = tuple(replace(f, time_s=s.case34_s / 2.0) for f in sc.faults)
    return scenario(case, duration_s=s.case34_s, faults=faults)


def _station_case(case, controllers, s, out, getters):
    sc = _station_scenario(case, s)
    seeds = _seeds(s)
    results, traces = {}, {}
    for name in controllers:
        start = time.perf_counter()
        run = run_core(sc, name, seeds)
        wall = time.perf_counter() - start
        results[name] = [score_core_run(run, b, sc, case=case, controller=name, seed=seed,
                                        reference="model", wall_time_s=wall / len(seeds))
                         for b, seed in enumerate(seeds)]
        traces[name] = (run["t"], run["eta"][0])
        print(f"report: case {case} {name}: {len(seeds)} seed(s) in {wall:.1f} s", flush=True)
    plots_compare.plot_overlay(traces, sc.path, out / "overlay.png",
                               label=f"case {case}, {len(seeds)} seeds; seed 0 of each shown")
    if case == 3:
        _, table = case3_table(results)
    else:
        table = {"case": 4, "paired": paired_differences(
            results, None, getters={k: g for k, (g, _) in getters.items()})}
    per_seed = _per_seed(results, {k: g for k, (g, _) in getters.items()})
    duration = s.case34_s
    return {"case": case, "controllers": controllers, "seeds": seeds,
            "duration_s": sc.duration_s, "faults": [format_fault(f) for f in sc.faults],
            "keys": list(getters), "labels": {k: label for k, (_, label) in getters.items()},
            "comparison": table, "per_seed": per_seed, "wall_s": _walls(results),
            "worst": _worst(case, controllers[0], per_seed, duration,
                            sc.faults if duration is not None else None),
            "images": ["overlay.png"]}


def case3(controllers, s, out):
    """Case 3: the worst single thruster fails at half time (thrusters in the loop)."""
    return _station_case(3, controllers, s, out, CASE3_KEYS)


def case4(controllers, s, out):
    """Case 4: the online controller of a redundant pair crashes at half time."""
    return _station_case(4, controllers, s, out, CASE4_KEYS)


def level3_item(controllers, s, out):
    """Level 3 capability, intact and worst single failure, of every controller."""
    criteria = Level3Criteria(duration_s=s.level3_s)
    per, curves = {}, []
    colours = ("tab:blue", "tab:red", "tab:green", "tab:orange", "tab:purple", "tab:brown")
    for i, name in enumerate(controllers):
        keep = out / "kept" / name.replace(":", "_").replace("/", "_")
        res = level3(controller=name, criteria=criteria, step_deg=s.level3_step_deg,
                     workers=s.workers, keep_dir=keep)
        tag = f"level3_{i}.png"
        plot_level3(res, out / tag)
        per[name] = {"summary": res["summary"], "cost": res["cost"], "image": tag,
                     "directions": [{"theta_deg": r["theta_deg"],
                                     "intact": r["intact"]["dp_number"],
                                     "failure": r["failure"]["dp_number"],
                                     "failed_thruster": r["failure"].get("name")}
                                    for r in res["directions"]]}
        th = [r["theta_deg"] for r in per[name]["directions"]]
        curves.append((f"{name} intact", th, [r["intact"] for r in per[name]["directions"]],
                       "-o", colours[i % len(colours)]))
        curves.append((f"{name} worst failure", th,
                       [r["failure"] for r in per[name]["directions"]], "--s",
                       colours[i % len(colours)]))
    top = max(c.dp_number for c in LEVEL1_TABLE)
    plot_capability(curves, out / "level3_all.png",
                    f"DP capability Level 3 per controller ({s.level3_step_deg:g} deg grid, "
                    f"{s.level3_s:g} s runs)\nenvironment from (deg, relative to the bow)", top)
    return {"controllers": controllers, "criteria": asdict(criteria),
            "step_deg": s.level3_step_deg, "per_controller": per,
            "images": ["level3_all.png", per[controllers[0]]["image"]]}


def campaign_item(controllers, s, out):
    """Run a small sea-state campaign of case 1: three seas, the controllers, a few seeds."""
    camp = parse_campaign({"name": "report-seas",
                           "cases": [{"case": "case1", "duration_s": s.campaign_s}],
                           "controllers": list(controllers), "seeds": s.campaign_seeds,
                           "seas": [dict(x) for x in SEAS], "batch_size": s.campaign_seeds},
                          "report campaign")
    total, computed = run_campaign(camp, out, workers=s.workers)
    campaign_report.write_report(out, camp)
    return {"runs": total, "computed": computed, "seas": [x["name"] for x in SEAS],
            "duration_s": s.campaign_s, "seeds": s.campaign_seeds,
            "paired": json.loads((out / "paired.json").read_text()),
            "worst": json.loads((out / "worst.json").read_text()),
            "summary_md": (out / "summary.md").read_text(),
            "images": ["distributions.png", "paired.png"]}


#: the benchmark set, in the order the page shows it
ITEMS = {"case1": case1, "case2": case2, "case3": case3, "case4": case4,
         "level3": level3_item, "campaign": campaign_item}


def mean_of(values):
    """Mean of the finite values (None when there is none)."""
    v = [x for x in values if x is not None and np.isfinite(x)]
    return float(np.mean(v)) if v else None
