"""Campaigns (dps_studies.campaign): validation, Dask cluster = serial, kill and resume, analysis.

A tiny campaign (short horizon) runs serially in this process as the reference; the same
file on a 2-worker Dask LocalCluster (scripts/campaign.sh) gives the same rows; a campaign
killed with SIGKILL once its first rows exist resumes without losing or repeating a run,
and a third run computes nothing. Bad campaign files are refused with one line. The
analysis is checked on hand-made rows; a row's reproducing run_case.sh command is run and
its recorded ROS run compared with the row.
"""
import json
import os
import signal
import subprocess
import sys
import time

import pytest
import srcpath
from srcpath import REPO

TINY = """\
name: tiny
cases: [{case: case1, duration_s: 20}]
controllers: [rafc, pid]
seeds: 3
seas:
  - {name: rough, hs: 2.5, tp: 8.0, wind_speed: 12.0, wind_direction_deg: 100,
     current_speed: 0.7, current_direction_deg: 200}
uncertainty: [0.15]
batch_size: 2
"""
#: columns that are not the computation's result (timing, the process that ran it)
NOT_RESULTS = ("wall_time_s", "worker")


def _env():
    return srcpath.environment()


def _campaign(*args, **kw):
    return subprocess.run([sys.executable, "-m", "dps_studies.campaign_cli", *map(str, args)],
                          env=_env(), capture_output=True, text=True, timeout=600, **kw)


def _results(rows):
    return {r["key"]: {k: v for k, v in r.items() if k not in NOT_RESULTS} for r in rows}


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """(campaign file, serial reference rows) of the tiny campaign."""
    from dps_studies.campaign_file import load_campaign
    from dps_studies.campaign import RowStore, run_campaign
    d = tmp_path_factory.mktemp("campaign")
    f = d / "tiny.yaml"
    f.write_text(TINY)
    total, computed = run_campaign(load_campaign(f), d / "serial", serial=True)
    assert (total, computed) == (6, 6)
    rows = RowStore(d / "serial").read()
    assert len(rows) == 6 and len({r["key"] for r in rows}) == 6
    return f, rows


