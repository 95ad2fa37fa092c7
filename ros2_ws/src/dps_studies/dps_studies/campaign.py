"""Monte Carlo campaigns of the in-memory core as Dask tasks, one Parquet row per run.

``expand(campaign, version)`` lists a campaign's runs (a row's ``key`` hashes its parameters
and the code version), ``plan_tasks`` batches runs that differ only in the seed (one
run_core batch per task), ``run_task`` runs one task and scores it, ``RowStore`` keeps the
finished rows (DIR/rows/<task>.parquet, written atomically, so a killed campaign resumes)
and ``run_campaign`` runs what is not done yet, serially or on Dask (dps_studies.runner),
recording DIR/throughput.json. The file format and the analysis: docs/campaigns.md.
"""
from __future__ import annotations

import hashlib
import itertools
import json
import math
import os
import socket
import time
from dataclasses import dataclass, field
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq
from distributed import as_completed
from dps_common import schema
from dps_common.faults import format_fault, parse_fault
from dps_common.marine import DEFAULT_DT
from dps_common.provenance import code_version, git_version
from dps_eval.metrics import DOFS, METRIC_KEYS, compared_values
from dps_eval.score import score_core_run
from dps_loop.core import run_core
from dps_loop.observation import DESIGN_HEADING_DEG, observer_for_sea
from dps_loop.scenario import scenario
from dps_sim.environment import EnvironmentConfig

from dps_studies.campaign_file import CampaignError
from dps_studies.compare import CASE3_KEYS
from dps_studies.runner import Progress, TaskError, dask_client

NAME = "campaign"
#: sea-state columns of a row (EnvironmentConfig fields; tp_s from wp)
SEA_COLUMNS = ("hs", "wave_direction_deg", "wind_speed", "wind_direction_deg",
               "current_speed", "current_direction_deg")


def _task_failed(task, exc):
    p = task[0].params
    return TaskError(f"task {task_id(task)} ({p['controller']}, {p['case']}, sea {p['sea']}, "
                     f"seeds {[r.params['seed'] for r in task]}) failed: "
                     f"{type(exc).__name__}: {' '.join(str(exc).split())}")


@dataclass(frozen=True)
class Run:
    """One run of a campaign: its parameters (plain values) and its key."""

    params: dict = field(hash=False, compare=False)
    key: str = ""

    @property
    def group(self):
        """Parameters without the seed (runs of one group can share a batch)."""
        return json.dumps({k: v for k, v in self.params.items() if k != "seed"},
                          sort_keys=True)


def run_key(params, version):
    """Key (16 hex) of a run: hash of its parameters and the code version."""
    text = json.dumps(params, sort_keys=True) + "\n" + version
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def expand(campaign, version):
    """Every run of a campaign, in a fixed order (cases, seas, faults, u, controllers, seeds)."""
    runs = []
    for case, sea, fset, u, ctrl in itertools.product(
            campaign.cases, campaign.seas, campaign.faults, campaign.uncertainty,
            campaign.controllers):
        unc = scenario(case.case).uncertainty if u is None else u
        for seed in campaign.seeds:
            params = {"case": case.case, "duration_s": case.duration_s,
                      "raw_steps": case.raw_steps, "measurement": case.measurement,
                      "actuation": case.actuation, "sea": sea.name,
                      "sea_changes": dict(sea.changes), "faults": fset.name,
                      "fault_list": [format_fault(f) for f in fset.faults],
                      "uncertainty": float(unc), "controller": ctrl, "seed": int(seed)}
            runs.append(Run(params, run_key(params, version)))
    keys = [r.key for r in runs]
    if len(set(keys)) != len(keys):
        raise CampaignError(f"{campaign.source}: two runs have the same parameters")
    return runs


def plan_tasks(runs, batch_size):
    """Tasks (lists of runs): runs of one group (all but the seed) in chunks of batch_size."""
    groups = {}
    for r in runs:
        groups.setdefault(r.group, []).append(r)
    tasks = []
    for members in groups.values():
        for i in range(0, len(members), batch_size):
            tasks.append(members[i:i + batch_size])
    return tasks


def task_id(task):
    """Name (16 hex) of a task: hash of its run keys."""
    return hashlib.sha256(" ".join(r.key for r in task).encode()).hexdigest()[:16]


def scenario_of(params):
    """Return the dps_loop.scenario.Scenario of a run's parameters."""
    observer = observer_of(params) if params["measurement"] == "observer" else None
    return scenario(params["case"], duration_s=params["duration_s"],
                    raw_steps=params["raw_steps"], measurement=params["measurement"],
                    actuation=params["actuation"], uncertainty=params["uncertainty"],
                    environment=sea_of(params), observer=observer,
                    faults=tuple(parse_fault(f) for f in params["fault_list"]))


def sea_of(params):
    """Return the EnvironmentConfig of a run's parameters (the case's seas, its changes)."""
    return schema.updated(EnvironmentConfig(), params["sea_changes"])


