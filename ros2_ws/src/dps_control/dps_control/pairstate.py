"""A controller's state as flat arrays, for a restarted member of a redundant pair (pure).

The state a controller gives away (dps_msgs/ControllerState over the service
GetControllerState) is a mapping of named numpy arrays: the law's
(``controller.export_state()``: adaptive parameters theta (B, 3, 25) N, N, N*m, integrators)
and the node's (``node.*``: the hold memory of the last valid command). ``pack`` flattens such
a mapping into the message's (names, ndims, dims, data), ``unpack`` restores it exactly
(float64; integer arrays are restored by the controller's own type check). ``config_text``
is the canonical JSON of everything two controllers must share for the state of one to be
valid in the other (law, dt, nominal vessel, gains, actuation): the reader compares it with
its own and refuses a different one.
"""
import json

import numpy as np
from dps_common import schema

__all__ = ["LAYOUT_VERSION", "pack", "unpack", "config_text", "config_difference",
           "PairStateError"]

#: the layout of dps_msgs/ControllerState this code writes and reads
LAYOUT_VERSION = 1


class PairStateError(ValueError):
    """A state message that cannot be taken over (message: one line)."""


def pack(arrays):
    """Return (names, ndims, dims, data) of a mapping name -> array (data float64)."""
    names, ndims, dims, data = [], [], [], []
    for name, value in arrays.items():
        a = np.asarray(value, dtype=float)
        names.append(str(name))
        ndims.append(a.ndim)
        dims.extend(int(n) for n in a.shape)
        data.append(a.ravel())
    flat = np.concatenate(data) if data else np.zeros(0)
    return names, ndims, dims, flat


def unpack(names, ndims, dims, data):
    """Return the mapping name -> float64 array that ``pack`` flattened."""
    names, ndims = list(names), [int(n) for n in ndims]
    dims, data = [int(n) for n in dims], np.asarray(data, dtype=float)
    if len(names) != len(ndims) or sum(ndims) != len(dims):
        raise PairStateError(f"state layout: {len(names)} names, {len(ndims)} ranks and "
                             f"{len(dims)} dimensions do not fit together")
    out, d, v = {}, 0, 0
    for name, nd in zip(names, ndims):
        shape = tuple(dims[d:d + nd])
        d += nd
        size = int(np.prod(shape)) if shape else 1
        if v + size > len(data):
            raise PairStateError(f"state layout: {name} {shape} needs {size} values, "
                                 f"{len(data) - v} left")
        out[name] = data[v:v + size].reshape(shape).copy()
        v += size
    if v != len(data):
        raise PairStateError(f"state layout: {len(data) - v} values left over")
    return out


def config_text(law, dt, vessel, gains, actuation):
    """Canonical JSON of what two controllers must share to exchange their state."""
    return json.dumps({"law": law, "dt": float(dt), "vessel": schema.to_mapping(vessel),
                       "gains": schema.to_mapping(gains), "actuation": actuation},
                      sort_keys=True)


def config_difference(mine, theirs):
    """Return '' when two config_text values agree, else one line naming what differs."""
    if mine == theirs:
        return ""
    try:
        a, b = json.loads(mine), json.loads(theirs)
    except ValueError:
        return "the other controller's configuration is not readable"
    keys = [k for k in sorted(set(a) | set(b)) if a.get(k) != b.get(k)]
    for k in keys:
        if isinstance(a.get(k), dict) and isinstance(b.get(k), dict):
            sub = [s for s in sorted(set(a[k]) | set(b[k])) if a[k].get(s) != b[k].get(s)]
            if sub:
                return (f"{k}.{sub[0]}: mine {a[k].get(sub[0])!r}, the online controller's "
                        f"{b[k].get(sub[0])!r}")
        return f"{k}: mine {a.get(k)!r}, the online controller's {b.get(k)!r}"
    return "the configurations differ"