# ------------------------------------------------------------------------------ validation
BAD = [
    ("cases: [case9]\ncontrollers: [rafc]\nseeds: 1\n", "cases[0].case: 'case9'"),
    ("cases: [case1]\ncontrollers: [rafc, nope]\nseeds: 1\n", "controllers[1]: 'nope'"),
    ("cases: [case1]\ncontrollers: [rafc]\nseeds: 0\n", "seeds: 0"),
    ("cases: [case1]\ncontrollers: [rafc]\nseeds: [1, 1]\n", "repeats a seed"),
    ("cases: [case1]\ncontrollers: [rafc]\nseeds: 1\nseas: [{hs: 1}, {hs: [2, -1]}]\n",
     "seas[1]: EnvironmentConfig.hs = -1: must be >= 0"),
    ("cases: [case1]\ncontrollers: [rafc]\nseeds: 1\nseas: [{wave_height: 2}]\n",
     "seas[0]: EnvironmentConfig.wave_height"),
    ("cases: [case1]\ncontrollers: [rafc]\nseeds: 1\nseas: [{tp: 8, wp: 0.7}]\n",
     "tp (peak period) or wp"),
    ("cases: [case1]\ncontrollers: [rafc]\nseeds: 1\nuncertainty: [0.1, 2]\n",
     "uncertainty[1]: 2"),
    ("cases: [case1]\ncontrollers: [rafc]\nseeds: 1\n"
     "faults: [[], [{time_s: 10, thruster: 1, mode: zero}]]\n",
     "faults[1]: 'time_s=10.0 thruster=1 mode=zero': case case1 with measurement 'true' and "
     "actuation 'generalized' models no thruster faults"),
    ("cases: [case1]\ncontrollers: [rafc]\nseeds: 1\nfaults: [[{time_s: 1, mode: zero}]]\n",
     "faults[0][0]: give exactly one of thruster"),
    ("cases: [case3]\ncontrollers: [rafc]\nseeds: 1\n"
     "faults: [[{time_s: 10, thruster: 6, mode: zero}]]\n",
     "faults[0]: case case3: fault 'time_s=10.0 thruster=6 mode=zero': thruster 6 does not "
     "exist (the layout has 6: 0..5)"),
    ("cases: [{case: case1, measurement: observer}]\ncontrollers: [rafc]\nseeds: 1\n"
     "faults: [[{time_s: 10, until_s: 20, sensor: lidar, mode: dropout}]]\n",
     "faults[0]: case case1: fault 'time_s=10.0 sensor=lidar mode=dropout until_s=20.0': "
     "unknown sensor 'lidar'; the sensors are gnss, gyro"),
    ("cases: [case1]\ncontrollers: [rafc]\nseeds: 1\n"
     "faults: [[{time_s: 10, until_s: 20, sensor: gnss, mode: dropout}]]\n",
     "case case1 with measurement 'true' and actuation 'generalized' models no sensor faults"),
    ("cases: [{case: case1, actuation: jets}]\ncontrollers: [rafc]\nseeds: 1\n",
     "cases[0].actuation: 'jets'"),
    ("cases: [{case: case1, duration: 5}]\ncontrollers: [rafc]\nseeds: 1\n",
     "cases[0]: unknown key 'duration'"),
    ("cases: [case1]\ncontrollers: [rafc]\nseeds: 1\nbatch_size: 0\n", "batch_size: 0"),
    ("cases: [case1]\ncontrolers: [rafc]\nseeds: 1\n", "unknown key 'controlers'"),
    ("cases: [{case: case3, duration_s: 600}]\ncontrollers: [rafc]\nseeds: 1\n"
     "faults: [[{time_s: 1800, thruster: 4, mode: zero}]]\n",
     "faults[0]: 'time_s=1800.0 thruster=4 mode=zero': time_s at or after the end of case "
     "case3 (600 s), it would never act"),
    ("cases: [case1\n", "not valid YAML (line 2)"),
    ("cases: [case1]\ncontrollers: [rafc]\nseeds: 1\n"
     "faults: [[{time_s: 10, controller: a, mode: crash}]]\n",
     "case case1 with measurement 'true' and actuation 'generalized' models no controller "
     "faults"),
    ("cases: [{case: case4, duration_s: 60}]\ncontrollers: [rafc]\nseeds: 1\n"
     "faults: [[{time_s: 10, controller: a, mode: crash}, "
     "{time_s: 20, controller: b, mode: nonfinite}]]\n", "double failure"),
]


@pytest.mark.parametrize("text,needle", BAD, ids=[b[1][:30] for b in BAD])
def test_bad_campaign_files_are_refused_with_one_line(tmp_path, text, needle):
    from dps_studies.campaign_file import CampaignError, load_campaign
    f = tmp_path / "bad.yaml"
    f.write_text(text)
    with pytest.raises(CampaignError) as info:
        load_campaign(f)
    msg = str(info.value)
    assert needle in msg and "\n" not in msg and msg.startswith("bad.yaml: "), msg


def test_command_line_refuses_a_bad_file_with_one_line_and_exit_2(tmp_path):
    f = tmp_path / "bad.yaml"
    f.write_text(BAD[4][0])
    res = _campaign(f, "--out", tmp_path / "out")
    assert res.returncode == 2, res.stderr
    assert res.stderr.strip().splitlines() == [f"campaign: bad.yaml: {BAD[4][1]} "
                                               "(allowed [0, 20])"]
    assert not (tmp_path / "out" / "rows").exists()


