"""Thruster layouts: what each thruster is, where it sits and what it can give (pure).

Shared by the plant (dps_sim.thrusters integrates the thrusters' dynamics) and the thrust
allocation (dps_control.allocation), so both read one description, from one YAML file a
user can replace (``thrusters_file``; default: the layout of the suite's vessel file,
dps_common/config/northern_clipper.yaml, whose ``thruster_layout`` a vessel file holds).

Per thruster i (body FSD frame, origin at the point the vessel's M and D refer to):

- ``type``: ``tunnel`` (force along +y for positive thrust), ``main`` (fixed propeller,
  force along +x) or ``azimuth`` (force along the angle alpha from +x towards +y, alpha
  within [alpha_min_deg, alpha_max_deg], turned at most ``slew_deg_s``; unidirectional:
  thrust >= 0, the angle gives the direction);
- position ``x``, ``y`` (m), thrust coefficient ``K`` (N/rpm^2), ``n_max`` (rpm), propeller
  speed time constant ``T_n`` (s): thrust ``T = K n |n|``, ``T_max = K n_max^2``;
- force of thrust T at angle alpha: ``T (cos a, sin a, x sin a - y cos a)`` (X N, Y N,
  N N*m), i.e. the column of the configuration matrix B(alpha) times T.

Every error is a ValueError whose message is one line naming the file, the thruster and
the bad value.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from dps_common import schema
from dps_common.datafiles import DEFAULT_VESSEL_FILE, config_path
from dps_common.schema import setting

__all__ = ["TYPES", "ThrusterConfig", "ThrusterLayout", "ThrusterFileSettings",
           "default_layout_path", "load_layout", "layout_from_mapping", "force_matrix",
           "thrust_from_rpm", "rpm_from_thrust"]

TYPES = ("tunnel", "main", "azimuth")
#: Fixed force direction of the fixed types (rad from body +x towards +y).
FIXED_ANGLE = {"tunnel": 0.5 * math.pi, "main": 0.0}


@dataclass
class ThrusterConfig:
    """One thruster (an entry of a layout file's ``thrusters:`` list)."""

    name: str = setting("thruster", "name shown in logs, plots and thrusters/state")
    type: str = setting("tunnel", "kind of thruster", choices=TYPES)
    x: float = setting(0.0, "position, forward of the reference point (body x)", "m",
                       min=-1000.0, max=1000.0)
    y: float = setting(0.0, "position, to starboard of the reference point (body y)", "m",
                       min=-1000.0, max=1000.0)
    K: float = setting(1.0, "thrust coefficient: T = K n |n|", "N/rpm^2", above=0.0,
                       max=1.0e6)
    n_max: float = setting(100.0, "largest propeller speed (both directions; azimuth: "
                           "forward only)", "rpm", above=0.0, max=1.0e5)
    T_n: float = setting(1.0, "propeller speed time constant: n_dot = (n_cmd - n) / T_n",
                         "s", above=0.0, max=1000.0)
    alpha_min_deg: float = setting(-180.0, "azimuth: smallest angle (from +x towards +y)",
                                   "deg", min=-360.0, max=360.0)
    alpha_max_deg: float = setting(180.0, "azimuth: largest angle", "deg", min=-360.0,
                                   max=360.0)
    slew_deg_s: float = setting(10.0, "azimuth: largest turning rate", "deg/s", above=0.0,
                                max=1000.0)
    alpha0_deg: float = setting(0.0, "azimuth: angle at the start of a run", "deg",
                                min=-360.0, max=360.0)

    def check(self):
        """Azimuth angles: alpha_min < alpha_max, a range of at most 180 deg or a full turn."""
        if self.type != "azimuth":
            return
        lo, hi = self.alpha_min_deg, self.alpha_max_deg
        if not lo < hi:
            raise schema.SettingError(type(self).__name__, "alpha_min_deg", lo,
                                      f"must be < alpha_max_deg = {hi:g}")
        if 180.0 < hi - lo < 360.0:
            raise schema.SettingError(type(self).__name__, "alpha_max_deg", hi,
                                      f"the range {lo:g} .. {hi:g} deg must span at most "
                                      f"180 deg (a convex force sector) or a full 360 deg")
        if not lo <= self.alpha0_deg <= hi:
            raise schema.SettingError(type(self).__name__, "alpha0_deg", self.alpha0_deg,
                                      f"must lie in [{lo:g}, {hi:g}] deg")

    @property
    def T_max(self):
        """Largest thrust K n_max^2 (N)."""
        return self.K * self.n_max * self.n_max


@dataclass
class ThrusterFileSettings:
    """Which thruster layout a node uses (plant_node, thrust_allocator, the tools)."""

    thrusters_file: str = setting("", "YAML file of the thruster layout ('' = the Northern "
                                  "Clipper default of dps_common)")


class ThrusterLayout:
    """The thrusters of one vessel, as arrays (m thrusters).

    Attributes: ``name``, ``source`` (file), ``thrusters`` (tuple of ThrusterConfig),
    ``names``, ``types``; arrays (m,): ``x``, ``y``, ``K``, ``n_max``, ``T_n``, ``T_max``
    (N), ``azimuth`` (bool), ``fixed_angle`` (rad; NaN for azimuths), ``alpha_min``,
    ``alpha_max``, ``slew`` (rad, rad/s; azimuths), ``full_turn`` (bool: range of 360 deg),
    ``alpha0`` (rad: initial angle, the fixed angle of fixed thrusters), ``n_min`` (rpm:
    -n_max, 0 for azimuths).
    """

    def __init__(self, thrusters, name="", source=""):
        self.thrusters = tuple(thrusters)
        if not self.thrusters:
            raise ValueError(f"{source or 'thruster layout'}: no thrusters")
        self.name, self.source = str(name), str(source)
        t = self.thrusters
        self.m = len(t)
        self.names = tuple(c.name for c in t)
        self.types = tuple(c.type for c in t)
        f = np.array
        self.x, self.y = f([c.x for c in t]), f([c.y for c in t])
        self.K, self.n_max, self.T_n = f([c.K for c in t]), f([c.n_max for c in t]), f(
            [c.T_n for c in t])
        self.T_max = self.K * self.n_max * self.n_max
        self.azimuth = f([c.type == "azimuth" for c in t], dtype=bool)
        self.fixed_angle = f([FIXED_ANGLE.get(c.type, math.nan) for c in t])
        self.alpha_min = np.radians([c.alpha_min_deg for c in t])
        self.alpha_max = np.radians([c.alpha_max_deg for c in t])
        self.slew = np.radians([c.slew_deg_s for c in t])
        self.full_turn = self.azimuth & (self.alpha_max - self.alpha_min >= 2 * math.pi - 1e-12)
        self.alpha0 = np.where(self.azimuth, np.radians([c.alpha0_deg for c in t]),
                               self.fixed_angle)
        self.n_min = np.where(self.azimuth, 0.0, -self.n_max)
        tunnel = np.array([c.type == "tunnel" for c in t])
        self._cos = np.where(tunnel, 0.0, 1.0)       # exact directions of fixed thrusters
        self._sin = np.where(tunnel, 1.0, 0.0)
        for a in (self.x, self.y, self.K, self.n_max, self.T_n, self.T_max, self.azimuth,
                  self.fixed_angle, self.alpha_min, self.alpha_max, self.slew,
                  self.full_turn, self.alpha0, self.n_min):
            a.setflags(write=False)

    def __len__(self):
        return self.m

    def force_matrix(self, alpha):
        """B(alpha): the (..., 3, m) configuration matrix for angles alpha (..., m), rad.

        Columns of fixed thrusters are exact ((0, 1, x) tunnel, (1, 0, -y) main) whatever
        alpha holds for them.
        """
        alpha = np.asarray(alpha, dtype=float)
        c = np.where(self.azimuth, np.cos(alpha), self._cos)
        s = np.where(self.azimuth, np.sin(alpha), self._sin)
        return np.stack((c, s, self.x * s - self.y * c), axis=-2)

    def capacity(self):
        """Sum over thrusters of |B_ji| T_max_i per DOF j at the initial angles (N, N, N*m).

        For fixed thrusters the largest |tau_j| any combination gives; a crude per-DOF
        scale for azimuths (taken at their best angle per DOF).
        """
        B = np.abs(self.force_matrix(self.alpha0))
        if self.azimuth.any():
            lever = np.hypot(self.x, self.y)
            best = np.stack([np.ones(self.m), np.ones(self.m), lever])
            B = np.where(self.azimuth[None, :], best, B)
        return B @ self.T_max

    def describe(self):
        """Return one line per thruster (for logs)."""
        rows = []
        for i, c in enumerate(self.thrusters):
            extra = (f", alpha {c.alpha_min_deg:g}..{c.alpha_max_deg:g} deg at "
                     f"{c.slew_deg_s:g} deg/s" if c.type == "azimuth" else "")
            rows.append(f"#{i} {c.name} ({c.type}) at x={c.x:g} m, y={c.y:g} m: K={c.K:g} "
                        f"N/rpm^2, n_max={c.n_max:g} rpm, T_max={c.T_max / 1e3:.0f} kN, "
                        f"T_n={c.T_n:g} s{extra}")
        return rows


def force_matrix(x, y, alpha):
    """Columns (cos a, sin a, x sin a - y cos a) for thrusters at (x, y) and angles alpha.

    Shapes: x, y (m,), alpha (..., m) rad; returns (..., 3, m).
    """
    alpha = np.asarray(alpha, dtype=float)
    c, s = np.cos(alpha), np.sin(alpha)
    return np.stack((c, s, x * s - y * c), axis=-2)


def thrust_from_rpm(K, n):
    """Thrust K n |n| (N) of propeller speed n (rpm)."""
    n = np.asarray(n, dtype=float)
    return K * n * np.abs(n)


def rpm_from_thrust(K, T):
    """Propeller speed sign(T) sqrt(|T| / K) (rpm) giving thrust T (N)."""
    T = np.asarray(T, dtype=float)
    return np.sign(T) * np.sqrt(np.abs(T) / K)


def default_layout_path():
    """Path of the file of the default layout: the suite's vessel file (dps_common.vessel)."""
    return config_path(DEFAULT_VESSEL_FILE)


def layout_from_mapping(data, source="<layout>"):
    """Build a ThrusterLayout from a mapping ``{name:, thrusters: [ {...}, ... ]}``."""
    if not isinstance(data, dict):
        raise ValueError(f"{source}: must be a mapping with a 'thrusters' list")
    unknown = [k for k in data if k not in ("name", "thrusters", "source", "notes")]
    if unknown:
        raise ValueError(f"{source}: unknown key {unknown[0]!r} (keys: name, thrusters, "
                         f"source, notes)")
    entries = data.get("thrusters")
    if not isinstance(entries, list) or not entries:
        raise ValueError(f"{source}: 'thrusters' must be a non-empty list of thrusters")
    out = []
    for i, entry in enumerate(entries):
        where = f"{source}: thrusters[{i}]"
        if not isinstance(entry, dict):
            raise ValueError(f"{where} = {entry!r}: must be a mapping of thruster settings")
        try:
            out.append(schema.from_mapping(ThrusterConfig, entry,
                                           owner=f"thrusters[{i}]"))
        except schema.SettingError as exc:
            raise ValueError(f"{source}: {exc}") from None
    names = [c.name for c in out]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ValueError(f"{source}: thruster name {dup[0]!r} is used twice")
    return ThrusterLayout(out, name=str(data.get("name", "")), source=source)


def load_layout(path=None):
    """Load a layout file, or a vessel file's layout (YAML); None or '' loads the default."""
    path = Path(path) if path else default_layout_path()
    try:
        text = path.read_text()
    except OSError as exc:
        raise ValueError(f"{path}: cannot read the thruster layout ({exc.strerror})") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ValueError(f"{path}: not valid YAML ({' '.join(str(exc).split())})") from None
    if isinstance(data, dict) and "thruster_layout" in data:    # a vessel file
        data = data["thruster_layout"]
    return layout_from_mapping(data, str(path))
