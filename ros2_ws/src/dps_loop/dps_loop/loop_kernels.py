"""The closed loop of run_core as one compiled kernel over steps and vessels.

``run_steps`` runs steps k0 .. k1-1 of B vessels, each step as dps_loop.core describes it
and with the same kernels the classes and the ROS nodes call one step at a time:
measurement (the published true state, or the sensors then the observer), the reference
(precomputed per step: a pure function of k), the control law, the actuation (the
saturated force on the hull, or the allocation then the thrusters) and the plant's RK4
step. Per vessel and step it writes a record row ``rec[b, k]`` (columns below; the optional
blocks of the observer and the thrusters start at ``offsets``) and the final state stays in
the state arrays. The caller (dps_loop.core) lays the arrays out and reads them back.
"""
import numpy as np
from dps_common.jit import njit
from dps_common.kmath import wrap
from dps_common.thruster_kernels import T_K
from dps_control.allocation_kernels import RES_SIZE, TS_CMD, TS_ROWS, TS_RPM, TS_T, allocate
from dps_control.control_kernels import OUT_SIZE, adapt, command
from dps_control.observer_kernels import WORK as OBS_WORK
from dps_control.observer_kernels import update as observer_update
from dps_sim.plant_kernels import (LOADS_REC, LOADS_SIZE, fault_state, limit_force, rk4_step,
                                   thruster_step)
from dps_sim.sensor_kernels import measure

# columns of a record row
R_ETA, R_NU, R_TAU, R_CMD, R_SAT, R_DIST, R_STATUS = 0, 3, 6, 9, 12, 15, 18   # status: 15
R_BASE = 33
# the observer block (from offsets[0]): eta_hat, nu_hat, eta_wave, nu_wave, bias, eta_std,
# nu_std (3 each), then the measured x, y, psi
O_EST, O_MEAS = 0, 21
O_SIZE = 24
# the thruster block (from offsets[1]), m each: thrust, rpm, angle, available, thrust_cmd,
# rpm_cmd, angle_cmd; then tau_allocated, tau_unattained, tau_applied (3 each)
TH_ROWS = 7


def record_width(observer, m):
    """(columns of a record row, offsets of the observer and thruster blocks)."""
    obs = R_BASE
    thr = obs + (O_SIZE if observer else 0)
    return thr + ((TH_ROWS * m + 9) if m else 0), np.array([obs, thr], dtype=np.int64)


@njit
def _observe(k, b, z, zrow, SP, bias, gnss_ok, gyro_ok, ox, oP, Fc, Minv, Qh, OV, dt,
             last_tau, est, work, row, off, eta_c, nu_c):
    """Sensors then observer for step k of vessel b; eta_c, nu_c get the estimate."""
    y = row[off + O_MEAS:off + O_MEAS + 3]
    measure(k, row[R_ETA:R_ETA + 3], z[b, zrow], bias[b], SP, gnss_ok[k], gyro_ok[k], y)
    observer_update(k == 0, 1, ox[b], oP[b], last_tau[b], gnss_ok[k], gyro_ok[k], y, Fc, Minv,
                    Qh, OV, dt, work, est)
    for i in range(7):
        for j in range(3):
            row[off + O_EST + 3 * i + j] = est[i, j]
    for j in range(3):
        eta_c[j], nu_c[j] = est[0, j], est[1, j]


@njit
def _thrusters(k, b, law, P, theta, nblk, integ, pend, feedback, cout, TL, FT, rpm, alpha,
               flags, AD, stepf, POLY, NPOLY, AS, dt, ts, res, ncmd, acmd, f, tau4, row, off):
    """Allocation, the applied force to the law, the thrusters' step; tau4 gets the forces.

    flags (4, m) bool scratch: zero, stuck, available, held.
    """
    m = rpm.shape[1]
    zero, stuck, available, held = flags[0], flags[1], flags[2], flags[3]
    fault_state(k * dt, FT, zero, stuck)
    thrust = row[off:off + m]
    for j in range(m):
        if zero[j]:
            rpm[b, j] = 0.0
        held[j] = zero[j] or stuck[j]
        available[j] = not held[j]
        thrust[j] = TL[T_K, j] * rpm[b, j] * abs(rpm[b, j])
        row[off + m + j], row[off + 2 * m + j] = rpm[b, j], alpha[b, j]
        row[off + 3 * m + j] = 1.0 if available[j] else 0.0
    allocate(cout[0:3], thrust, alpha[b], available, TL, AD, stepf, POLY, NPOLY, AS[b], dt,
             ts, res)
    for j in range(m):
        ncmd[j], acmd[j] = ts[TS_RPM, j], ts[TS_CMD, j]
        row[off + 4 * m + j] = ts[TS_T, j]
        row[off + 5 * m + j], row[off + 6 * m + j] = ncmd[j], acmd[j]
    for i in range(3):
        row[off + 7 * m + i], row[off + 7 * m + 3 + i] = res[i], res[3 + i]
    if feedback:     # the deferred update with the force really applied (else done)
        adapt(law, P[b], theta[b], nblk[b], integ[b], pend[b], res[0:3], True, cout)
    thruster_step(rpm[b], alpha[b], ncmd, acmd, held, TL, dt, f)
    for i in range(3):
        tau4[0, i], tau4[1, i], tau4[2, i], tau4[3, i] = f[0, i], f[1, i], f[1, i], f[2, i]


