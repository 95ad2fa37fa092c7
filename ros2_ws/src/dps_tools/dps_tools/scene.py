"""The 3D scene of a run for Foxglove, built from its messages (pure: rosbags, numpy).

    builder = SceneBuilder(layout=None, vessel=None)
    builder.feed(topic, data, log_time_ns) -> [(scene topic, CDR bytes, log_time_ns), ...]

``feed`` takes the CDR bytes of a suite topic (state, reference, path, thrusters/state; any
other topic gives nothing) and returns the scene messages it implies, ROS 2 CDR of the
foxglove_msgs types (SCENE_TYPES, definitions in FOXGLOVE_MSGS), so the live server and a
rosbag2 bag carry the same bytes with ros2msg schemas (``definition``), and a bag that holds
them stays all-CDR (rosbag2 plays a bag only when every topic has one serialization format).

- TRANSFORMS (foxglove_msgs/FrameTransforms): VIEW_FRAME (ENU) -> EARTH_FRAME (NED,
  marine.NED_IN_ENU) with every state; EARTH_FRAME -> BODY_FRAME (x, y, psi of the state);
  EARTH_FRAME -> DESIRED_FRAME (eta_d of the reference).
- ENTITIES (foxglove_msgs/SceneUpdate): ``hull`` (the outline, length x beam of the vessel
  file, in BODY_FRAME) and ``desired`` (the same outline in DESIRED_FRAME), frame-locked and
  sent again every REPEAT_S of simulated time (a viewer seeking in a bag finds them);
  ``footprint`` (circle of dps_eval.station.FOOTPRINT_RADIUS_M posed at the reference's
  target, EARTH_FRAME) whenever the target moves, and with them; ``path`` (the waypoints: line,
  spheres, labels); ``thrusters`` (one arrow per thruster at its position in BODY_FRAME,
  along its force, length THRUST_ARROW_M at T_max) with every thrusters/state.
- ERRORS (geometry_msgs/Vector3Stamped, EARTH_FRAME): the pose error of step k, eta - eta_d
  (x m, y m, psi rad wrapped) of state k and reference k, once both are in (plots).
Stamps are the messages' own (simulated time).
"""
import math
import struct

import numpy as np
from dps_bag.typestore import dps_msg_definitions
from dps_common import topics
from dps_common.marine import NED_IN_ENU, wrap_angle, yaw_to_quaternion
from dps_common.thrusters import load_layout
from dps_common.vessel import default_vessel
from dps_eval.station import FOOTPRINT_RADIUS_M
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

TRANSFORMS = "/scene/transforms"
ENTITIES = "/scene/entities"
ERRORS = "/scene/errors"
DESIRED_FRAME = "desired_fsd"   # the reference pose eta_d, body-like axes (FSD)
SCENE_TYPES = {TRANSFORMS: "foxglove_msgs/msg/FrameTransforms",
               ENTITIES: "foxglove_msgs/msg/SceneUpdate",
               ERRORS: "geometry_msgs/msg/Vector3Stamped"}
REPEAT_S = 5.0          # static entities again after this much simulated time
THRUST_ARROW_M = 20.0   # arrow length of a thruster at full thrust
CIRCLE_POINTS = 72

