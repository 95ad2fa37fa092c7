"""The live view end to end, driven by a client nobody here wrote (Foxglove's own libraries).

One paced live run (scripts/run_case.sh --live, RAFC with kappa 0.25, case 1) is watched by
tests/live_client/client.mjs (Node.js: @foxglove/ws-protocol, @foxglove/rosmsg,
@foxglove/rosmsg2-serialization, installed by setup.sh from its package-lock.json): a client
offering only foxglove.websocket.v1 is refused; it lists the channels, decodes /state with the
advertised schema, reads kappa, sets 0.5 (delta_rc / s doubles), sets -1 (refused, an error
status), publishes a setpoint and sees the reference take it; the run is then stopped with
Ctrl-C. The tests compare what the client saw with the bag, and the bag with the in-memory
core run up to the first change (pacing changes nothing). replay --live serves that bag to a
counting client, and foxglove_bag converts it. Everything on loopback, every wait bounded,
no assertion on wall-clock time but a lower bound the pacing guarantees.
"""
import json
import math
import os
import shutil
import signal
import socket
import subprocess
import time

import numpy as np
import pytest
from rosutil import REPO, executable, fresh_domain, require_ros, ros_env

RUN_CASE = str(REPO / "scripts" / "run_case.sh")
REPLAY = str(REPO / "scripts" / "replay.sh")
CLIENT = REPO / "tests" / "live_client"
KAPPA0, KAPPA1 = 0.25, 0.5
SETPOINT = (40.0, -25.0, 30.0)          # x m, y m, psi deg (NED)
PACE = 10.0
TIMEOUT_S = 600                          # bound of each process wait


def _node():
    node = shutil.which("node")
    if node is None:
        pytest.skip("Node.js (node) is not installed: the live-view client tests need it")
    if not (CLIENT / "node_modules" / "@foxglove" / "ws-protocol").is_dir():
        pytest.skip("tests/live_client/node_modules missing (scripts/setup.sh installs it "
                    "with npm ci when npm exists)")
    return node


def free_port():
    """Return a TCP port free on 127.0.0.1 now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_port(port, proc, timeout=TIMEOUT_S):
    """Until 127.0.0.1:port accepts a connection (or proc ended): True when it does."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and proc.poll() is None:
        try:
            with socket.create_connection(("127.0.0.1", port), timeout=1):
                return True
        except OSError:
            time.sleep(0.2)
    return False


def _stop(proc, timeout=TIMEOUT_S):
    """Ctrl-C a process group started by a test; its (returncode, stdout, stderr)."""
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGINT)
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        out, err = proc.communicate()
    return proc.returncode, out, err


