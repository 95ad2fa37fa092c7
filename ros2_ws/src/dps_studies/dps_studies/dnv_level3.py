"""DP capability Level 3 in the manner of DNV-ST-0111: time-domain runs per direction (pure).

Pure core: the in-memory closed loop ``dps_loop.core.run_core`` (controller, thrust
allocation and thruster plant in the loop: actuation ``thrusters``) and Level 1's static
balance (``dps_studies.dnv_capability``); Dask only to spread directions over workers
(``dps_studies.runner.dask_client``). ``scripts/capability.sh --level3 --out DIR`` writes
``DIR/level3.json``, ``DIR/level3.png`` and ``DIR/level1_level3.png``.

Method: per direction theta and condition of the Level 1 table (now with the waves: the
suite's spectrum at Hs and Tp = TP_PER_TZ * Tz), hold (0 m, 0 m, 0 deg) for ``duration_s``
(the current ramped in over the first sixth); held (``footprint``) when every state of the
last two thirds is within FOOTPRINT_RADIUS_M = 5 m and HEADING_LIMIT_DEG = 3 deg, with N
``realisations`` when all are. The controller gets the true state, or with ``observer``
the wave-filtering observer tuned to each condition's sea
(``dps_loop.observation.observer_for_sea``). ``search_dp_number`` starts at the Level 1
number, steps up while held, bisects when not (assuming "held" is monotone); the failure
case is Level 1's worst thruster there (``worst_level1_failure``), failed from t = 0.
``keep_dir`` keeps each finished direction under a key of everything that decides it, so
an interrupted Level 3 resumes. The method in full: docs/capability.md, "Method (Level 3)".
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from distributed import as_completed
from dps_common.faults import Fault
from dps_common.marine import DEFAULT_DT, wrap_angle
from dps_common.provenance import code_version
from dps_common.thrusters import load_layout
from dps_control.plugins import law_class
from dps_eval.station import FOOTPRINT_RADIUS_M
from dps_loop.core import run_core
from dps_loop.observation import observer_for_sea
from dps_loop.scenario import case3_scenario
from dps_sim.environment import EnvironmentConfig

from dps_studies.dnv_capability import (
    DIRECTION_STEP_DEG,
    LEVEL1_TABLE,
    TP_PER_TZ,
    _check_table,
    directions,
    level1_direction,
    plot_capability,
    pm_tp_per_tz,
)
from dps_studies.runner import Progress, dask_client

__all__ = ["HEADING_LIMIT_DEG", "DEFAULT_DURATION_S", "SEED", "pm_tp_per_tz", "TP_PER_TZ",
           "Level3Criteria", "check_step", "sea_state", "level3_scenario", "footprint",
           "combine_realisations", "run_condition", "search_dp_number", "worst_level1_failure",
           "direction_level3", "direction_key", "level3", "plot_level3", "plot_levels"]

#: Heading limit of the footprint, deg (our choice: the standard's figure was not found).
HEADING_LIMIT_DEG = 3.0
#: Default run length, s: settling (the first third) plus the evaluation window.
DEFAULT_DURATION_S = 900.0
#: Wave realisation of every run (the first one with ``realisations`` > 1).
SEED = 0
#: What the controller gets in a Level 3 with ``Level3Criteria.observer`` (the JSON's text).
CONTROLLER_INPUT_OBSERVER = (
    "the wave-filtering observer's estimate (sensors and observer, measurement 'observer'); "
    "its wave model tuned to each condition's sea at the held heading: w0 = wp, the std of "
    "the open-loop wave-frequency motion (observed.observer_for_sea); the footprint is "
    "judged on the true motion")


@dataclass(frozen=True)
class Level3Criteria:
    """Footprint, run length and controller input of the Level 3 runs.

    radius_m: footprint radius about the held position, m; heading_deg: heading limit,
    deg; duration_s: run length, s. The current ramps in over ``ramp_s`` (a sixth of the
    run); the evaluation window is [``settle_s``, duration_s] (the last two thirds).
    realisations: wave realisations per condition (``seeds``), held when all are held.
    observer: the controller on the wave-filtering observer tuned to each condition's sea
    (module docstring) instead of the true state.
    """

    radius_m: float = FOOTPRINT_RADIUS_M
    heading_deg: float = HEADING_LIMIT_DEG
    duration_s: float = DEFAULT_DURATION_S
    realisations: int = 1
    observer: bool = False

    def __post_init__(self):
        """Refuse a bad figure with a one-line ValueError naming it."""
        if not isinstance(self.observer, bool):
            raise ValueError(f"Level 3 observer {self.observer!r}: must be true or false")
        n = self.realisations
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise ValueError(f"Level 3 realisations {n!r}: must be an integer >= 1")
        for name, lo, what in (("radius_m", 0.0, "a number > 0 m"),
                               ("heading_deg", 0.0, "a number > 0 deg"),
                               ("duration_s", 1.0, "a number >= 1 s")):
            v = getattr(self, name)
            ok = (not isinstance(v, bool) and isinstance(v, (int, float)) and math.isfinite(v)
                  and (v > lo if lo == 0.0 else v >= lo))
            if not ok:
                raise ValueError(f"Level 3 {name} {v!r}: must be {what}")

    @property
    def settle_s(self):
        """Start of the evaluation window, s (a third of the run)."""
        return self.duration_s / 3.0

    @property
    def ramp_s(self):
        """Ramp-in time of the current, s (a sixth of the run)."""
        return self.duration_s / 6.0

    @property
    def seeds(self):
        """Wave seeds of every condition's run: SEED, SEED + 1, ... (``realisations``)."""
        return tuple(SEED + i for i in range(self.realisations))


