"""Tests of the pure dps_sim core: vessel helpers, environment, plant (numpy only)."""
import math

import numpy as np
import pytest
from dps_common.marine import check_spd, rotation, saturate, wrap_angle
from dps_common.vessel import default_vessel
from dps_sim.environment import (
    Environment,
    EnvironmentConfig,
    pm_spectrum,
    sinc,
    sinc_prime,
    wave_slots,
)
from dps_sim.plant import Plant, PlantConfig

VESSEL = default_vessel()

OFF = EnvironmentConfig(enabled=False)
SPEC_STD = np.array([1.5e5, 1.3e5, 4.8e6])          # spec section 3, psi = 20 deg


def reference_wave_loads(env, i, t, eta):
    """Spec section 3 Froude-Krylov formulas, written out plainly for one vessel."""
    cfg, c = env.config, env.wave_components[i]
    x, y, psi = eta
    br = c.beta - psi
    a = c.k * np.cos(br) * cfg.L / 2
    b = c.k * np.sin(br) * cfg.B / 2
    Z = (1 - np.exp(-c.k * cfg.T)) / c.k
    th = c.omega * t + c.phase - c.k * (x * np.cos(c.beta) + y * np.sin(c.beta))
    rgz = cfg.rho * cfg.g * c.amplitude * Z * cfg.wave_scale
    X = -2 * rgz * cfg.B * sinc(b) * np.sin(a) * np.sin(th)
    Y = -2 * rgz * cfg.L * sinc(a) * np.sin(b) * np.sin(th)
    N = rgz * (cfg.B ** 2 * np.sin(a) * sinc_prime(b)
               - cfg.L ** 2 * np.sin(b) * sinc_prime(a)) * np.cos(th)
    return np.array([X.sum(), Y.sum(), N.sum()])


def reference_wave_drift(env, i, eta):
    """Mean wave drift of one vessel's components, written out plainly (wave_drift_share)."""
    cfg, c = env.config, env.wave_components[i]
    br = c.beta - eta[2]
    m = 0.5 * cfg.rho * cfg.g * c.amplitude ** 2 * (1.0 - np.exp(-2.0 * c.k * cfg.T)) \
        * cfg.wave_scale
    return np.array([np.sum(m * cfg.B * np.cos(br) * np.abs(np.cos(br))),
                     np.sum(m * cfg.L * np.sin(br) * np.abs(np.sin(br))), 0.0])


def reference_slow_drift(env, i, t, eta):
    """Newman's slowly varying drift within each direction, as a plain double sum.

    F = sum over directions of sum_ij A_i A_j (T_i + T_j) / 2 cos(th_i - th_j), T_i A_i^2
    the mean drift of component i alone (reference_wave_drift's terms).
    """
    cfg, c = env.config, env.wave_components[i]
    br = c.beta - eta[2]
    share = 0.5 * cfg.rho * cfg.g * (1.0 - np.exp(-2.0 * c.k * cfg.T)) * cfg.wave_scale
    per_a2 = (share * cfg.B * np.cos(br) * np.abs(np.cos(br)),
              share * cfg.L * np.sin(br) * np.abs(np.sin(br)))
    th = c.omega * t + c.phase - c.k * (eta[0] * np.cos(c.beta) + eta[1] * np.sin(c.beta))
    out = np.zeros(3)
    for direction in np.unique(c.beta):
        idx = np.nonzero(c.beta == direction)[0]
        for i_ in idx:
            for j in idx:
                aa = c.amplitude[i_] * c.amplitude[j] * math.cos(th[i_] - th[j])
                for dof in (0, 1):
                    out[dof] += aa * 0.5 * (per_a2[dof][i_] + per_a2[dof][j])
    return out


def random_states(seed, n, batch=3):
    """Yield n random (t s, eta (batch, 3)): times to 9000 s, positions to 500 m, any heading."""
    rng = np.random.default_rng(seed)
    for _ in range(n):
        yield rng.uniform(0, 9000), np.column_stack(
            [rng.uniform(-500, 500, batch), rng.uniform(-500, 500, batch),
             rng.uniform(-7, 7, batch)])


def run(plant, tau, n):
    out = np.empty((n + 1, plant.batch, 6))
    out[0] = np.hstack([plant.eta, plant.nu])
    for i in range(n):
        plant.step(tau)
        out[i + 1] = np.hstack([plant.eta, plant.nu])
    return out


