"""Sensors and the wave-filtering observer (pure core) against independent oracles.

- the sensor model's statistics (white noise, Gauss-Markov bias, rates, dropouts, streams);
- the observer converges from a wrong initial estimate;
- its wave filter: the attenuation of a synthetic wave-frequency component at the peak
  frequency and the passing of the low-frequency motion, measured on the filter and compared
  with the transfer function of the steady-state Kalman filter computed independently
  (scipy's expm (Van Loan) and discrete algebraic Riccati solver on a model written out
  here);
- the bias estimate converges to a constant applied load;
- drift through a DGNSS dropout stays within the bound the filter's covariance predicts;
- the closed loop with sensors and observer (run_core, measurement "observer").
"""
import math

import numpy as np
import pytest
from dps_common.faults import Fault
from dps_common.marine import wrap_angle
from dps_common.sensing import GnssFigures, GyroFigures, SensorFigures
from dps_common.vessel import default_vessel
from dps_control.observer import ObserverConfig, WaveFilterEKF
from dps_sim.sensors import SensorModel
from scipy.linalg import expm, solve_discrete_are

VESSEL = default_vessel()

DT = 0.1


class _Meas:
    """A measurement for WaveFilterEKF.update built by hand (one vessel)."""

    def __init__(self, x=None, y=None, psi=None):
        self.gnss_valid = x is not None
        self.gyro_valid = psi is not None
        self.position = np.array([[x, y]]) if x is not None else np.full((1, 2), np.nan)
        self.heading = np.array([psi if psi is not None else np.nan])


# ------------------------------------------------------------------------------ sensors
def test_sensor_noise_bias_and_rates_match_the_figures():
    fig = SensorFigures(gnss=GnssFigures(rate_hz=1.0, white_std_m=0.5, bias_std_m=2.0,
                                         bias_time_s=50.0),
                        gyro=GyroFigures(rate_hz=10.0, white_std_deg=0.2, bias_std_deg=1.0,
                                         bias_time_s=20.0))
    B, n = 64, 2000
    sm = SensorModel(fig, seeds=range(B), dt=DT)
    truth = np.zeros((B, 3))
    xs, psis, biases = [], [], []
    for k in range(n):
        m = sm.measure(k, truth)
        assert m.gnss_valid == (k % 10 == 0) and m.gyro_valid
        assert np.all(np.isnan(m.position)) != m.gnss_valid
        if m.gnss_valid:
            xs.append(m.position[:, 0].copy())
        psis.append(m.heading.copy())
        biases.append(sm.bias.copy())
    xs, psis, biases = np.array(xs), np.array(psis), np.array(biases)
    # stationary total std: hypot(white, bias)
    assert xs.std() == pytest.approx(math.hypot(0.5, 2.0), rel=0.1)
    assert psis.std() == pytest.approx(math.radians(math.hypot(0.2, 1.0)), rel=0.1)
    # the white part: heading minus its bias
    white = psis - biases[:, :, 2]
    assert white.std() == pytest.approx(math.radians(0.2), rel=0.05)
    # Gauss-Markov: lag-L autocorrelation exp(-L dt / T) of the heading bias
    b = biases[:, :, 2]
    lag = 100   # 10 s, T = 20 s
    rho = np.mean(b[lag:] * b[:-lag]) / np.mean(b * b)
    assert rho == pytest.approx(math.exp(-10.0 / 20.0), abs=0.08)


def test_sensor_dropouts_and_streams():
    faults = (Fault(time_s=5.0, until_s=8.0, sensor="gnss", mode="dropout"),
              Fault(time_s=2.0, until_s=2.5, sensor="gyro", mode="dropout"),
              Fault(time_s=1.0, thruster=0, mode="zero"))
    a = SensorModel(seeds=(7,), faults=faults, dt=DT)
    b = SensorModel(seeds=(7,), dt=DT)
    for k in range(120):
        ma, mb = a.measure(k, np.zeros((1, 3))), b.measure(k, np.zeros((1, 3)))
        t = k * DT
        assert ma.gnss_dropout == (5.0 <= t + 1e-9 < 8.0 - 1e-9 or 5.0 <= t < 8.0)
        if ma.gnss_valid:
            np.testing.assert_array_equal(ma.position, mb.position)   # same draws
        if 5.0 <= t < 8.0:
            assert not ma.gnss_valid and mb.gnss_valid == (k % 10 == 0)
        if 2.0 <= t < 2.5:
            assert not ma.gyro_valid and ma.gyro_dropout
        elif ma.gyro_valid:
            assert ma.heading[0] == mb.heading[0]
    with pytest.raises(ValueError, match="unknown sensor 'lidar'"):
        SensorModel(faults=(Fault(time_s=0.0, sensor="lidar", mode="dropout"),))
    with pytest.raises(ValueError, match="gnss.rate_hz = 3 Hz"):
        SensorModel(SensorFigures(gnss=GnssFigures(rate_hz=3.0)), dt=DT)