def check_step(step_deg):
    """Direction step (deg) as a float: a multiple of Level 1's 10 deg that divides 360."""
    try:
        step = float(step_deg)
    except (TypeError, ValueError):
        raise ValueError(f"--step-deg {step_deg!r}: must be a number of degrees") from None
    ok = (math.isfinite(step) and step > 0 and abs(step / DIRECTION_STEP_DEG - round(
        step / DIRECTION_STEP_DEG)) < 1e-9 and abs(360.0 / step - round(360.0 / step)) < 1e-9)
    if not ok:
        raise ValueError(f"--step-deg {step_deg!r}: must be a multiple of "
                         f"{DIRECTION_STEP_DEG:g} deg that divides 360 (10, 20, 30, 40, 60, "
                         "90, 120, 180, 360)")
    return step


def sea_state(environment, condition, theta_deg, ramp_s):
    """EnvironmentConfig of a table condition coming from theta deg (see the module docstring).

    ``environment``: the base config (wave model, hull areas and coefficients); its speeds,
    heights, periods and directions are replaced; validated.
    """
    if condition.tz <= 0 or condition.hs <= 0:
        raise ValueError(f"DP number {condition.dp_number}: Hs {condition.hs!r} and Tz "
                         f"{condition.tz!r} must be > 0 for a Level 3 run")
    to = float((theta_deg + 180.0) % 360.0)
    cfg = replace(environment, enabled=True, waves_enabled=True, wind_enabled=True,
                  current_enabled=True, hs=float(condition.hs),
                  wp=2.0 * math.pi / (TP_PER_TZ * float(condition.tz)), wave_direction_deg=to,
                  wave_scale=1.0, wind_speed=float(condition.wind_speed), wind_scale=1.0,
                  wind_direction_deg=to, current_speed=float(condition.current),
                  current_scale=1.0, current_direction_deg=to, current_ramp_s=float(ramp_s))
    return cfg.validate()


def level3_scenario(theta_deg, condition, criteria, failed=None, thrusters_file="",
                    environment=None):
    """Scenario of one Level 3 run: hold (0, 0, 0 deg) in ``condition`` from theta deg.

    ``failed``: index of the thruster that is at zero thrust from t = 0 (None: intact).
    With ``criteria.observer`` the controller gets the observer's estimate, the observer
    tuned to the run's sea at the held heading (observed.observer_for_sea).
    """
    base = EnvironmentConfig() if environment is None else environment
    faults = () if failed is None else (Fault(time_s=0.0, mode="zero", thruster=int(failed)),)
    sc = case3_scenario(faults=(), thrusters_file=thrusters_file or "")
    sea = sea_state(base, condition, theta_deg, criteria.ramp_s)
    sc = replace(sc, name="level3", path=np.zeros((1, 4)), initial_eta=(0.0, 0.0, 0.0),
                 duration_s=float(criteria.duration_s), faults=faults, environment=sea)
    if criteria.observer:
        sc = replace(sc, measurement="observer", observer=observer_for_sea(sea, 0.0))
    return sc