# ----------------------------------------------------------------------------- vessel
def test_rotation_orthonormal_many_headings():
    psi = np.linspace(-20.0, 20.0, 1001)
    J = rotation(psi)
    assert J.shape == (1001, 3, 3)
    eye = np.broadcast_to(np.eye(3), J.shape)
    assert np.allclose(J @ np.swapaxes(J, -1, -2), eye, atol=1e-14)
    assert np.allclose(np.linalg.det(J), 1.0, atol=1e-14)
    assert rotation(0.3).shape == (3, 3)
    assert rotation(np.zeros((4, 2))).shape == (4, 2, 3, 3)
    # body surge at heading 90 deg moves east
    assert np.allclose(rotation(np.pi / 2) @ [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], atol=1e-15)


def test_wrap_angle_range():
    a = np.concatenate([np.linspace(-50, 50, 10001), [np.pi, -np.pi, 3 * np.pi, -3 * np.pi,
                                                      np.nextafter(np.pi, 4), 0.0]])
    w = wrap_angle(a)
    assert np.all(w > -np.pi) and np.all(w <= np.pi)
    assert np.allclose(np.sin(w), np.sin(a), atol=1e-12)
    assert np.allclose(np.cos(w), np.cos(a), atol=1e-12)
    assert wrap_angle(-np.pi) == np.pi and wrap_angle(np.pi) == np.pi
    assert isinstance(wrap_angle(1.0), float)


def test_saturate_clips_and_flags_per_dof():
    tau = np.array([[3e6, -1e6, -4e6], [0.0, 2.272e6, 5e6]])
    sat, flag = saturate(tau, -VESSEL.tau_max, VESSEL.tau_max)
    assert np.array_equal(sat, [[2.268e6, -1e6, -3.674e6], [0.0, 2.272e6, 3.674e6]])
    # the one rule: at or beyond a limit is saturated (2.272e6 sits exactly on it)
    assert np.array_equal(flag, [[True, False, True], [False, True, True]])
    sat, flag = saturate(np.nextafter(2.272e6, 0.0), -VESSEL.tau_max[1], VESSEL.tau_max[1])
    assert not flag
    # asymmetric limits, scalar-shaped input
    sat, flag = saturate([1.0, -5.0, 2.0], [-1.0, -2.0, 3.0], [0.5, 2.0, 4.0])
    assert np.array_equal(sat, [0.5, -2.0, 3.0]) and flag.tolist() == [True, True, True]


def test_plant_saturates_and_reports():
    p = Plant(PlantConfig(environment=OFF), seeds=[0, 1])
    cmd = np.array([[1e7, 1e3, -1e8], [-1e3, -1e7, 1e2]])
    applied = p.step(cmd)
    assert np.array_equal(applied, [[2.268e6, 1e3, -3.674e6], [-1e3, -2.272e6, 1e2]])
    assert np.array_equal(p.last_saturated, [[True, False, True], [False, True, False]])
    assert np.array_equal(p.last_tau, applied)
    # the applied force is what was integrated: u after one step ~ dt X / M11
    assert p.nu[0, 0] == pytest.approx(0.1 * 2.268e6 / VESSEL.M[0, 0], rel=1e-3)
    applied = p.step([0.0, 0.0, 0.0])          # (3,) broadcasts to the batch
    assert applied.shape == (2, 3) and not p.last_saturated.any()
    with pytest.raises(ValueError, match="finite"):
        p.step([np.nan, 0.0, 0.0])
    with pytest.raises(ValueError, match="shape"):
        p.step(np.zeros(4))


def test_check_spd():
    assert check_spd(VESSEL.M, "M").shape == (3, 3)
    for bad in (np.diag([1.0, -1.0, 1.0]), [[1.0, 2.0], [0.0, 1.0]], np.ones((2, 3)),
                [[1.0, np.nan], [np.nan, 1.0]]):
        with pytest.raises(ValueError, match="^Mx is not symmetric positive definite: ") as e:
            check_spd(bad, "Mx")
        assert "\n" not in str(e.value)


# ------------------------------------------------------------------------ plant basics
def test_steady_surge_speed_equals_tau_over_d11():
    tau = 1.0e5
    p = Plant(PlantConfig(dt=0.5, environment=OFF), seeds=[0])
    for _ in range(4000):                               # 2000 s = 19 time constants
        p.step([tau, 0.0, 0.0])
    assert p.nu[0, 0] == pytest.approx(tau / VESSEL.D[0, 0], rel=1e-3)
    assert abs(p.nu[0, 1]) < 1e-12 and abs(p.nu[0, 2]) < 1e-15
    assert p.t == pytest.approx(2000.0) and p.k == 4000


