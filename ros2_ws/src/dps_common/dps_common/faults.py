"""Faults of a scenario (pure): thruster failures and sensor dropouts at given times.

A scenario's ``faults:`` list (YAML) holds one mapping per fault::

    faults:
      - {time_s: 1800, thruster: 2, mode: zero}               # fails to zero thrust for good
      - {time_s: 2000, until_s: 2600, thruster: 0, mode: stuck}  # sticks, recovers at 2600 s
      - {time_s: 1000, until_s: 1060, sensor: gnss, mode: dropout}

``thruster`` is a 0-based index into the vessel's thruster list, ``sensor`` a sensor name;
modes: thrusters ``zero`` (no thrust) or ``stuck`` (holds the thrust it had when it failed),
sensors ``dropout`` (no measurement). A fault is active on ``[time_s, until_s)``
(``until_s`` absent: to the end of the run).

ROS nodes take the same list as a string-array parameter ``faults`` with one
``key=value ...`` string per fault (``format_fault`` / ``parse_fault``), e.g.
``faults:="['time_s=1800 thruster=2 mode=zero']"``. Every error is a FaultError (a
ValueError) whose message is one line naming the fault and the bad value.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable, Mapping, Sequence

__all__ = ["Fault", "FaultError", "THRUSTER_MODES", "SENSOR_MODES", "fault_from_mapping",
           "faults_from_list", "parse_fault", "format_fault", "active", "thruster_faults",
           "sensor_faults", "check_targets", "after_end"]

THRUSTER_MODES = ("zero", "stuck")
SENSOR_MODES = ("dropout",)
_KEYS = ("time_s", "until_s", "thruster", "sensor", "mode")


class FaultError(ValueError):
    """A fault entry that cannot be used (message: one line)."""


@dataclass(frozen=True)
class Fault:
    """One fault: a thruster (index) or a sensor (name) in ``mode`` on [time_s, until_s)."""

    time_s: float
    mode: str
    thruster: int | None = None
    sensor: str | None = None
    until_s: float | None = None

    @property
    def target(self):
        """('thruster', index) or ('sensor', name)."""
        return ("thruster", self.thruster) if self.thruster is not None else (
            "sensor", self.sensor)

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
    has_t, has_s = entry.get("thruster") is not None, entry.get("sensor") is not None
    if has_t == has_s:
        raise FaultError(f"{where}: give exactly one of thruster (an index) or sensor (a name)")
    if has_t:
        idx = entry["thruster"]
        if isinstance(idx, bool) or not isinstance(idx, int) and not (
                isinstance(idx, str) and idx.isdigit()):
            raise FaultError(f"{where}: thruster = {idx!r} must be a thruster index >= 0")
        idx = int(idx)
        if idx < 0:
            raise FaultError(f"{where}: thruster = {idx} must be a thruster index >= 0")
        if mode not in THRUSTER_MODES:
            raise FaultError(f"{where}: mode = {mode!r} for a thruster must be one of "
                             f"{', '.join(THRUSTER_MODES)}")
        return Fault(time_s=time_s, mode=mode, thruster=idx, until_s=until)
    name = str(entry["sensor"]).strip()
    if not name:
        raise FaultError(f"{where}: sensor = '' must name a sensor")
    if mode not in SENSOR_MODES:
        raise FaultError(f"{where}: mode = {mode!r} for a sensor must be one of "
                         f"{', '.join(SENSOR_MODES)}")
    return Fault(time_s=time_s, mode=mode, sensor=name, until_s=until)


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


def check_targets(faults: Sequence[Fault], thrusters: int | None = None,
                  sensors: Sequence[str] | None = None) -> None:
    """Raise a one-line ValueError for a fault whose target does not exist.

    ``thrusters``: the layout's thruster count m (indices 0..m-1 exist); ``sensors``: the
    sensor names. A kind given as None is not checked.
    """
    for f in faults:
        if thrusters is not None and f.thruster is not None and not 0 <= f.thruster < thrusters:
            raise ValueError(f"fault {format_fault(f)!r}: thruster {f.thruster} does not exist "
                             f"(the layout has {thrusters}: 0..{thrusters - 1})")
        if sensors is not None and f.sensor is not None and f.sensor not in sensors:
            raise ValueError(f"fault {format_fault(f)!r}: unknown sensor {f.sensor!r}; the "
                             f"sensors are {', '.join(sensors)}")


def after_end(faults: Sequence[Fault], end_s: float) -> Fault | None:
    """Return the first fault that starts at or after ``end_s`` (it would never act), or None."""
    return next((f for f in faults if f.time_s >= end_s), None)