def footprint(t, eta, criteria, held=(0.0, 0.0, 0.0)):
    """Decide one run: is it held within the footprint over the evaluation window.

    t (N,) s; eta (N, 3) (x m, y m, psi rad, NED); held the held pose. Returns
    {held, max_excursion_m, max_heading_error_deg, window_s, finite} over the states with
    t >= criteria.settle_s; the limits themselves count as held.
    """
    t = np.asarray(t, dtype=float)
    eta = np.asarray(eta, dtype=float)
    if t.ndim != 1 or eta.shape != (len(t), 3):
        raise ValueError(f"footprint: {t.shape} times and {eta.shape} poses do not match")
    win = t >= criteria.settle_s
    if not win.any():
        raise ValueError(f"footprint: no state after the settling time {criteria.settle_s} s")
    e = eta[win]
    window = [float(t[win][0]), float(t[win][-1])]
    if not np.all(np.isfinite(e)):
        return {"held": False, "max_excursion_m": None, "max_heading_error_deg": None,
                "window_s": window, "finite": False}
    dist = float(np.max(np.hypot(e[:, 0] - held[0], e[:, 1] - held[1])))
    yaw = float(np.max(np.abs(wrap_angle(e[:, 2] - held[2]))))       # compared in rad
    held_ = dist <= criteria.radius_m and yaw <= math.radians(criteria.heading_deg)
    return {"held": bool(held_), "max_excursion_m": dist,
            "max_heading_error_deg": math.degrees(yaw), "window_s": window, "finite": True}


def combine_realisations(decisions):
    """One decision from the footprint decisions of several realisations of a condition.

    Held when every realisation is held and finite; the largest excursion and heading error
    over them (None when one is not finite); the window of the first.
    """
    finite = all(d["finite"] for d in decisions)
    return {"held": finite and all(d["held"] for d in decisions),
            "max_excursion_m": (max(d["max_excursion_m"] for d in decisions) if finite
                                else None),
            "max_heading_error_deg": (max(d["max_heading_error_deg"] for d in decisions)
                                      if finite else None),
            "window_s": decisions[0]["window_s"], "finite": finite}


def run_condition(theta_deg, condition, controller, criteria, failed=None, thrusters_file="",
                  environment=None, seeds=None):
    """One Level 3 run (in-memory core) and its decision: a JSON-ready dict.

    ``controller``: a law name (dps_control.plugins.law_class: registered, plugin or
    module:Class) or an object built for
    batch len(seeds) (run_core). ``seeds``: the wave realisations (default
    ``criteria.seeds``), run as one batch; with more than one, the decision combines them
    (``combine_realisations``) and ``realisations`` lists each one's. Adds dp_number,
    wind_speed_m_s, hs_m, tp_s, steps (vessel-steps: the run's steps times the number of
    realisations) and wall_s.
    """
    seeds = criteria.seeds if seeds is None else tuple(int(s) for s in seeds)
    sc = level3_scenario(theta_deg, condition, criteria, failed, thrusters_file, environment)
    start = time.perf_counter()
    run = run_core(sc, controller, list(seeds))
    wall = time.perf_counter() - start
    out = {"dp_number": condition.dp_number, "wind_speed_m_s": condition.wind_speed,
           "hs_m": condition.hs, "tp_s": 2.0 * math.pi / sc.environment.wp}
    each = [footprint(run["t"], run["eta"][b], criteria) for b in range(len(seeds))]
    if len(seeds) == 1:
        out.update(each[0])
    else:
        out.update(combine_realisations(each))
        out["realisations"] = [{"seed": s, **{k: d[k] for k in (
            "held", "max_excursion_m", "max_heading_error_deg", "finite")}}
            for s, d in zip(seeds, each)]
    out.update({"steps": sc.n_steps * len(seeds), "wall_s": wall})
    return out


