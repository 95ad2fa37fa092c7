"""Faults of a scenario (pure): thruster failures and sensor dropouts at given times.

A scenario's ``faults:`` list (YAML) holds one mapping per fault::

    faults:
      - {time_s: 1800, thruster: 2, mode: zero}               # fails to zero thrust for good
      - {time_s: 2000, until_s: 2600, thruster: 0, mode: stuck}  # sticks, recovers at 2600 s
      - {time_s: 1000, until_s: 1060, sensor: gnss, mode: dropout}
      - {time_s: 1800, controller: a, mode: crash}            # one of a redundant pair

``thruster`` is a 0-based index into the vessel's thruster list, ``sensor`` a sensor name,
``controller`` a member of a redundant controller pair (a or b); modes: thrusters ``zero``
(no thrust) or ``stuck`` (holds the thrust it had when it failed), sensors ``dropout`` (no
measurement), controllers ``crash`` (the process dies; no until_s), ``nonfinite`` (answers
NaN), ``limits`` (answers beyond the limits), ``unhealthy`` (reports itself unhealthy).
A fault is active on ``[time_s, until_s)`` (``until_s`` absent: to the end of the run).

ROS nodes take the same list as a string-array parameter ``faults`` with one
``key=value ...`` string per fault (``format_fault`` / ``parse_fault``), e.g.
``faults:="['time_s=1800 thruster=2 mode=zero']"``. Every error is a FaultError (a
ValueError) whose message is one line naming the fault and the bad value.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable, Mapping, Sequence

__all__ = ["Fault", "FaultError", "THRUSTER_MODES", "SENSOR_MODES", "CONTROLLER_MODES",
           "PAIR", "LIMITS_FACTOR", "fault_from_mapping", "faults_from_list", "parse_fault",
           "format_fault", "active", "thruster_faults", "sensor_faults", "controller_faults",
           "check_targets", "after_end"]

THRUSTER_MODES = ("zero", "stuck")
SENSOR_MODES = ("dropout",)
CONTROLLER_MODES = ("crash", "nonfinite", "limits", "unhealthy")
#: the members of a redundant controller pair (controller faults name one)
PAIR = ("a", "b")
#: controller fault mode "limits": the answer is this multiple of tau_max
LIMITS_FACTOR = 10.0
_KEYS = ("time_s", "until_s", "thruster", "sensor", "controller", "mode")
_TARGETS = ("thruster", "sensor", "controller")


class FaultError(ValueError):
    """A fault entry that cannot be used (message: one line)."""


@dataclass(frozen=True)
class Fault:
    """One fault of a thruster (index), sensor or controller (name) on [time_s, until_s)."""

    time_s: float
    mode: str
    thruster: int | None = None
    sensor: str | None = None
    until_s: float | None = None
    controller: str | None = None

    @property
    def target(self):
        """('thruster', index), ('sensor', name) or ('controller', name)."""
        if self.thruster is not None:
            return ("thruster", self.thruster)
        if self.controller is not None:
            return ("controller", self.controller)
        return ("sensor", self.sensor)

    def active(self, t):
        """Return True while the fault acts at time t (s)."""
        return self.time_s <= t and (self.until_s is None or t < self.until_s)


def _number(where, key, value):
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        try:
            value = float(value)
        except (TypeError, ValueError):
            raise FaultError(f"{where}: {key} = {value!r} is not a number") from None
    value = float(value)
    if not math.isfinite(value) or value < 0:
        raise FaultError(f"{where}: {key} = {value!r} must be a finite time >= 0 s")
    return value


def fault_from_mapping(entry: Mapping, where: str = "fault") -> Fault:
    """Build a validated Fault from one mapping (a YAML list entry)."""
    if not isinstance(entry, Mapping):
        raise FaultError(f"{where}: {entry!r} is not a mapping of {', '.join(_KEYS)}")
    unknown = [k for k in entry if k not in _KEYS]
    if unknown:
        raise FaultError(f"{where}: unknown key {unknown[0]!r} (keys: {', '.join(_KEYS)})")
    if "time_s" not in entry or "mode" not in entry:
        raise FaultError(f"{where}: needs time_s and mode, got {dict(entry)!r}")
    time_s = _number(where, "time_s", entry["time_s"])
    until = entry.get("until_s")
    until = None if until is None else _number(where, "until_s", until)
    if until is not None and not until > time_s:
        raise FaultError(f"{where}: until_s = {until:g} must be after time_s = {time_s:g}")
    mode = str(entry["mode"])
    given = [k for k in _TARGETS if entry.get(k) is not None]
    if len(given) != 1:
        raise FaultError(f"{where}: give exactly one of thruster (an index), sensor (a name) "
                         f"or controller (a or b)")
    if given[0] == "thruster":
        idx = entry["thruster"]
        if isinstance(idx, bool) or not isinstance(idx, int) and not (
                isinstance(idx, str) and idx.isdigit()):
            raise FaultError(f"{where}: thruster = {idx!r} must be a thruster index >= 0")
        idx = int(idx)
        if idx < 0:
            raise FaultError(f"{where}: thruster = {idx} must be a thruster index >= 0")
        _mode(where, mode, "a thruster", THRUSTER_MODES)
        return Fault(time_s=time_s, mode=mode, thruster=idx, until_s=until)
    name = str(entry[given[0]]).strip()
    if not name:
        raise FaultError(f"{where}: {given[0]} = '' must name a {given[0]}")
    if given[0] == "sensor":
        _mode(where, mode, "a sensor", SENSOR_MODES)
        return Fault(time_s=time_s, mode=mode, sensor=name, until_s=until)
    _mode(where, mode, "a controller", CONTROLLER_MODES)
    if mode == "crash" and until is not None:
        raise FaultError(f"{where}: a crash has no until_s (the supervisor restarts the "
                         f"controller, which takes the online one's state)")
    return Fault(time_s=time_s, mode=mode, controller=name, until_s=until)


def _mode(where, mode, what, modes):
    if mode not in modes:
        raise FaultError(f"{where}: mode = {mode!r} for {what} must be one of "
                         f"{', '.join(modes)}")


def faults_from_list(entries: Iterable | None, where: str = "faults") -> tuple[Fault, ...]:
    """Validate a ``faults:`` list (mappings or key=value strings); return it in time order."""
    out = []
    for i, entry in enumerate(entries or ()):
        at = f"{where}[{i}]"
        out.append(parse_fault(entry, at) if isinstance(entry, str) else
                   fault_from_mapping(entry, at))
    return tuple(sorted(out, key=lambda f: f.time_s))


def parse_fault(text: str, where: str = "fault") -> Fault:
    """Parse a Fault from its ROS parameter form ``key=value key=value ...``."""
    entry = {}
    for token in str(text).split():
        key, sep, value = token.partition("=")
        if not sep:
            raise FaultError(f"{where}: {token!r} in {text!r} is not key=value")
        entry[key] = int(value) if key == "thruster" and value.isdigit() else value
    return fault_from_mapping(entry, where)


def format_fault(fault: Fault) -> str:
    """Return the ROS parameter form of a fault (parse_fault's inverse)."""
    kind, target = fault.target
    parts = [f"time_s={fault.time_s!r}", f"{kind}={target}", f"mode={fault.mode}"]
    if fault.until_s is not None:
        parts.append(f"until_s={fault.until_s!r}")
    return " ".join(parts)


def active(faults: Sequence[Fault], t: float) -> list[Fault]:
    """Return the faults acting at time t (s)."""
    return [f for f in faults if f.active(t)]


def thruster_faults(faults: Sequence[Fault]) -> list[Fault]:
    """Return the thruster faults of a list."""
    return [f for f in faults if f.thruster is not None]


def sensor_faults(faults: Sequence[Fault], sensor: str | None = None) -> list[Fault]:
    """Return the sensor faults of a list (of one sensor when ``sensor`` is given)."""
    return [f for f in faults if f.sensor is not None and (sensor is None or f.sensor == sensor)]


def controller_faults(faults: Sequence[Fault], name: str | None = None) -> list[Fault]:
    """Return the controller faults of a list (of one controller when ``name`` is given)."""
    return [f for f in faults if f.controller is not None and (name is None or
                                                                f.controller == name)]


def check_targets(faults: Sequence[Fault], thrusters: int | None = None,
                  sensors: Sequence[str] | None = None,
                  controllers: Sequence[str] | None = None) -> None:
    """Raise a one-line ValueError for a fault whose target does not exist.

    ``thrusters``: the layout's thruster count m (indices 0..m-1 exist); ``sensors``: the
    sensor names; ``controllers``: the pair's names. A kind given as None is not checked.
    """
    for f in faults:
        if thrusters is not None and f.thruster is not None and not 0 <= f.thruster < thrusters:
            raise ValueError(f"fault {format_fault(f)!r}: thruster {f.thruster} does not exist "
                             f"(the layout has {thrusters}: 0..{thrusters - 1})")
        if sensors is not None and f.sensor is not None and f.sensor not in sensors:
            raise ValueError(f"fault {format_fault(f)!r}: unknown sensor {f.sensor!r}; the "
                             f"sensors are {', '.join(sensors)}")
        if controllers is not None and f.controller is not None and \
                f.controller not in controllers:
            raise ValueError(f"fault {format_fault(f)!r}: unknown controller "
                             f"{f.controller!r}; the pair is {', '.join(controllers)}")


def after_end(faults: Sequence[Fault], end_s: float) -> Fault | None:
    """Return the first fault that starts at or after ``end_s`` (it would never act), or None."""
    return next((f for f in faults if f.time_s >= end_s), None)