@njit
def run_steps(k0, k1, X, Mi, D, W, E, EI, group, ework, tau_lo, tau_hi, law, P, theta, nblk,
              integ, pend, feedback, REF, observer, z, SP, bias, gnss_ok, gyro_ok, ox, oP, Fc,
              Minv, Qh, OV, thrusters, TL, FT, rpm, alpha, AD, stepf, POLY, NPOLY, AS, dt,
              last_tau, offsets, rec):
    """Run steps k0 .. k1-1 of every vessel (see the module docstring).

    z holds the sensors' normals of steps k0 .. from its row 0.
    """
    S, K, lo = np.zeros((4, 6)), np.zeros((4, 6)), np.zeros(LOADS_SIZE)
    lrec, cwork, cout = np.zeros(LOADS_REC), np.zeros(16), np.zeros(OUT_SIZE)
    tau4, est, owork = np.zeros((4, 3)), np.zeros((8, 3)), np.zeros((OBS_WORK, 18, 18))
    m = TL.shape[1]
    ts, res, f = np.zeros((TS_ROWS, m)), np.zeros(RES_SIZE), np.zeros((3, 3))
    ncmd, acmd = np.zeros(m), np.zeros(m)
    flags = np.zeros((4, m), dtype=np.bool_)
    eta_c, nu_c, sat = np.zeros(3), np.zeros(3), np.zeros(3, dtype=np.bool_)
    for b in range(X.shape[0]):
        x = X[b]
        for k in range(k0, k1):
            row = rec[b, k]
            for j in range(3):
                row[R_ETA + j], row[R_NU + j] = x[j], x[3 + j]
                eta_c[j], nu_c[j] = x[j], x[3 + j]
            row[R_ETA + 2] = eta_c[2] = wrap(x[2])
            if observer:
                _observe(k, b, z, k - k0, SP, bias, gnss_ok, gyro_ok, ox, oP, Fc, Minv, Qh,
                         OV, dt, last_tau, est, owork, row, offsets[0], eta_c, nu_c)
            command(law, P[b], theta[b], nblk[b], integ[b], eta_c, nu_c, REF[k, 0:3],
                    REF[k, 3:6], feedback, pend[b], cwork, cout)
            for j in range(3):
                row[R_TAU + j], row[R_CMD + j], row[R_SAT + j] = cout[j], cout[3 + j], \
                    cout[6 + j]
            for j in range(15):
                row[R_STATUS + j] = cout[9 + j]
            if thrusters:
                _thrusters(k, b, law, P, theta, nblk, integ, pend, feedback, cout, TL, FT, rpm,
                           alpha, flags, AD, stepf, POLY, NPOLY, AS, dt, ts, res, ncmd, acmd, f,
                           tau4, row, offsets[1])
                for j in range(3):
                    last_tau[b, j] = (tau4[0, j] + 4.0 * tau4[1, j] + tau4[3, j]) / 6.0
                    row[offsets[1] + 7 * m + 6 + j] = last_tau[b, j]
            else:
                limit_force(cout[0:3], tau_lo, tau_hi, last_tau[b], sat)
                for s in range(4):
                    for j in range(3):
                        tau4[s, j] = last_tau[b, j]
            rk4_step(x, k, dt, tau4, Mi[b], D[b], W[b], E, EI, group, ework, S, K, lo, lrec)
            for j in range(3):
                row[R_DIST + j] = (lrec[j] + lrec[3 + j]) + lrec[9 + j]