def search_dp_number(probe, start, top):
    """Largest DP number held by ``probe(n) -> bool``, searched from ``start`` (1..top).

    Held at start: up one at a time while held (at most to top). Not held: bisection
    between 0 (held by definition) and start. Returns (DP number, [(n, held), ...] in the
    order run). Assumes held is monotone in n (module docstring).
    """
    if not 1 <= start <= top:
        raise ValueError(f"search start {start!r}: must be in 1..{top}")
    probed = []

    def run(n):
        held = bool(probe(n))
        probed.append((n, held))
        return held

    if run(start):
        n = start
        while n < top and run(n + 1):
            n += 1
        return n, probed
    lo, hi = 0, start
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if run(mid):
            lo = mid
        else:
            hi = mid
    return lo, probed


def worst_level1_failure(failures):
    """(DP number, thruster) of Level 1's worst single failure at one direction.

    ``failures``: level1_direction's list of (DP number, index, margins). The smallest
    DP number; ties: the smallest holding margin at that DP number (the top one when the
    DP number is 0: margins[0]), then the lowest index.
    """
    def key(row):
        n, i, lam = row
        return (n, lam[max(n, 1) - 1], i)
    n, i, _ = min(failures, key=key)
    return n, i


def _chain(theta, table, start, controller, criteria, failed, thrusters_file, environment):
    """Search one condition at one direction; its DP number, runs and deciding runs."""
    by_n = {c.dp_number: c for c in table}
    top = max(by_n)
    runs = {}

    def probe(n):
        runs[n] = run_condition(theta, by_n[n], controller, criteria, failed, thrusters_file,
                                environment)
        return runs[n]["held"]

    n, probed = search_dp_number(probe, max(1, min(start, top)), top)
    return {"dp_number": n, "wind_speed_m_s": by_n[n].wind_speed, "start": start,
            "runs": [runs[k] for k, _ in probed],
            "held_run": runs.get(n), "not_held_run": runs.get(n + 1)}


def direction_level3(theta_deg, controller="rafc", criteria=None, table=LEVEL1_TABLE,
                     thrusters_file="", environment=None):
    """Level 3 at one direction (a Dask task): Level 1 there, the intact and failure searches.

    Returns a JSON-ready dict: theta_deg, level1 {intact, failure, failure_thruster},
    intact and failure {dp_number, wind_speed_m_s, start, runs, held_run, not_held_run}
    (failure also thruster and name).
    """
    criteria = Level3Criteria() if criteria is None else criteria
    layout = load_layout(thrusters_file or None)
    env = (EnvironmentConfig() if environment is None else environment).validate()
    # Level 1 of the loads these runs apply: wind and current, and the mean wave drift only
    # when the environment simulates it (wave_drift_enabled; the paper's waves have none)
    n1, _, fails = level1_direction(layout, env, theta_deg, table,
                                    wave_drift=env.wave_drift_enabled)
    f1, worst = worst_level1_failure(fails)
    intact = _chain(theta_deg, table, n1, controller, criteria, None, thrusters_file, env)
    failure = _chain(theta_deg, table, min(f1, intact["dp_number"]), controller, criteria,
                     worst, thrusters_file, env)
    failure = {"thruster": worst, "name": layout.names[worst], **failure}
    return {"theta_deg": float(theta_deg),
            "level1": {"intact": n1, "failure": min(r[0] for r in fails),
                       "failure_thruster": worst, "failure_thruster_dp_number": f1},
            "intact": intact, "failure": failure}


def direction_key(theta_deg, controller, criteria, table, thrusters_file, environment,
                  code=None):
    """Key (16 hex) of one direction's Level 3 result: everything that decides it.

    The code version of the suite's packages (``dps_studies.campaign.code_version``, or
    ``code``), controller name, criteria, table, the layout file's text, environment and
    direction.
    """
    layout = load_layout(thrusters_file or None)
    what = {"code": code or code_version(), "theta_deg": float(theta_deg),
            "controller": controller, "criteria": dataclasses.asdict(criteria),
            "table": [dataclasses.asdict(c) for c in table],
            "layout": Path(layout.source).read_text(),
            "environment": repr(environment)}
    return hashlib.sha256(json.dumps(what, sort_keys=True).encode()).hexdigest()[:16]


