"""Campaign files: what a campaign runs, read and checked (YAML; docs/campaigns.md).

``load_campaign(path)`` / ``parse_campaign(data)`` turn a campaign file (cases x controllers x
seeds x sea states x model uncertainties x fault sets) into a ``Campaign``; every problem is
a CampaignError of one line naming the entry, e.g. ``campaign.yaml: seas[1]:
EnvironmentConfig.hs = -1.0: must be >= 0 ...``.
"""
from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from pathlib import Path

import yaml
from dps_common import schema
from dps_common.faults import FaultError, after_end, faults_from_list, format_fault
from dps_control.plugins import law_class
from dps_control.paths import case_duration
from dps_loop.redundancy import FAULT_TARGETS as PAIR_TARGETS
from dps_loop.redundancy import check_pair_faults
from dps_loop.scenario import CASES, scenario
from dps_loop.stages import ACTUATIONS, MEASUREMENTS
from dps_sim.environment import EnvironmentConfig

__all__ = ["CampaignError", "Campaign", "CaseEntry", "Sea", "FaultSet", "parse_campaign",
           "load_campaign", "TOP_KEYS", "CASE_KEYS"]


#: keys of a campaign file
TOP_KEYS = ("name", "cases", "controllers", "seeds", "seas", "uncertainty", "faults",
            "batch_size")


#: Scenario fields a case entry may override
CASE_KEYS = ("case", "duration_s", "raw_steps", "measurement", "actuation")


class CampaignError(ValueError):
    """A campaign file or option that cannot be used (message: one line)."""


class PairFaults:
    """The fault targets of a case with a redundant controller pair (dps_loop.redundancy)."""

    FAULT_TARGETS = PAIR_TARGETS
    check_faults = staticmethod(check_pair_faults)


# ---------------------------------------------------------------------------- the file
@dataclass(frozen=True)
class CaseEntry:
    """One case of a campaign: the case name and the Scenario fields it overrides."""

    case: str
    duration_s: float
    raw_steps: bool = False
    measurement: str = "true"
    actuation: str = "generalized"


@dataclass(frozen=True)
class Sea:
    """One sea state: a label and the EnvironmentConfig fields it sets (plain values)."""

    name: str
    changes: tuple          # ((field, value), ...) in file order


@dataclass(frozen=True)
class FaultSet:
    """One fault set: a label and its faults (dps_common.faults.Fault, time order)."""

    name: str
    faults: tuple


@dataclass(frozen=True)
class Campaign:
    """A validated campaign file."""

    name: str
    cases: tuple
    controllers: tuple
    seeds: tuple
    seas: tuple
    uncertainty: tuple      # floats, or (None,): the case's own
    faults: tuple
    batch_size: int
    source: str = ""


def _fail(where, message):
    raise CampaignError(f"{where}: {' '.join(str(message).split())}")


def _as_list(where, value, what):
    if not isinstance(value, list) or not value:
        _fail(where, f"{value!r} must be a non-empty list of {what}")
    return value


def _number(where, value, lo=None, hi=None):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(
            value):
        _fail(where, f"{value!r} must be a finite number")
    if lo is not None and value < lo or hi is not None and value > hi:
        _fail(where, f"{value!r} must be in [{lo:g}, {hi:g}]")
    return float(value)


def _seeds(where, value):
    if isinstance(value, bool):
        _fail(where, f"{value!r} must be a count, a list of seeds or {{start, count}}")
    if isinstance(value, int):
        if value < 1:
            _fail(where, f"{value!r} must be >= 1")
        return tuple(range(value))
    if isinstance(value, dict):
        unknown = [k for k in value if k not in ("start", "count")]
        if unknown or "count" not in value:
            _fail(where, f"{value!r} must be {{start: S, count: N}}")
        start, count = value.get("start", 0), value["count"]
        for k, v in (("start", start), ("count", count)):
            if isinstance(v, bool) or not isinstance(v, int) or v < (0 if k == "start" else 1):
                _fail(f"{where}.{k}", f"{v!r} must be an integer >= {0 if k == 'start' else 1}")
        return tuple(range(start, start + count))
    seeds = _as_list(where, value, "seeds")
    for i, s in enumerate(seeds):
        if isinstance(s, bool) or not isinstance(s, int) or not 0 <= s < 2**31:
            _fail(f"{where}[{i}]", f"{s!r} must be an integer seed in [0, 2^31)")
    if len(set(seeds)) != len(seeds):
        _fail(where, f"{seeds!r} repeats a seed")
    return tuple(seeds)


