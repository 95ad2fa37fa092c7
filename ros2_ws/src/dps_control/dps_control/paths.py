"""Waypoint tables (paper Tables 3 and 5) and a CSV/YAML path loader (spec section 5).

Pure core: numpy, pyyaml and the standard library. A path table is a float array (N, 4) with
columns ``time_s, x_m, y_m, psi_rad``; times strictly increase and the first row is at
t = 0 (the initial pose). Row k is the active target from ``time_s[k]`` until
``time_s[k+1]``; the last row until the schedule's ``end_time``.

Files use degrees for the heading:

- CSV: header ``time_s,x_m,y_m,psi_deg`` then one waypoint per line (blank lines and lines
  starting with ``#`` are ignored);
- YAML: a list of mappings ``{time_s, x_m, y_m, psi_deg}``, or a mapping with such a list
  under ``waypoints``.

Every loader error is a ``PathError`` (a ValueError) whose message is one line
``<file>:<line>: <what>``.
"""
from __future__ import annotations

import csv
import io
import math
import os
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import yaml
from dps_common import yamlio
from dps_common.schema import SettingError, setting

from . import reference_kernels as rk
from .reference import ReferenceModel

__all__ = ["PathError", "PathConfig", "COLUMNS", "FILE_COLUMNS", "TAIL_S", "case1_path",
           "case2_path", "case3_path", "CASE3_HEADING_DEG", "CASE3_DURATION_S", "case_path",
           "case_duration", "validate_table", "load_path", "save_path",
           "PathSchedule", "ReferenceSample", "ReferenceGenerator", "reference_trajectory",
           "reference_arrays"]

COLUMNS = ("time_s", "x_m", "y_m", "psi_rad")
FILE_COLUMNS = ("time_s", "x_m", "y_m", "psi_deg")
#: Time the last waypoint is held before a case ends (s).
TAIL_S = 300.0


class PathError(ValueError):
    """Invalid waypoint file or table; message ``<file>:<line>: <what>``."""


@dataclass
class PathConfig:
    """Which path a run follows: a case of the paper or a file, and its tail."""

    path: str = setting("case1", "path: case1 (paper Table 3), case2 (Table 5), case3 "
                        "(hold one pose: single-failure station keeping), case4 (the same "
                        "pose) or file", choices=("case1", "case2", "case3", "case4", "file"))
    path_file: str = setting("", "CSV or YAML path file (time_s, x_m, y_m, psi_deg), with "
                             "path:=file")
    tail_s: float = setting(TAIL_S, "time after the last waypoint until the path is "
                            "finished", "s", min=0.0, max=1.0e6)

    def check(self):
        """Require path_file for a file path."""
        if self.path == "file" and not self.path_file:
            raise SettingError(type(self).__name__, "path_file", self.path_file,
                               "give a CSV/YAML file with path:=file")

    def table(self):
        """Return the path table (N, 4) this config names (PathError for a bad file)."""
        return load_path(self.path_file) if self.path == "file" else case_path(self.path)


# --------------------------------------------------------------------------- paper tables
def case1_path():
    """Return paper Table 3 with its start row as a (29, 4) array.

    The start row is (0 m, 0 m, 0 deg) at t = 0, then a waypoint every 5 min (28 steps,
    heading 20 deg) to (0, 0) at 140 min = 8400 s.
    """
    xy = [(10, -10), (20, -20), (30, -30), (40, -40), (50, -50), (60, -60), (70, -70),
          (60, -80), (50, -90), (40, -100), (30, -110), (20, -120), (10, -130), (0, -140),
          (-10, -130), (-20, -120), (-30, -110), (-40, -100), (-50, -90), (-60, -80),
          (-70, -70), (-60, -60), (-50, -50), (-40, -40), (-30, -30), (-20, -20), (-10, -10),
          (0, 0)]
    rows = [(0.0, 0.0, 0.0, 0.0)]
    rows += [(300.0 * (k + 1), x, y, math.radians(20.0)) for k, (x, y) in enumerate(xy)]
    return np.array(rows, dtype=float)


def case2_path():
    """Paper Table 5 with its lost first time column restored (t = 0 ... 60 min).

    The printed table has three column groups at 0-60, 60-120 and 120-180 min; 60 and 120 min
    appear twice and the later row wins: (120, 0) at 60 min and (0, 120) at 120 min. The
    result has 37 rows, t = 0 ... 180 min every 5 min: the start (0, 0, 0 deg) and 36
    waypoint steps at 20 deg.
    """
    g1 = [(0, 0)] + [(5, 0)] + [(x, 0) for x in range(15, 116, 10)]             # 0..60 min
    g2 = [(120, 0)] + [(115 - 10 * i, 5 + 10 * i) for i in range(11)] + [(5, 115)]  # 60..120
    g3 = [(0, 120)] + [(5, 120)] + [(x, 120) for x in range(15, 116, 10)]       # 120..180 min
    rows = {}
    for t0, group in ((0, g1), (60, g2), (120, g3)):
        for i, (x, y) in enumerate(group):
            t = 60.0 * (t0 + 5 * i)
            psi = 0.0 if t == 0 else math.radians(20.0)
            rows[t] = (t, float(x), float(y), psi)           # later duplicate wins
    return np.array([rows[t] for t in sorted(rows)], dtype=float)


