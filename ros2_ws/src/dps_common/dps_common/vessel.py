"""The vessel of a run, from one data file: model M and D, thrust limits, size, thrusters (pure).

A vessel file (YAML; the default is ``config/northern_clipper.yaml`` of dps_common, installed
to ``share/dps_common/config``) holds ``name``, ``model: {M, D}`` (3x3, SI: kg, kg*m^2,
N*s/m, N*m*s/rad), ``tau_max`` (N, N, N*m), ``dimensions: {length_m, beam_m, draught_m,
mass_kg}`` and ``thruster_layout`` (a thruster layout, dps_common.thrusters; a vessel file is
also a valid ``thrusters_file``). ``load_vessel(path)`` reads and checks one (a ValueError
of one line naming the file, the key and the value); ``default_vessel()`` is the suite's,
read once. Everything that needs the hull (the settings defaults of dps_common.marine, the
environment's load box, the observer, capability studies) takes it from here.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from dps_common.datafiles import DEFAULT_VESSEL_FILE, config_path
from dps_common.thrusters import ThrusterLayout, layout_from_mapping

__all__ = ["Vessel", "load_vessel", "default_vessel", "vessel_from_mapping"]

_KEYS = ("name", "model", "tau_max", "dimensions", "thruster_layout", "notes")
_DIMENSIONS = ("length_m", "beam_m", "draught_m", "mass_kg")


@dataclass(frozen=True)
class Vessel:
    """One vessel: M, D (3, 3), tau_max (3,) read-only arrays, size (m, kg), thrusters."""

    name: str
    M: np.ndarray
    D: np.ndarray
    tau_max: np.ndarray
    length_m: float
    beam_m: float
    draught_m: float
    mass_kg: float
    layout: ThrusterLayout
    source: str


def _number(where, value, positive=False):
    """``value`` as a finite float, or a one-line ValueError naming ``where`` and the value."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        hint = " (YAML reads 5e6 as text: write 5.0e+6)" if isinstance(value, str) else ""
        raise ValueError(f"{where} = {value!r}: must be a number{hint}")
    if not math.isfinite(value) or (positive and not value > 0):
        raise ValueError(f"{where} = {value!r}: must be finite" + (" and > 0" if positive
                                                                 else ""))
    return float(value)


def _array(where, value, shape, positive=False):
    """Return a read-only float array of ``shape`` from nested lists, checked entry by entry."""
    a = np.asarray(value, dtype=object)
    if a.shape != shape:
        raise ValueError(f"{where} = {value!r}: must have shape {shape}")
    out = np.array([_number(f"{where}{list(i)}", a[i], positive)
                    for i in np.ndindex(shape)]).reshape(shape)
    out.setflags(write=False)
    return out


def vessel_from_mapping(data, source="<vessel>"):
    """Build a Vessel from a vessel file's mapping (see the module docstring)."""
    if not isinstance(data, dict):
        raise ValueError(f"{source}: must be a mapping with {', '.join(_KEYS[:-1])}")
    unknown = [k for k in data if k not in _KEYS]
    if unknown:
        raise ValueError(f"{source}: unknown key {unknown[0]!r} (keys: {', '.join(_KEYS)})")
    missing = [k for k in _KEYS[:-1] if k not in data]
    if missing:
        raise ValueError(f"{source}: missing key {missing[0]!r}")
    model, dims = data["model"], data["dimensions"]
    for key, value, names in (("model", model, ("M", "D")), ("dimensions", dims, _DIMENSIONS)):
        if not isinstance(value, dict) or sorted(value) != sorted(names):
            raise ValueError(f"{source}: {key} = {value!r}: must hold exactly "
                             f"{', '.join(names)}")
    size = {k: _number(f"{source}: dimensions.{k}", dims[k], positive=True)
            for k in _DIMENSIONS}
    return Vessel(name=str(data["name"]),
                  M=_array(f"{source}: model.M", model["M"], (3, 3)),
                  D=_array(f"{source}: model.D", model["D"], (3, 3)),
                  tau_max=_array(f"{source}: tau_max", data["tau_max"], (3,), positive=True),
                  layout=layout_from_mapping(data["thruster_layout"], source),
                  source=source, **size)


def load_vessel(path=None):
    """Load a vessel file (YAML); None or '' loads the suite's default (the Northern Clipper)."""
    path = Path(path) if path else config_path(DEFAULT_VESSEL_FILE)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ValueError(f"{path}: cannot read the vessel file ({exc.strerror})") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ValueError(f"{path}: not valid YAML ({' '.join(str(exc).split())})") from None
    return vessel_from_mapping(data, str(path))


@functools.lru_cache(maxsize=1)
def default_vessel():
    """Return the suite's default vessel (read once per process)."""
    return load_vessel()