def test_free_surge_decay_is_exponential():
    u0 = 1.5
    p = Plant(PlantConfig(environment=OFF), seeds=[0], nu0=[u0, 0.0, 0.0])
    traj = run(p, np.zeros(3), 3000)
    t = 0.1 * np.arange(3001)
    lam = VESSEL.D[0, 0] / VESSEL.M[0, 0]
    assert np.allclose(traj[:, 0, 3], u0 * np.exp(-lam * t), rtol=1e-9, atol=0)
    assert np.allclose(traj[:, 0, 0], u0 / lam * (1 - np.exp(-lam * t)), rtol=1e-9, atol=1e-12)


def test_rk4_error_falls_sixteen_fold_when_h_halves():
    """Full environment (waves, wind, current) with turning motion, against h = 0.0125 s."""
    env = EnvironmentConfig(current_ramp_s=0.0)

    def final(h, T=20.0):
        p = Plant(PlantConfig(dt=h, environment=env), seeds=[3], eta0=[0.0, 0.0, 0.2],
                  nu0=[1.0, 0.3, 0.01])
        for _ in range(int(round(T / h))):
            p.step([1e6, -5e5, 2e6])
        return np.concatenate([p.eta[0], p.nu[0]])

    ref = final(0.0125)
    e = [np.max(np.abs(final(h) - ref)) for h in (0.2, 0.1, 0.05)]
    ratios = [e[0] / e[1], e[1] / e[2]]
    print("RK4 errors", e, "ratios", ratios)
    assert all(10.0 < r < 22.0 for r in ratios)
    assert e[1] < 1e-7                      # h = 0.1 s: well under a micrometre


# ------------------------------------------------------------------------ environment
def test_wave_spectrum_recovers_hs():
    """The realised waves recover Hs = 4 sqrt(m0), m0 = sum a^2/2.

    One random frequency per bin samples S, so a single realisation scatters by about 2 % (1
    sigma); the band [0.3, 3] wp itself holds 0.794 m.
    """
    cfg = EnvironmentConfig()
    env = Environment(cfg, seeds=range(60))
    hs = np.array([4 * math.sqrt(np.sum(c.amplitude ** 2 / 2)) for c in env.wave_components])
    print("realised Hs: mean", hs.mean(), "min", hs.min(), "max", hs.max())
    assert abs(hs.mean() / cfg.hs - 1) < 0.02
    assert np.mean(np.abs(hs / cfg.hs - 1) < 0.05) >= 0.9
    assert np.all(np.abs(hs / cfg.hs - 1) < 0.08)
    big = Environment(EnvironmentConfig(hs=3.0), seeds=[0]).wave_components[0]
    assert np.sum(big.amplitude ** 2) == pytest.approx(
        (3.0 / 0.8) ** 2 * np.sum(env.wave_components[0].amplitude ** 2), rel=1e-12)


def test_wave_components_follow_spectrum_and_spreading():
    cfg = EnvironmentConfig()
    c = Environment(cfg, seeds=[7]).wave_components[0]
    nf, nd = cfg.n_frequencies, cfg.n_directions
    lo, hi = cfg.freq_min_factor * cfg.wp, cfg.freq_max_factor * cfg.wp
    dw, dmu = (hi - lo) / nf, np.pi / nd
    assert np.all((c.omega >= lo) & (c.omega < hi))
    # one random frequency per bin: all components of a bin share it
    bins = np.floor((c.omega - lo) / dw).astype(int)
    for i in np.unique(bins):
        assert np.unique(c.omega[bins == i]).size == 1
    mu = c.beta - math.radians(cfg.wave_direction_deg)
    assert np.all(np.abs(mu) < np.pi / 2)
    spread = np.cos(mu) ** (2 * cfg.spreading_s) / (3 * np.pi / 8)   # s = 2 normaliser
    energy = pm_spectrum(c.omega, cfg.hs, cfg.wp) * spread * dw * dmu
    assert np.allclose(c.amplitude ** 2 / 2, energy, rtol=1e-12)
    assert np.all(energy >= cfg.energy_limit * energy.max())
    assert np.allclose(c.k, c.omega ** 2 / cfg.g)
    assert np.all((c.phase >= 0) & (c.phase < 2 * np.pi))
    assert 100 < c.omega.size < nf * nd and c.omega.size <= wave_slots(cfg).sum()


def test_wave_loads_match_plain_formulas():
    env = Environment(EnvironmentConfig(wave_scale=1.3), seeds=[1, 5, 7])
    for t, eta in random_states(3, 40):
        wave, _ = env.loads(t, eta)
        for i in range(3):
            assert np.allclose(wave[i], reference_wave_loads(env, i, t, eta[i]),
                               rtol=1e-9, atol=1e-4)