def test_a_scheduler_that_cannot_be_reached_is_one_line_and_exit_2(tiny, tmp_path,
                                                                    monkeypatch):
    """A bad or unreachable scheduler address ends in one line naming it.

    The CLI with a malformed address; dask_client with Client raising OSError, as
    distributed does after its connect timeout.
    """
    f, _ = tiny
    res = _campaign(f, "--out", tmp_path / "out", "--scheduler", "notaurl::x")
    assert res.returncode == 2, res.stderr
    (line,) = res.stderr.strip().splitlines()
    assert line.startswith("campaign: --scheduler 'notaurl::x': cannot connect"), line
    from dps_studies import runner

    def refuse(address, timeout):
        raise OSError(f"Timed out trying to connect to {address} after {timeout} s")
    monkeypatch.setattr(runner, "Client", refuse)
    with pytest.raises(runner.ClusterError, match=r"--scheduler 'tcp://127.0.0.1:1': cannot "
                                            r"connect \(Timed out"):
        with runner.dask_client(2, "tcp://127.0.0.1:1"):
            pass


def test_expansion_is_the_full_product_and_keys_follow_parameters_and_code(tmp_path):
    from dps_studies.campaign_file import load_campaign
    from dps_studies.campaign import expand, plan_tasks
    f = tmp_path / "c.yaml"
    f.write_text("cases: [{case: case1, duration_s: 50}, case2]\ncontrollers: [rafc, afc]\n"
                 "seeds: {start: 5, count: 3}\nseas: [{name: a}, {hs: [1, 2], tp: [6, 9]}]\n"
                 "uncertainty: [0, 0.2]\nbatch_size: 2\n")
    c = load_campaign(f)
    runs = expand(c, "v1")
    assert len(runs) == 2 * 2 * 3 * 5 * 2 and len({r.key for r in runs}) == len(runs)
    assert {r.params["seed"] for r in runs} == {5, 6, 7}
    assert {r.params["sea"] for r in runs} == {"a", "hs=1 tp=6", "hs=1 tp=9", "hs=2 tp=6",
                                               "hs=2 tp=9"}
    from dps_control.paths import case_duration
    case2 = [r for r in runs if r.params["case"] == "case2"]
    assert {r.params["duration_s"] for r in case2} == {float(case_duration("case2"))}
    assert {r.params["uncertainty"] for r in case2} == {0.0, 0.2}
    # same parameters, same key; another code version, other keys
    assert [r.key for r in expand(c, "v1")] == [r.key for r in runs]
    assert not {r.key for r in expand(c, "v2")} & {r.key for r in runs}
    tasks = plan_tasks(runs, 2)
    assert sorted(len(t) for t in tasks) == [1] * 40 + [2] * 40   # 3 seeds: 2 + 1 per group
    for t in tasks:
        assert len({r.group for r in t}) == 1


# ------------------------------------------------------------------------- running the rows
def test_two_worker_local_cluster_gives_the_serial_rows(tiny, tmp_path):
    f, reference = tiny
    # options before the file and --out=DIR in one word are the script's business too
    res = subprocess.run([str(REPO / "scripts" / "campaign.sh"), "--workers", "2", str(f),
                          f"--out={tmp_path / 'cluster'}", "--no-analysis"],
                         env=_env(), capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]
    assert "2 worker(s) tcp://127.0.0.1:" in res.stdout and \
        "tcp://" not in res.stdout.split("worker(s)")[1].splitlines()[0].replace(
            "tcp://127.0.0.1:", ""), "scheduler and workers on loopback only"
    assert "6/6 runs (100 %)" in res.stdout and "ETA" in res.stdout
    from dps_studies.campaign import RowStore
    rows = RowStore(tmp_path / "cluster").read()
    assert len({r["worker"] for r in rows}) >= 1
    assert _results(rows) == _results(reference)


def _row_files(d):
    """Finished row files (a writer's temporary file is hidden and has no .parquet suffix)."""
    rows = d / "rows"
    return sorted(p for p in rows.glob("*.parquet") if not p.name.startswith(".")) \
        if rows.is_dir() else []


