"""Station-keeping and thruster metrics of a thruster run (case 3; pure numpy).

``station_metrics`` gives metrics.json its ``failure`` and ``thrusters`` entries:

- ``failure``: ``thruster`` (0-based index of the first thruster that became unavailable,
  None if none did), ``name``, ``time_s`` (first state at which thrusters/state reported
  it unavailable), ``max_deviation_m`` (largest horizontal distance from the held position
  at or after that time), ``max_deviation_before_m``, ``max_heading_error_deg`` after it,
  ``time_outside_m`` ({``radius_m``, ``seconds``} beyond the footprint radius after the
  failure), ``recovered`` (back within the radius at the end of the run),
  ``max_thrust_after_failure_N``.
- ``thrusters``: ``utilisation`` (mean |T_i| / T_max,i per thruster and overall),
  ``power_proxy`` (mean of sum_i (|T_i| / T_max,i)^(3/2): one thruster at full power = 1),
  ``thrust_variation_N`` (sum over steps of |T_i,k+1 - T_i,k|, per thruster and in total:
  a wear proxy).

Footprint radius FOOTPRINT_RADIUS_M = 5 m, our choice (about 6 % of the 82 m hull, a
close-proximity watch circle); the reasoning: docs/thrusters.md, case 3.
"""
from __future__ import annotations

import math

import numpy as np
from dps_common.marine import wrap_angle

__all__ = ["FOOTPRINT_RADIUS_M", "station_metrics", "held_pose", "core_station_metrics"]

FOOTPRINT_RADIUS_M = 5.0


def _time_weights(t):
    """Duration each sample stands for (forward differences; the last gets the last dt)."""
    t = np.asarray(t, dtype=float)
    if len(t) < 2:
        return np.zeros(len(t))
    dt = np.diff(t)
    return np.append(dt, dt[-1])


def station_metrics(t, eta, held, available, thrust, T_max, names=None,
                    radius_m=FOOTPRINT_RADIUS_M):
    """Metrics of a station-keeping run (see the module docstring).

    t (N,) s; eta (N, 3) (x m, y m, psi rad, earth NED); held (3,) the held pose (or (N, 3):
    the reference at each state, for a run that moves); available
    (N, m) bool and thrust (N, m) N: the thrusters' state at the same steps; T_max (m,) N.
    """
    t = np.asarray(t, dtype=float)
    eta = np.asarray(eta, dtype=float)
    held = np.asarray(held, dtype=float)
    available = np.asarray(available, dtype=bool)
    thrust = np.asarray(thrust, dtype=float)
    T_max = np.asarray(T_max, dtype=float)
    if not (len(t) == len(eta) == len(available) == len(thrust)):
        raise ValueError(f"station_metrics: {len(t)} times, {len(eta)} poses, "
                         f"{len(available)} and {len(thrust)} thruster rows differ")
    m = thrust.shape[1]
    names = list(names) if names is not None else [f"thruster {i}" for i in range(m)]
    dist = np.hypot(eta[:, 0] - held[..., 0], eta[:, 1] - held[..., 1])
    yaw = np.degrees(np.abs(wrap_angle(eta[:, 2] - held[..., 2])))
    w = _time_weights(t)
    down = ~available
    failed = np.flatnonzero(down.any(axis=0))
    if len(failed):
        first = {int(i): int(np.argmax(down[:, i])) for i in failed}
        thruster = min(first, key=lambda i: (first[i], i))
        k = first[thruster]
        after = slice(k, None)
        outside = dist[after] > radius_m
        failure = {
            "thruster": thruster, "name": names[thruster], "time_s": float(t[k]),
            "max_deviation_m": float(np.max(dist[after])),
            "max_deviation_before_m": float(np.max(dist[:k])) if k else None,
            "max_heading_error_deg": float(np.max(yaw[after])),
            "time_outside_m": {"radius_m": float(radius_m),
                               "seconds": float(np.sum(w[after][outside]))},
            "recovered": bool(dist[-1] <= radius_m),
            "max_thrust_after_failure_N": float(np.max(np.abs(thrust[after, thruster]))),
        }
    else:
        failure = {"thruster": None, "name": None, "time_s": None, "max_deviation_m": None,
                   "max_deviation_before_m": float(np.max(dist)) if len(dist) else None,
                   "max_heading_error_deg": None,
                   "time_outside_m": {"radius_m": float(radius_m),
                                      "seconds": float(np.sum(w[dist > radius_m]))},
                   "recovered": bool(len(dist) and dist[-1] <= radius_m),
                   "max_thrust_after_failure_N": None}
    frac = np.abs(thrust) / T_max
    util = frac.mean(axis=0) if len(frac) else np.zeros(m)
    dT = np.abs(np.diff(thrust, axis=0)).sum(axis=0) if len(thrust) > 1 else np.zeros(m)
    thrusters = {
        "names": names,
        "utilisation": {"per_thruster": util.tolist(), "mean": float(util.mean())},
        "power_proxy": float(np.mean(np.sum(frac ** 1.5, axis=1))) if len(frac) else 0.0,
        "thrust_variation_N": {"per_thruster": dT.tolist(), "total": float(dT.sum())},
        "max_deviation_m": float(np.max(dist)) if len(dist) else None,
    }
    if not all(math.isfinite(v) for v in util.tolist() + dT.tolist()):
        raise ValueError("station_metrics: thrust holds NaN/Inf")
    return {"failure": failure, "thrusters": thrusters}


def held_pose(path, eta_d):
    """Return the held pose: the path's only waypoint, else the reference at each state.

    ``path`` (W, 4) rows (t, x, y, psi); ``eta_d`` (N, 3) the reference of the scored
    states (used only when the path has several waypoints).
    """
    path = np.asarray(path, dtype=float)
    return path[0, 1:4] if len(path) == 1 or eta_d is None else np.asarray(eta_d, float)


def core_station_metrics(run, sc, layout, b=0):
    """station_metrics of vessel b of an in-memory thruster run (dps_loop.core.run_core).

    The states t_0 .. t_n-1, whose thrusters' state the run holds (the last state t_n has
    none; a recorded run is scored on the same states, dps_eval.score.thruster_scores);
    the held pose is held_pose's.
    """
    n = run["thrust"].shape[1]
    return station_metrics(run["t"][:n], run["eta"][b, :n], held_pose(sc.path, run["eta_d"]),
                           run["available"][b], run["thrust"][b], layout.T_max,
                           names=layout.names)