def test_sinc_small_arguments_and_exact_alignment():
    x = np.array([0.0, 1e-300, 1e-12, -1e-6, 9.99e-5, 1e-4, 1e-3, 0.5, -2.0, 30.0])
    assert sinc(0.0) == 1.0 and sinc_prime(0.0) == 0.0
    s, sp = sinc(x), sinc_prime(x)
    assert np.all(np.isfinite(s)) and np.all(np.isfinite(sp))
    # series -x/3 + x^3/30 and the direct form agree where both are accurate
    assert np.allclose(sp[2:6], -x[2:6] / 3, rtol=1e-7, atol=0)
    big = x[6:]
    assert np.allclose(sp[6:], (big * np.cos(big) - np.sin(big)) / big ** 2, rtol=1e-9)
    assert np.allclose(s[6:], np.sin(big) / big, rtol=1e-15)
    # heading exactly along / across a wave component: b = 0 or a = 0 exactly
    env = Environment(EnvironmentConfig(n_directions=9), seeds=[2])
    c = env.wave_components[0]
    for psi in (c.beta[0], c.beta[0] - np.pi / 2, math.radians(30.0)):
        eta = np.array([10.0, -3.0, psi])
        wave, _ = env.loads(12.3, eta)
        assert np.all(np.isfinite(wave))
        assert np.allclose(wave[0], reference_wave_loads(env, 0, 12.3, eta), rtol=1e-9,
                           atol=1e-4)


@pytest.mark.parametrize("environment", [
    EnvironmentConfig(),
    EnvironmentConfig(wave_drift_enabled=True, wave_drift_slowly_varying=True)],
    ids=["paper", "slow_drift"])
def test_plant_loads_equal_direct_evaluation(environment):
    """The plant's loads equal a from-scratch evaluation at the same time and state.

    The plant rotates wave phasors between stages and steps (Environment.bind); its loads
    must equal a from-scratch evaluation at the same time and state, across re-anchoring.
    """
    p = Plant(PlantConfig(environment=environment), seeds=[9], nu0=[0.8, -0.3, 0.01])
    env = Environment(p.config.environment, seeds=[9])
    worst = 0.0
    for _ in range(230):
        t, eta = p.t, p.eta.copy()
        p.step([5e5, 2e5, 3e6])
        wave, wind = env.loads(t, eta)
        assert np.array_equal(p.last_loads["wind"], wind)
        worst = max(worst, np.max(np.abs(p.last_loads["wave"] - wave) / SPEC_STD))
    assert worst < 1e-12


def long_run_std(env, i, psi):
    """Compute the exact long-run std of the wave loads at eta = (0, 0, psi).

    Components of one frequency bin share omega, so they add as phasors; different bins are
    incoherent.
    """
    cfg, c = env.config, env.wave_components[i]
    br = c.beta - psi
    a, b = c.k * np.cos(br) * cfg.L / 2, c.k * np.sin(br) * cfg.B / 2
    rgz = cfg.rho * cfg.g * c.amplitude * (1 - np.exp(-c.k * cfg.T)) / c.k
    amp = np.stack([-2 * rgz * cfg.B * sinc(b) * np.sin(a), -2 * rgz * cfg.L * sinc(a) * np.sin(b),
                    rgz * (cfg.B ** 2 * np.sin(a) * sinc_prime(b)
                           - cfg.L ** 2 * np.sin(b) * sinc_prime(a))])
    var = 0.0
    for w in np.unique(c.omega):
        sel = c.omega == w
        var = var + np.abs((amp[:, sel] * np.exp(1j * c.phase[sel])).sum(axis=1)) ** 2 / 2
    return np.sqrt(var)


def test_wave_load_std_near_spec_at_20_deg():
    psi = math.radians(20.0)
    env = Environment(EnvironmentConfig(), seeds=range(32))
    std = np.array([long_run_std(env, i, psi) for i in range(32)])
    mean = std.mean(axis=0)
    print("wave load std at psi = 20 deg (X N, Y N, N N*m), mean of 32 seeds:",
          np.round(mean, -3), "spec", SPEC_STD)
    assert np.all(np.abs(mean / SPEC_STD - 1) < 0.35)
    # the simulated time series has that std (2 h, 4 seeds)
    env4 = Environment(EnvironmentConfig(), seeds=range(4))
    eta = np.tile([0.0, 0.0, psi], (4, 1))
    series = np.array([env4.loads(t, eta)[0] for t in np.arange(0.0, 7200.0, 1.1)])
    assert np.allclose(series.std(axis=0), std[:4], rtol=0.15)
    assert np.all(np.abs(series.mean(axis=0)) < 0.1 * series.std(axis=0))