def test_killed_campaign_resumes_without_losing_or_repeating_a_run(tiny, tmp_path):
    from dps_studies.campaign_file import load_campaign
    from dps_studies.campaign import RowStore, run_campaign
    f, reference = tiny
    out = tmp_path / "killed"
    proc = subprocess.Popen([sys.executable, "-m", "dps_studies.campaign_cli", str(f), "--out",
                             str(out), "--serial", "--no-analysis"], env=_env(),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    deadline = time.monotonic() + 300
    while not _row_files(out) and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.01)
    os.killpg(proc.pid, signal.SIGKILL)         # for real: no handler, no cleanup
    proc.communicate(timeout=60)
    assert proc.returncode == -signal.SIGKILL, "killed before it finished"
    before = {p.name: p.read_bytes() for p in _row_files(out)}
    kept = RowStore(out).read()
    assert 1 <= len(kept) < 6, f"{len(kept)} rows at the kill"
    res = _campaign(f, "--out", out, "--serial", "--no-analysis")
    assert res.returncode == 0, res.stderr[-2000:]
    assert f"{len(kept)} already done, {6 - len(kept)} to run" in res.stdout
    assert f"({6 - len(kept)} computed now)" in res.stdout
    for name, data in before.items():             # the rows finished before the kill stay
        assert (out / "rows" / name).read_bytes() == data, name
    rows = RowStore(out).read()
    assert len(rows) == 6 and _results(rows) == _results(reference)
    assert not list((out / "rows").glob(".tmp-*"))
    # a third run of the same file computes nothing
    assert run_campaign(load_campaign(f), out, serial=True) == (6, 0)
    assert RowStore(out).read() == rows


#: six one-run tasks of a few seconds each: SIGINT after the first row leaves most to run
SIX_TASKS = """\
name: six
cases: [{case: case1, duration_s: 300}]
controllers: [pid]
seeds: 6
batch_size: 1
"""


@pytest.mark.parametrize("workers", ["--serial", "--workers=2"])
def test_interrupted_campaign_ends_in_one_line_and_keeps_its_rows(tmp_path, workers):
    """SIGINT ends a campaign started with SIGINT ignored (a background job, as in CI).

    It exits 130 with one line naming the kept runs, every finished row file stays, and the
    same command resumes (fails without dps_common.cli.interrupt_on_signals: the campaign
    then ignores the signal and runs to the end).
    """
    from dps_studies.campaign import RowStore
    f = tmp_path / "six.yaml"
    f.write_text(SIX_TASKS)
    out = tmp_path / "interrupted"

    def ignore_sigint():
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    proc = subprocess.Popen([sys.executable, "-m", "dps_studies.campaign_cli", str(f), "--out",
                             str(out), workers, "--no-analysis"], env=_env(),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=ignore_sigint)
    deadline = time.monotonic() + 300
    while not _row_files(out) and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.01)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    kept = RowStore(out).read()
    if proc.returncode == 0:
        pytest.fail(f"the campaign ran on to the end through SIGINT ({len(kept)} rows)")
    assert proc.returncode == 130, err[-2000:]
    lines = err.strip().splitlines()
    assert lines[-1].startswith(f"campaign: interrupted; the {len(kept)} finished run(s) are "
                                f"kept"), err[-2000:]
    assert 1 <= len(kept) < 6
    res = _campaign(f, "--out", out, "--serial", "--no-analysis")
    assert res.returncode == 0 and f"{len(kept)} already done" in res.stdout, res.stderr


# ------------------------------------------------------------------------------- analysis
def _row(key, controller, seed, fluct, sea="s", yaw=None):
    m = {"response_time_s": {"mean": None}, "fluctuation_m": {"mean": fluct},
         "overshoot_m": {"mean": None}, "overshoot_waypoint_m": {"mean": None},
         "settled_offset_m": {"mean": None}, "steady_state_error_m": {"mean": None},
         "yaw_rms_deg": yaw, "disturbance_gain": None, "seed": seed}
    params = {"case": "case1", "controller": controller, "seed": seed, "duration_s": 700.0,
              "raw_steps": False, "measurement": "true", "actuation": "generalized",
              "sea": sea, "sea_changes": {"hs": 3.0} if sea == "s" else {}, "faults": "intact",
              "fault_list": [], "uncertainty": 0.1}
    return {"key": key, "controller": controller, "seed": seed, "case": "case1", "sea": sea,
            "duration_s": 700.0, "raw_steps": False, "measurement": "true",
            "actuation": "generalized", "faults": "intact", "uncertainty": 0.1,
            "metrics_json": json.dumps(m), "params_json": json.dumps(params),
            "code_version": "v"}


