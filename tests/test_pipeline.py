"""The main job end to end: scripts/run_case.sh, its bag, its score and its replay.

scripts/run_case.sh starts recorder, controller, waypoint and plant as separate processes;
the bag is complete and agrees with what the nodes published; its score equals the
in-memory core run; replaying it into a fresh rafc_node reproduces the recorded commands;
Ctrl-C and a failing node are handled; the scorer refuses bad bags.
"""
import ast
import json
import os
import re
import shutil
import signal
import subprocess

import numpy as np
import pytest
from rosutil import REPO, RosClient, executable, finish, fresh_domain, require_ros, ros_env, start

RUN_CASE = str(REPO / "scripts" / "run_case.sh")
SEED = 3
DURATION = 700.0  # covers the first waypoint step (300 s .. 600 s) and part of the second


@pytest.fixture(scope="module", autouse=True)
def _ros():
    require_ros()


def _run_case(out, *args, timeout=600):
    env = ros_env(fresh_domain())
    return subprocess.run([RUN_CASE, "--out", str(out), *args], env=env, capture_output=True,
                          text=True, timeout=timeout)


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("run") / "case1"
    res = _run_case(out, "--case", "1", "--controller", "rafc", "--seed", str(SEED),
                    "--duration", str(DURATION))
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]
    return out, res


def _published(out):
    """{topic: count} from the 'published:' lines the nodes log on exit."""
    counts = {}
    for log in (out / "logs").glob("*.log"):
        for m in re.finditer(r"published: (\{.*\})", log.read_text()):
            counts.update(ast.literal_eval(m.group(1)))
    return counts


def test_run_case_outputs_and_progress(short_run):
    out, res = short_run
    for name in ("metrics.json", "metrics.md", "pose.png", "error.png", "xy.png", "tau.png",
                 "adaptive.png", "steps.png", "bag/metadata.yaml"):
        assert (out / name).is_file() and (out / name).stat().st_size > 0, name
    assert "%" in res.stdout and "ETA" in res.stdout, "progress with percent and ETA"
    assert "| paper |" in res.stdout, "metrics printed beside the paper's column"
    m = json.loads((out / "metrics.json").read_text())
    for key in ("case", "controller", "seed", "response_time_s", "fluctuation_m", "overshoot_m",
                "steady_state_error_m", "yaw_rms_deg", "yaw_max_deg", "saturation_fraction",
                "sim_time_s", "wall_time_s"):
        assert key in m, key
    assert (m["case"], m["controller"], m["seed"]) == (1, "rafc", SEED)
    for key in ("response_time_s", "fluctuation_m", "overshoot_m", "steady_state_error_m"):
        assert set(m[key]) >= {"mean", "max"} and m[key]["n"] >= 2, key
    assert len(m["saturation_fraction"]) == 3
    assert m["sim_time_s"] == pytest.approx(DURATION)


def test_bag_reads_back_with_rosbags_and_mcap_and_counts_match_publishers(short_run):
    from dps_bag import message_counts, read_raw, read_topic_arrays, verify
    out, _ = short_run
    bag = out / "bag"
    by_rosbags = {t: len(v) for t, v in read_raw(bag).items()}
    report = verify(bag)   # mcap library, file order: counts, log-time order, no overlap
    assert report["problems"] == [], report["problems"]
    by_meta = message_counts(bag)
    assert by_rosbags == report["counts"] == by_meta
    published = _published(out)
    n = int(round(DURATION / 0.1))
    steps = read_topic_arrays(bag, "state")["step"]
    assert sorted(set(steps.tolist())) == list(range(n + 1)), "every step recorded"
    assert published["/state"] >= n + 1 and published["/reference"] >= n + 1
    for topic, count in published.items():
        assert by_rosbags.get(topic) == count, (topic, count, by_rosbags.get(topic))
    meta = (bag / "metadata.yaml").read_text()
    for field in ("storage_identifier: mcap", "offered_qos_profiles", "type_description_hash",
                  "relative_file_paths", "custom_data", "controller: rafc", "seed: '3'"):
        assert field in meta, field