def test_wind_quadratic_and_heading_relative():
    def wind(speed, psi, direction=20.0):
        cfg = EnvironmentConfig(waves_enabled=False, current_enabled=False,
                                wind_speed=speed, wind_direction_deg=direction)
        return Environment(cfg, seeds=[0]).loads(0.0, [0.0, 0.0, psi])[1][0]

    w = wind(2.0, math.radians(20.0))               # wind from astern (blowing towards 20 deg)
    assert w[0] > 0 and abs(w[1]) < 1e-9 * w[0] and abs(w[2]) < 1e-9 * w[0]
    assert 100.0 < np.linalg.norm(wind(2.0, 0.0)[:2]) < 1000.0      # "about 0.3 kN"
    assert np.allclose(wind(6.0, 0.4), 9.0 * wind(2.0, 0.4), rtol=1e-12)
    beam = wind(10.0, math.radians(20.0 - 90.0))    # blowing towards starboard
    assert beam[1] > 0 and abs(beam[0]) < 1e-9 * beam[1]
    turned = wind(3.0, 1.0 + 0.5, direction=50.0 + math.degrees(0.5))
    assert np.allclose(wind(3.0, 1.0, direction=50.0), turned, rtol=1e-9)


def test_current_ramp_and_direction():
    env = Environment(EnvironmentConfig(), seeds=[0, 1])
    bc = math.radians(30.0)
    for t, frac in ((0.0, 0.0), (450.0, 0.5), (900.0, 1.0), (1800.0, 1.0)):
        nu_c = env.current_velocity(t, [0.0, bc])
        assert nu_c.shape == (2, 3)
        assert np.allclose(nu_c[0], [2.0 * frac * math.cos(bc), 2.0 * frac * math.sin(bc), 0],
                           atol=1e-12)
        assert np.allclose(nu_c[1], [2.0 * frac, 0.0, 0.0], atol=1e-12)
    step = Environment(EnvironmentConfig(current_ramp_s=0.0, current_scale=0.5), seeds=[0])
    assert np.allclose(step.current_velocity(0.0, bc), [[1.0, 0.0, 0.0]], atol=1e-12)
    # the plant reports the current it integrates, at the start of the step
    p = Plant(PlantConfig(), seeds=[4], eta0=[0.0, 0.0, 0.3])
    for _ in range(20):
        p.step(np.zeros(3))
    t0, psi0 = p.t, p.eta[:, 2].copy()
    p.step(np.zeros(3))
    assert np.array_equal(p.last_loads["current_velocity"],
                          p.environment.current_velocity(t0, psi0))
    assert p.last_loads["current_velocity"][0, 0] > 0


def test_switches_turn_parts_off():
    eta = np.array([5.0, -7.0, 0.4])
    full = Environment(EnvironmentConfig(), seeds=[3])
    w, wi = full.loads(100.0, eta)
    assert np.all(w != 0) and np.all(wi != 0) and np.any(full.current_velocity(100.0, 0.4) != 0)
    for flags in ({"enabled": False}, {"waves_enabled": False, "wind_enabled": False,
                                       "current_enabled": False},
                  {"wave_scale": 0.0, "wind_scale": 0.0, "current_scale": 0.0}):
        env = Environment(EnvironmentConfig(**flags), seeds=[3])
        w0, wi0 = env.loads(100.0, eta)
        assert not w0.any() and not wi0.any() and not env.current_velocity(100.0, 0.4).any()
    only_waves = Environment(EnvironmentConfig(wind_enabled=False, current_enabled=False), [3])
    w1, wi1 = only_waves.loads(100.0, eta)
    assert np.array_equal(w1, w) and not wi1.any()
    assert np.allclose(Environment(EnvironmentConfig(wave_scale=2.0), [3]).loads(100.0, eta)[0],
                       2 * w, rtol=1e-12)
    # switching wind off must not change the wave realisation
    assert np.array_equal(only_waves.wave_components[0].phase, full.wave_components[0].phase)


def test_wave_drift_matches_plain_formula_and_adds_to_the_first_order_load():
    from dataclasses import replace
    cfg = EnvironmentConfig(wave_drift_enabled=True, wave_scale=1.3, hs=3.0)
    on, off = Environment(cfg, [1, 5, 7]), Environment(replace(cfg, wave_drift_enabled=False),
                                                     [1, 5, 7])
    assert not EnvironmentConfig().wave_drift_enabled        # the paper's model: no drift
    for t, eta in random_states(4, 20):
        w1, wind1 = on.loads(t, eta)
        w0, wind0 = off.loads(t, eta)
        assert np.array_equal(wind1, wind0)
        for i in range(3):
            drift = reference_wave_drift(on, i, eta[i])
            assert np.allclose(w1[i] - w0[i], drift, rtol=1e-9, atol=1e-6)
            assert np.allclose(w0[i], reference_wave_loads(off, i, t, eta[i]), rtol=1e-9,
                               atol=1e-4)
        assert np.abs(w1 - w0)[:, :2].max() > 1e3               # 3 m sea: kN of drift
    # no waves, no drift
    calm = Environment(replace(cfg, waves_enabled=False), [1])
    assert not calm.loads(10.0, np.zeros(3))[0].any()