# ------------------------------------------------------------------------------ observer
def test_converges_from_a_wrong_initial_estimate():
    """A vessel at rest at a pose; the observer starts 30 m, -20 m and 15 deg off."""
    cfg = ObserverConfig(initial_from_measurement=False, initial_eta=(30.0, -20.0, 15.0),
                         initial_std=(50.0, 50.0, 20.0))
    ekf = WaveFilterEKF(cfg, dt=DT)
    sm = SensorModel(seeds=(1,), dt=DT)
    truth = np.array([[5.0, 3.0, math.radians(40.0)]])
    zero = np.zeros((1, 3))
    errors, stds = [], []
    for k in range(6000):
        est = ekf.update(k, sm.measure(k, truth), zero)
        e = est.eta[0] - truth[0]
        e[2] = wrap_angle(e[2])
        errors.append(e)
        stds.append(est.eta_std[0])
    errors, stds = np.abs(np.array(errors)), np.array(stds)
    assert errors[0, 0] > 20 and errors[0, 2] > math.radians(10)
    late = slice(3000, None)   # after 300 s
    # within the sensors' accuracy (0.04 m, 0.27 deg 1 sigma) and the filter's own bound
    assert errors[late, 0:2].max() < 0.25
    assert errors[late, 2].max() < math.radians(1.2)
    assert np.all(errors[late] < 4.0 * stds[late] + 1e-3)
    assert np.all(np.abs(est.nu[0]) < [0.02, 0.02, math.radians(0.05)])


def _steady_state_filter(cfg, fig, dt):
    """(Phi, K) of the steady-state Kalman filter of the observer's model at psi = 0.

    Written out from the model of the observer's docstring, independently of its code:
    Van Loan discretisation with scipy's expm, the gain from scipy's DARE solver.
    """
    deg = np.array([1.0, 1.0, math.pi / 180.0])
    w0 = np.array(cfg.wave_frequency)
    lam = np.array(cfg.wave_damping)
    kw = np.array(cfg.wave_motion_std) * deg * np.sqrt(4.0 * lam * w0)
    Mi = np.linalg.inv(VESSEL.M)
    i3, z = np.eye(3), np.zeros((3, 3))
    tb, tbeta = np.array(cfg.bias_time_s), np.array(fig.bias_time())
    A = np.block([
        [z, i3, z, z, z, z],
        [-np.diag(w0 ** 2), -np.diag(2.0 * lam * w0), z, z, z, z],
        [z, z, z, z, i3, z],
        [z, z, z, -np.diag(1.0 / tb), z, z],
        [z, z, z, Mi, -Mi @ VESSEL.D, z],
        [z, z, z, z, z, -np.diag(1.0 / tbeta)]])
    Q = np.zeros((18, 18))
    Q[3:6, 3:6] = np.diag(kw ** 2)
    Q[9:12, 9:12] = np.diag(np.array(cfg.bias_noise) ** 2)
    Q[12:15, 12:15] = Mi @ np.diag(np.array(cfg.force_noise) ** 2) @ Mi.T
    Q[15:18, 15:18] = np.diag(2.0 * np.array(fig.bias_std()) ** 2 / tbeta)
    n = 18
    vl = expm(np.block([[-A, Q], [np.zeros((n, n)), A.T]]) * dt)
    Phi = vl[n:, n:].T
    Qd = Phi @ vl[:n, n:]
    H = np.hstack([z, i3, i3, z, z, i3])
    R = np.diag(np.array(fig.white_std()) ** 2)
    P = solve_discrete_are(Phi.T, H.T, Qd, R)
    K = P @ H.T @ np.linalg.inv(H @ P @ H.T + R)
    return Phi, K, H