def observer_of(params):
    """Return the ObserverConfig of an observer run: tuned to a campaign sea, else None.

    A sea state that changes the case's seas gets the wave filter tuned to it at the
    design heading (dps_loop.observation.observer_for_sea at DESIGN_HEADING_DEG), as the
    defaults are to the case's own; None keeps those defaults (as observer_node has them).
    """
    if not params["sea_changes"]:
        return None
    return observer_for_sea(sea_of(params), math.radians(DESIGN_HEADING_DEG))


def _flatten(metrics):
    """Flat metric columns of a score_arrays dict (None where undefined)."""
    out = {}
    for key in METRIC_KEYS:
        for stat in ("mean", "max", "n"):
            out[f"{key}.{stat}"] = (metrics.get(key) or {}).get(stat)
    for key, value in compared_values(metrics).items():
        if key.startswith("disturbance_gain_"):
            out[key] = value
    out["yaw_rms_deg"] = metrics.get("yaw_rms_deg")
    out["yaw_max_deg"] = metrics.get("yaw_max_deg")
    for dof, frac in zip(DOFS, metrics.get("saturation_fraction") or (None,) * 3):
        out[f"saturation_fraction_{dof}"] = frac
    out["sim_time_s"] = metrics.get("sim_time_s")
    # thruster runs: the case-3 station-keeping and thruster quantities (None in other rows:
    # the same columns in every row file)
    for key, (get, _) in CASE3_KEYS.items():
        out[key] = get(metrics) if "thrusters" in metrics else None
    # the redundant pair (case 4): the first changeover (None where there is none)
    change = metrics.get("changeover") or {}
    for key in ("time_s", "reason", "max_deviation_m", "max_deviation_before_m"):
        out[f"changeover_{key}"] = change.get(key)
    return out


def run_task(params_list, keys, version):
    """Run one task (runs that differ only in the seed) as one run_core batch; its rows.

    Runs on a Dask worker: refuses (RuntimeError) when the worker's code version differs
    from the client's, so every row's key names the code that computed it.
    """
    mine = code_version()
    if mine != version:
        raise RuntimeError(f"worker {socket.gethostname()}:{os.getpid()} runs code version "
                           f"{mine}, the campaign {version}: update the worker's checkout")
    p0 = params_list[0]
    sc = scenario_of(p0)
    seeds = [p["seed"] for p in params_list]
    start = time.perf_counter()
    run = run_core(sc, p0["controller"], seeds)
    wall = time.perf_counter() - start
    rows = []
    case_no = int(p0["case"][4:])
    reference = "raw_steps" if p0["raw_steps"] else "model"
    for b, (params, key) in enumerate(zip(params_list, keys)):
        m = score_core_run(run, b, sc, case=case_no, controller=p0["controller"],
                           seed=params["seed"], reference=reference,
                           wall_time_s=wall / len(seeds))
        env = sc.environment
        row = {"key": key, "case": params["case"], "controller": params["controller"],
               "seed": params["seed"], "sea": params["sea"],
               **{c: float(getattr(env, c)) for c in SEA_COLUMNS},
               "tp_s": 2.0 * math.pi / env.wp, "uncertainty": params["uncertainty"],
               "faults": params["faults"], "duration_s": params["duration_s"],
               "raw_steps": params["raw_steps"], "measurement": params["measurement"],
               "actuation": params["actuation"],
               "params_json": json.dumps(params, sort_keys=True)}
        row.update(_flatten(m))
        # the final state: a fingerprint of the whole trajectory (bit-level comparisons)
        for name, v in zip(("x_m", "y_m", "psi_rad"), run["eta"][b, -1]):
            row[f"eta_final_{name}"] = float(v)
        m.pop("wall_time_s")    # a column of its own: the rest is what the code computes
        row["metrics_json"] = json.dumps(m, allow_nan=False)
        row.update({"code_version": version, "batch": len(seeds), "n_steps": sc.n_steps,
                    "wall_time_s": wall / len(seeds),
                    "worker": f"{socket.gethostname()}:{os.getpid()}"})
        rows.append(row)
    return rows


# ---------------------------------------------------------------------------- the rows
class RowStore:
    """The Parquet dataset DIR/rows/: one file per finished task, written atomically."""

    def __init__(self, out):
        self.dir = Path(out) / "rows"
        self.dir.mkdir(parents=True, exist_ok=True)
        for tmp in self.dir.glob(".tmp-*"):     # a killed writer's leftovers, never rows
            tmp.unlink()

    def files(self):
        """Return the finished row files, sorted."""
        return sorted(p for p in self.dir.glob("*.parquet") if not p.name.startswith("."))

    def done_keys(self):
        """Keys of every row already written."""
        keys = set()
        for f in self.files():
            keys.update(pq.read_table(f, columns=["key"]).column("key").to_pylist())
        return keys

    def write(self, name, rows, extra):
        """Write the rows of one task (each updated with ``extra``) to <name>.parquet."""
        table = pa.Table.from_pylist([{**r, **extra} for r in rows])
        # a column that is None in every row of this task (a metric undefined here) is a
        # float column like in the other files, so the directory reads as one dataset
        table = table.cast(pa.schema([pa.field(f.name, pa.float64())
                                      if pa.types.is_null(f.type) else f
                                      for f in table.schema]))
        tmp = self.dir / f".tmp-{name}-{os.getpid()}"      # never matches *.parquet
        pq.write_table(table, tmp)
        with open(tmp, "rb") as handle:
            os.fsync(handle.fileno())
        os.replace(tmp, self.dir / f"{name}.parquet")

    def read(self):
        """Every row (list of dicts), sorted by key."""
        rows = []
        for f in self.files():
            rows.extend(pq.read_table(f).to_pylist())
        return sorted(rows, key=lambda r: r["key"])