def test_slowly_varying_drift_is_newmans_double_sum_per_direction():
    """wave_drift_slowly_varying against a plain double sum, on random states and times."""
    from dataclasses import replace
    cfg = EnvironmentConfig(wave_drift_enabled=True, wave_drift_slowly_varying=True,
                            wave_scale=1.3, hs=3.0, n_frequencies=8, n_directions=4)
    slow = Environment(cfg, [1, 5, 7])
    off = Environment(replace(cfg, wave_drift_enabled=False, wave_drift_slowly_varying=False),
                      [1, 5, 7])
    mean = Environment(replace(cfg, wave_drift_slowly_varying=False), [1, 5, 7])
    differs = 0.0
    for t, eta in random_states(9, 15):
        w1, wind1 = slow.loads(t, eta)
        w0, wind0 = off.loads(t, eta)
        assert np.array_equal(wind1, wind0)
        for i in range(3):
            ref = reference_slow_drift(slow, i, t, eta[i])
            scale = np.abs(reference_wave_drift(slow, i, eta[i])).max()
            assert np.allclose(w1[i] - w0[i], ref, rtol=1e-9, atol=1e-9 * scale + 1e-6)
        differs = max(differs, np.abs(w1 - mean.loads(t, eta)[0]).max())
    assert differs > 1e3          # it varies: not the mean drift


def test_slowly_varying_drift_averages_to_the_mean_drift_and_fluctuates():
    """Over 20,000 s at a fixed state the time mean is the mean drift (within 1 %).

    Its standard deviation is of the order of the mean (a squared wave envelope).
    """
    from dataclasses import replace
    cfg = EnvironmentConfig(wave_drift_enabled=True, wave_drift_slowly_varying=True, hs=3.0)
    slow, off = Environment(cfg, [1]), Environment(
        replace(cfg, wave_drift_enabled=False, wave_drift_slowly_varying=False), [1])
    mean = Environment(replace(cfg, wave_drift_slowly_varying=False), [1])
    eta = np.array([3.0, -2.0, 0.4])
    f = np.array([slow.loads(t, eta)[0][0] - off.loads(t, eta)[0][0]
                  for t in np.arange(0.0, 20000.0, 1.0)])
    m = (mean.loads(0.0, eta)[0] - off.loads(0.0, eta)[0])[0]
    assert np.allclose(f.mean(axis=0)[:2], m[:2], rtol=0.01), (f.mean(axis=0), m)
    assert np.all(f.std(axis=0)[:2] > 0.2 * np.abs(m[:2]))
    assert not f[:, 2].any()                 # no drift yaw moment (as the mean drift)


def test_slowly_varying_drift_needs_the_drift_on():
    with pytest.raises(ValueError, match="wave_drift_slowly_varying.*needs wave_drift_enabled"):
        Environment(EnvironmentConfig(wave_drift_slowly_varying=True), [1])


@pytest.mark.parametrize("theta", [0.0, 40.0, 90.0, 135.0, 270.0])
def test_wave_drift_long_crested_equals_level1_spectral_integral(theta):
    """Many components, one direction: the sum tends to Level 1's integral over the spectrum.

    200 frequency bins up to 20 wp (the tail above 3 wp, fully reflected, carries about 5 %
    of the drift), one random frequency per bin: a Riemann sum, within 2 %.
    """
    from dataclasses import replace

    from dps_studies.dnv_capability import TP_PER_TZ, wave_drift_load
    hs, tz = 3.1, 8.5
    cfg = EnvironmentConfig(wave_drift_enabled=True, hs=hs, wp=2 * math.pi / (TP_PER_TZ * tz),
                            n_directions=1, n_frequencies=200, freq_max_factor=20.0,
                            energy_limit=0.0, wave_direction_deg=(theta + 180.0) % 360.0)
    z = np.zeros(3)
    drift = (Environment(cfg, [3]).loads(0.0, z)[0]
             - Environment(replace(cfg, wave_drift_enabled=False), [3]).loads(0.0, z)[0])[0]
    level1 = wave_drift_load(cfg, theta, hs, tz)     # waves from theta relative to the bow
    scale = np.abs(level1).max()
    assert np.allclose(drift, level1, rtol=0.02, atol=0.02 * scale), (drift, level1)