#: Case 3 (single-failure station keeping): the heading held, the paper's 20 deg, and the
#: run length (the worst single thruster fails at half time, dps_loop.scenario).
CASE3_HEADING_DEG = 20.0
CASE3_DURATION_S = 3600.0


def case3_path():
    """Case 3: one row, hold (0 m, 0 m, 20 deg) from t = 0 (the vessel starts there)."""
    return np.array([(0.0, 0.0, 0.0, math.radians(CASE3_HEADING_DEG))], dtype=float)


def case_path(case):
    """Path table of ``"case1"``, ``"case2"``, ``"case3"`` or ``"case4"`` (case 3's path)."""
    if case == "case1":
        return case1_path()
    if case == "case2":
        return case2_path()
    if case in ("case3", "case4"):
        return case3_path()
    raise ValueError(f"unknown case {case!r}; expected 'case1', 'case2', 'case3' or 'case4'")


def case_duration(case):
    """Run length of a case: last waypoint time plus the 300 s tail (8700 s, 11100 s).

    Cases 3 and 4 hold one pose for CASE3_DURATION_S (3600 s).
    """
    if case in ("case3", "case4"):
        return CASE3_DURATION_S
    return float(case_path(case)[-1, 0] + TAIL_S)


# --------------------------------------------------------------------------- validation
def validate_table(table, source="<table>", lines=None):
    """Check a path table and return it as a float (N, 4) array; raise PathError otherwise.

    ``lines`` optionally gives the source line of every row for the messages.
    """
    try:
        a = np.asarray(table, dtype=float)
    except (TypeError, ValueError):
        raise PathError(f"{source}:1: path table is not numeric") from None
    if a.ndim != 2 or a.shape[1] != 4:
        raise PathError(f"{source}:1: path table must have shape (N, 4), got {a.shape}")
    if a.shape[0] == 0:
        raise PathError(f"{source}:1: path has no waypoints")
    lines = list(range(1, a.shape[0] + 1)) if lines is None else list(lines)
    for i, row in enumerate(a):
        for j, v in enumerate(row):
            if not math.isfinite(v):
                raise PathError(f"{source}:{lines[i]}: {COLUMNS[j]} is {v} (must be finite)")
    if a[0, 0] != 0.0:
        raise PathError(f"{source}:{lines[0]}: first waypoint must be at time_s = 0 "
                        f"(the initial pose), got {a[0, 0]:g}")
    for i in range(1, a.shape[0]):
        if not a[i, 0] > a[i - 1, 0]:
            raise PathError(f"{source}:{lines[i]}: time_s = {a[i, 0]:g} is not greater than "
                            f"the previous {a[i - 1, 0]:g} (times must strictly increase)")
    return a


def _number(source, line, key, value):
    if isinstance(value, bool) or value is None:
        raise PathError(f"{source}:{line}: {key} = {value!r} is not a number")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise PathError(f"{source}:{line}: {key} = {value!r} is not a number") from None
    if not math.isfinite(v):
        raise PathError(f"{source}:{line}: {key} = {value!r} is not finite")
    return v


# --------------------------------------------------------------------------- loaders
def load_path(file):
    """Load a waypoint file (.csv, .yaml/.yml) into a validated (N, 4) table (psi in rad)."""
    file = os.fspath(file)
    try:
        with open(file, "r", encoding="utf-8") as fh:
            text = fh.read()
    except OSError as exc:
        raise PathError(f"{file}:0: cannot read file ({exc.strerror})") from None
    ext = os.path.splitext(file)[1].lower()
    if ext in (".yaml", ".yml"):
        return _load_yaml(file, text)
    if ext == ".csv":
        return _load_csv(file, text)
    raise PathError(f"{file}:0: unknown path file type {ext!r} (use .csv, .yaml or .yml)")


