"""The live view's pure parts: the scene, its CDR fast path, frames, setpoints, the layout.

Oracles: rosbags' CDR serializer (the scene templates must give its bytes), rclpy's
serializer (the bytes the scene reads), the vessel and thruster files, hand-computed frame
changes. No ROS graph, no server.
"""
import json
import math

import numpy as np
import pytest
from rosutil import REPO, require_ros


@pytest.fixture(scope="module")
def ros_msgs():
    require_ros()
    from dps_msgs.msg import Reference, ThrusterState, VesselState
    from rclpy.serialization import serialize_message
    return VesselState, Reference, ThrusterState, serialize_message


def _state(ros_msgs, step, eta, frame="odom_ned"):
    VesselState, _, _, ser = ros_msgs
    m = VesselState()
    m.header.frame_id = frame
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(step * 100_000_000, 1_000_000_000)
    m.step, m.eta, m.nu, m.tau = step, list(eta), [0.1, 0.2, 0.3], [1.0, 2.0, 3.0]
    return ser(m)


def _reference(ros_msgs, step, eta_d, target):
    _, Reference, _, ser = ros_msgs
    m = Reference()
    m.header.frame_id = "odom_ned"
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(step * 100_000_000, 1_000_000_000)
    m.step, m.eta_d, m.eta_d_dot, m.eta_target = step, list(eta_d), [0.0] * 3, list(target)
    return ser(m)


def _decode(data, msgtype):
    from dps_tools import scene
    return scene.store().deserialize_cdr(data, msgtype)


@pytest.mark.parametrize("frame", ["", "a", "odom_ned", "abcdefgh", "a_longer_frame_name"])
def test_read_stamped_reads_what_rclpy_wrote(ros_msgs, frame):
    from dps_tools.scene import read_stamped
    eta = (12.5, -3.25, 0.75)
    sec, nanosec, step, values = read_stamped(_state(ros_msgs, 1234567, eta, frame), 3)
    assert (sec, nanosec, step, values) == (123456, 700_000_000, 1234567, eta)
    data = _reference(ros_msgs, 7, (1.0, 2.0, 3.0), (4.0, 5.0, 6.0))
    assert read_stamped(data, 9)[3][6:] == (4.0, 5.0, 6.0)


def test_templates_give_rosbags_bytes():
    """pack() equals rosbags' serialization of the same message built independently."""
    from dps_tools import scene
    b = scene.SceneBuilder()
    t = scene.store().types
    q = (0.1, 0.2, 0.3, 0.9)
    msg = t["foxglove_msgs/msg/FrameTransforms"](transforms=[
        t["foxglove_msgs/msg/FrameTransform"](
            timestamp=t["builtin_interfaces/msg/Time"](sec=s, nanosec=n), parent_frame_id=p,
            child_frame_id=c, translation=t["geometry_msgs/msg/Vector3"](x=x, y=y, z=0.0),
            rotation=t["geometry_msgs/msg/Quaternion"](x=q[0], y=q[1], z=q[2], w=q[3]))
        for (s, n, p, c, x, y) in [(5, 7, "odom", "odom_ned", 1.5, 2.5),
                                   (5, 7, "odom_ned", "base_link_fsd", -3.0, 4.0)]])
    want = bytes(scene.store().serialize_cdr(msg, "foxglove_msgs/msg/FrameTransforms"))
    got = b._body_tf.pack((5, 7, 1.5, 2.5, *q, 5, 7, -3.0, 4.0, *q))
    assert got == want
    err = t["geometry_msgs/msg/Vector3Stamped"](
        header=t["std_msgs/msg/Header"](stamp=t["builtin_interfaces/msg/Time"](sec=9, nanosec=1),
                                        frame_id="odom_ned"),
        vector=t["geometry_msgs/msg/Vector3"](x=1.0, y=-2.0, z=0.5))
    assert b._error_tpl.pack((9, 1, 1.0, -2.0, 0.5)) == bytes(
        scene.store().serialize_cdr(err, "geometry_msgs/msg/Vector3Stamped"))