def test_analysis_pairs_same_conditions_and_lists_the_worst_with_commands(tmp_path):
    from dps_studies import campaign_report as rep
    rows = [_row("a0", "rafc", 0, 0.10), _row("a1", "rafc", 1, 0.30), _row("a2", "rafc", 2, 0.2),
            _row("b0", "pid", 0, 0.15), _row("b1", "pid", 1, 0.20), _row("b2", "pid", 2, 0.5),
            _row("c0", "pid", 0, 9.0, sea="other")]   # no rafc partner: not paired
    pairs = rep.paired(rows)
    # the rows' order (their keys hash the code version) changes no bit of the result
    assert json.dumps(rep.paired(rows[::-1])) == json.dumps(pairs)
    (row,) = pairs["metrics"]["fluctuation_m"]
    assert (row["a"], row["b"], row["n"]) == ("rafc", "pid", 3)
    diffs = [0.10 - 0.15, 0.30 - 0.20, 0.2 - 0.5]
    assert row["mean"] == pytest.approx(sum(diffs) / 3) and row["a_better"] == 2
    lo, hi = row["ci"]
    assert lo < row["mean"] < hi
    worst = rep.worst_cases(rows, tmp_path, n=2)
    fl = [w for w in worst if w["quantity"] == "fluctuation_m"]
    assert [(w["key"], w["value"]) for w in fl] == [("c0", 9.0), ("b2", 0.5)]
    cmd = fl[1]["command"]
    assert cmd[:9] == ["scripts/run_case.sh", "--case", "1", "--controller", "pid", "--seed",
                       "2", "--duration", "700"]
    assert cmd[9:11] == ["--uncertainty", "0.1"] and cmd[11] == "--params"
    import yaml
    assert yaml.safe_load(open(cmd[12])) == {"plant_node": {"ros__parameters": {
        "environment.hs": 3.0}}}
    assert "--params" not in fl[0]["command"], "the case's own seas need no parameter file"
    assert not [w for w in worst if w["quantity"] == "response_time_s"], "no values, no rows"


def test_reproducing_command_names_the_params_file_from_the_repository(tmp_path, monkeypatch):
    """Inside the repository the file is named relative to it (no path of this machine)."""
    from dps_studies import campaign_report as rep
    monkeypatch.setenv("DPS_REPO", str(tmp_path))
    cmd = rep.reproduce_command(_row("k1", "pid", 2, 0.5), tmp_path / "runs" / "c")
    assert cmd[cmd.index("--params") + 1] == "runs/c/repro/k1.yaml"
    monkeypatch.setenv("DPS_REPO", str(tmp_path / "elsewhere"))
    cmd = rep.reproduce_command(_row("k1", "pid", 2, 0.5), tmp_path / "runs" / "c")
    assert cmd[cmd.index("--params") + 1] == str((tmp_path / "runs/c/repro/k1.yaml").resolve())


def test_report_files_of_the_tiny_campaign(tiny, tmp_path):
    import shutil

    from dps_studies import campaign_report
    from dps_studies.campaign_file import load_campaign
    f, _ = tiny
    shutil.copytree(f.parent / "serial" / "rows", tmp_path / "rows")
    text = campaign_report.write_report(tmp_path, load_campaign(f))
    for name in ("results.parquet", "summary.md", "distributions.png", "paired.json",
                 "worst.json"):
        assert (tmp_path / name).stat().st_size > 0, name
    import pyarrow.parquet as pq
    assert pq.read_table(tmp_path / "results.parquet").num_rows == 6
    assert "# Campaign tiny: 6 runs" in text and "rafc - pid" in text


def _reproduce(row, tmp_path, name):
    """Run a row's reproducing command through ROS; return (its argv, metrics, bag arrays)."""
    from dps_eval.score import load_run
    from dps_studies import campaign_report
    from rosutil import fresh_domain, require_ros, ros_env
    require_ros()
    argv = campaign_report.reproduce_command(row, tmp_path)
    out = tmp_path / name
    res = subprocess.run([str(REPO / argv[0]), *argv[1:], "--out", str(out)],
                         env=ros_env(fresh_domain()), capture_output=True, text=True,
                         timeout=600)
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]
    return argv, json.loads((out / "metrics.json").read_text()), load_run(out / "bag")


