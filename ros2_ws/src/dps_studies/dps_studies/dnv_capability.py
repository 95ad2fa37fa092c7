"""DP capability Level 1 in the manner of DNV-ST-0111: the DP number held per direction (pure).

Pure core: numpy and the attainable-set linear programs of ``dps_control.attainable``; no ROS.
``scripts/capability.sh --level1 --out DIR`` writes ``DIR/level1.json`` and
``DIR/level1.png`` with it (see docs/capability.md for what is and is not the standard).

Method (a static balance, as DNV-ST-0111 Level 1 prescribes): for the environment coming
*from* theta = 0, 10, ..., 350 deg relative to the bow (collinear wind, waves and current,
heading held at psi = 0) and each DP number of ``LEVEL1_TABLE`` (Beaufort-based wind speed,
Hs, Tz, current 0.25, 0.50, then 0.75 m/s), the load (body frame, N, N, N*m) is the suite's
mean wind load plus the current on the vessel's hull ``D nu_c``
(``dps_sim.seastate.mean_load``) plus the mean wave drift (``wave_drift_load``, an estimate
of ours in place of the standard's formula; ``wave_drift=False`` leaves it out). Held:
holding margin lambda >= 1 (``dps_control.attainable.holding_margin``: every thruster
within its nominal thrust; no thrust losses are modelled). The DP number of a direction is
the largest n with every n' = 1..n held; the failure case is the worst single thruster
failure there (the smallest DP number; ties: the lowest index). ``level1`` returns the
result as a JSON-ready dict. The method in full: docs/capability.md.
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass, replace

import numpy as np
from dps_control.attainable import holding_margin
from dps_sim.environment import EnvironmentConfig, wave_drift_share
from dps_sim.seastate import mean_load

__all__ = ["Level1Condition", "LEVEL1_TABLE", "DIRECTION_STEP_DEG",
           "TP_PER_TZ", "directions", "level1_load", "drift_reflection", "wave_drift_load",
           "condition_loads", "margins", "dp_number", "level1_direction",
           "level1", "plot_capability", "plot_level1"]

#: Direction step of the Level 1 assessment, deg.
DIRECTION_STEP_DEG = 10.0
#: Gauss-Legendre nodes of the drift's spectral integral (drift_reflection).
_DRIFT_NODES = 200


def pm_tp_per_tz():
    """Tp / Tz of the suite's modified Pierson-Moskowitz spectrum (dps_sim.environment).

    S(w) = 5/16 Hs^2 wp^4 w^-5 exp(-5/4 (wp / w)^4) has m0 = Hs^2 / 16 and
    m2 = 5 sqrt(pi) / (64 sqrt(5/4)) Hs^2 wp^2, so Tz = 2 pi sqrt(m0 / m2) =
    Tp sqrt(4 sqrt(5/4) / (5 sqrt(pi))) = 0.7104 Tp (Tp = 2 pi / wp).
    """
    return 1.0 / math.sqrt(4.0 * math.sqrt(1.25) / (5.0 * math.sqrt(math.pi)))


#: Peak period per zero-crossing period of the suite's spectrum (1.4077).
TP_PER_TZ = pm_tp_per_tz()


@dataclass(frozen=True)
class Level1Condition:
    """One row of the Level 1 table: DP number, Beaufort-based wind, sea state and current.

    wind_speed m/s, hs m, tz s (the mean wave drift, ``wave_drift_load``), current m/s.
    """

    dp_number: int
    wind_speed: float
    hs: float
    tz: float
    current: float


# Wind speeds: the upper limit of each Beaufort force (WMO Beaufort scale, m/s); Hs, Tz and the
# current (0.25, 0.50, then 0.75 m/s) as DNV-ST-0111 tabulates them for Level 1, recalled and
# matched against a public transcription of the table (the search tool did not return the
# standard's own text; docs/capability.md says so). DP number 0 is calm.
LEVEL1_TABLE = tuple(Level1Condition(n, w, h, t, c) for n, w, h, t, c in (
    (0, 0.0, 0.0, 0.0, 0.0), (1, 1.5, 0.1, 3.5, 0.25), (2, 3.4, 0.4, 4.5, 0.5),
    (3, 5.4, 0.8, 5.5, 0.75), (4, 7.9, 1.3, 6.5, 0.75), (5, 10.7, 2.1, 7.5, 0.75),
    (6, 13.8, 3.1, 8.5, 0.75), (7, 17.1, 4.2, 9.0, 0.75), (8, 20.7, 5.7, 10.0, 0.75),
    (9, 24.4, 7.4, 10.5, 0.75), (10, 28.4, 9.5, 11.5, 0.75), (11, 32.6, 12.1, 12.0, 0.75)))


def directions(step_deg=DIRECTION_STEP_DEG):
    """Environment directions theta (deg, coming from, relative to the bow): 0, step, ... < 360.

    The step must divide 360 deg into a whole number of directions.
    """
    step = float(step_deg)
    if not (math.isfinite(step) and 0.0 < step <= 360.0):
        raise ValueError(f"direction step {step_deg!r}: must be in (0, 360] deg")
    n = 360.0 / step
    if abs(n - round(n)) > 1e-9:
        raise ValueError(f"direction step {step_deg!r}: must divide 360 deg")
    return step * np.arange(int(round(n)))


def level1_load(environment, theta_deg, wind_speed, current):
    """Mean environmental load (N, N, N*m, body) from theta deg at the given wind and current.

    ``environment``: an EnvironmentConfig giving the hull's wind areas and coefficients (its
    own speeds and directions are replaced). The vessel is held at eta = (0, 0, 0).
    """
    for name, v in (("wind speed", wind_speed), ("current", current), ("theta", theta_deg)):
        if not (isinstance(v, (int, float, np.floating, np.integer)) and math.isfinite(v)):
            raise ValueError(f"{name} {v!r}: must be a finite number")
    if wind_speed < 0 or current < 0:
        raise ValueError(f"wind speed {wind_speed!r} / current {current!r}: must be >= 0")
    to = float((theta_deg + 180.0) % 360.0)
    cfg = replace(environment, enabled=True, waves_enabled=False, wind_enabled=True,
                  current_enabled=True, wind_speed=float(wind_speed), wind_scale=1.0,
                  wind_direction_deg=to, current_speed=float(current), current_scale=1.0,
                  current_direction_deg=to, current_ramp_s=0.0)
    return mean_load(cfg, np.zeros(3))


@functools.lru_cache(maxsize=1)
def _gauss_nodes():
    """Gauss-Legendre nodes on (0, 1) and their weights on (-1, 1) (_DRIFT_NODES of them)."""
    x, wts = np.polynomial.legendre.leggauss(_DRIFT_NODES)
    return 0.5 * (x + 1.0), wts


def drift_reflection(hs, tz, draught, g=9.81):
    """Return (int S(w) R(w)^2 dw, its m0 = Hs^2/16), m^2, over the suite's spectrum at Hs, Tz.

    R^2 = 1 - exp(-2 k T), k = w^2 / g (deep water), T the draught: the reflected share of
    the incident wave power at a fixed vertical wall of draught T, all the power below T
    passing under it (``dps_sim.environment.wave_drift_share``, which the simulated drift
    uses too). S: the suite's modified Pierson-Moskowitz spectrum with Tp = TP_PER_TZ Tz
    (dps_sim.environment.pm_spectrum). Computed in the spectrum's own cumulative variable
    p = exp(-5/4 (wp/w)^4), in which S dw = m0 dp: int S R^2 dw = m0 int_0^1 R^2(w(p)) dp,
    a smooth integral on [0, 1] (Gauss-Legendre).
    """
    for name, v in (("hs", hs), ("tz", tz), ("draught", draught)):
        if not (isinstance(v, (int, float, np.floating, np.integer)) and math.isfinite(v)
                and v >= 0):
            raise ValueError(f"wave drift {name} {v!r}: must be a finite number >= 0")
    m0 = hs * hs / 16.0
    if m0 == 0.0:
        return 0.0, 0.0
    if tz <= 0:
        raise ValueError(f"wave drift tz {tz!r}: must be > 0 when hs > 0")
    wp = 2.0 * math.pi / (TP_PER_TZ * tz)
    p, wts = _gauss_nodes()
    w2 = wp * wp * np.sqrt(1.25 / -np.log(p))          # w(p)^2
    return m0 * 0.5 * float(np.dot(wts, wave_drift_share(w2 / g, draught))), m0


def wave_drift_load(environment, theta_deg, hs, tz):
    """Mean wave drift load (N, N, N*m, body) of long-crested waves from theta deg, Hs m, Tz s.

    Our estimate (the standard's Level 1 drift formula was not retrieved): the hull as the
    environment's wave-load box L x B x T (EnvironmentConfig L, B, T, rho, g); in regular
    waves of amplitude A a wall-sided body takes the mean drift 1/2 rho g A^2 R^2 sin^2(a)
    per unit length of the waterline it turns to the waves (a: the angle between the waves'
    direction and the wall; Faltinsen, Sea Loads on Ships and Offshore Structures, 1990,
    short-wave limit R = 1), R^2 from drift_reflection; the simulated drift
    (EnvironmentConfig.wave_drift_enabled) sums the same per wave component. Summed over the
    spectrum (A^2 = 2 S dw): X = -rho g I B cos(theta)|cos(theta)|, Y = -rho g I L
    sin(theta)|sin(theta)|, N = 0 (the box is symmetric), I = int S R^2 dw; the load pushes
    the hull the way the waves go. Conservative in long waves: a freely floating hull lets more of
    them pass than a fixed wall, and a ship's bow turns less of its width to head seas.
    """
    reflected, _ = drift_reflection(hs, tz, environment.T, environment.g)
    th = math.radians(theta_deg)
    c, s = math.cos(th), math.sin(th)
    q = environment.rho * environment.g * reflected
    return np.array([-q * environment.B * c * abs(c), -q * environment.L * s * abs(s), 0.0])


def condition_loads(environment, theta_deg, table=LEVEL1_TABLE, wave_drift=True):
    """Return the Level 1 loads per DP number 1, 2, ... of the table (N, N, N*m, body).

    Wind and current (level1_load), plus the mean wave drift (wave_drift_load) unless
    ``wave_drift`` is False.
    """
    loads = []
    for c in table:
        if c.dp_number == 0:
            continue
        load = level1_load(environment, theta_deg, c.wind_speed, c.current)
        if wave_drift:
            load = load + wave_drift_load(environment, theta_deg, c.hs, c.tz)
        loads.append(load)
    return loads


def margins(layout, environment, theta_deg, table=LEVEL1_TABLE, available=None, loads=None,
            wave_drift=True):
    """Return the holding margin lambda per DP number 1, 2, ... of the table (>= 1: held).

    ``loads``: the loads per DP number 1, 2, ... if already computed (condition_loads).
    """
    if loads is None:
        loads = condition_loads(environment, theta_deg, table, wave_drift)
    return [holding_margin(layout, load, available) for load in loads]


def dp_number(lambdas, table=LEVEL1_TABLE):
    """Largest DP number n with every DP number 1..n held (lambda >= 1); 0 if none."""
    numbers = [c.dp_number for c in table if c.dp_number > 0]
    best = 0
    for n, lam in zip(numbers, lambdas):
        if lam < 1.0:
            break
        best = n
    return best


def level1_direction(layout, environment, theta_deg, table=LEVEL1_TABLE, wave_drift=True):
    """Level 1 at one direction: (intact DP number, its margins, failures).

    ``failures``: per thruster i, (DP number, i, margins) with thruster i unavailable.
    ``wave_drift``: include the mean wave drift in the loads (condition_loads).
    """
    loads = condition_loads(environment, theta_deg, table, wave_drift)
    lam = margins(layout, environment, theta_deg, table, loads=loads)
    fails = []
    for i in range(layout.m):
        av = np.ones(layout.m, bool)
        av[i] = False
        lam_i = margins(layout, environment, theta_deg, table, av, loads)
        fails.append((dp_number(lam_i, table), i, lam_i))
    return dp_number(lam, table), lam, fails


def _check_table(table):
    numbers = [c.dp_number for c in table]
    if numbers != list(range(len(table))):
        raise ValueError(f"Level 1 table DP numbers {numbers}: must be 0, 1, 2, ...")
    winds = [c.wind_speed for c in table]
    if any(b <= a for a, b in zip(winds, winds[1:])) or winds[0] < 0:
        raise ValueError(f"Level 1 table wind speeds {winds}: must increase from >= 0")


def level1(layout, environment=None, step_deg=DIRECTION_STEP_DEG, table=LEVEL1_TABLE,
           wave_drift=True):
    """Level 1 result as a JSON-ready dict (see the module docstring for the method).

    Per direction: intact DP number, its wind speed and the raw margins; the worst single
    failure there (thruster index and name), its DP number and wind speed. Summary: the
    smallest DP number over the directions, intact and with the worst failure.
    """
    env = EnvironmentConfig() if environment is None else environment
    env.validate()
    _check_table(table)
    wind = {c.dp_number: c.wind_speed for c in table}
    rows = []
    for theta in directions(step_deg):
        n, lam, fails = level1_direction(layout, env, theta, table, wave_drift)
        fn, fi, flam = min(fails, key=lambda r: (r[0], r[1]))
        rows.append({"theta_deg": float(theta), "intact": {
            "dp_number": n, "wind_speed_m_s": wind[n], "margins": lam},
            "failure": {"thruster": fi, "name": layout.names[fi], "dp_number": fn,
                        "wind_speed_m_s": wind[fn], "margins": flam}})
    intact_min = min(r["intact"]["dp_number"] for r in rows)
    failure_min = min(r["failure"]["dp_number"] for r in rows)
    return {
        "standard": "DNV-ST-0111 Level 1 (static balance; see method and departures)",
        "layout": layout.name,
        "heading_deg": 0.0,
        "direction_convention": "theta: the environment comes from theta deg relative to "
                                "the bow, clockwise (0 head-on, 90 from starboard)",
        "table": [c.__dict__ for c in table],
        "held_rule": "holding margin >= 1 (thrust utilisation <= 100 % of nominal thrust, "
                     "no thrust losses)",
        "wave_drift": _drift_summary(env, table) if wave_drift else "left out",
        "directions": rows,
        "summary": {"intact_min_dp_number": intact_min,
                    "intact_min_wind_speed_m_s": wind[intact_min],
                    "failure_min_dp_number": failure_min,
                    "failure_min_wind_speed_m_s": wind[failure_min]},
    }


def _drift_summary(environment, table):
    """Return the wave drift's model and its beam-on and head-on loads per DP number (JSON)."""
    rows = []
    for c in table:
        if c.dp_number == 0:
            continue
        reflected, m0 = drift_reflection(c.hs, c.tz, environment.T, environment.g)
        rows.append({"dp_number": c.dp_number, "reflected_share": reflected / m0,
                     "beam_on_N": -float(wave_drift_load(environment, 90.0, c.hs, c.tz)[1]),
                     "head_on_N": -float(wave_drift_load(environment, 0.0, c.hs, c.tz)[0])})
    return {"model": "mean drift of a wall-sided box L x B x T in long-crested waves, "
                     "reflected share R^2 = 1 - exp(-2 k T) (dnv_capability.wave_drift_load)",
            "box_m": [environment.L, environment.B, environment.T],
            "tp_per_tz": TP_PER_TZ, "per_dp_number": rows}


def plot_capability(curves, path, title, top):
    """Polar DP capability plot in the standard's style; writes a PNG to path.

    0 deg at the top (environment from ahead), clockwise, radius the DP number 0..top.
    ``curves``: (label, theta_deg list, DP number list, matplotlib format, colour) each,
    closed round the circle.
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig = plt.figure(figsize=(6.4, 6.8))
    ax = fig.add_subplot(projection="polar")
    ax.set_theta_zero_location("N")
    ax.set_theta_direction(-1)
    for label, thetas, values, fmt, colour in curves:
        th = np.deg2rad(list(thetas) + [thetas[0]])
        ax.plot(th, list(values) + [values[0]], fmt, ms=3, color=colour, label=label)
    ax.set_ylim(0, top + 0.5)
    ax.set_yticks(range(1, top + 1))
    ax.set_thetagrids(range(0, 360, 30))
    ax.set_title(title, fontsize=9)
    below = -0.14 if len(curves) <= 2 else -0.19
    ax.legend(loc="lower center", bbox_to_anchor=(0.5, below), ncol=2, fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120, **({"bbox_inches": "tight"} if len(curves) > 2 else {}))
    plt.close(fig)


def plot_level1(result, path, title=None):
    """Polar DP capability plot: DP number per direction, intact and worst-failure curves.

    0 deg at the top (head-on), clockwise, radius the DP number 0..11; writes a PNG to path.
    """
    rows = result["directions"]
    th = [r["theta_deg"] for r in rows]
    intact = [r["intact"]["dp_number"] for r in rows]
    fail = [r["failure"]["dp_number"] for r in rows]
    top = max(c["dp_number"] for c in result["table"])
    s = result["summary"]
    name = result["layout"].split(" (")[0]
    plot_capability(
        [("intact", th, intact, "-o", "tab:blue"),
         ("worst single thruster failure", th, fail, "--s", "tab:red")], path,
        title or f"DP capability Level 1 (DNV-ST-0111 method): {name}\n"
        f"smallest DP number: intact {s['intact_min_dp_number']}, worst single "
        f"failure {s['failure_min_dp_number']}\nenvironment from (deg, relative to "
        "the bow); " + ("wind, current and wave drift"
                        if isinstance(result.get("wave_drift"), dict)
                        else "wind and current, no wave drift"), top)
