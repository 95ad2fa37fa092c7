"""The attainable force set of a thruster layout and its holding margins (numpy, scipy LP).

Every tau = B T with each thrust within its limits (azimuths: at their best angle, their
force within the disc or sector of their angle range, as the allocation's polygons,
dps_control.allocation.force_polygon), by linear programs (scipy HiGHS):

- ``extreme_forces``: per DOF the largest +/- tau_j with the other two DOFs zero;
- ``box_scale``: the largest s with every corner of a tau box times s attainable;
- ``holding_margin``: against a load d, the largest lambda with tau = -lambda d attainable
  (lambda >= 1: the thrusters can hold d; lambda - 1 is the reserve);
- ``failure_margins`` / ``worst_single_failure``: the margin with each single thruster lost,
  and the thruster whose loss leaves the smallest (ties: the lowest index), the DP class 2
  question case 3 and DP capability ask.
"""
from __future__ import annotations

import itertools
import math

import numpy as np
from dps_common.marine import DOFS
from dps_common.vessel import default_vessel
from scipy.optimize import linprog

from dps_control.allocation import force_polygon

__all__ = ["extreme_forces", "box_scale", "holding_margin", "failure_margins",
           "worst_single_failure"]


def _force_columns(layout, available=None):
    """Return the generators of the attainable set: per thruster its force directions and bounds.

    Returns (G, lo, hi): tau = G u with lo <= u <= hi, plus polygon rows (A u <= b) for the
    azimuths (force components as variables).
    """
    m = layout.m
    available = np.ones(m, bool) if available is None else np.asarray(available, bool)
    cols, lo, hi, rows, rhs = [], [], [], [], []
    for i in range(m):
        if not available[i]:
            continue
        if not layout.azimuth[i]:
            B = layout.force_matrix(layout.alpha0)[:, i]
            cols.append(B * layout.T_max[i])
            lo.append(-1.0)
            hi.append(1.0)
            continue
        j = len(cols)
        cols.append(np.array([1.0, 0.0, -layout.y[i]]) * layout.T_max[i])
        cols.append(np.array([0.0, 1.0, layout.x[i]]) * layout.T_max[i])
        lo += [-1.0, -1.0]
        hi += [1.0, 1.0]
        for normal, offset in force_polygon(layout, i):
            row = {j: normal[0], j + 1: normal[1]}
            rows.append(row)
            rhs.append(offset)
    n = len(cols)
    G = np.array(cols).T if cols else np.zeros((3, 0))
    A = np.zeros((len(rows), n))
    for r, row in enumerate(rows):
        for j, v in row.items():
            A[r, j] = v
    return G, np.array(lo), np.array(hi), A, np.array(rhs)


def _max_along(layout, direction, available=None):
    """Largest lambda with tau = lambda * direction attainable (LP); 0 if none."""
    G, lo, hi, A, b = _force_columns(layout, available)
    n = G.shape[1]
    if n == 0:
        return 0.0
    d = np.asarray(direction, dtype=float)
    # variables [u, lambda]: max lambda  s.t.  G u - lambda d = 0, bounds, polygons
    c = np.zeros(n + 1)
    c[-1] = -1.0
    A_eq = np.hstack([G, -d[:, None]])
    A_ub = np.hstack([A, np.zeros((len(A), 1))]) if len(A) else None
    res = linprog(c, A_ub=A_ub, b_ub=b if len(A) else None, A_eq=A_eq, b_eq=np.zeros(3),
                  bounds=list(zip(lo, hi)) + [(0.0, None)], method="highs")
    if res.status != 0:
        raise RuntimeError(f"capability LP failed: {res.message}")
    return float(res.x[-1])


def extreme_forces(layout, available=None):
    """Per DOF (surge, sway, yaw): (largest positive, largest negative) tau_j alone."""
    out = {}
    for j, dof in enumerate(DOFS):
        e = np.zeros(3)
        e[j] = 1.0
        out[dof] = (_max_along(layout, e, available), -_max_along(layout, -e, available))
    return out


def box_scale(layout, box=None, available=None):
    """Largest s with every corner of the box (+-box; default the vessel's tau_max) attainable."""
    box = default_vessel().tau_max if box is None else np.asarray(box, dtype=float)
    corners = [np.array(signs) * box for signs in itertools.product((1, -1), repeat=3)]
    return min(_max_along(layout, c, available) for c in corners)


def holding_margin(layout, load, available=None):
    """Largest lambda with tau = -lambda * load attainable (inf for a zero load)."""
    load = np.asarray(load, dtype=float)
    if not np.any(load):
        return math.inf
    return _max_along(layout, -load, available)


def failure_margins(layout, load):
    """Return the holding margin with each single thruster unavailable: list of (index, margin)."""
    rows = []
    for i in range(layout.m):
        av = np.ones(layout.m, bool)
        av[i] = False
        rows.append((i, holding_margin(layout, load, av)))
    return rows


def worst_single_failure(layout, load):
    """Index of the thruster whose loss leaves the smallest holding margin (ties: lowest)."""
    rows = failure_margins(layout, load)
    return min(rows, key=lambda r: (r[1], r[0]))[0]