def _case(where, entry, default_duration):
    if isinstance(entry, str):
        entry = {"case": entry}
    if not isinstance(entry, dict):
        _fail(where, f"{entry!r} must be a case name or a mapping of {', '.join(CASE_KEYS)}")
    unknown = [k for k in entry if k not in CASE_KEYS]
    if unknown:
        _fail(where, f"unknown key {unknown[0]!r} (keys: {', '.join(CASE_KEYS)})")
    name = entry.get("case")
    if name not in CASES:
        _fail(f"{where}.case", f"{name!r} must be one of {', '.join(CASES)}")
    duration = entry.get("duration_s", default_duration)
    duration = (float(case_duration(name)) if duration is None else
                _number(f"{where}.duration_s", duration, 1.0, 1.0e6))
    raw = entry.get("raw_steps", False)
    if not isinstance(raw, bool):
        _fail(f"{where}.raw_steps", f"{raw!r} must be true or false")
    own = scenario(name)        # the case's own stages unless the entry overrides them
    meas, act = entry.get("measurement", own.measurement), entry.get("actuation", own.actuation)
    if meas not in MEASUREMENTS:
        _fail(f"{where}.measurement", f"{meas!r} must be one of {', '.join(MEASUREMENTS)}")
    if act not in ACTUATIONS:
        _fail(f"{where}.actuation", f"{act!r} must be one of {', '.join(ACTUATIONS)}")
    return CaseEntry(name, duration, raw, meas, act)


def _sea_label(changes):
    return " ".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}" for k, v in changes)


def _seas(where, entries):
    out = []
    for i, entry in enumerate(_as_list(where, entries, "sea states")):
        at = f"{where}[{i}]"
        if not isinstance(entry, dict):
            _fail(at, f"{entry!r} must be a mapping of EnvironmentConfig fields (and name, tp)")
        entry = dict(entry)
        name = entry.pop("name", None)
        if name is not None and not isinstance(name, str):
            _fail(f"{at}.name", f"{name!r} must be a string")
        keys = list(entry)
        axes = [entry[k] if isinstance(entry[k], list) else [entry[k]] for k in keys]
        for k, values in zip(keys, axes):
            if not values:
                _fail(f"{at}.{k}", "[] must list at least one value")
        for combo in itertools.product(*axes):
            changes = {}
            for k, v in zip(keys, combo):
                if k == "tp":
                    if "wp" in keys:
                        _fail(at, "give tp (peak period) or wp (peak frequency), not both")
                    changes["wp"] = 2.0 * math.pi / _number(f"{at}.tp", v, 0.5, 100.0)
                else:
                    changes[k] = v
            try:
                env = schema.from_mapping(EnvironmentConfig, changes)
            except schema.SettingError as exc:
                _fail(at, exc)
            flat = schema.to_mapping(env, flat=True)
            shown = tuple((k, combo[j]) for j, k in enumerate(keys))
            label = name or _sea_label(shown) or "case seas"
            if name and len([a for a in axes if len(a) > 1]):
                label = f"{name} {_sea_label(shown)}"
            out.append(Sea(label, tuple((k, flat[k]) for k in changes)))
    labels = [s.name for s in out]
    dup = [n for n in labels if labels.count(n) > 1]
    if dup:
        _fail(where, f"two sea states are named {dup[0]!r}")
    return tuple(out)