def test_recorded_run_scores_like_the_core_run(short_run):
    from dps_eval.score import score_arrays
    from dps_loop.core import run_core
    from dps_loop.scenario import scenario
    out, _ = short_run
    recorded = json.loads((out / "metrics.json").read_text())
    sc = scenario(1)
    n = int(round(DURATION / 0.1))
    core = run_core(sc, "rafc", [SEED], n_steps=n)
    sat = np.zeros((n + 1, 3), dtype=bool)
    sat[:n] = core["saturated"][0]
    dist = np.full((n + 1, 3), np.nan)
    dist[:n] = core["disturbance"][0]
    ours = score_arrays(core["t"], core["eta"][0], sc.path, saturated=sat, disturbance=dist,
                        case=1, controller="rafc", seed=SEED)
    for key in ("response_time_s", "fluctuation_m", "overshoot_m", "overshoot_waypoint_m",
                "settled_offset_m", "steady_state_error_m", "disturbance_gain",
                "yaw_rms_deg", "yaw_max_deg", "sim_time_s", "per_step"):
        assert recorded[key] == json.loads(json.dumps(ours[key])), key
    assert recorded["disturbance_gain"]["n_samples"] == 1800   # [420 s, 600 s) at 10 Hz
    # the recorded final answer may be the one for state n, which the core does not compute
    assert recorded["saturation_fraction"] is not None


def test_replayed_states_drive_rafc_node_to_the_recorded_commands(short_run):
    from dps_bag import read_topic_arrays
    out, _ = short_run
    bag = out / "bag"
    recorded = read_topic_arrays(bag, "tau")
    want = {int(s): tuple(t) for s, t in zip(recorded["step"], recorded["tau"])}
    domain = fresh_domain()
    with RosClient(domain) as ros:
        from dps_common import topics
        from dps_msgs.msg import ControlForce
        got = {}
        ros.node.create_subscription(ControlForce, topics.TAU,
                                     lambda m: got.setdefault(m.step, tuple(m.tau)),
                                     topics.publisher_qos())   # transient local: all of it
        ctrl = start([executable("dps_control", "rafc_node")], domain)
        ros.spin_until(lambda: ros.node.count_publishers(topics.TAU) >= 1, 20)
        replay = start([str(REPO / "scripts" / "replay.sh"), str(bag), "--rate", "50",
                        "--topics", "state", "reference", "--wait-subscribers", "1"], domain)
        # as long as answers keep coming: a loaded machine is slow, not wrong
        ros.spin_while_progress(lambda: len(got) >= len(want), lambda: len(got), 60)
        finish(replay, grace=0)
        rc, _, err = finish(ctrl, grace=0)
    assert len(got) == len(want), (len(got), len(want), err[-500:])
    assert got == want, "recomputed tau differs from the recorded tau"