def _same_run(row, recorded, run, extra=()):
    """Assert that the recorded ROS run has the row's metrics (listed keys) and final pose."""
    from dps_eval.metrics import METRIC_KEYS
    core = json.loads(row["metrics_json"])
    for key in (*METRIC_KEYS, "disturbance_gain", "yaw_rms_deg", "yaw_max_deg",
                "saturation_fraction", "sim_time_s", "per_step", "case", "controller", "seed",
                *extra):
        assert recorded[key] == core[key], key
    final = run["eta"][-1]
    assert [float(v) for v in final] == [row["eta_final_x_m"], row["eta_final_y_m"],
                                         row["eta_final_psi_rad"]], "the same trajectory"


def test_reproducing_command_records_the_same_run_as_the_row(tiny, tmp_path):
    """run_case.sh with the row's command (sea via --params, --uncertainty) = the core row."""
    _, rows = tiny
    row = next(r for r in rows if r["controller"] == "rafc" and r["seed"] == 1)
    argv, recorded, run = _reproduce(row, tmp_path, "ros")
    assert "--params" in argv and "--uncertainty" in argv
    _same_run(row, recorded, run)


REPRO_OBSERVER_SEA = """\
name: repro_observer_sea
cases: [{case: case1, duration_s: 40, measurement: observer}]
controllers: [rafc]
seeds: [1]
seas: [{name: beam, hs: 2.5, tp: 9.0, wave_direction_deg: 110}]
"""


def test_observer_rows_on_a_campaign_sea_tune_the_filter_and_reproduce(tmp_path):
    """An observer row on a campaign sea: the filter tuned to that sea, in core and in ROS.

    The core run's observer has w0 = the sea's wp and the wave-motion std of that sea
    (observed.observer_for_sea at the design heading); the case's own seas keep the
    defaults; the reproducing command's parameter file gives observer_node the same
    figures, so the recorded ROS run has the row's metrics (it would not with the defaults).
    """
    import math

    import yaml as pyyaml
    from dps_control.observer import ObserverConfig
    from dps_loop.observation import DESIGN_HEADING_DEG, observer_for_sea
    from dps_studies.campaign_file import load_campaign
    from dps_studies.campaign import RowStore, run_campaign, scenario_of
    f = tmp_path / "c.yaml"
    f.write_text(REPRO_OBSERVER_SEA)
    run_campaign(load_campaign(f), tmp_path / "rows", serial=True)
    (row,) = RowStore(tmp_path / "rows").read()
    params = json.loads(row["params_json"])
    sc = scenario_of(params)
    wp = 2.0 * math.pi / 9.0
    assert sc.environment.wp == pytest.approx(wp)
    assert sc.observer.wave_frequency == pytest.approx((wp,) * 3)
    assert sc.observer == observer_for_sea(sc.environment, math.radians(DESIGN_HEADING_DEG))
    assert sc.observer.wave_motion_std != ObserverConfig().wave_motion_std
    assert scenario_of({**params, "sea_changes": {}}).observer is None
    argv, recorded, run = _reproduce(row, tmp_path, "ros")
    params_file = pyyaml.safe_load((REPO / argv[argv.index("--params") + 1]).read_text())
    tuned = params_file["observer_node"]["ros__parameters"]
    assert tuned["observer.wave_frequency"] == list(sc.observer.wave_frequency)
    assert tuned["observer.wave_motion_std"] == list(sc.observer.wave_motion_std)
    assert "--observer" in argv
    _same_run(row, recorded, run, extra=["thrust_variation", "estimation"])