#: The foxglove_msgs definitions the scene uses (field for field as the ROS package has them).
FOXGLOVE_MSGS = {
    "Color": "float64 r\nfloat64 g\nfloat64 b\nfloat64 a\n",
    "KeyValuePair": "string key\nstring value\n",
    "FrameTransform": "builtin_interfaces/Time timestamp\nstring parent_frame_id\n"
                      "string child_frame_id\ngeometry_msgs/Vector3 translation\n"
                      "geometry_msgs/Quaternion rotation\n",
    "FrameTransforms": "foxglove_msgs/FrameTransform[] transforms\n",
    "ArrowPrimitive": "geometry_msgs/Pose pose\nfloat64 shaft_length\nfloat64 shaft_diameter\n"
                      "float64 head_length\nfloat64 head_diameter\nfoxglove_msgs/Color color\n",
    "CubePrimitive": "geometry_msgs/Pose pose\ngeometry_msgs/Vector3 size\n"
                     "foxglove_msgs/Color color\n",
    "SpherePrimitive": "geometry_msgs/Pose pose\ngeometry_msgs/Vector3 size\n"
                       "foxglove_msgs/Color color\n",
    "CylinderPrimitive": "geometry_msgs/Pose pose\ngeometry_msgs/Vector3 size\n"
                         "float64 bottom_scale\nfloat64 top_scale\nfoxglove_msgs/Color color\n",
    "LinePrimitive": "uint8 LINE_STRIP=0\nuint8 LINE_LOOP=1\nuint8 LINE_LIST=2\nuint8 type\n"
                     "geometry_msgs/Pose pose\nfloat64 thickness\nbool scale_invariant\n"
                     "geometry_msgs/Point[] points\nfoxglove_msgs/Color color\n"
                     "foxglove_msgs/Color[] colors\nuint32[] indices\n",
    "TriangleListPrimitive": "geometry_msgs/Pose pose\ngeometry_msgs/Point[] points\n"
                             "foxglove_msgs/Color color\nfoxglove_msgs/Color[] colors\n"
                             "uint32[] indices\n",
    "TextPrimitive": "geometry_msgs/Pose pose\nbool billboard\nfloat64 font_size\n"
                     "bool scale_invariant\nfoxglove_msgs/Color color\nstring text\n",
    "ModelPrimitive": "geometry_msgs/Pose pose\ngeometry_msgs/Vector3 scale\n"
                      "foxglove_msgs/Color color\nbool override_color\nstring url\n"
                      "string media_type\nuint8[] data\n",
    "SceneEntityDeletion": "builtin_interfaces/Time timestamp\nuint8 MATCHING_ID=0\n"
                           "uint8 ALL=1\nuint8 type\nstring id\n",
    "SceneEntity": "builtin_interfaces/Time timestamp\nstring frame_id\nstring id\n"
                   "builtin_interfaces/Duration lifetime\nbool frame_locked\n"
                   "foxglove_msgs/KeyValuePair[] metadata\nfoxglove_msgs/ArrowPrimitive[] arrows\n"
                   "foxglove_msgs/CubePrimitive[] cubes\nfoxglove_msgs/SpherePrimitive[] spheres\n"
                   "foxglove_msgs/CylinderPrimitive[] cylinders\n"
                   "foxglove_msgs/LinePrimitive[] lines\n"
                   "foxglove_msgs/TriangleListPrimitive[] triangles\n"
                   "foxglove_msgs/TextPrimitive[] texts\nfoxglove_msgs/ModelPrimitive[] models\n",
    "SceneUpdate": "foxglove_msgs/SceneEntityDeletion[] deletions\n"
                   "foxglove_msgs/SceneEntity[] entities\n",
}

_STORE = None


def store():
    """Return the rosbags typestore of the scene: ROS 2 Jazzy, dps_msgs and FOXGLOVE_MSGS."""
    global _STORE
    if _STORE is None:
        s = get_typestore(Stores.ROS2_JAZZY)
        types = {}
        for name, text in dps_msg_definitions().items():
            types.update(get_types_from_msg(text, name))
        for name, text in FOXGLOVE_MSGS.items():
            types.update(get_types_from_msg(text, f"foxglove_msgs/msg/{name}"))
        s.register(types)
        _STORE = s
    return _STORE


def definition(msgtype):
    """Return the ros2msg definition text of a scene type (rosbag2's concatenated form)."""
    return store().generate_msgdef(msgtype, ros_version=2)[0]