def _gain_eta(Phi, K, H, w, dt):
    """|eta_hat / y| (3,) at frequency w of the steady-state filter (diagonal entries)."""
    n = Phi.shape[0]
    acl = (np.eye(n) - K @ H) @ Phi
    z = np.exp(1j * w * dt)
    G = np.linalg.solve(z * np.eye(n) - acl, K) * z
    return np.abs(np.diagonal(G[6:9, :]))


def _amplitude(t, signal, w):
    """Least-squares amplitude of the component at w of a signal."""
    basis = np.column_stack([np.sin(w * t), np.cos(w * t), np.ones_like(t)])
    coef, *_ = np.linalg.lstsq(basis, signal, rcond=None)
    return math.hypot(coef[0], coef[1])


def test_wave_filter_attenuation_at_the_peak_frequency_matches_its_transfer_function():
    """Measure x as a slow LF motion plus a wave component at wp; filter fed noise-free.

    The filter runs with its covariance propagation (an EKF at psi ~ 0 is the linear filter),
    so its attenuation at wp must equal the independently computed steady-state transfer
    function; the wave component must come out attenuated, the LF motion passed.
    """
    fig = SensorFigures(gnss=GnssFigures(rate_hz=10.0))   # every step: a time-invariant filter
    cfg = ObserverConfig()
    wp = cfg.wave_frequency[0]
    w_lf = 0.01                                           # a 10 min period: LF motion
    Phi, K, H = _steady_state_filter(cfg, fig, DT)
    g_wp = _gain_eta(Phi, K, H, wp, DT)[0]
    g_lf = _gain_eta(Phi, K, H, w_lf, DT)[0]
    assert g_wp < 0.3 and abs(g_lf - 1.0) < 0.01        # what a wave filter must do
    ekf = WaveFilterEKF(cfg, fig, dt=DT)
    n = 30000
    t = np.arange(n) * DT
    a_wave, a_lf = 0.5, 2.0
    y = a_wave * np.sin(wp * t) + a_lf * np.sin(w_lf * t)
    zero = np.zeros((1, 3))
    x_hat = np.empty(n)
    for k in range(n):
        x_hat[k] = ekf.update(k, _Meas(y[k], 0.0, 0.0), zero).eta[0, 0]
    late = slice(12000, None)                             # after the filter has settled
    measured_wp = _amplitude(t[late], x_hat[late], wp) / a_wave
    measured_lf = _amplitude(t[late], x_hat[late], w_lf) / a_lf
    assert measured_wp == pytest.approx(g_wp, rel=0.05, abs=0.005)
    assert measured_lf == pytest.approx(g_lf, rel=0.02)
    # and the raw measurement's wave component really is reduced by that factor
    assert measured_wp < 0.3


def test_bias_estimate_converges_to_a_constant_applied_load():
    """A constant earth-frame load b0 held by thrust -b0: the vessel stays at rest.

    The observer knows only the thrust and the measurements; its bias must converge to b0.
    """
    psi = math.radians(30.0)
    b0 = np.array([8.0e4, -1.5e5, 2.0e6])                 # N, N, N*m, earth frame
    c, s = math.cos(psi), math.sin(psi)
    load_body = np.array([c * b0[0] + s * b0[1], -s * b0[0] + c * b0[1], b0[2]])
    tau = -load_body[None, :]
    ekf = WaveFilterEKF(dt=DT)
    sm = SensorModel(seeds=(4,), dt=DT)
    truth = np.array([[10.0, -4.0, psi]])
    hist = []
    for k in range(20000):
        est = ekf.update(k, sm.measure(k, truth), tau if k else np.zeros((1, 3)))
        hist.append(est.bias[0])
    hist = np.array(hist)
    b_std = np.sqrt(np.diagonal(ekf.P[0])[9:12])
    late = hist[-3000:].mean(axis=0)
    assert np.all(np.abs(hist[0] - b0) > 0.5 * np.abs(b0))      # it did start far off
    np.testing.assert_allclose(late, b0, rtol=0.1)
    assert np.all(np.abs(late - b0) < 3.0 * b_std + 0.02 * np.abs(b0))