REPRO_THRUSTERS = """\
name: repro_thrusters
cases: [{case: case1, duration_s: 40, actuation: thrusters}]
controllers: [pid]
seeds: [1]
faults: [[{time_s: 15, thruster: 4, mode: zero}]]
"""
REPRO_CASE3_OBSERVER = """\
name: repro_case3_observer
cases: [{case: case3, duration_s: 30, measurement: observer}]
controllers: [rafc]
seeds: [0]
faults: [[{time_s: 10, thruster: 4, mode: zero}, {time_s: 12, until_s: 20, sensor: gnss,
          mode: dropout}]]
"""
REPRO_OBSERVER = """\
name: repro_observer
cases: [{case: case1, duration_s: 40, measurement: observer}]
controllers: [rafc]
seeds: [2]
faults: [[{time_s: 10, until_s: 25, sensor: gnss, mode: dropout}]]
"""


@pytest.mark.parametrize("text,case", [(REPRO_THRUSTERS, "case1"),
                                       (REPRO_CASE3_OBSERVER, "case3"),
                                       (REPRO_OBSERVER, "case1")],
                         ids=["case1-thrusters-fault", "case3-observer-fault-dropout",
                              "case1-observer-dropout"])
def test_rows_with_thrusters_faults_or_observer_are_reproduced_by_their_command(
        text, case, tmp_path):
    """A fault, thruster or observer row's command (--thrusters, --faults, --observer) = the row.

    The recorded ROS run has the row's metrics, including the failure and thruster entries
    (the failed thruster gives no thrust after its fault) and the estimation errors through
    the dropout; case 3 runs with both a thruster failure and a GNSS dropout.
    """
    from dps_studies.campaign_file import load_campaign
    from dps_studies.campaign import RowStore, run_campaign
    f = tmp_path / "c.yaml"
    f.write_text(text)
    run_campaign(load_campaign(f), tmp_path / "rows", serial=True)
    row = next(r for r in RowStore(tmp_path / "rows").read() if r["case"] == case)
    argv, recorded, run = _reproduce(row, tmp_path, "ros")
    assert "--faults" in argv
    extra = ["thrust_variation"]
    if row["actuation"] == "thrusters":
        assert ("--thrusters" in argv) == (case != "case3")
        assert recorded["failure"]["thruster"] == 4
        assert recorded["failure"]["max_thrust_after_failure_N"] == 0.0
        extra += ["failure", "thrusters"]
    if row["measurement"] == "observer":
        assert "--observer" in argv
        assert recorded["estimation"]["dropouts"], "the gnss dropout is scored"
        extra.append("estimation")
    _same_run(row, recorded, run, extra=extra)


def test_thruster_campaign_runs_faults_and_reports_station_keeping(tmp_path):
    """case3 keeps its thrusters; a thruster fault set runs; the report covers station keeping.

    The failed thruster shows in the rows (a failure deviation only where it failed, more
    power for the remaining thrusters is not asserted: a 30 s horizon), and the summary has
    the case-3 quantities beside the main ones.
    """
    from dps_studies.campaign import RowStore
    f = tmp_path / "c3.yaml"
    f.write_text("name: c3\ncases: [{case: case3, duration_s: 30}]\ncontrollers: [rafc, pid]\n"
                 "seeds: 1\nfaults: [[], {name: main1, faults: [{time_s: 10, thruster: 4, "
                 "mode: zero}]}]\n")
    res = _campaign(f, "--out", tmp_path / "out", "--serial")
    assert res.returncode == 0, res.stderr[-2000:]
    rows = RowStore(tmp_path / "out").read()
    assert len(rows) == 4 and {r["actuation"] for r in rows} == {"thrusters"}
    for r in rows:
        m = json.loads(r["metrics_json"])
        assert r["power_proxy"] == m["thrusters"]["power_proxy"] > 0
        if r["faults"] == "main1":
            assert m["failure"]["thruster"] == 4 and m["failure"]["time_s"] == 10.0
            assert r["max_deviation_m"] == m["failure"]["max_deviation_m"] >= 0
            assert m["failure"]["max_thrust_after_failure_N"] == 0.0
        else:
            assert m["failure"]["thruster"] is None and r["max_deviation_m"] is None
    summary = (tmp_path / "out" / "summary.md").read_text()
    assert "max deviation after the failure (m) | pid | 1 |" in summary, summary
    assert "power proxy" in summary and "--faults 'time_s=10.0 thruster=4 mode=zero'" in summary
    import pyarrow.parquet as pq  # the row files read as one dataset (null columns cast)
    assert pq.read_table(tmp_path / "out" / "rows").num_rows == 4


