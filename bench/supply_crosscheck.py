"""Cross-check of the suite's hull against PythonVehicleSimulator's supply.py model.

    python bench/supply_crosscheck.py

The thruster layout of the suite (dps_common/config/northern_clipper.yaml) is taken from
Fossen's supply-vessel model; the hull it is put on is the paper's (spec section 2). This
script compares the two hulls and what the difference changes for the same thrusters:
the entries of M and D (ours against that model's, relative difference), the open-loop
time constants (eigenvalues of M^-1 D), the sway-to-yaw coupling (the yaw moment per sway
velocity through damping, the yaw acceleration per sway force through added mass, the
steady yaw rate per sway force) and the current's load on the hull at rest D nu_c in a
beam current. Ours is read from the suite's vessel file (dps_common.vessel); the other
model's numbers are hard-coded below from its source, cited. Units SI, body FSD frame
(surge, sway, yaw). docs/thrusters.md quotes what it prints; it only measures.
"""
import argparse
import math
import platform
import time
from pathlib import Path

import numpy as np
from dps_common.cli import command_line
from dps_common.vessel import default_vessel
from dps_sim.environment import EnvironmentConfig
from dps_studies.dnv_capability import (LEVEL1_TABLE, directions, dp_number, level1_load,
                                        margins, wave_drift_load)

#: Published numbers of PythonVehicleSimulator src/python_vehicle_simulator/vehicles/supply.py
#: (github.com/cybergalactic/PythonVehicleSimulator, commit 7a138c62e1f5, the last change of
#: that file; read, not copied): mass m = 6000e3 kg, L = 76.2 m, g = 9.81 m/s^2, and the
#: 3-DOF "bis"-scaled matrices (Fossen 2021, Handbook, App. D), rows surge, sway, yaw.
SUPPLY_SOURCE = ("PythonVehicleSimulator supply.py, commit 7a138c62e1f5 "
                 "(Fossen, Sagatun and Sorensen 1996)")
SUPPLY_MASS, SUPPLY_L, SUPPLY_G = 6000.0e3, 76.2, 9.81
SUPPLY_MBIS = ((1.1274, 0.0, 0.0), (0.0, 1.8902, -0.0744), (0.0, -0.0744, 0.1278))
SUPPLY_DBIS = ((0.0358, 0.0, 0.0), (0.0, 0.1183, -0.0124), (0.0, -0.0041, 0.0308))
#: Beam currents at which the current's load on the hull at rest is shown (m/s): DNV Level 1's
#: from DP 3 on (docs/capability.md) and the paper's Table 2 current (spec section 2).
BEAM_CURRENTS = (0.75, 2.0)
#: The paper's current: speed (m/s) and the direction it sets towards (deg from north).
PAPER_CURRENT = (2.0, 30.0)
NAMES = ("surge", "sway", "yaw")


def supply_matrices():
    """Return (M, D) of the supply.py model, dimensional: the bis scaling undone.

    M = m T Mbis T, D = m sqrt(g / L) T Dbis T with T = diag(1, 1, L) (Fossen 2021, App. D).
    """
    T = np.diag([1.0, 1.0, SUPPLY_L])
    M = SUPPLY_MASS * T @ np.array(SUPPLY_MBIS) @ T
    D = SUPPLY_MASS * math.sqrt(SUPPLY_G / SUPPLY_L) * T @ np.array(SUPPLY_DBIS) @ T
    return M, D


def entry_rows(ours, theirs, label):
    """Rows (entry, ours, theirs, ours / theirs - 1) for every entry either model sets."""
    rows = []
    for i in range(3):
        for j in range(3):
            a, b = float(ours[i, j]), float(theirs[i, j])
            if a == 0.0 and b == 0.0:
                continue
            rel = "0 here" if a == 0.0 else f"{100.0 * (a / b - 1.0):+.1f} %"
            rows.append((f"{label}{i + 1}{j + 1}", f"{a:.4g}", f"{b:.4g}", rel))
    return rows