def _kept_path(keep_dir, theta):
    return Path(keep_dir) / f"theta_{theta:g}.json"


def _read_kept(keep_dir, theta, key):
    """Return the kept row of ``theta`` when its key matches, else None."""
    try:
        kept = json.loads(_kept_path(keep_dir, theta).read_text())
    except (OSError, ValueError):
        return None
    return kept.get("row") if isinstance(kept, dict) and kept.get("key") == key else None


def _keep(keep_dir, theta, key, row):
    """Write one finished direction (atomically: a temporary file, then a rename)."""
    path = _kept_path(keep_dir, theta)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps({"key": key, "row": row}, allow_nan=False) + "\n")
    tmp.replace(path)


def level3(thrusters_file="", controller="rafc", criteria=None, step_deg=DIRECTION_STEP_DEG,
           workers=2, scheduler=None, serial=False, table=LEVEL1_TABLE, environment=None,
           progress=True, keep_dir=None):
    """Level 3 result as a JSON-ready dict: every direction as Dask tasks, one per direction.

    ``serial``: in this process instead (no Dask). ``keep_dir``: keep each finished direction
    there and reuse the kept ones (module docstring; a controller object is never kept).
    Summary: the smallest DP number over the directions, intact and with the worst single
    failure; cost: runs, steps, run walls (reused directions included), directions reused.
    """
    criteria = Level3Criteria() if criteria is None else criteria
    _check_table(table)
    drift = bool(environment is not None and environment.wave_drift_enabled)
    slow = bool(drift and environment.wave_drift_slowly_varying)
    if isinstance(controller, str):
        law_class(controller)           # registered, a plugin or module:Class (one line)
    thetas = [float(v) for v in directions(check_step(step_deg))]
    layout = load_layout(thrusters_file or None)
    start = time.monotonic()
    args = (controller, criteria, table, thrusters_file, environment)
    keys, rows = {}, []
    if keep_dir is not None and isinstance(controller, str):
        code = code_version()
        keys = {th: direction_key(th, *args, code=code) for th in thetas}
        rows = [r for r in (_read_kept(keep_dir, th, keys[th]) for th in thetas) if r]
    reused = len(rows)
    todo = [th for th in thetas if th not in {r["theta_deg"] for r in rows}]
    meter = (Progress(len(thetas), reused, name="capability", unit="directions")
             if progress else None)

    def done(row):
        rows.append(row)
        if row["theta_deg"] in keys:
            _keep(keep_dir, row["theta_deg"], keys[row["theta_deg"]], row)
        if meter:
            meter.add(1)

    n_workers = 1
    if serial or not todo:
        for theta in todo:
            done(direction_level3(theta, *args))
    else:

        with dask_client(workers, scheduler) as client:
            n_workers = len(client.scheduler_info().get("workers", {}))
            futures = [client.submit(direction_level3, theta, *args, pure=False,
                                     key=f"level3-{theta:g}-{time.time_ns()}")
                       for theta in todo]
            for fut in as_completed(futures):
                done(fut.result())
                fut.release()
    wall = time.monotonic() - start
    rows.sort(key=lambda r: r["theta_deg"])
    wind = {c.dp_number: c.wind_speed for c in table}
    all_runs = [r for row in rows for kind in ("intact", "failure") for r in row[kind]["runs"]]
    steps = sum(r["steps"] for r in all_runs)
    run_wall = sum(r["wall_s"] for r in all_runs)
    intact_min = min(r["intact"]["dp_number"] for r in rows)
    failure_min = min(r["failure"]["dp_number"] for r in rows)
    return {
        "standard": "DNV-ST-0111 Level 3 (time-domain simulation; see method and departures)",
        "layout": layout.name,
        "controller": controller if isinstance(controller, str) else type(controller).__name__,
        "heading_deg": 0.0,
        "direction_step_deg": float(check_step(step_deg)),
        "direction_convention": "theta: wind, waves and current come from theta deg relative "
                                "to the bow, clockwise (0 head-on, 90 from starboard)",
        "table": [{**c.__dict__, "tp_s": TP_PER_TZ * c.tz} for c in table],
        "wave_drift": drift,
        "wave_drift_slowly_varying": slow,
        "controller_input": (CONTROLLER_INPUT_OBSERVER if criteria.observer
                             else "the true state (no sensors, no wave filter)"),
        "waves": f"the suite's first-order wave loads: modified Pierson-Moskowitz spectrum "
                 f"at the table's Hs, Tp = {TP_PER_TZ:.4f} Tz (Tz = 0.7104 Tp for that "
                 "spectrum), cos^2s spreading s = 2, collinear with wind and current; "
                 + ("with the slowly varying wave drift (Newman's approximation within "
                    "each direction, its mean the mean drift; EnvironmentConfig."
                    "wave_drift_slowly_varying)" if slow else
                    "with the mean wave drift (EnvironmentConfig.wave_drift_enabled)" if drift
                    else "no wave drift"),
        "criteria": {"footprint_radius_m": criteria.radius_m,
                     "heading_limit_deg": criteria.heading_deg,
                     "duration_s": criteria.duration_s, "current_ramp_s": criteria.ramp_s,
                     "settle_s": criteria.settle_s,
                     "window_s": [criteria.settle_s, criteria.duration_s],
                     "seeds": list(criteria.seeds), "dt_s": DEFAULT_DT,
                     "observer": criteria.observer,
                     "held": "every state of the window within the radius of the held "
                             "position and within the heading limit (limits included)"
                             + (", in every realisation (seeds)" if criteria.realisations > 1
                                else "")},
        "search": "start at the Level 1 number (>= 1); held: up while held; not held: "
                  "bisection down to 0; assumes held is monotone in the DP number",
        "failure_choice": "per direction Level 1's worst single thruster (smallest DP "
                          "number, then smallest margin, then lowest index), failed to zero "
                          "thrust from t = 0; the other thrusters' failures are not run",
        "level1": "static balance of the loads these runs apply: wind and current"
                  + (" and the mean wave drift" if drift else ", no wave drift")
                  + " (dnv_capability.level1_direction)",
        "directions": rows,
        "summary": {"intact_min_dp_number": intact_min,
                    "intact_min_wind_speed_m_s": wind[intact_min],
                    "failure_min_dp_number": failure_min,
                    "failure_min_wind_speed_m_s": wind[failure_min]},
        "cost": {"runs": len(all_runs), "steps": steps, "wall_s": round(wall, 1),
                 "workers": n_workers, "run_wall_s": round(run_wall, 1),
                 "directions_reused": reused,
                 "ms_per_step": round(1e3 * run_wall / steps, 3) if steps else None},
    }