def test_a_controller_crash_in_case4_is_a_changeover_and_no_change(tmp_path):
    """Case 4's redundant pair in a campaign: the crash of one member changes nothing.

    The in-memory core models the pair (dps_loop.redundancy): the crash row's trajectory is
    the intact row's, bit for bit, and its changeover columns say when and why.
    """
    from dps_studies.campaign import RowStore
    f = tmp_path / "c4.yaml"
    f.write_text("name: c4\ncases: [{case: case4, duration_s: 30}]\ncontrollers: [rafc]\n"
                 "seeds: 1\nfaults: [[], {name: crash_a, faults: [{time_s: 15, controller: a, "
                 "mode: crash}]}]\n")
    res = _campaign(f, "--out", tmp_path / "out", "--serial")
    assert res.returncode == 0, res.stderr[-2000:]
    rows = {r["faults"]: r for r in RowStore(tmp_path / "out").read()}
    crash, intact = rows["crash_a"], rows["intact"]
    for key in ("eta_final_x_m", "eta_final_y_m", "eta_final_psi_rad", "fluctuation_m.max"):
        assert crash[key] == intact[key], key
    assert crash["changeover_time_s"] == 15.0 and crash["changeover_reason"] == "heartbeat"
    assert intact["changeover_time_s"] is None
    m = json.loads(crash["metrics_json"])["changeover"]
    assert (m["from"], m["to"]) == ("a", "b")



def test_code_version_is_the_suites_code_only(tmp_path, monkeypatch):
    """A plugin's dps_* package on sys.path does not change the rows' code version.

    SUITE_PACKAGES names every package of ros2_ws/src but the generated dps_msgs, and a
    change of one of its sources changes the version.
    """
    from dps_common import provenance
    names = {p.name for p in (REPO / "ros2_ws" / "src").iterdir() if (p / "setup.py").exists()}
    assert set(provenance.SUITE_PACKAGES) == names - {"dps_msgs"}
    before = provenance.code_version()
    fake = tmp_path / "dps_fake_law"
    fake.mkdir()
    (fake / "__init__.py").write_text("X = 1\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    assert "dps_fake_law" not in provenance.suite_packages()
    assert provenance.code_version() == before
    # a package the suite names does count
    named = provenance.SUITE_PACKAGES + ("dps_fake_law",)
    monkeypatch.setattr(provenance, "SUITE_PACKAGES", named)
    assert provenance.code_version() != before


def test_every_committed_campaign_file_loads_with_its_stated_size():
    """campaigns/*.yaml parse; the throughput probe is the example's runs with 60 seeds."""
    from dps_studies.campaign import expand
    from dps_studies.campaign_file import load_campaign
    files = {f.stem: load_campaign(f) for f in sorted((REPO / "campaigns").glob("*.yaml"))}
    assert set(files) == {"example", "throughput"}
    sizes = {name: len(expand(c, "v")) for name, c in files.items()}
    assert sizes == {"example": 12, "throughput": 240}
    ex, thr = files["example"], files["throughput"]
    assert (thr.cases, thr.controllers, thr.seas) == (ex.cases, ex.controllers, ex.seas)
    assert list(thr.seeds) == list(range(60))


def test_suite_packages_are_regular_packages_only(tmp_path, monkeypatch):
    """A bare directory named like a package (a namespace portion) is not a suite package."""
    from dps_common import provenance
    (tmp_path / "dps_bare").mkdir()
    (tmp_path / "dps_regular").mkdir()
    (tmp_path / "dps_regular" / "__init__.py").write_text("")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(provenance, "SUITE_PACKAGES", ("dps_bare", "dps_common", "dps_missing",
                                                       "dps_regular"))
    assert provenance.suite_packages() == ["dps_common", "dps_regular"]