def _fault_sets(where, entries, cases):
    out = []
    for i, entry in enumerate(_as_list(where, entries, "fault sets")):
        at = f"{where}[{i}]"
        name = None
        if isinstance(entry, dict) and "faults" in entry:
            unknown = [k for k in entry if k not in ("name", "faults")]
            if unknown:
                _fail(at, f"unknown key {unknown[0]!r} (keys: name, faults)")
            name, entry = entry.get("name"), entry["faults"]
        if not isinstance(entry, list):
            _fail(at, f"{entry!r} must be a list of faults ([] = intact) or {{name, faults}}")
        try:
            faults = faults_from_list(entry, at)
        except FaultError as exc:
            raise CampaignError(str(exc)) from None
        for case in cases:
            stages = (MEASUREMENTS[case.measurement], ACTUATIONS[case.actuation])
            if scenario(case.case).redundant:       # case 4: the redundant controller pair
                stages += (PairFaults,)
            handled = {t for stage in stages for t in getattr(stage, "FAULT_TARGETS", ())}
            for f in faults:
                if f.target[0] not in handled:
                    _fail(at, f"{format_fault(f)!r}: case {case.case} with measurement "
                              f"{case.measurement!r} and actuation {case.actuation!r} models "
                              f"no {f.target[0]} faults")
            late = after_end(faults, case.duration_s)
            if late is not None:
                _fail(at, f"{format_fault(late)!r}: time_s at or after the end of case "
                          f"{case.case} ({case.duration_s:g} s), it would never act")
            if faults:
                sc = scenario(case.case, measurement=case.measurement,
                              actuation=case.actuation, faults=faults)
                for stage in stages:
                    if hasattr(stage, "check_faults"):
                        try:
                            stage.check_faults(sc, faults)
                        except ValueError as exc:
                            _fail(at, f"case {case.case}: {exc}")
        out.append(FaultSet(str(name) if name else ("; ".join(map(format_fault, faults))
                                                     or "intact"), faults))
    return tuple(out)


def parse_campaign(data, source="campaign"):
    """Validate a campaign mapping (a loaded YAML file); CampaignError (one line) if bad."""
    if not isinstance(data, dict):
        _fail(source, f"must be a mapping of {', '.join(TOP_KEYS)}")
    unknown = [k for k in data if k not in TOP_KEYS]
    if unknown:
        _fail(source, f"unknown key {unknown[0]!r} (keys: {', '.join(TOP_KEYS)})")
    for key in ("cases", "controllers", "seeds"):
        if key not in data:
            _fail(source, f"needs {key!r}")
    name = data.get("name", Path(source).stem)
    if not isinstance(name, str) or not name.strip():
        _fail(f"{source}: name", f"{name!r} must be a non-empty string")
    cases = tuple(_case(f"{source}: cases[{i}]", e, None)
                  for i, e in enumerate(_as_list(f"{source}: cases", data["cases"], "cases")))
    controllers = _as_list(f"{source}: controllers", data["controllers"], "controllers")
    for i, c in enumerate(controllers):
        try:
            law_class(c)                # registered, a plugin or module:Class
        except ValueError as exc:
            _fail(f"{source}: controllers[{i}]", f"{c!r}: {exc}")
    if len(set(controllers)) != len(controllers):
        _fail(f"{source}: controllers", f"{controllers!r} repeats a controller")
    seeds = _seeds(f"{source}: seeds", data["seeds"])
    seas = _seas(f"{source}: seas", data.get("seas", [{"name": "case seas"}]))
    unc = data.get("uncertainty")
    if unc is None:
        uncertainty = (None,)
    else:
        unc = unc if isinstance(unc, list) else [unc]
        uncertainty = tuple(_number(f"{source}: uncertainty[{i}]", u, 0.0, 0.9)
                            for i, u in enumerate(_as_list(f"{source}: uncertainty", unc,
                                                           "uncertainties")))
    faults = _fault_sets(f"{source}: faults", data.get("faults", [[]]), cases)
    batch = data.get("batch_size", 4)
    if isinstance(batch, bool) or not isinstance(batch, int) or not 1 <= batch <= 1024:
        _fail(f"{source}: batch_size", f"{batch!r} must be an integer in [1, 1024]")
    return Campaign(name.strip(), cases, tuple(controllers), seeds, seas, uncertainty, faults,
                    batch, source)


def load_campaign(path):
    """Read and validate a campaign file; CampaignError (one line) if it cannot be used."""
    p = Path(path)
    if not p.is_file():
        raise CampaignError(f"{path}: no such campaign file")
    try:
        data = yaml.safe_load(p.read_text())
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" (line {mark.line + 1})" if mark is not None else ""
        raise CampaignError(f"{p.name}: not valid YAML{where}: "
                            f"{getattr(exc, 'problem', None) or exc}") from None
    return parse_campaign(data, p.name)