def hull_outline(length, beam):
    """Return the closed outline (n, 2) of a ``length`` x ``beam`` m hull, body frame (m).

    A drawing: transom at -length/2, parallel sides, a bow rounded over the fore quarter.
    """
    half, b = 0.5 * length, 0.5 * beam
    bow = [(half - 0.25 * length * (1.0 - math.sin(a)), b * math.cos(a))
           for a in np.linspace(0.0, 0.5 * math.pi, 7)]
    starboard = [(-half, b)] + bow
    port = [(x, -y) for x, y in reversed(starboard[:-1])]
    return np.array(starboard + port)


def read_stamped(data, count):
    """Return (sec, nanosec, step, count doubles) of a message laid out as VesselState.

    Header, uint64 step, then float64 fields (VesselState: eta, nu, tau; Reference: eta_d,
    eta_d_dot, eta_target): read from the CDR bytes at their offsets (little endian, CDR
    alignment from the end of the 4-byte encapsulation header), without building a message.
    """
    mv = memoryview(data)
    if bytes(mv[:2]) != b"\x00\x01":
        raise ValueError("not little-endian CDR")
    sec, nanosec, n = _U3.unpack_from(mv, 4)
    step_at = 4 + _align(12 + n, 8)
    step = _U64.unpack_from(mv, step_at)[0]
    return sec, nanosec, step, struct.unpack_from(f"<{count}d", mv, step_at + 8)


def _align(offset, size):
    return (offset + size - 1) // size * size


class CdrTemplate:
    """CDR bytes of one message of a fixed shape, numeric slots packed in (the fast path).

    ``make(values)`` builds the rosbags message of ``msgtype`` from the slot values; the
    template serializes it once with a distinct sentinel per slot (``kinds``: struct codes
    'd', 'i', 'I'), finds where each one lands and ``pack(values)`` writes new values there.
    The bytes equal rosbags' serialization of ``make(values)`` (the tests check it).
    """

    def __init__(self, msgtype, make, kinds):
        sentinels = [_sentinel(k, i) for i, k in enumerate(kinds)]
        self.raw = bytes(store().serialize_cdr(make(sentinels), msgtype))
        self.slots = []
        for k, v in zip(kinds, sentinels):
            packed = struct.pack("<" + k, v)
            at = self.raw.find(packed)
            if at < 0 or self.raw.find(packed, at + 1) >= 0:
                raise ValueError(f"{msgtype}: slot {len(self.slots)} not found once")
            self.slots.append((at, _STRUCTS[k]))

    def pack(self, values):
        """CDR bytes with ``values`` in the slots (in the order of ``kinds``)."""
        out = bytearray(self.raw)
        for (at, st), v in zip(self.slots, values):
            st.pack_into(out, at, v)
        return bytes(out)


def _sentinel(kind, i):
    if kind == "d":
        return 1.0e300 * (1.0 + i / 1024.0)
    return (0x7EDC0000 if kind == "i" else 0x3B9A0000) + i


_STRUCTS = {k: struct.Struct("<" + k) for k in "diI"}
_U64, _U3 = struct.Struct("<Q"), struct.Struct("<iII")