def test_state_and_reference_give_frames_and_the_pose_error(ros_msgs):
    from dps_common.marine import NED_IN_ENU, yaw_to_quaternion
    from dps_tools import scene
    b = scene.SceneBuilder()
    eta, eta_d = (10.0, -4.0, 3.1), (9.0, -5.0, -3.1)
    ref = b.feed("reference", _reference(ros_msgs, 3, eta_d, (20.0, 0.0, 0.0)), 1)
    out = b.feed("/state", _state(ros_msgs, 3, eta), 2)
    topics = [t for t, _, _ in ref + out]
    assert topics.count(scene.TRANSFORMS) == 2 and topics.count(scene.ERRORS) == 1
    tf = _decode(out[0][1], scene.SCENE_TYPES[scene.TRANSFORMS]).transforms
    assert [(x.parent_frame_id, x.child_frame_id) for x in tf] == [
        ("odom", "odom_ned"), ("odom_ned", "base_link_fsd")]
    assert (tf[1].translation.x, tf[1].translation.y) == eta[:2]
    r = tf[1].rotation
    assert (r.x, r.y, r.z, r.w) == yaw_to_quaternion(eta[2])
    assert (tf[0].rotation.x, tf[0].rotation.y, tf[0].rotation.z, tf[0].rotation.w) == NED_IN_ENU
    e = _decode(next(d for t, d, _ in out if t == scene.ERRORS),
                "geometry_msgs/msg/Vector3Stamped")
    assert (e.vector.x, e.vector.y) == (1.0, 1.0)
    assert e.vector.z == pytest.approx(6.2 - 2 * math.pi, abs=1e-12)     # wrapped, short way
    assert b.feed("/state", _state(ros_msgs, 3, eta), 2)[1:] == []       # a repeat: no error