def test_ctrl_c_leaves_a_complete_scoreable_bag(tmp_path):
    from dps_bag import message_counts, verify
    out = tmp_path / "interrupted"
    env = ros_env(fresh_domain())
    proc = subprocess.Popen([RUN_CASE, "--out", str(out), "--duration", "8700"], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    first = []
    for line in proc.stdout:               # the run is under way: its first progress line
        first.append(line)
        if "%" in line and "ETA" in line:
            break
    os.killpg(proc.pid, signal.SIGINT)  # what Ctrl-C in a terminal does
    stdout, stderr = proc.communicate(timeout=300)
    stdout = "".join(first) + stdout
    assert proc.returncode == 130, stdout[-1000:] + stderr[-1000:]
    counts = message_counts(out / "bag")
    report = verify(out / "bag")
    assert report["problems"] == [] and report["counts"] == counts
    assert counts["/state"] > 100
    m = json.loads((out / "metrics.json").read_text())
    assert m["partial"] is True and m["sim_time_s"] > 10
    leftover = subprocess.run(["pgrep", "-f", str(out)], capture_output=True, text=True)
    assert leftover.stdout.strip() == "", "every node started by run_case is gone"


def _once_per_stamp(bag, topic):
    """Return a topic's rows but the receive time, the first of each stamp (resends repeat)."""
    from dps_bag import read_topic_arrays
    rows = read_topic_arrays(bag, topic.lstrip("/"))
    stamp = rows.get("stamp_ns", rows.get("clock_ns"))
    _, first = np.unique(stamp, return_index=True)
    return {k: v[np.sort(first)] for k, v in rows.items() if k != "log_time"}


def _assert_same_run(out, multi, topics):
    """Both runs' `topics` equal field for field (once per stamp), and their metrics.json."""
    for topic in topics - {"/path"}:   # /path: one latched nav_msgs/Path
        ours, theirs = _once_per_stamp(out / "bag", topic), _once_per_stamp(multi / "bag", topic)
        assert ours.keys() == theirs.keys(), topic
        assert len(ours["t"]) >= int(round(DURATION / 0.1)), topic
        for key in ours:
            assert np.array_equal(ours[key], theirs[key]), (topic, key)
    a = json.loads((out / "metrics.json").read_text())
    b = json.loads((multi / "metrics.json").read_text())
    for run_specific in ("wall_time_s", "bag"):
        a.pop(run_specific), b.pop(run_specific)
    assert a == b


def test_composed_run_equals_the_multi_process_run_bit_for_bit(short_run, tmp_path):
    """--composed: the same nodes in one process give the same bag content and score.

    Every recorded topic with every field but the receive time, and the same metrics.json
    (but the wall time) as short_run's one-process-per-node run. A lockstep resend (the plant
    sends state k again after 1 s of wall time without an answer, on a loaded machine) adds an
    identical copy of a message: rows are compared once per stamp.
    """
    from dps_bag import message_counts, verify
    multi, _ = short_run
    out = tmp_path / "composed"
    res = _run_case(out, "--case", "1", "--controller", "rafc", "--seed", str(SEED),
                    "--duration", str(DURATION), "--composed")
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]
    assert sorted(p.name for p in (out / "logs").iterdir()) == ["composed.log"]
    assert verify(out / "bag")["problems"] == []
    topics = set(message_counts(out / "bag"))
    assert topics == set(message_counts(multi / "bag"))
    _assert_same_run(out, multi, topics)


def test_lean_run_leaves_out_only_the_mirrors(short_run, tmp_path):
    """--lean (here composed): no odom or tau_wrench published or recorded, all else equal.

    Every other recorded topic is field for field short_run's (once per stamp, as above) and
    metrics.json is the same but for the wall time.
    """
    from dps_bag import message_counts
    multi, _ = short_run
    out = tmp_path / "lean"
    res = _run_case(out, "--case", "1", "--controller", "rafc", "--seed", str(SEED),
                    "--duration", str(DURATION), "--composed", "--lean")
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]
    topics = set(message_counts(out / "bag"))
    assert topics == set(message_counts(multi / "bag")) - {"/odom", "/tau_wrench"}
    published = _published(out)
    assert published["/odom"] == published["/tau_wrench"] == 0, published
    assert published["/state"] >= int(round(DURATION / 0.1))
    _assert_same_run(out, multi, topics)


def test_composed_failing_node_is_named_and_the_others_stopped(tmp_path):
    params = tmp_path / "bad.yaml"
    params.write_text("rafc_node:\n  ros__parameters:\n    kappa: -1.0\n")
    out = tmp_path / "failed"
    res = _run_case(out, "--duration", "60", "--params", str(params), "--composed",
                    timeout=120)
    assert res.returncode == 1
    last = res.stderr.strip().splitlines()[-1]
    assert "composed exited (code 2)" in last and "rafc_node: " in last and "kappa" in last, \
        res.stderr
    leftover = subprocess.run(["pgrep", "-f", str(out)], capture_output=True, text=True)
    assert leftover.stdout.strip() == ""