# ---------------------------------------------------------------- determinism and batch
def test_same_seed_same_trajectory_different_seed_differs():
    cfg = PlantConfig(uncertainty=0.2)
    tau = np.array([2e5, -1e5, 3e5])
    a = run(Plant(cfg, seeds=[11]), tau, 300)
    b = run(Plant(cfg, seeds=[11]), tau, 300)
    c = run(Plant(cfg, seeds=[12]), tau, 300)
    assert np.array_equal(a, b)
    assert np.max(np.abs(a - c)) > 1e-3


@pytest.mark.parametrize("drift", [False, True, "slow"],
                         ids=["paper", "wave_drift", "slow_drift"])
def test_batch_equals_single_runs_bit_for_bit(drift):
    seeds = [5, 0, 17, 5, 123456789]
    cfg = PlantConfig(uncertainty=0.2, initial_eta=(1.0, -2.0, np.degrees(0.35)),
                      initial_nu=(0.2, 0.0, np.degrees(0.001)),
                      environment=EnvironmentConfig(
                          wave_drift_enabled=bool(drift),
                          wave_drift_slowly_varying=drift == "slow"))
    rng = np.random.default_rng(0)
    taus = rng.uniform(-3e6, 3e6, (400, len(seeds), 3))        # saturates now and then
    taus[:, 3] = taus[:, 0]
    batch = Plant(cfg, seeds=seeds)
    singles = [Plant(cfg, seeds=[s]) for s in seeds]
    for k in range(400):
        batch.step(taus[k])
        for i, p in enumerate(singles):
            p.step(taus[k, i])
    for i, p in enumerate(singles):
        assert np.array_equal(batch.eta[i], p.eta[0])
        assert np.array_equal(batch.nu[i], p.nu[0])
        assert np.array_equal(batch.M_true[i], p.M_true[0])
        for key in ("wave", "wind", "current_velocity"):
            assert np.array_equal(batch.last_loads[key][i], p.last_loads[key][0])
    assert np.array_equal(batch.eta[0], batch.eta[3])           # same seed twice