def _load_csv(source, text):
    rows, lines = [], []
    header = None
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        cells = [c.strip() for c in next(csv.reader([line]))]
        if header is None:
            header = cells
            if tuple(header) != FILE_COLUMNS:
                raise PathError(f"{source}:{lineno}: header must be "
                                f"'{','.join(FILE_COLUMNS)}', got '{','.join(header)}'")
            continue
        if len(cells) != 4:
            raise PathError(f"{source}:{lineno}: expected 4 values, got {len(cells)}")
        vals = [_number(source, lineno, k, c) for k, c in zip(FILE_COLUMNS, cells)]
        rows.append(vals)
        lines.append(lineno)
    if header is None:
        raise PathError(f"{source}:1: file is empty (expected header "
                        f"'{','.join(FILE_COLUMNS)}')")
    if not rows:
        raise PathError(f"{source}:{len(text.splitlines()) or 1}: no waypoints after the header")
    return _finish(source, rows, lines)


def _load_yaml(source, text):
    try:
        root = yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        line = mark.line + 1 if mark is not None else 1
        what = getattr(exc, "problem", None) or "invalid YAML"
        raise PathError(f"{source}:{line}: {what}") from None
    if root is None:
        raise PathError(f"{source}:1: file is empty (expected a list of waypoints)")
    seq = root
    if isinstance(root, yaml.MappingNode):
        seq = None
        for knode, vnode in root.value:
            if knode.value == "waypoints":
                seq = vnode
        if seq is None:
            raise PathError(f"{source}:{root.start_mark.line + 1}: mapping has no "
                            f"'waypoints' list")
    if not isinstance(seq, yaml.SequenceNode):
        raise PathError(f"{source}:{seq.start_mark.line + 1}: expected a list of waypoints")
    if not seq.value:
        raise PathError(f"{source}:{seq.start_mark.line + 1}: path has no waypoints")
    rows, lines = [], []
    for item in seq.value:
        line = item.start_mark.line + 1
        if not isinstance(item, yaml.MappingNode):
            raise PathError(f"{source}:{line}: waypoint must be a mapping with keys "
                            f"{', '.join(FILE_COLUMNS)}")
        fields = {}
        for knode, vnode in item.value:
            key = knode.value
            if key not in FILE_COLUMNS:
                raise PathError(f"{source}:{knode.start_mark.line + 1}: unknown key {key!r} "
                                f"(expected {', '.join(FILE_COLUMNS)})")
            if not isinstance(vnode, yaml.ScalarNode):
                raise PathError(f"{source}:{vnode.start_mark.line + 1}: {key} is not a number")
            value = yaml.SafeLoader(io.StringIO("")).construct_object(vnode)
            fields[key] = (_number(source, vnode.start_mark.line + 1, key, value))
        missing = [k for k in FILE_COLUMNS if k not in fields]
        if missing:
            raise PathError(f"{source}:{line}: waypoint misses {', '.join(missing)}")
        rows.append([fields[k] for k in FILE_COLUMNS])
        lines.append(line)
    return _finish(source, rows, lines)


def _finish(source, rows, lines):
    a = np.array(rows, dtype=float)
    a[:, 3] = np.radians(a[:, 3])
    return validate_table(a, source, lines)


def save_path(table, file):
    """Write a table to .csv or .yaml (heading in degrees); ``load_path`` reads it back."""
    a = validate_table(table, os.fspath(file))
    file = os.fspath(file)
    ext = os.path.splitext(file)[1].lower()
    rows = [(float(t), float(x), float(y), float(math.degrees(p))) for t, x, y, p in a]
    if ext == ".csv":
        with open(file, "w", encoding="utf-8", newline="") as fh:
            fh.write(",".join(FILE_COLUMNS) + "\n")
            for r in rows:
                fh.write(",".join(repr(v) for v in r) + "\n")
    elif ext in (".yaml", ".yml"):
        data = {"waypoints": [dict(zip(FILE_COLUMNS, r)) for r in rows]}
        with open(file, "w", encoding="utf-8") as fh:
            yamlio.dump(data, fh)
    else:
        raise PathError(f"{file}:0: unknown path file type {ext!r} (use .csv, .yaml or .yml)")


# --------------------------------------------------------------------------- schedule
class PathSchedule:
    """Piecewise-constant waypoint target: row k is active on [time_s[k], time_s[k+1])."""

    def __init__(self, table, tail_s=TAIL_S):
        self.table = validate_table(table)
        self.times = self.table[:, 0].copy()
        self.tail_s = float(tail_s)
        #: time at which the path is complete (last waypoint time + tail)
        self.end_time = float(self.times[-1] + self.tail_s)

    def __len__(self):
        return self.table.shape[0]

    def index(self, t):
        """Index of the active row at time t (0 before the path starts)."""
        i = int(np.searchsorted(self.times, float(t) + 1e-9, side="right")) - 1
        return max(i, 0)

    def indices(self, t):
        """Index of the active row at each time of the array t (index(), vectorised)."""
        i = np.searchsorted(self.times, np.asarray(t, dtype=float) + 1e-9, side="right") - 1
        return np.maximum(i, 0).astype(np.int64)

    def target(self, t):
        """(eta_target (3,), waypoint_index) active at time t (s)."""
        i = self.index(t)
        return self.table[i, 1:4].copy(), i

    def finished(self, t):
        """Return whether the path is complete at time t (s): t >= end_time."""
        return float(t) >= self.end_time