class SceneBuilder:
    """Scene messages from a run's messages (see the module docstring); one per stream."""

    def __init__(self, layout=None, vessel=None):
        s = store()
        self.t = s.types
        self._ser, self._de = s.serialize_cdr, s.deserialize_cdr
        v = vessel or default_vessel()
        self.outline = hull_outline(v.length_m, v.beam_m)
        self.layout = layout if layout is not None else load_layout(None)
        self._next_static = None     # simulated time (s) the static entities are due again
        self._target = None          # the footprint's centre (x, y) in the earth frame
        self.warnings = []           # one-line notes (e.g. a thruster state of another layout)
        self._body_tf = self._transforms([(topics.VIEW_FRAME, topics.EARTH_FRAME),
                                          (topics.EARTH_FRAME, topics.BODY_FRAME)])
        self._desired_tf = self._transforms([(topics.EARTH_FRAME, DESIRED_FRAME)])
        self._thrust_tpl = None
        self._error_tpl = self._errors_template()
        self._static_tpl = self._static_template()
        self._footprint_tpl = self._footprint_template()
        self._poses = {}, {}      # step -> (sec, nanosec, eta) of states, eta_d of references
        self._handlers = {  # topic -> (its type, None: the handler reads the bytes, handler)
            "/" + topics.STATE: (None, self._state),
            "/" + topics.REFERENCE: (None, self._reference),
            "/" + topics.PATH: ("nav_msgs/msg/Path", self._path),
            "/" + topics.THRUSTER_STATE: ("dps_msgs/msg/ThrusterState", self._thrusters)}

    # -- the input
    def feed(self, topic, data, log_time):
        """Return the scene messages [(topic, bytes, log_time_ns)] of one message of ``topic``."""
        entry = self._handlers.get(topic if topic.startswith("/") else "/" + topic)
        if entry is None:
            return []
        msgtype, handler = entry
        msg = data if msgtype is None else self._de(data, msgtype)
        return [(t, bytes(b), log_time) for t, b in handler(msg)]

    def _state(self, data):
        sec, nanosec, step, (x, y, psi) = read_stamped(data, 3)
        out = [(TRANSFORMS, self._body_tf.pack((sec, nanosec, 0.0, 0.0, *NED_IN_ENU,
                                                sec, nanosec, x, y, *yaw_to_quaternion(psi))))]
        out += self._error(0, step, (sec, nanosec, (x, y, psi)))
        t = sec + 1e-9 * nanosec
        if self._next_static is None or t >= self._next_static:
            self._next_static = t + REPEAT_S
            out.append((ENTITIES, self._static_tpl.pack((sec, nanosec, sec, nanosec))))
            if self._target is not None:
                out.append((ENTITIES, self._footprint_tpl.pack((sec, nanosec, *self._target))))
        return out

    def _reference(self, data):
        sec, nanosec, step, values = read_stamped(data, 9)
        x, y, psi = values[:3]
        out = [(TRANSFORMS, self._desired_tf.pack((sec, nanosec, x, y,
                                                   *yaw_to_quaternion(psi))))]
        out += self._error(1, step, (sec, nanosec, values[:3]))
        target = values[6:8]
        if target != self._target:
            self._target = target
            out.append((ENTITIES, self._footprint_tpl.pack((sec, nanosec, *target))))
        return out

    def _error(self, side, step, pose):
        """Return the ERRORS message of ``step`` once its state (0) and reference (1) are in."""
        mine, other = self._poses[side], self._poses[1 - side]
        if step in mine:             # a repeat (a resent state, a replayed reference)
            return []
        mine[step] = pose
        for book in self._poses:     # keep the last few steps only
            for k in [k for k in book if k < step - 8]:
                del book[k]
        if step not in other:
            return []
        (sec, nanosec, eta), eta_d = self._poses[0][step], self._poses[1][step][2]
        e = (eta[0] - eta_d[0], eta[1] - eta_d[1], wrap_angle(eta[2] - eta_d[2]))
        return [(ERRORS, self._error_tpl.pack((sec, nanosec, *e)))]

    def _errors_template(self):
        t = self.t

        def make(v):
            return t["geometry_msgs/msg/Vector3Stamped"](
                header=t["std_msgs/msg/Header"](stamp=self._time(v[0], v[1]),
                                                frame_id=topics.EARTH_FRAME),
                vector=t["geometry_msgs/msg/Vector3"](x=v[2], y=v[3], z=v[4]))
        return CdrTemplate(SCENE_TYPES[ERRORS], make, "iIddd")

    def _time(self, sec, nanosec):
        return self.t["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec)

    def _path(self, m):
        pts = [(p.pose.position.x, p.pose.position.y) for p in m.poses]
        return [(ENTITIES, self._update([self._path_entity(m.header.stamp, pts)]))] if pts \
            else []

    def _thrusters(self, m):
        lay = self.layout
        if tuple(m.name) != tuple(lay.names):
            note = (f"thrusters/state names {list(m.name)} are not those of the layout "
                    f"{lay.source or lay.name}: no thruster arrows")
            if note not in self.warnings:
                self.warnings.append(note)
            return []
        if self._thrust_tpl is None:
            self._thrust_tpl = self._thrust_template()
        values = [m.header.stamp.sec, m.header.stamp.nanosec]
        for i in range(lay.m):
            thrust = float(m.thrust[i]) if math.isfinite(m.thrust[i]) else 0.0
            angle = float(m.angle[i]) + (math.pi if thrust < 0.0 else 0.0)
            length = THRUST_ARROW_M * min(abs(thrust) / float(lay.T_max[i]), 1.5)
            values += [*yaw_to_quaternion(angle)[2:], 0.75 * length, 0.25 * length,
                       *(_ON if m.available[i] else _OFF)]
        return [(ENTITIES, self._thrust_tpl.pack(values))]

    def _thrust_template(self):
        """Return the thrusters' SceneUpdate template: one arrow per thruster.

        Slots: stamp, then per arrow the yaw quaternion (z, w), shaft and head length and
        colour (r, g, b, a).
        """
        lay = self.layout

        def make(v):
            arrows = []
            for i in range(lay.m):
                z, w, shaft, head, r, g, b, a = v[2 + 8 * i:10 + 8 * i]
                arrow = self._arrow((float(lay.x[i]), float(lay.y[i])), 0.0, 1.0, (r, g, b, a))
                arrow.pose.orientation.z, arrow.pose.orientation.w = z, w
                arrow.shaft_length, arrow.head_length = shaft, head
                arrows.append(arrow)
            entity = self._entity(self._time(v[0], v[1]), topics.BODY_FRAME, "thrusters",
                                  frame_locked=True, arrows=arrows)
            return self.t["foxglove_msgs/msg/SceneUpdate"](deletions=[], entities=[entity])
        return CdrTemplate(SCENE_TYPES[ENTITIES], make, "iI" + "d" * 8 * lay.m)

    # -- entities
    def _static_template(self):
        """Return the SceneUpdate template of the hull and the desired outline (slots: stamps)."""
        def make(v):
            return self.t["foxglove_msgs/msg/SceneUpdate"](deletions=[], entities=[
                self._entity(self._time(v[0], v[1]), topics.BODY_FRAME, "hull",
                             frame_locked=True, lines=[self._line(
                                 self.outline, (0.1, 0.4, 0.9, 1.0), 0.6, loop=True)]),
                self._entity(self._time(v[2], v[3]), DESIRED_FRAME, "desired",
                             frame_locked=True, lines=[self._line(
                                 self.outline, (0.1, 0.8, 0.3, 0.8), 0.3, loop=True)])])
        return CdrTemplate(SCENE_TYPES[ENTITIES], make, "iIiI")

    def _footprint_template(self):
        """Return the footprint's SceneUpdate template: a circle posed at (x, y).

        Slots: stamp, x, y.
        """
        a = np.linspace(0.0, 2.0 * math.pi, CIRCLE_POINTS, endpoint=False)
        circle = np.column_stack((FOOTPRINT_RADIUS_M * np.cos(a), FOOTPRINT_RADIUS_M * np.sin(a)))

        def make(v):
            line = self._line(circle, (0.9, 0.7, 0.1, 0.9), 0.3, loop=True)
            line.pose = self._pose((v[2], v[3]), 0.0)
            entity = self._entity(self._time(v[0], v[1]), topics.EARTH_FRAME, "footprint",
                                  lines=[line])
            return self.t["foxglove_msgs/msg/SceneUpdate"](deletions=[], entities=[entity])
        return CdrTemplate(SCENE_TYPES[ENTITIES], make, "iIdd")

    def _path_entity(self, time, pts):
        t = self.t
        line = self._line(np.array(pts), (0.6, 0.6, 0.6, 0.8), 0.3, loop=False)
        spheres = [t["foxglove_msgs/msg/SpherePrimitive"](
            pose=self._pose((x, y), 0.0), size=t["geometry_msgs/msg/Vector3"](x=2.0, y=2.0, z=2.0),
            color=self._color((0.6, 0.6, 0.6, 0.9))) for x, y in pts]
        texts = [t["foxglove_msgs/msg/TextPrimitive"](
            pose=self._pose((x, y), 0.0), billboard=True, font_size=14.0, scale_invariant=True,
            color=self._color((0.9, 0.9, 0.9, 1.0)), text=f"WP{i}")
            for i, (x, y) in enumerate(pts)]
        return self._entity(time, topics.EARTH_FRAME, "path", lines=[line], spheres=spheres,
                            texts=texts)

    # -- messages
    def _transforms(self, frames):
        """Return the FrameTransforms template of (parent, child) frames.

        Slots per transform: stamp (sec, nanosec), x, y, rotation (x, y, z, w).
        """
        t = self.t

        def make(v):
            rows = [v[8 * i:8 * i + 8] for i in range(len(frames))]
            return t["foxglove_msgs/msg/FrameTransforms"](transforms=[
                t["foxglove_msgs/msg/FrameTransform"](
                    timestamp=self._time(r[0], r[1]), parent_frame_id=parent,
                    child_frame_id=child,
                    translation=t["geometry_msgs/msg/Vector3"](x=r[2], y=r[3], z=0.0),
                    rotation=t["geometry_msgs/msg/Quaternion"](x=r[4], y=r[5], z=r[6], w=r[7]))
                for (parent, child), r in zip(frames, rows)])
        return CdrTemplate(SCENE_TYPES[TRANSFORMS], make, "iIdddddd" * len(frames))

    def _update(self, entities):
        msg = self.t["foxglove_msgs/msg/SceneUpdate"](deletions=[], entities=entities)
        return self._ser(msg, SCENE_TYPES[ENTITIES])

    def _entity(self, time, frame, name, frame_locked=False, **primitives):
        t = self.t
        kinds = ("arrows", "cubes", "spheres", "cylinders", "lines", "triangles", "texts",
                 "models")
        return t["foxglove_msgs/msg/SceneEntity"](
            timestamp=time, frame_id=frame, id=name,
            lifetime=t["builtin_interfaces/msg/Duration"](sec=0, nanosec=0),
            frame_locked=frame_locked, metadata=[], **{k: primitives.get(k, []) for k in kinds})

    def _line(self, pts, rgba, thickness, loop):
        t = self.t
        return t["foxglove_msgs/msg/LinePrimitive"](
            type=1 if loop else 0, pose=self._pose((0.0, 0.0), 0.0), thickness=thickness,
            scale_invariant=False,
            points=[t["geometry_msgs/msg/Point"](x=float(x), y=float(y), z=0.0) for x, y in pts],
            color=self._color(rgba), colors=[], indices=np.zeros(0, dtype=np.uint32))

    def _arrow(self, xy, angle, length, rgba):
        return self.t["foxglove_msgs/msg/ArrowPrimitive"](
            pose=self._pose(xy, angle), shaft_length=0.75 * length, shaft_diameter=1.0,
            head_length=0.25 * length, head_diameter=2.5, color=self._color(rgba))

    def _pose(self, xy, yaw):
        t = self.t
        q = yaw_to_quaternion(yaw)
        return t["geometry_msgs/msg/Pose"](
            position=t["geometry_msgs/msg/Point"](x=float(xy[0]), y=float(xy[1]), z=0.0),
            orientation=t["geometry_msgs/msg/Quaternion"](x=q[0], y=q[1], z=q[2], w=q[3]))

    def _color(self, rgba):
        r, g, b, a = rgba
        return self.t["foxglove_msgs/msg/Color"](r=r, g=g, b=b, a=a)


_ON, _OFF = (0.9, 0.3, 0.1, 0.9), (0.5, 0.5, 0.5, 0.9)   # thruster arrows: available or not