def time_constants(M, D):
    """Open-loop time constants (s): surge M11 / D11, the two sway-yaw modes, uncoupled.

    The sway-yaw modes are 1 / eigenvalue of the (sway, yaw) block of M^-1 D (surge does
    not couple in either model); "uncoupled" are M22 / D22 and M33 / D33 alone.
    """
    lam = np.linalg.eigvals(np.linalg.solve(M[1:, 1:], D[1:, 1:]))
    if np.any(np.abs(lam.imag) > 1e-9 * np.abs(lam.real)):
        raise SystemExit(f"supply_crosscheck: complex sway-yaw modes {lam}")
    modes = sorted(1.0 / lam.real)
    return (M[0, 0] / D[0, 0], modes[0], modes[1], M[1, 1] / D[1, 1], M[2, 2] / D[2, 2])


def coupling(M, D):
    """Sway-to-yaw coupling figures of one hull (dict of name -> value, SI)."""
    Minv, Dinv = np.linalg.inv(M), np.linalg.inv(D)
    return {
        "yaw moment per sway velocity, -D32 (N m per m/s)": -D[2, 1],
        "sway force per yaw rate, -D23 (N per rad/s)": -D[1, 2],
        "yaw acceleration per sway force, (M^-1)32 (rad/s^2 per MN)": 1e6 * Minv[2, 1],
        "steady yaw rate per sway force, (D^-1)32 (deg/s per MN)":
            1e6 * math.degrees(Dinv[2, 1]),
        "steady sway speed per sway force, (D^-1)22 (m/s per MN)": 1e6 * Dinv[1, 1],
    }


def held_headings(D, vc, beta_deg, n_max):
    """Headings psi whose current yaw moment |D32 Vc sin(beta - psi)| is within n_max (text).

    The current's load on the hull at rest is D nu_c, nu_c = Vc (cos(beta - psi),
    sin(beta - psi), 0) in the body frame; its yaw part is D32 Vc sin(beta - psi) (D31 = 0).
    """
    peak = abs(D[2, 1]) * vc
    if peak <= n_max:
        return "every heading"
    half = math.degrees(math.asin(n_max / peak))
    a, b = beta_deg - half, beta_deg + half
    return (f"{a:.1f} to {b:.1f} deg and {a - 180:.1f} to {b - 180:.1f} deg "
            f"({4 * half:.1f} of 360 deg)")


def level1_with_current_damping(vessel, D_current):
    """Level 1 with the current on D_current: smallest DP numbers, intact margin at that number.

    Returns (intact DP number, worst single failure DP number, smallest intact margin at the
    intact DP number over the directions).

    The loads of dps_studies.dnv_capability (wind, current, mean wave drift; 10 deg grid) on
    the suite's thrusters, with the current's part D nu_c computed on ``D_current`` instead
    of the suite's D (wind and drift unchanged: they do not depend on D).
    """
    env, layout, D = EnvironmentConfig(), vessel.layout, np.asarray(vessel.D)
    intact, failure, lams = [], [], []
    for theta in directions():
        loads = []
        for c in LEVEL1_TABLE[1:]:
            current_load = level1_load(env, theta, 0.0, c.current)     # D nu_c, no wind
            nu_c = np.linalg.solve(D, current_load)
            loads.append(level1_load(env, theta, c.wind_speed, c.current) - current_load
                         + D_current @ nu_c + wave_drift_load(env, theta, c.hs, c.tz))
        lams.append(margins(layout, env, theta, loads=loads))
        intact.append(dp_number(lams[-1]))
        worst = LEVEL1_TABLE[-1].dp_number
        for i in range(layout.m):
            available = np.ones(layout.m, bool)
            available[i] = False
            worst = min(worst, dp_number(margins(layout, env, theta, available=available,
                                                 loads=loads)))
        failure.append(worst)
    n = min(intact)
    return n, min(failure), min(lam[n - 1] for lam in lams)