def _pure_python_plant():
    """bench/bench_sim.py's PurePythonPlant: the plain per-step loop (math, lists)."""
    import importlib.util
    from pathlib import Path
    path = Path(__file__).resolve().parents[1] / "bench" / "bench_sim.py"
    spec = importlib.util.spec_from_file_location("bench_sim_oracle", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.PurePythonPlant


def test_numpy_plant_follows_the_pure_python_reference_loop():
    """The numpy core against the plain per-step loop of bench_sim (the test oracle).

    Same vessel (perturbed model), same wave components, wind, ramped current, saturation;
    400 steps of random commands from a non-zero state: the trajectories agree to 1e-9 of
    their scale. A 1 % stronger wind in the oracle (the negative control) is far outside.
    """
    pure_cls = _pure_python_plant()
    cfg = PlantConfig(uncertainty=0.2, initial_eta=(1.0, -2.0, 20.0),
                      initial_nu=(0.2, -0.1, 0.01))
    rng = np.random.default_rng(3)
    taus = rng.uniform(-2e6, 2e6, (400, 3))                   # saturates now and then
    ref = Plant(cfg, seeds=[7])
    pure, control = pure_cls(ref), pure_cls(ref)
    control.wind = tuple(1.01 * f for f in control.wind)
    scale = np.array([1.0, 1.0, 1.0, 0.1, 0.1, 0.01])
    worst = worst_control = 0.0
    for k in range(400):
        applied = ref.step(taus[k])
        got = pure.step(taus[k].tolist())
        control.step(taus[k].tolist())
        assert np.array_equal(np.asarray(got), np.asarray(applied).reshape(3))
        x = np.concatenate([ref.eta[0], ref.nu[0]])
        worst = max(worst, float(np.max(np.abs(np.array(pure.x) - x) / scale)))
        worst_control = max(worst_control,
                            float(np.max(np.abs(np.array(control.x) - x) / scale)))
    assert worst < 1e-9, worst
    assert worst_control > 1e3 * max(worst, 1e-12), worst_control


def test_state_arrays_are_not_mutated_by_later_steps():
    p = Plant(PlantConfig(), seeds=[0])
    eta, nu, loads = p.eta, p.nu, p.last_loads
    p.step([1e5, 0.0, 0.0])
    w = p.last_loads["wave"].copy()
    p.step([1e5, 0.0, 0.0])
    assert not eta.any() and not nu.any() and not loads["wave"].any()
    assert not np.array_equal(w, p.last_loads["wave"])


def test_uncertainty_bounded_seeded_and_spd():
    u = 0.2
    seeds = list(range(40))
    p = Plant(PlantConfig(uncertainty=u, environment=OFF), seeds=seeds)
    nz_m, nz_d = VESSEL.M != 0, VESSEL.D != 0
    fm = p.M_true[:, nz_m] / VESSEL.M[nz_m]
    fd = p.D_true[:, nz_d] / VESSEL.D[nz_d]
    for f in (fm, fd):
        assert np.all((f >= 1 - u) & (f <= 1 + u))
        assert f.std() > 0.05                                # actually perturbed
    assert np.all(p.M_true[:, ~nz_m] == 0) and np.all(p.D_true[:, ~nz_d] == 0)
    assert np.array_equal(p.D_true, np.swapaxes(p.D_true, 1, 2))
    for M in p.M_true:
        check_spd(M, "M_true")
    again = Plant(PlantConfig(uncertainty=u, environment=OFF), seeds=[3])
    assert np.array_equal(again.M_true[0], p.M_true[3])
    assert not np.array_equal(p.M_true[3], p.M_true[4])
    nominal = Plant(PlantConfig(environment=OFF), seeds=[3])
    assert np.array_equal(nominal.M_true[0], VESSEL.M)
    assert np.array_equal(nominal.D_true[0], VESSEL.D)


# ------------------------------------------------------------------------- validation
PLANT_BAD = [
    ({"dt": 0.0}, "dt"), ({"dt": -0.1}, "dt"), ({"dt": float("nan")}, "dt"),
    ({"M": np.diag([1.0, -1.0, 1.0])}, "M"), ({"M": [[1.0, 0.5, 0], [0, 1, 0], [0, 0, 1]]}, "M"),
    ({"M": np.full((3, 3), np.nan)}, "M"), ({"M": np.eye(2)}, "M"),
    ({"D": np.diag([1.0, np.inf, 1.0])}, "D"),
    ({"tau_min": VESSEL.tau_max}, "tau_min"), ({"tau_max": [1.0, 2.0]}, "tau_max"),
    ({"tau_min": [np.nan, 0.0, 0.0]}, "tau_min"),
    ({"initial_eta": [0.0, np.nan, 0.0]}, "initial_eta"), ({"initial_nu": [0.0, 0.0]},
                                                             "initial_nu"),
    ({"uncertainty": 1.0}, "uncertainty"), ({"uncertainty": -0.1}, "uncertainty"),
    ({"uncertainty": float("inf")}, "uncertainty"),
]
ENV_BAD = [
    ({"hs": -0.8}, "hs"), ({"hs": float("nan")}, "hs"), ({"wp": 0.0}, "wp"),
    ({"n_frequencies": 0}, "n_frequencies"), ({"n_directions": 2.5}, "n_directions"),
    ({"wind_speed": float("inf")}, "wind_speed"), ({"current_ramp_s": -1.0}, "current_ramp_s"),
    ({"energy_limit": 1.5}, "energy_limit"), ({"freq_max_factor": 0.2}, "freq_max_factor"),
    ({"spreading_s": -1.0}, "spreading_s"), ({"rho": 0.0}, "rho"),
    ({"enabled": "yes"}, "enabled"), ({"wave_scale": -1.0}, "wave_scale"),
    ({"current_speed": float("nan")}, "current_speed"), ({"T": -4.6}, "T"),
]


@pytest.mark.parametrize("kwargs,field", PLANT_BAD)
def test_plant_validate_rejects(kwargs, field):
    cfg = PlantConfig(**kwargs)
    with pytest.raises(ValueError, match=rf"PlantConfig\.{field}\b") as e:
        cfg.validate()
    assert "\n" not in str(e.value)
    with pytest.raises(ValueError):
        Plant(cfg, seeds=[0])


@pytest.mark.parametrize("kwargs,field", ENV_BAD)
def test_environment_validate_rejects(kwargs, field):
    cfg = EnvironmentConfig(**kwargs)
    with pytest.raises(ValueError, match=rf"EnvironmentConfig\.{field}\b") as e:
        cfg.validate()
    assert "\n" not in str(e.value)
    with pytest.raises(ValueError, match=rf"PlantConfig\.environment\.{field}\b"):
        Plant(PlantConfig(environment=cfg), seeds=[0])


def test_defaults_validate_and_bad_seeds_rejected():
    PlantConfig().validate()
    EnvironmentConfig().validate()
    for seeds in ([], [-1], [1.5], ["a"]):
        with pytest.raises(ValueError, match="seeds"):
            Plant(PlantConfig(), seeds=seeds)
    with pytest.raises(ValueError, match="eta0"):
        Plant(PlantConfig(), seeds=[0, 1, 2], eta0=np.zeros((2, 3)))
    p = Plant(PlantConfig(), seeds=[0, 1], eta0=[[1.0, 0, 0], [2.0, 0, 0]])
    assert p.eta[:, 0].tolist() == [1.0, 2.0]