def test_drift_through_a_dropout_stays_within_the_predicted_bound():
    """Closed loop case 1 (RAFC on the observer), DGNSS out for 60 s at station keeping."""
    from dps_loop.core import run_core
    from dps_loop.scenario import scenario
    t0, t1 = 200.0, 260.0
    sc = scenario("case1", measurement="observer",
                  faults=(Fault(time_s=t0, until_s=t1, sensor="gnss", mode="dropout"),))
    seeds = (0, 1, 2, 3)
    n = 3000
    r = run_core(sc, "rafc", seeds=seeds, n_steps=n)
    t = r["t"][:n]
    drop = (t >= t0) & (t < t1)
    np.testing.assert_array_equal(r["gnss_dropout"], drop)
    assert not r["gnss_valid"][drop].any() and r["gyro_valid"][drop].all()
    # the estimate of the total pose eta + eta_w against the truth, with its predicted std
    total = r["eta_hat"][:, :n, 0:2] + r["eta_wave"][:, :n, 0:2]
    err = np.abs(total - r["eta"][:, :n, 0:2])
    std = r["eta_std"][:, :n, 0:2]
    before = t < t0
    # the covariance grows through the dropout: its prediction of the drift
    assert np.all(std[:, drop][:, -1] > 3.0 * std[:, before][:, -1])
    # and bounds it: within 3.5 predicted sigma (sensor bias included) at every dropout step
    ratio = err[:, drop] / std[:, drop]
    assert ratio.max() < 3.5, ratio.max()
    # the drift itself is real (over 5 cm in 60 s of dead reckoning while the current ramps
    # in: the bias changes and is not observed) and within the bound a DP operator sees
    assert 0.05 < err[:, drop].max() < 3.5 * std[:, drop].max()
    # back within the sensors' accuracy 30 s after the fixes return
    after = t >= t1 + 30.0
    assert err[:, after].max() < 0.3


def test_observer_stage_in_the_loop_filters_and_tracks():
    """Case 1 with sensors and observer: estimate near the truth, less thrust variation."""
    from dps_eval.estimation import thrust_variation
    from dps_loop.core import run_core
    from dps_loop.scenario import scenario
    n = 3000
    obs = run_core(scenario("case1", measurement="observer"), "rafc", seeds=(5,), n_steps=n)
    true = run_core(scenario("case1"), "rafc", seeds=(5,), n_steps=n)
    for key in ("eta_hat", "nu_hat", "eta_wave", "bias", "gnss", "gyro", "gnss_valid"):
        assert key in obs
    e = obs["eta_hat"][0, 1000:] - obs["eta"][0, 1000:n]
    assert np.sqrt(np.mean(e[:, 0:2] ** 2)) < 0.15
    assert np.sqrt(np.mean(np.degrees(e[:, 2]) ** 2)) < 0.5
    tv_obs = np.array(thrust_variation(obs["tau"][0, 1000:]))
    tv_true = np.array(thrust_variation(true["tau"][0, 1000:]))
    assert np.all(tv_obs < 0.5 * tv_true), tv_true / tv_obs
    # the same seed and scenario give the same numbers (the sensors' stream 3 is seeded)
    again = run_core(scenario("case1", measurement="observer"), "rafc", seeds=(5,),
                     n_steps=200)
    np.testing.assert_array_equal(again["eta_hat"], obs["eta_hat"][:, :200])