def test_ned_in_enu_maps_north_to_y_and_down_to_minus_z():
    from dps_common.marine import NED_IN_ENU, enu_to_ned
    x, y, z, w = NED_IN_ENU
    R = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                  [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                  [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    np.testing.assert_allclose(R @ [1, 0, 0], [0, 1, 0], atol=1e-15)   # north is ENU y
    np.testing.assert_allclose(R @ [0, 1, 0], [1, 0, 0], atol=1e-15)   # east is ENU x
    np.testing.assert_allclose(R @ [0, 0, 1], [0, 0, -1], atol=1e-15)  # down is -up
    assert enu_to_ned(10.0, 20.0, 0.0) == (20.0, 10.0, pytest.approx(math.pi / 2))
    assert enu_to_ned(0.0, 5.0, math.pi / 2)[2] == pytest.approx(0.0)   # facing north


def test_static_entities_come_again_and_the_footprint_follows_the_target(ros_msgs):
    from dps_common.vessel import default_vessel
    from dps_eval.station import FOOTPRINT_RADIUS_M
    from dps_tools import scene
    b = scene.SceneBuilder()
    first = b.feed("/state", _state(ros_msgs, 0, (0.0, 0.0, 0.0)), 0)
    update = _decode(first[1][1], scene.SCENE_TYPES[scene.ENTITIES])
    ids = {e.id: e for e in update.entities}
    assert set(ids) == {"hull", "desired"} and ids["hull"].frame_locked
    pts = np.array([(p.x, p.y) for p in ids["hull"].lines[0].points])
    v = default_vessel()
    assert pts[:, 0].min() == -v.length_m / 2 and pts[:, 0].max() == v.length_m / 2
    assert np.abs(pts[:, 1]).max() == v.beam_m / 2
    assert len(b.feed("/state", _state(ros_msgs, 49, (0.0, 0.0, 0.0)), 0)) == 1
    assert len(b.feed("/state", _state(ros_msgs, 50, (0.0, 0.0, 0.0)), 0)) == 2   # REPEAT_S
    out = b.feed("/reference", _reference(ros_msgs, 51, (0, 0, 0), (30.0, 40.0, 0.0)), 0)
    foot = _decode(out[-1][1], scene.SCENE_TYPES[scene.ENTITIES]).entities[0]
    line = foot.lines[0]
    c = np.array([(p.x, p.y) for p in line.points]) + [line.pose.position.x,
                                                       line.pose.position.y]
    np.testing.assert_allclose(np.hypot(c[:, 0] - 30.0, c[:, 1] - 40.0), FOOTPRINT_RADIUS_M)
    again = b.feed("/reference", _reference(ros_msgs, 52, (0, 0, 0), (30.0, 40.0, 0.0)), 0)
    assert [t for t, _, _ in again] == [scene.TRANSFORMS]     # same target: no new footprint


def test_thruster_arrows_sit_on_the_thrusters_along_their_force(ros_msgs):
    from dps_common.marine import quaternion_to_yaw
    from dps_tools import scene
    _, _, ThrusterState, ser = ros_msgs
    b = scene.SceneBuilder()
    lay = b.layout
    m = ThrusterState()
    m.name = list(lay.names)
    m.thrust = [float(v) for v in lay.T_max * np.array([0.5, -0.25, 0.0, 1.0, 0.1, -0.1])]
    m.rpm = [0.0] * lay.m
    m.angle = [float(a) for a in lay.alpha0]
    m.available = [True, True, True, False, True, True]
    (topic, data, _), = b.feed("/thrusters/state", ser(m), 0)
    want = bytes(data)
    arrows = _decode(want, scene.SCENE_TYPES[scene.ENTITIES]).entities[0].arrows
    for i, a in enumerate(arrows):
        assert (a.pose.position.x, a.pose.position.y) == (lay.x[i], lay.y[i])
        length = a.shaft_length + a.head_length
        assert length == pytest.approx(scene.THRUST_ARROW_M * abs(m.thrust[i]) / lay.T_max[i])
        o = a.pose.orientation
        yaw = quaternion_to_yaw(o.x, o.y, o.z, o.w)
        expect = lay.alpha0[i] + (math.pi if m.thrust[i] < 0 else 0.0)
        assert math.cos(yaw - expect) == pytest.approx(1.0)
    assert arrows[3].color.r == 0.5 and arrows[0].color.r == 0.9     # unavailable: grey
    m.name = ["x"] * lay.m
    assert b.feed("/thrusters/state", ser(m), 0) == [] and b.warnings


def test_hold_steers_to_the_setpoint_from_the_next_step_only():
    from dps_control.paths import ReferenceGenerator
    from dps_loop.scenario import scenario
    sc = scenario(1)
    a, b = ReferenceGenerator(sc.path, sc.dt), ReferenceGenerator(sc.path, sc.dt)
    before = [a.advance_to(k).eta_d.copy() for k in range(10)]
    assert [b.advance_to(k).eta_d.tolist() for k in range(10)] == [x.tolist() for x in before]
    assert b.hold((50.0, -20.0, 0.5)) == 10
    samples = [b.advance_to(k) for k in range(10, 3000)]
    assert all(s.eta_target.tolist() == [50.0, -20.0, 0.5] for s in samples)
    end = samples[-1].eta_d
    assert math.hypot(end[0] - 50.0, end[1] + 20.0) < 0.5 and abs(end[2] - 0.5) < 0.05
    with pytest.raises(ValueError, match="finite"):
        b.hold((1.0, math.nan, 0.0))
    with pytest.raises(ValueError, match="3 numbers"):
        b.hold(("a", 1, 2))


def test_parameter_values_convert_to_the_nodes_types():
    require_ros()
    import foxglove
    from dps_tools.live_params import native, split_name, to_foxglove, to_ros
    from rcl_interfaces.msg import ParameterType as T
    v = to_ros(1, T.PARAMETER_DOUBLE)
    assert v.type == T.PARAMETER_DOUBLE and v.double_value == 1.0
    v = to_ros([1, 2.5, 3], T.PARAMETER_DOUBLE_ARRAY)
    assert v.type == T.PARAMETER_DOUBLE_ARRAY and list(v.double_array_value) == [1.0, 2.5, 3.0]
    assert to_ros(2.0, T.PARAMETER_INTEGER).integer_value == 2
    assert to_ros("x", T.PARAMETER_DOUBLE).type == T.PARAMETER_STRING   # the node refuses it
    p = to_foxglove("/n.kappa", to_ros(1, T.PARAMETER_DOUBLE))
    assert p.type == foxglove.ParameterType.Float64 and p.get_value() == 1.0
    assert native(to_ros([True, False], T.PARAMETER_BOOL_ARRAY)) == [True, False]
    assert split_name("/ns/rafc_node.environment.hs") == ("/ns/rafc_node", "environment.hs")
    for bad in ("kappa", "/rafc_node", "rafc_node.kappa"):
        with pytest.raises(ValueError, match="expected /<node>.<parameter>"):
            split_name(bad)


def test_the_layout_file_is_the_generated_one_and_plots_existing_fields():
    from dps_common.topics import SUITE_TOPICS
    from dps_tools import foxglove_layout, scene
    assert (REPO / "docs" / "foxglove" / "dps.json").read_text() == foxglove_layout.text(), \
        "regenerate: python -m dps_tools.foxglove_layout"
    json.loads(foxglove_layout.text())
    types = {"/" + k.lstrip("/"): v[0] for k, v in SUITE_TOPICS.items()} | scene.SCENE_TYPES
    store = scene.store()
    for path in foxglove_layout.series():
        topic, _, fields = path.partition(".")
        msgtype = types[topic]
        for part in fields.split("."):
            name = part.split("[")[0]
            fields_of = dict((f[0], f[1]) for f in store.fielddefs[msgtype][1])
            assert name in fields_of, (path, name)
            node, detail = fields_of[name]
            assert ("[" in part) == (node.name in ("ARRAY", "SEQUENCE")), path
            msgtype = detail if node.name == "NAME" else None