def table(header, rows):
    """Print a Markdown table."""
    print("| " + " | ".join(header) + " |")
    print("|" + "---|" * len(header))
    for r in rows:
        print("| " + " | ".join(str(c) for c in r) + " |")


def main(argv=None):
    """Print the comparison tables."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.parse_args(argv)
    vessel = default_vessel()
    M, D = np.asarray(vessel.M), np.asarray(vessel.D)
    Ms, Ds = supply_matrices()
    print(f"# supply.py cross-check, {time.strftime('%Y-%m-%d %H:%M', time.gmtime())} UTC on "
          f"{platform.node()} ({platform.machine()}), "
          f"`{command_line('python bench/supply_crosscheck.py', argv)}`")
    print(f"ours: {vessel.name}, vessel file {Path(vessel.source).name} "
          f"(L = {vessel.length_m:g} m, the paper's hull); theirs: {SUPPLY_SOURCE}, "
          f"L = {SUPPLY_L:g} m, m = {SUPPLY_MASS:.4g} kg\n")
    print("## Entries (SI: kg, kg m^2; N s/m, N m s/rad)\n")
    table(("entry", "ours", "supply.py", "ours vs supply.py"),
          entry_rows(M, Ms, "M") + entry_rows(D, Ds, "D"))
    print("\n## Open-loop time constants (s)\n")
    table(("hull", "surge M11/D11", "sway-yaw mode 1", "sway-yaw mode 2",
           "uncoupled sway M22/D22", "uncoupled yaw M33/D33"),
          [("ours", *(f"{v:.1f}" for v in time_constants(M, D))),
           ("supply.py", *(f"{v:.1f}" for v in time_constants(Ms, Ds)))])
    print("\n## Sway-to-yaw coupling\n")
    co, cs = coupling(M, D), coupling(Ms, Ds)
    table(("quantity", "ours", "supply.py", "ours / supply.py"),
          [(k, f"{co[k]:.4g}", f"{cs[k]:.4g}",
            "-" if cs[k] == 0.0 else f"{co[k] / cs[k]:.2f}") for k in co])
    print("\n## The current's load on the hull at rest, D nu_c, beam current (from port, "
          "setting to starboard: nu_c = (0, V, 0))\n")
    rows = []
    for v in BEAM_CURRENTS:
        nu_c = np.array([0.0, v, 0.0])
        lo, ls = D @ nu_c, Ds @ nu_c
        rows.append((f"{v:g} m/s", f"{lo[1] / 1e3:.0f} kN / {lo[2] / 1e6:.2f} MN m",
                     f"{ls[1] / 1e3:.0f} kN / {ls[2] / 1e6:.2f} MN m"))
    table(("current", "ours: sway / yaw", "supply.py: sway / yaw"), rows)
    vc, beta = PAPER_CURRENT
    n_max = float(vessel.tau_max[2])
    print(f"\n## Headings held in the paper's current ({vc:g} m/s towards {beta:g} deg) "
          f"within the paper's yaw limit {n_max:.4g} N m\n")
    table(("hull", "largest yaw moment of the current (MN m)", "headings held"),
          [(name, f"{abs(d[2, 1]) * vc / 1e6:.2f}", held_headings(d, vc, beta, n_max))
           for name, d in (("ours", D), ("supply.py", Ds))])
    print("\n## DP capability Level 1 of the suite's thrusters, the current's load on either D\n")
    rows = []
    for name, d in (("ours", D), ("supply.py", Ds)):
        n, nf, lam = level1_with_current_damping(vessel, d)
        rows.append((name, n, nf, f"{lam:.4f}"))
    table(("current load on", "smallest DP number intact", "with the worst single failure",
           "smallest intact margin at that DP number"), rows)


if __name__ == "__main__":
    main()