def test_a_failing_node_stops_the_others_and_is_named(tmp_path):
    params = tmp_path / "bad.yaml"
    params.write_text("rafc_node:\n  ros__parameters:\n    kappa: -1.0\n")
    out = tmp_path / "failed"
    res = _run_case(out, "--duration", "60", "--params", str(params), timeout=120)
    assert res.returncode == 1
    last = res.stderr.strip().splitlines()[-1]
    assert "controller" in last and "kappa" in last, res.stderr
    leftover = subprocess.run(["pgrep", "-f", str(out)], capture_output=True, text=True)
    assert leftover.stdout.strip() == ""


def test_a_node_killed_mid_run_is_named_with_its_signal_and_time_and_the_run_is_scored(
        tmp_path):
    out = tmp_path / "killed"
    env = ros_env(fresh_domain())
    proc = subprocess.Popen([RUN_CASE, "--out", str(out), "--duration", "8700"], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    lines = []
    for line in proc.stdout:               # wait for the first progress line
        lines.append(line)
        if "%" in line and "ETA" in line:
            break
    children = subprocess.run(["pgrep", "-P", str(proc.pid)], capture_output=True,
                              text=True).stdout.split()
    ctrl = [pid for pid in children
            if "rafc_node" in open(f"/proc/{pid}/cmdline", "rb").read().decode(errors="replace")]
    assert len(ctrl) == 1, (children, lines)
    os.kill(int(ctrl[0]), signal.SIGKILL)
    stdout, stderr = proc.communicate(timeout=300)
    assert proc.returncode == 1, stdout[-1000:] + stderr[-1000:]
    last = stderr.strip().splitlines()[-1]
    m = re.search(r"controller exited \(signal 9\) at t = (\d+\.\d) s", last)
    assert m and float(m.group(1)) > 0, last
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["partial"] is True
    assert abs(metrics["sim_time_s"] - float(m.group(1))) < 60.0   # about where it stopped
    leftover = subprocess.run(["pgrep", "-f", str(out)], capture_output=True, text=True)
    assert leftover.stdout.strip() == "", "every node started by run_case is gone"


@pytest.mark.parametrize("args, needle", [
    (["--case", "5"], "--case"),
    (["--redundant", "--controller", "external"], "--redundant"),
    (["--faults", "time_s=10 controller=a mode=crash"], "needs the redundant pair"),
    (["--case", "4", "--faults", "time_s=10 controller=c mode=crash"], "unknown controller"),
    (["--case", "4", "--duration", "60", "--fail-at", "60"], "never happen"),
    (["--case", "1", "--fail-at", "10"], "--fail-at"),
    (["--case", "3", "--fail-at", "soon"], "--fail-at"),
    (["--case", "3", "--fail-at", "3600"], "never happen"),
    (["--case", "3", "--duration", "60", "--fail-at", "90"], "never happen"),
    (["--case", "1", "--thrusters", "--duration", "60", "--faults",
      "time_s=60 thruster=4 mode=zero"], "never happen"),
    (["--case", "3", "--thrusters", "/nonexistent.yaml"], "--thrusters"),
    (["--controller", "lqr"], "--controller"),
    (["--seed", "-1"], "--seed"),
    (["--duration", "0"], "--duration"),
    (["--bogus"], "--bogus"),
    (["--case", "1", "--faults", "time_s=10 thruster=4 mode=zero"], "needs thrusters"),
    (["--case", "1", "--faults", "time_s=10 until_s=20 sensor=gnss mode=dropout"],
     "needs the sensors"),
    (["--case", "1", "--thrusters", "--faults", "time_s=10 thruster=9 mode=zero"],
     "thruster 9 does not exist"),
    (["--case", "1", "--observer", "--faults", "time_s=1 sensor=lidar mode=dropout"],
     "unknown sensor 'lidar'"),
    (["--case", "3", "--faults", "time_s=10 thruster=4"], "--faults"),
    (["--case", "3", "--faults", "", "--fail-at", "10"], "give one"),
    (["--controller", "external", "--composed"], "leave out --composed"),
])
def test_run_case_rejects_bad_arguments(tmp_path, args, needle):
    res = _run_case(tmp_path / "x", *args, timeout=60)
    assert res.returncode == 2 and needle in res.stderr and len(res.stderr.splitlines()) == 1


def _score(*args):
    return subprocess.run([executable("dps_eval", "score"), *map(str, args)],
                          capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize("args, needle", [
    (["--seed", "x"], "--seed: invalid int value: 'x'"),
    (["--case", "5"], "--case: invalid choice: 5"),
    (["--bogus"], "unrecognized arguments: --bogus"),
])
def test_scorer_refuses_bad_options_with_one_line(tmp_path, args, needle):
    res = _score(tmp_path / "bag", *args)
    assert res.returncode == 2 and needle in res.stderr, res.stderr
    assert res.stderr.strip().splitlines() == [res.stderr.strip()], "one line"


def test_scorer_refuses_missing_truncated_and_incomplete_bags(short_run, tmp_path):
    out, _ = short_run
    res = _score(tmp_path / "nope")
    assert res.returncode == 2 and len(res.stderr.splitlines()) == 1 and "nope" in res.stderr
    cut = tmp_path / "cut"
    shutil.copytree(out / "bag", cut)
    mcap = next(cut.glob("*.mcap"))
    data = mcap.read_bytes()
    mcap.write_bytes(data[: len(data) // 2])
    res = _score(cut)
    assert res.returncode == 2 and len(res.stderr.splitlines()) == 1 and mcap.name in res.stderr
    # a bag without the needed topics
    from dps_bag import BagWriter, read_raw
    only = tmp_path / "only_clock"
    raw = read_raw(out / "bag", ["/clock"])["/clock"]
    writer = BagWriter(only)
    tid = writer.add_topic("/clock", "rosgraph_msgs/msg/Clock")
    for stamp, data in raw:
        writer.write(tid, stamp, data)
    writer.close()
    res = _score(only)
    assert res.returncode == 2 and len(res.stderr.splitlines()) == 1
    assert "state" in res.stderr


def test_realtime_run_case_ends_and_scores(tmp_path):
    """A realtime run (3 s of wall time) ends, is recorded and scored.

    Realtime is wall-clock paced by design: the plant starts once the loop is connected
    (its readers and the controller's tau publisher matched), so the 3 s need only absorb
    the rest of the discovery (a run on a loaded machine once had no tau in 1.5 s at x20).
    """
    out = tmp_path / "rt"
    res = _run_case(out, "--realtime", "10", "--duration", "30", "--controller", "pid",
                    timeout=180)
    assert res.returncode == 0, res.stderr[-1500:]
    m = json.loads((out / "metrics.json").read_text())
    assert m["controller"] == "pid" and m["sim_time_s"] == pytest.approx(30.0)
    assert "mode: realtime" in (out / "bag" / "metadata.yaml").read_text()


COMPARE = str(REPO / "scripts" / "compare.sh")


@pytest.mark.parametrize("args, needle", [
    (["--controllers", "rafc lqr"], "--controllers 'lqr': must be one of"),
    (["--controllers", " "], "--controllers '': give at least one"),
    (["--duration", "-1"], "--duration '-1'"),
    (["--core", "--duration", "soon"], "--duration 'soon'"),
    (["--seeds", "0"], "--seeds '0'"),
    (["--observer", "maybe"], "--observer 'maybe'"),
])
def test_compare_rejects_bad_arguments_before_any_run(tmp_path, args, needle):
    res = subprocess.run([COMPARE, *args, "--out", str(tmp_path / "c")],
                         env=ros_env(fresh_domain()), capture_output=True, text=True,
                         timeout=120)
    assert res.returncode == 2 and needle in res.stderr, res.stderr
    assert len(res.stderr.strip().splitlines()) == 1, res.stderr
    assert not (tmp_path / "c" / "runs").exists(), "no run was started"


@pytest.mark.parametrize("args, line", [
    (["--core", "--steps", "5", "--duration", "1"], "--steps and --duration: give one"),
    (["--steps", "5"], "--steps: only with --core (ROS runs take --duration)"),
    (["--core", "--lean"], "--lean: only for ROS runs, not with --core"),
    (["--runs", "x", "--observer", "on"], "--runs: the runs are made already (no --duration "
                                          "or --observer)"),
])
def test_compare_refuses_an_option_its_mode_would_ignore(tmp_path, capsys, args, line):
    from dps_tools.compare_runs import main
    assert main([*args, "--out", str(tmp_path / "c")]) == 2
    assert capsys.readouterr().err.strip() == f"compare.sh: {line}"
    assert not (tmp_path / "c").exists()


def test_compare_core_and_ros_give_tables_beside_the_paper(tmp_path):
    env = ros_env(fresh_domain())
    tables = {}
    for mode in ("core", "ros"):
        out = tmp_path / mode
        cmd = [COMPARE, "--case", "1", "--seeds", "1", "--duration", "700",
               "--controllers", "fuzzy rafc", "--out", str(out)]
        if mode == "core":
            cmd.append("--core")
        res = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=600)
        assert res.returncode == 0, res.stderr[-1500:]
        for name in ("table.md", "table.json", "overlay.png"):
            assert (out / name).is_file() and (out / name).stat().st_size > 0, name
        tables[mode] = json.loads((out / "table.json").read_text())
        md = (out / "table.md").read_text()
        assert "0.31" in md and "0.22" in md, "the paper's Table 4 overshoots are shown"
    assert (tmp_path / "ros" / "runs" / "rafc_seed0" / "bag" / "metadata.yaml").is_file()
    # the recorded ROS runs and the in-memory runs give the same table (same seeds)
    assert tables["core"]["controllers"].keys() == tables["ros"]["controllers"].keys() \
        == {"fuzzy", "rafc"}
    for c in tables["core"]["controllers"]:
        core_c = tables["core"]["controllers"][c]["metrics"]
        ros_c = tables["ros"]["controllers"][c]["metrics"]
        for key in ("overshoot_m", "overshoot_waypoint_m", "response_time_s",
                    "steady_state_error_m", "disturbance_gain_surge", "disturbance_gain_yaw"):
            assert core_c[key]["mean"] is not None
            assert core_c[key]["mean"] == ros_c[key]["mean"], (c, key)
    assert tables["core"]["paired"] == tables["ros"]["paired"]


def test_compare_raw_steps_core_and_ros_agree(tmp_path):
    """The paper's mode through ROS scores exactly as the core run.

    waypoint_node steps the raw waypoints (its reference is the waypoint itself) and the
    recorded run scores exactly as the core run. The ROS runs are composed (compare.sh
    --composed, one process per run), which must not change a number either.
    """
    from dps_bag import read_topic_arrays
    env = ros_env(fresh_domain())
    tables = {}
    for mode in ("core", "ros"):
        out = tmp_path / mode
        cmd = [COMPARE, "--case", "2", "--seeds", "1", "--duration", "500", "--raw-steps",
               "--controllers", "afc", "--out", str(out)] + (["--core"] if mode == "core" else
                                                          ["--composed"])
        res = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=600)
        assert res.returncode == 0, res.stderr[-1500:]
        tables[mode] = json.loads((out / "table.json").read_text())
        assert tables[mode]["reference_mode"] == "raw_steps"
    assert (tmp_path / "ros" / "runs" / "afc_seed0" / "logs" / "composed.log").is_file()
    ref = read_topic_arrays(tmp_path / "ros" / "runs" / "afc_seed0" / "bag", "reference")
    assert np.array_equal(ref["eta_d"], ref["eta_target"]) and not ref["eta_d_dot"].any()
    # (the saturated fraction may differ by the recorded answer to state n, see above)
    assert tables["core"]["controllers"]["afc"]["metrics"] == \
        tables["ros"]["controllers"]["afc"]["metrics"]
    assert tables["core"]["controllers"]["afc"]["metrics"]["disturbance_gain_sway"]["mean"] > 0


def test_run_case_leaves_a_params_file_in_charge(tmp_path):
    """run_case sets raw_steps only when asked, so a --params file's raw_steps is obeyed.

    (An explicit ``-p raw_steps:=false`` after ``--params-file`` overrode the file: compare's
    ROS paper-mode runs then followed the reference model.)
    """
    from dps_tools.run_case import node_commands, parse_args
    params = tmp_path / "p.yaml"
    params.write_text("waypoint_node:\n  ros__parameters:\n    raw_steps: true\n")

    def waypoint_command(argv):
        return next(cmd for label, _, cmd in node_commands(parse_args(argv), tmp_path)
                    if label == "waypoint")
    from_file = waypoint_command(["--params", str(params)])
    assert str(params.resolve()) in from_file
    assert not any(a.startswith("raw_steps:=") for a in from_file)
    assert "raw_steps:=true" in waypoint_command(["--raw-steps"])


def test_faults_and_thrusters_reach_the_nodes_that_model_them(tmp_path):
    """--faults: thruster faults to plant_node, dropouts to sensor_node; --thrusters on case 1.

    Case 3's own failure is replaced by --faults ('' = intact); case 1 with --thrusters gets
    the allocator and actuation:=thrusters for plant and controller.
    """
    from dps_tools.run_case import node_commands, parse_args

    def commands(*argv):
        return {label: cmd for label, _, cmd in node_commands(parse_args(list(argv)), tmp_path)}
    drop = "time_s=10 until_s=20 sensor=gnss mode=dropout"
    c = commands("--case", "1", "--thrusters", "--observer", "--faults",
                 f"time_s=5 thruster=4 mode=zero; {drop}")
    assert "allocator" in c and "actuation:=thrusters" in c["controller"]
    assert "faults:=['time_s=5.0 thruster=4 mode=zero']" in c["plant"]
    assert "faults:=['time_s=10.0 sensor=gnss mode=dropout until_s=20.0']" in c["sensors"]
    assert "actuation:=thrusters" not in commands("--case", "1")["plant"]
    default = commands("--case", "3")["plant"]
    assert any(a.startswith("faults:=['time_s=1800.0 thruster=") for a in default), default
    assert not any(a.startswith("faults:=") for a in commands("--case", "3", "--faults", "")
                   ["plant"]), "an empty --faults runs case 3 intact"


@pytest.mark.parametrize("args, needle", [
    ([], "usage"),
    (["rafc_node"], "--node NAME first"),
    (["--node", "lqr_node"], "lqr_node"),
    (["--node", "rafc_node", "--node"], "--node needs a name"),
])
def test_composed_rejects_bad_arguments_in_one_line(args, needle):
    res = subprocess.run([executable("dps_tools", "composed"), *args], capture_output=True,
                         text=True, timeout=60, env=ros_env(fresh_domain()))
    assert res.returncode == 2 and needle in res.stderr and len(res.stderr.splitlines()) == 1


def test_interrupted_compare_resumes_keeping_its_finished_runs(tmp_path):
    """Ctrl-C in compare.sh: exit 130 and one line; the same command keeps the finished runs.

    The first seed's run finished (compare.done) is kept as it is by the second call; the
    run that was interrupted is moved aside (not deleted) and run again.
    """
    import time
    env = ros_env(fresh_domain())
    out = tmp_path / "cmp"
    cmd = [COMPARE, "--case", "1", "--seeds", "2", "--duration", "60", "--controllers",
           "pid", "--out", str(out)]
    first = out / "runs" / "pid_seed0"
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, start_new_session=True)
    deadline = time.monotonic() + 300
    while not (first / "compare.done").exists() and proc.poll() is None \
            and time.monotonic() < deadline:
        time.sleep(0.05)
    while not (out / "runs" / "pid_seed1" / "logs").is_dir() and proc.poll() is None \
            and time.monotonic() < deadline:
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGINT)           # Ctrl-C: the whole foreground group
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err[-1500:]
    assert err.strip().splitlines()[-1] == (
        f"compare.sh: interrupted; the runs finished before are kept in {out}/runs (the same "
        "command resumes)"), err[-1500:]
    kept_bag = (first / "bag" / "metadata.yaml").stat().st_mtime_ns
    res = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stdout[-1500:] + res.stderr[-1500:]
    assert "case 1, pid, seed 0: finished before, kept" in res.stdout, res.stdout
    assert (first / "bag" / "metadata.yaml").stat().st_mtime_ns == kept_bag
    aside = [p.name for p in (out / "runs").iterdir() if ".unfinished-" in p.name]
    assert len(aside) == 1 and aside[0].startswith("pid_seed1.unfinished-"), aside
    table = json.loads((out / "table.json").read_text())
    assert table["controllers"]["pid"]["n_seeds"] == 2
    again = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=600)
    assert again.returncode == 0 and again.stdout.count("finished before, kept") == 2
    assert json.loads((out / "table.json").read_text()) == table