# ------------------------------------------------------------------------------ metrics
def test_estimation_metrics_and_thrust_variation_on_known_signals():
    from dps_eval.estimation import estimation_metrics, flag_windows, thrust_variation
    n = 1000
    t = np.arange(n) * DT
    eta = np.zeros((n, 3))
    eta[:, 2] = math.pi - 0.001                      # across the wrap: errors are small
    eta_hat = eta.copy()
    eta_hat[:, 0] += 0.3                            # 0.3 m north, 0.4 m east: 0.5 m
    eta_hat[:, 1] += 0.4
    eta_hat[:, 2] = -math.pi + 0.001                # 0.002 rad across +-pi
    nu, nu_hat = np.zeros((n, 3)), np.zeros((n, 3))
    nu_hat[500:600, 0] = 0.2
    flags = (t >= 50.0) & (t < 60.0)
    windows = flag_windows(t, flags)
    assert windows == [(50.0, 60.0)]
    m = estimation_metrics(t, eta, nu, eta_hat, nu_hat, {"gnss": windows})
    w = m["whole_run"]
    assert w["position_m"]["rms"] == pytest.approx(0.5) and w["position_m"]["max"] == (
        pytest.approx(0.5))
    assert w["heading_deg"]["max"] == pytest.approx(math.degrees(0.002))
    assert w["u_m_s"]["max"] == pytest.approx(0.2)
    assert w["u_m_s"]["rms"] == pytest.approx(0.2 * math.sqrt(0.1))
    (d,) = m["dropouts"]
    assert d["n"] == 100 and d["u_m_s"]["rms"] == pytest.approx(0.2)
    tau = np.zeros((5, 3))
    tau[2] = [1.0, -2.0, 3.0]
    assert thrust_variation(tau) == [2.0, 4.0, 6.0]


def test_observer_comparison_pairs_seeds_and_gives_the_factor():
    from dps_eval.observer_compare import observer_comparison

    def m(seed, fluct, tv, offset):
        return {"seed": seed, "fluctuation_m": {"mean": fluct},
                "settled_offset_m": {"max": offset},
                "thrust_variation": {"sum_abs_dtau": tv}}
    results = {"rafc": [m(0, 1.0, [10.0, 20.0, 30.0], -0.001),
                        m(1, 2.0, [12.0, 20.0, 30.0], 0.0005)],
               "rafc+observer": [m(1, 2.5, [3.0, 5.0, 10.0], 0.01),
                                 m(0, 1.2, [2.0, 5.0, 10.0], 0.002)]}
    text, out = observer_comparison(results)
    row = out["rafc"]
    f = row["metrics"]["fluctuation_m"]
    assert f["mean"] == pytest.approx((0.2 + 0.5) / 2) and f["n"] == 2
    assert f["relative"] == pytest.approx(0.35 / 1.5)
    # a signed offset scattered about zero gets its difference but no relative change
    o = row["metrics"]["settled_offset_m"]
    assert o["mean"] == pytest.approx((0.003 + 0.0095) / 2) and o["relative"] is None
    (line,) = [ln for ln in text.splitlines() if ln.startswith("| settled_offset_m |")]
    assert line.endswith("| - |")
    assert row["thrust_variation_factor"]["X"]["mean"] == pytest.approx((5.0 + 4.0) / 2)
    assert row["thrust_variation_factor"]["N"]["mean"] == pytest.approx(3.0)
    assert "on the observer vs on the true state" in text
    assert observer_comparison({"rafc": results["rafc"]}) == ("", None)


def test_observer_for_sea_gives_the_defaults_for_the_table2_sea():
    """The shipped wave-model figures are the design calculation for case 1's sea at 20 deg.

    observer_for_sea (dps_loop.observation, used by Level 3 on the observer) must give them
    back (the defaults are rounded to two digits) and w0 = wp; another sea gives its own.
    """
    from dps_loop.observation import observer_for_sea
    from dps_sim.environment import EnvironmentConfig
    from dps_sim.seastate import wave_motion_std
    table2 = EnvironmentConfig()
    tuned = observer_for_sea(table2, math.radians(20.0))
    shipped = ObserverConfig()
    assert tuned.wave_frequency == shipped.wave_frequency == (table2.wp,) * 3
    assert np.allclose(tuned.wave_motion_std, shipped.wave_motion_std, rtol=0.02, atol=0)
    for name in ("wave_damping", "bias_time_s", "bias_std", "bias_noise", "force_noise"):
        assert getattr(tuned, name) == getattr(shipped, name), name
    rough = EnvironmentConfig(hs=5.7, wp=0.45, wave_direction_deg=90.0)
    other = observer_for_sea(rough, 0.0)
    sx, sy, spsi = wave_motion_std(rough, VESSEL.M, VESSEL.D, 0.0)
    assert other.wave_frequency == (0.45,) * 3
    assert other.wave_motion_std == pytest.approx((sx, sy, math.degrees(spsi)), rel=1e-12)
    assert other.wave_motion_std[1] > 10 * shipped.wave_motion_std[1]   # beam sea, 7x Hs