def reference_trajectory(table, dt, n_steps, **ref_kwargs):
    """Compute the reference of steps 0 .. n_steps-1 for a path table.

    Step k uses the target active at t = k * dt and one ReferenceModel step from the state of
    step k - 1 (the filter starts at rest at the first row's pose unless ``eta0`` is given),
    so the reference of step k is a pure function of k. Returns (eta_d (n, 3),
    eta_d_dot (n, 3), waypoint_index (n,) int).
    """
    eta_d, eta_d_dot, _, idx = reference_arrays(table, dt, n_steps, **ref_kwargs)
    return eta_d, eta_d_dot, idx


def reference_arrays(table, dt, n_steps, tail_s=TAIL_S, **ref_kwargs):
    """Compute the reference of steps 0 .. n_steps-1 in one kernel call.

    Returns (eta_d, eta_d_dot, eta_target (n, 3), waypoint_index (n,) int), the same bits as
    ReferenceGenerator.advance_to gives step by step.
    """
    schedule = PathSchedule(table, tail_s=tail_s)
    ref_kwargs.setdefault("eta0", schedule.table[0, 1:4])
    model = ReferenceModel(dt=dt, **ref_kwargs)
    n = int(n_steps)
    idx = schedule.indices(np.arange(n) * float(dt))
    targets = np.ascontiguousarray(schedule.table[idx, 1:4])
    out = np.empty((n, 6))
    rk.run(model.state, targets, model.settings, model.dt, out, np.zeros((5, 9)))
    return out[:, 0:3].copy(), out[:, 3:6].copy(), targets, idx


class ReferenceSample(NamedTuple):
    """Reference of one step.

    eta_d (m, m, rad), eta_d_dot (m/s, m/s, rad/s), the raw waypoint eta_target, its index and
    whether the path is finished.
    """

    eta_d: np.ndarray
    eta_d_dot: np.ndarray
    eta_target: np.ndarray
    index: int
    finished: bool


class ReferenceGenerator:
    """Reference of step k as a pure function of k, produced incrementally.

    Step k takes the target active at t = k * dt and one ReferenceModel step from the state
    of step k - 1 (the filter starts at rest at the first row's pose unless `eta0` is given).
    `advance_to(k)` runs the model forward to step k (k never decreases) and returns its
    ReferenceSample; `k` is the next step to be produced.
    """

    def __init__(self, table, dt, tail_s=TAIL_S, **ref_kwargs):
        self.schedule = PathSchedule(table, tail_s=tail_s)
        ref_kwargs.setdefault("eta0", self.schedule.table[0, 1:4])
        self.model = ReferenceModel(dt=dt, **ref_kwargs)
        self.dt = float(dt)
        self.end_time = self.schedule.end_time
        self.k = 0
        self.sample = None
        self.station = None   # an operator setpoint held instead of the path (hold())

    def hold(self, eta):
        """Steer to the station ``eta`` (x m, y m, psi rad) from the next step on; return it.

        An operator setpoint: the steps already produced keep their references; from step
        ``k`` (the next one) the reference model's target is ``eta`` instead of the path's
        waypoint (the path's later rows are dropped; ``index`` and ``finished`` still follow
        the path's clock). A ValueError (one line) for anything but 3 finite numbers.
        """
        try:
            station = np.array([float(v) for v in eta])
        except (TypeError, ValueError):
            raise ValueError(f"setpoint {eta!r}: must be 3 numbers (x m, y m, psi rad)") from None
        if station.shape != (3,) or not np.all(np.isfinite(station)):
            raise ValueError(f"setpoint {station.tolist()}: must be 3 finite numbers")
        self.station = station
        return self.k

    def advance_to(self, step):
        """Run the model forward to ``step`` and return its ReferenceSample.

        ``step`` may repeat the last step produced; an earlier one is a ValueError.
        """
        if step < self.k - 1 or (step == self.k - 1 and self.sample is None):
            raise ValueError(f"reference step {step} is in the past (next is {self.k})")
        while self.k <= step:
            t = self.k * self.dt
            target, index = self.schedule.target(t)
            if self.station is not None:
                target = self.station
            eta_d, eta_d_dot = self.model.step(target)
            self.sample = ReferenceSample(eta_d, eta_d_dot, target, index,
                                          self.schedule.finished(t))
            self.k += 1
        return self.sample