@pytest.fixture(scope="module")
def live(tmp_path_factory):
    """Run the live run and its client: (run directory, client report, run output)."""
    require_ros()
    node = _node()
    base = tmp_path_factory.mktemp("live")
    params = base / "kappa.yaml"
    params.write_text(f"rafc_node:\n  ros__parameters:\n    kappa: {KAPPA0}\n")
    out, port = base / "run", free_port()
    env = ros_env(fresh_domain())
    proc = subprocess.Popen([RUN_CASE, "--live", "--port", str(port), "--pace", str(PACE),
                             "--duration", "3000", "--params", str(params), "--out", str(out)],
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    try:
        assert wait_port(port, proc), "the live server never listened"
        report_path = base / "client.json"
        client = subprocess.run([node, str(CLIENT / "client.mjs"), "check",
                                 f"ws://127.0.0.1:{port}", str(report_path), str(KAPPA1),
                                 *map(str, SETPOINT)], capture_output=True, text=True,
                                timeout=TIMEOUT_S, cwd=CLIENT)
        report = json.loads(report_path.read_text()) if report_path.exists() else {}
    finally:
        rc, stdout, stderr = _stop(proc)
    assert client.returncode == 0, (client.stderr[-2000:], report.get("error"))
    assert rc == 130, stdout[-2000:] + stderr[-2000:]     # interrupted, bag kept and scored
    return out, report, stdout + stderr


def _bag(out, topic):
    from dps_bag import read_topic_arrays
    return read_topic_arrays(out / "bag", topic)


def _paired_steps(out):
    """Count the steps with a state and a reference in the bag (one /scene/errors each)."""
    return len(set(_bag(out, "/state")["step"].tolist())
               & set(_bag(out, "/reference")["step"].tolist()))


def test_old_protocol_is_refused_and_the_server_says_what_it_offers(live):
    _, report, _ = live
    old = report["old_protocol"]
    assert not old["accepted"] and "400" in old["error"], old
    server = report["server"]
    assert server["protocol"] == "foxglove.sdk.v1"
    assert {"time", "parameters", "parametersSubscribe", "clientPublish"} <= \
        set(server["capabilities"])
    assert set(server["encodings"]) == {"cdr", "json"}


def test_channels_carry_the_bags_schemas(live):
    """Every suite channel: cdr with the ros2msg definition text the bag stores for it."""
    from dps_bag import message_definition
    from dps_tools import scene
    from mcap.reader import make_reader
    out, report, _ = live
    channels = {c["topic"]: c for c in report["channels"]}
    assert {"/state", "/reference", "/tau", "/controller/status", "/clock", "/path",
            *scene.SCENE_TYPES} <= set(channels)
    with open(next((out / "bag").glob("*.mcap")), "rb") as f:
        summary = make_reader(f).get_summary()
    in_bag = {ch.topic: summary.schemas[ch.schema_id] for ch in summary.channels.values()}
    for topic, c in channels.items():
        assert c["encoding"] == "cdr" and c["schemaEncoding"] == "ros2msg", c
        if topic in scene.SCENE_TYPES:
            assert c["schemaName"] == scene.SCENE_TYPES[topic]
            assert c["schema"] == scene.definition(c["schemaName"])
            continue
        assert c["schema"] == message_definition(c["schemaName"]), topic
        if topic in in_bag:
            assert in_bag[topic].name == c["schemaName"]
            assert in_bag[topic].data.decode() == c["schema"], topic


def test_decoded_states_equal_the_bags_bit_for_bit(live):
    out, report, _ = live
    bag = _bag(out, "/state")
    by_step = {int(k): i for i, k in enumerate(bag["step"])}
    states = report["states"]
    assert len(states) >= 20
    for s in states:
        i = by_step[s["step"]]
        for key in ("eta", "nu", "tau"):
            assert s[key] == bag[key][i].tolist(), (s["step"], key)
        assert s["timestamp"] == int(bag["stamp_ns"][i]) == round(s["step"] * 1e8)


def test_the_paced_run_equals_the_unpaced_core_until_the_operator_acted(live):
    """Pacing only waits: the states equal run_core's until kappa changed, bit for bit.

    And the run went no faster than PACE x real time (a lower bound the pacing guarantees).
    """
    from dps_loop.core import run_core
    from dps_loop.scenario import scenario
    out, report, _ = live
    bag = _bag(out, "/state")
    changed = report["status_after"]["step"]
    n = int(changed)
    core = run_core(scenario(1), "rafc", [0], n_steps=n,
                    controller_params={"kappa": KAPPA0})
    steps = bag["step"].astype(int)
    keep = steps <= n - 1
    np.testing.assert_array_equal(bag["eta"][keep], core["eta"][0][steps[keep]])
    np.testing.assert_array_equal(bag["nu"][keep], core["nu"][0][steps[keep]])
    # from step 50 on (the recorder's first messages may come late, as history): receive
    # times span at least the simulated time / PACE, less a latency allowance
    late = steps >= 50
    wall = (bag["log_time"][late][-1] - bag["log_time"][late][0]) * 1e-9
    sim = (bag["stamp_ns"][late][-1] - bag["stamp_ns"][late][0]) * 1e-9
    assert sim > 5.0 and wall >= sim / PACE - 0.1, (wall, sim)


def test_kappa_is_read_set_applied_and_a_bad_value_refused(live):
    out, report, _ = live
    (got,) = report["kappa_read"]
    assert got["name"] == "/rafc_node.kappa" and got["value"] == KAPPA0
    assert report["kappa_set"][0]["value"] == KAPPA1
    before, after = report["status_before"]["ratio"], report["status_after"]["ratio"]
    np.testing.assert_allclose(np.array(after) / np.array(before), KAPPA1 / KAPPA0, rtol=1e-12)
    assert report["kappa_bad"][0]["value"] == KAPPA1          # the refused set changed nothing
    errors = [s["message"] for s in report["statuses"] if s["level"] == 2]
    assert any(m.startswith("/rafc_node.kappa = -1:") and "kappa" in m[20:] for m in errors), \
        errors
    wn = [m for m in errors if m.startswith("/rafc_node.wn = ")]
    assert wn and wn[0].endswith(": parameter 'wn' = [0.2, 0.0, 0.1]: sway must be >= 0.0001 "
                                 "(allowed [0.0001, 10])"), errors
    assert report["wn_bad"][0]["value"] == [0.2, 0.2, 0.1]       # the default, unchanged
    # the bag: k_RC = delta_rc / s doubles once, at the step the client saw it change
    status = _bag(out, "/controller/status")
    with np.errstate(divide="ignore", invalid="ignore"):
        k_rc = status["delta_rc"][:, 0] / status["s"][:, 0]
    ok = np.isfinite(k_rc)
    first = np.flatnonzero(ok & (np.abs(k_rc - before[0]) > 1e-9 * abs(before[0])))[0]
    assert int(status["step"][first]) <= report["status_after"]["step"]
    np.testing.assert_allclose(k_rc[ok][status["step"][ok] >= status["step"][first]],
                               after[0], rtol=1e-12)


def test_a_setpoint_from_the_client_moves_the_reference_and_is_recorded(live):
    out, report, _ = live
    x, y, psi_deg = SETPOINT
    sp = report["setpoint"]
    assert sp["target"] == [x, y, pytest.approx(math.radians(psi_deg), abs=1e-12)]
    far = math.hypot(sp["eta_d_first"][0] - x, sp["eta_d_first"][1] - y)
    near = math.hypot(sp["eta_d_later"][0] - x, sp["eta_d_later"][1] - y)
    assert near < far - 0.5                           # the reference model moves towards it
    recorded = _bag(out, "/setpoint")
    assert recorded["pose.position.x"].tolist() == [x, 10.0, 10.0]      # every one recorded
    assert recorded["frame_id"].tolist() == ["odom_ned", "map", "odom"]
    ref = _bag(out, "/reference")
    at = (ref["step"] >= sp["first_step"]) & (ref["step"] < report["setpoint_enu"]["first_step"])
    assert np.all(ref["eta_target"][at][:, :2] == [x, y])
    assert not np.any(np.all(ref["eta_target"][ref["step"] < sp["first_step"]][:, :2] == [x, y],
                             axis=1))
    log = (out / "logs" / "waypoint.log").read_text()
    assert f"held from step {sp['first_step']}" in log
    # ENU (east 10, north 60, facing east) from the view frame is NED (60, 10, 90 deg); the
    # frame 'map' before it was refused with a warning and changed nothing
    enu = report["setpoint_enu"]
    assert enu["target"] == [60.0, 10.0, pytest.approx(math.pi / 2, abs=1e-12)]
    assert "refused setpoint in frame 'map'" in log
    assert f"held from step {enu['first_step']}" in log


def test_scene_transforms_follow_the_state(live):
    from dps_common.marine import NED_IN_ENU, yaw_to_quaternion
    out, report, _ = live
    bag = _bag(out, "/state")
    by_stamp = {int(ns): i for i, ns in enumerate(bag["stamp_ns"])}
    seen = 0
    for message in report["transforms"]:
        for tf in message:
            ns = tf["stamp"]["sec"] * 1_000_000_000 + tf["stamp"]["nanosec"]
            if tf["child"] == "odom_ned":
                assert tf["parent"] == "odom" and tf["q"] == list(NED_IN_ENU)
            if tf["child"] == "base_link_fsd":
                i = by_stamp[ns]
                assert [tf["x"], tf["y"]] == bag["eta"][i][:2].tolist()
                assert tf["q"] == list(yaw_to_quaternion(bag["eta"][i][2]))
                seen += 1
    assert seen >= 10


def test_replay_live_serves_every_message_of_the_bag_with_the_scene(live, tmp_path):
    from dps_bag import message_counts
    node = _node()
    out, _, _ = live
    port = free_port()
    proc = subprocess.Popen([REPLAY, str(out / "bag"), "--live", "--port", str(port),
                             "--rate", "50"], env=ros_env(fresh_domain()),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    try:
        assert wait_port(port, proc), "replay --live never listened"
        report_path = tmp_path / "count.json"
        duration = max(20.0, _bag(out, "/state")["t"][-1] / 50 + 15)
        client = subprocess.run([node, str(CLIENT / "client.mjs"), "count",
                                 f"ws://127.0.0.1:{port}", str(report_path), str(duration)],
                                capture_output=True, text=True, timeout=TIMEOUT_S, cwd=CLIENT)
    finally:
        rc, stdout, stderr = _stop(proc)
    assert client.returncode == 0, client.stderr[-2000:]
    assert rc == 0, stderr[-2000:]
    counts = json.loads(report_path.read_text())["counts"]
    expected = message_counts(out / "bag")
    assert {t: counts[t]["n"] for t in expected} == expected
    assert counts["/scene/transforms"]["n"] == expected["/state"] + expected["/reference"]
    assert counts["/scene/errors"]["n"] == _paired_steps(out)
    assert counts["/scene/entities"]["n"] >= 2


def test_foxglove_bag_adds_the_scene_and_keeps_every_message(live, tmp_path):
    from dps_bag import message_counts, read_raw, verify
    out, _, _ = live
    copy = tmp_path / "copy"
    res = subprocess.run([str(REPO / "scripts" / "foxglove_bag.sh"), str(out / "bag"),
                          "--out", str(copy)], capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    report = verify(copy)
    assert report["problems"] == []
    original, converted = message_counts(out / "bag"), message_counts(copy)
    assert {t: converted[t] for t in original} == original
    assert converted["/scene/errors"] == _paired_steps(out)
    assert converted["/scene/transforms"] == original["/state"] + original["/reference"]
    a, b = read_raw(out / "bag"), read_raw(copy, list(original))
    assert a == b                                   # same bytes, same log times
    again = subprocess.run([str(REPO / "scripts" / "foxglove_bag.sh"), str(out / "bag"),
                            "--out", str(copy)], capture_output=True, text=True, timeout=600)
    assert again.returncode == 2 and len(again.stderr.strip().splitlines()) == 1


def test_an_unpaced_composed_live_run_equals_the_core_bit_for_bit(tmp_path):
    """--live --pace 0 --composed: foxglove_node in the one process changes no number."""
    require_ros()
    from dps_loop.core import run_core
    from dps_loop.scenario import scenario
    out = tmp_path / "run"
    res = subprocess.run([RUN_CASE, "--live", "--port", str(free_port()), "--pace", "0",
                          "--composed", "--duration", "30", "--out", str(out)],
                         env=ros_env(fresh_domain()), capture_output=True, text=True,
                         timeout=TIMEOUT_S)
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]
    bag = _bag(out, "/state")
    core = run_core(scenario(1), "rafc", [0], n_steps=300)
    np.testing.assert_array_equal(bag["eta"], core["eta"][0][bag["step"].astype(int)])
    assert "forwarded: {" in (out / "logs" / "composed.log").read_text()


@pytest.mark.parametrize("args, needle", [
    (["--pace", "2"], "--pace is an option of --live"),
    (["--port", "9000"], "--port is an option of --live"),
    (["--live", "--port", "70000"], "--port '70000'"),
    (["--live", "--pace", "-1"], "--pace '-1'"),
    (["--live", "--realtime", "--pace", "2"], "--pace with --realtime"),
])
def test_bad_live_options_are_refused_in_one_line(tmp_path, args, needle):
    res = subprocess.run([RUN_CASE, "--out", str(tmp_path / "x"), *args],
                         env=ros_env(fresh_domain()), capture_output=True, text=True,
                         timeout=300)
    assert res.returncode == 2 and needle in res.stderr, res.stderr
    assert len(res.stderr.strip().splitlines()) == 1, res.stderr


def test_a_port_in_use_is_one_line_and_exit_2():
    require_ros()
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen(1)
        port = s.getsockname()[1]
        res = subprocess.run([executable("dps_tools", "foxglove_node"), "--ros-args", "-p",
                              f"port:={port}"], env=ros_env(fresh_domain()),
                             capture_output=True, text=True, timeout=120)
    assert res.returncode == 2, res.stderr
    last = res.stderr.strip().splitlines()[-1]
    assert last.startswith("foxglove_node: parameter 'port'") and str(port) in last, last


def test_foxglove_bag_help_and_bad_input_are_one_screen_or_one_line(tmp_path):
    script = str(REPO / "scripts" / "foxglove_bag.sh")
    res = subprocess.run([script, "--help"], capture_output=True, text=True, timeout=60)
    assert res.returncode == 0 and "usage: scripts/foxglove_bag.sh" in res.stdout, res.stdout
    assert "--thrusters FILE" in res.stdout and "BAG" in res.stdout
    assert "setup:" not in res.stdout + res.stderr
    res = subprocess.run([script, str(tmp_path / "no_bag")], capture_output=True, text=True,
                         timeout=300)
    assert res.returncode == 2 and len(res.stderr.strip().splitlines()) == 1, res.stderr
    assert "no_bag" in res.stderr