def _serial(tasks, version, on_done):
    for task in tasks:
        try:
            rows = run_task([r.params for r in task], [r.key for r in task], version)
        except Exception as exc:          # noqa: BLE001 - reported in one line, exit 1
            raise _task_failed(task, exc) from None
        on_done(task, rows)
    return 1


def _dask(tasks, version, on_done, workers, scheduler):
    with dask_client(workers, scheduler) as client:
        addresses = sorted(client.scheduler_info().get("workers", {}))
        print(f"{NAME}: Dask scheduler {client.scheduler.address}, {len(addresses)} "
              f"worker(s) {' '.join(addresses)}", flush=True)
        futures, tasks_of = [], {}
        for task in tasks:
            fut = client.submit(run_task, [r.params for r in task], [r.key for r in task],
                                version, key=f"campaign-{task_id(task)}", pure=False)
            futures.append(fut)
            tasks_of[fut.key] = task
        for fut in as_completed(futures):
            try:
                rows = fut.result()
            except Exception as exc:      # noqa: BLE001 - reported in one line, exit 1
                raise _task_failed(tasks_of[fut.key], exc) from None
            on_done(tasks_of[fut.key], rows)
            fut.release()
        return len(addresses)


def run_campaign(campaign, out, workers=2, scheduler=None, serial=False, command=None):
    """Run every run of a campaign not yet in DIR/rows; return (total, computed) runs.

    When it computed runs, DIR/throughput.json records the measured throughput (runs per
    minute, per worker, vessel-steps per second), the date, host and ``command``.
    """
    version = code_version()
    commit, dirty = git_version()
    runs = expand(campaign, version)
    store = RowStore(out)
    done = store.done_keys() & {r.key for r in runs}
    todo = [r for r in runs if r.key not in done]
    tasks = plan_tasks(todo, campaign.batch_size)
    print(f"{NAME}: {campaign.name}: {len(runs)} runs ({len(campaign.controllers)} "
          f"controllers x {len(campaign.seeds)} seeds x {len(campaign.seas)} seas x "
          f"{len(campaign.uncertainty)} uncertainties x {len(campaign.faults)} fault sets x "
          f"{len(campaign.cases)} cases), {len(done)} already done, {len(todo)} to run in "
          f"{len(tasks)} tasks; code version {version}", flush=True)
    progress = Progress(len(runs), len(done), NAME)
    extra = {"campaign": campaign.name, "git_commit": commit, "git_dirty": dirty}

    def on_done(task, rows):
        store.write(task_id(task), rows, extra)
        progress.add(len(rows))

    if tasks:
        load_before = os.getloadavg()[0]
        t0 = time.monotonic()
        if serial:
            n_workers = _serial(tasks, version, on_done)
        else:
            n_workers = _dask(tasks, version, on_done, workers, scheduler)
        wall = time.monotonic() - t0
        steps = sum(int(round(r.params["duration_s"] / DEFAULT_DT)) for r in todo)
        rate = {"date_utc": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
                "host": socket.gethostname(), "cpus": os.cpu_count(),
                "command": command or f"campaign {campaign.source}",
                "executor": "serial" if serial else (scheduler or "LocalCluster"),
                "workers": n_workers, "runs": len(todo), "tasks": len(tasks),
                "batch_size": campaign.batch_size, "vessel_steps": steps,
                "wall_s": round(wall, 3), "runs_per_min": 60.0 * len(todo) / wall,
                "runs_per_min_per_worker": 60.0 * len(todo) / wall / n_workers,
                "vessel_steps_per_s": steps / wall,
                "vessel_steps_per_s_per_worker": steps / wall / n_workers,
                "load_average_1min_before": round(load_before, 2),
                "code_version": version, "git_commit": commit, "git_dirty": dirty}
        (Path(out) / "throughput.json").write_text(json.dumps(rate, indent=2) + "\n")
        print(f"{NAME}: {len(todo)} runs in {wall:.1f} s wall on {n_workers} worker(s): "
              f"{rate['runs_per_min']:.1f} runs/min ({rate['runs_per_min_per_worker']:.1f} "
              f"per worker), {rate['vessel_steps_per_s']:.0f} vessel-steps/s "
              f"({rate['vessel_steps_per_s_per_worker']:.0f} per worker)", flush=True)
    return len(runs), len(todo)