def _realisations(result):
    """Wave realisations per condition of a level3() result (1 for a JSON without seeds)."""
    return len(result["criteria"].get("seeds", [0]))


def _controller_text(result):
    """'rafc' or 'rafc on the observer' (a JSON without the key: on the true state)."""
    on = " on the observer" if result["criteria"].get("observer") else ""
    return f"{result['controller']}{on}"


def _run_text(run):
    """'4.25 m, 1.87 deg' of a run (its largest excursion and heading error), or '-'."""
    if not run:
        return "-"
    return f"{run['max_excursion_m']:.2f} m, {run['max_heading_error_deg']:.2f} deg"


def level3_markdown(result):
    """Markdown tables of a level3() result (written as DIR/level3.md beside the JSON).

    The smallest DP number intact and with the worst failure (with the directions where it
    occurs), then per direction: Level 1, the Level 3 number, the deciding runs (held at the
    number, not held one up) and the number of runs, intact and failed.
    """
    rows, summary, gen = result["directions"], result["summary"], result.get("generated", {})
    cost = result["cost"]
    n_real = _realisations(result)
    lines = [f"# DP capability Level 3 ({_controller_text(result)}, {result['layout']})", "",
             f"Generated {gen.get('date', '?')} on {gen.get('machine', '?')} "
             f"({gen.get('arch', '?')}, {gen.get('cpus', '?')} cpus, Python "
             f"{gen.get('python', '?')}) by `{gen.get('command', '?')}`: direction step "
             f"{result['direction_step_deg']:g} deg, {cost['runs']} runs of "
             + (f"{n_real} wave realisations each (held: all held; the figures: the largest "
                "over them)" if n_real > 1 else "one wave realisation")
             + f" ({cost['steps']} vessel-steps), {cost['wall_s']:.0f} s wall on "
             f"{cost['workers']} worker(s), {cost['ms_per_step']} ms per vessel-step inside "
             f"the runs.", "", f"Waves: {result.get('waves', '?')}.", "",
             f"| | smallest DP number over the {len(rows)} directions | wind speed of that "
             "DP number |", "|---|---|---|"]
    for key, label in (("intact", "intact"),
                       ("failure", "worst single thruster failure (per direction)")):
        n = summary[f"{key}_min_dp_number"]
        where = ", ".join(f"{r['theta_deg']:g}" for r in rows if r[key]["dp_number"] == n)
        lines.append(f"| {label} | **{n}** ({where} deg) | "
                     f"{summary[f'{key}_min_wind_speed_m_s']:g} m/s |")
    lines += ["", "| theta (deg) | Level 1 intact / failure | Level 3 intact | held run | "
              "next up, not held | failed thruster | Level 3 failure | held run | next up, "
              "not held | runs |", "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        i, f = r["intact"], r["failure"]
        lines.append(f"| {r['theta_deg']:g} | {r['level1']['intact']} / "
                     f"{r['level1']['failure']} | **{i['dp_number']}** | "
                     f"{_run_text(i.get('held_run'))} | {_run_text(i.get('not_held_run'))} | "
                     f"{f['name']} | **{f['dp_number']}** | {_run_text(f.get('held_run'))} | "
                     f"{_run_text(f.get('not_held_run'))} | {len(i['runs'])} + "
                     f"{len(f['runs'])} |")
    return "\n".join(lines) + "\n"


def plot_level3(result, path):
    """Polar Level 3 plot: DP number per direction, intact and worst-failure curves (PNG)."""
    rows = result["directions"]
    th = [r["theta_deg"] for r in rows]
    s = result["summary"]
    c = result["criteria"]
    plot_capability(
        [("intact", th, [r["intact"]["dp_number"] for r in rows], "-o", "tab:blue"),
         ("worst single thruster failure", th, [r["failure"]["dp_number"] for r in rows],
          "--s", "tab:red")], path,
        f"DP capability Level 3 (DNV-ST-0111 method, time domain, "
        f"{_controller_text(result)}): "
        f"{result['layout'].split(' (')[0]}\nsmallest DP number: intact "
        f"{s['intact_min_dp_number']}, worst single failure {s['failure_min_dp_number']}; "
        f"footprint {c['footprint_radius_m']:g} m, +-{c['heading_limit_deg']:g} deg\n"
        "environment from (deg, relative to the bow); first-order waves, "
        + _drift_text(result)
        + (f"; {_realisations(result)} wave realisations, all held"
           if _realisations(result) > 1 else ""),
        max(r["dp_number"] for r in result["table"]))


def _drift_text(result):
    """'no drift', 'with the mean drift' or 'with the slowly varying drift' (plot titles)."""
    if result.get("wave_drift_slowly_varying"):
        return "with the slowly varying drift"
    return "with the mean drift" if result.get("wave_drift") else "no drift"


def plot_levels(result, path):
    """Level 1 and Level 3 on one polar plot (Level 1 at Level 3's directions), PNG."""
    rows = result["directions"]
    th = [r["theta_deg"] for r in rows]
    loads = "wind, current, drift" if result.get("wave_drift") else "wind, current"
    plot_capability(
        [(f"Level 1 intact ({loads})", th, [r["level1"]["intact"] for r in rows], "-",
          "tab:cyan"),
         (f"Level 1 worst failure ({loads})", th,
          [r["level1"]["failure"] for r in rows], "--", "tab:orange"),
         ("Level 3 intact", th, [r["intact"]["dp_number"] for r in rows], "-o", "tab:blue"),
         ("Level 3 worst failure", th, [r["failure"]["dp_number"] for r in rows], "--s",
          "tab:red")], path,
        f"DP capability Level 1 (static) and Level 3 ({_controller_text(result)}, "
        "time domain): "
        f"{result['layout'].split(' (')[0]}\nenvironment from (deg, relative to the bow)",
        max(r["dp_number"] for r in result["table"]))