def test_an_external_controller_of_the_user_drives_the_run_and_is_scored(tmp_path):
    """run_case --controller external: every node but the controller; the user's node runs.

    examples/user_pd_controller.py (plain rclpy, default QoS) is started beside it in the
    same domain; the run ends, is scored as "external", and every recorded tau is the
    example's PD law of the recorded state and of the reference generator's step k.
    """
    import importlib.util
    import sys

    from dps_control.paths import ReferenceGenerator
    from dps_eval.score import load_run
    from dps_loop.scenario import scenario
    spec = importlib.util.spec_from_file_location(
        "user_pd_controller", REPO / "examples" / "user_pd_controller.py")
    user = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(user)

    env = ros_env(fresh_domain())
    out = tmp_path / "mine"
    run = subprocess.Popen([RUN_CASE, "--out", str(out), "--controller", "external",
                            "--duration", "60"], env=env, stdout=subprocess.PIPE,
                           stderr=subprocess.PIPE, text=True)
    mine = subprocess.Popen([sys.executable, str(REPO / "examples" / "user_pd_controller.py")],
                            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            text=True)
    try:
        stdout, stderr = run.communicate(timeout=600)
    finally:
        mine.send_signal(signal.SIGINT)
        try:
            mine.wait(timeout=30)
        except subprocess.TimeoutExpired:
            mine.kill()
    assert run.returncode == 0, stdout[-2000:] + stderr[-2000:] + mine.stderr.read()[-2000:]
    assert "start your controller in this domain" in stdout
    assert not (out / "logs" / "controller.log").exists()          # not started by the run
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["controller"] == "external" and not metrics.get("partial")
    assert metrics["sim_time_s"] == pytest.approx(60.0, abs=0.2)
    rec = load_run(out / "bag")
    sc = scenario(1)
    gen = ReferenceGenerator(sc.path, sc.dt)
    by_t = {round(float(t), 6): i for i, t in enumerate(rec["t"])}
    assert len(rec["tau"]) >= 590
    for j, t in enumerate(rec["tau_t"]):
        i = by_t[round(float(t), 6)]
        ref = gen.advance_to(int(rec["step"][i]))
        tau, _, _ = user.pd_force(list(rec["eta"][i]), list(rec["nu"][i]), list(ref.eta_d),
                                  list(ref.eta_d_dot))
        assert np.allclose(rec["tau"][j], tau, rtol=1e-12, atol=1e-6), (j, rec["tau"][j], tau)
