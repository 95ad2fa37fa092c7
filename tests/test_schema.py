"""The one parameter schema (dps_common.schema) and the helpers that replaced their copies.

Every settings class derives ROS declarations, YAML loading and validation from its fields;
one wrap_angle, one saturation rule, one yaw <-> quaternion; live gains keep the adaptive
state.
"""
import dataclasses
import math

import numpy as np
import pytest
from dps_common import schema
from dps_common.marine import (
    Timing,
    VesselConfig,
    quaternion_to_yaw,
    wrap_angle,
    yaw_to_quaternion,
)
from dps_common.vessel import default_vessel
from dps_control.controllers import CONTROLLERS, make_controller
from dps_control.plugins import gains_class
from dps_control.paths import PathConfig
from dps_control.reference import ReferenceConfig
from dps_sim.environment import EnvironmentConfig
from dps_sim.plant import PlantConfig

VESSEL = default_vessel()

SETTINGS = [Timing, VesselConfig, PlantConfig, EnvironmentConfig, ReferenceConfig,
            PathConfig, *{gains_class(c) for c in CONTROLLERS}]


@pytest.mark.parametrize("cls", SETTINGS, ids=lambda c: c.__name__)
def test_every_field_is_described_once_and_its_default_validates(cls):
    rows = schema.settings(cls)
    assert rows and len({r.name for r in rows}) == len(rows)
    for r in rows:
        assert r.spec.description and r.text.startswith(r.spec.description), r.name
        if r.kind in ("float", "int", "vector", "matrix"):
            assert (r.spec.min is not None or r.spec.above is not None) or r.kind == "matrix", \
                f"{cls.__name__}.{r.name} has no lower bound"
    schema.validate(cls())
    # to_mapping / from_mapping round trip (what YAML loading and ROS declaration use)
    again = schema.from_mapping(cls, schema.to_mapping(cls(), flat=True))
    assert schema.to_mapping(again) == schema.to_mapping(cls())


def test_plant_config_nests_the_environment_and_inherits_the_shared_settings():
    names = {r.name for r in schema.settings(PlantConfig)}
    assert {"dt", "M", "D", "tau_max", "tau_min", "environment.hs",
            "environment.current_ramp_s"} <= names
    # the shared settings are defined once: the plant's rows are the same objects
    shared = {r.name: r.spec for r in schema.settings(VesselConfig) + schema.settings(Timing)}
    plant = {r.name: r.spec for r in schema.settings(PlantConfig)}
    assert all(plant[k] is shared[k] for k in shared)


@pytest.mark.parametrize("cls, values, message", [
    (EnvironmentConfig, {"hs": -0.8}, "EnvironmentConfig.hs = -0.8: must be >= 0 (allowed "
                                      "[0, 20])"),
    (EnvironmentConfig, {"n_frequencies": 2.5}, "n_frequencies = 2.5: must be an integer"),
    (EnvironmentConfig, {"enabled": "yes"}, "enabled = 'yes': must be true or false"),
    (EnvironmentConfig, {"freq_max_factor": 0.2}, "must be > freq_min_factor"),
    (PlantConfig, {"environment": {"wp": 0.0}}, "PlantConfig.environment.wp = 0.0: must be > 0"),
    (PlantConfig, {"environment.rho": float("nan")}, "environment.rho = nan: must be finite"),
    (PlantConfig, {"M": [1.0] * 8}, "PlantConfig.M"),
    (PlantConfig, {"M": [1.0, 0, 0, 0, -1.0, 0, 0, 0, 1.0]}, "eigenvalue"),
    (PlantConfig, {"tau_min": [3e6, -1.0, -1.0]}, "surge must be < tau_max surge"),
    (PlantConfig, {"hs": 1.0}, "PlantConfig.hs = 1.0: unknown setting"),
    (ReferenceConfig, {"omega": [0.25, -1.0, 0.05]}, "omega = [0.25, -1.0, 0.05]: y must be > 0"),
    (PathConfig, {"path": "file"}, "PathConfig.path_file = '': give a CSV/YAML file"),
    (PathConfig, {"path": "case5"}, "must be one of case1, case2, case3, case4, file"),
    (gains_class("rafc"), {"hinf_gamma": [1.0, 1.0]}, "needs 3 numbers (surge, sway, yaw)"),
])
def test_bad_values_give_one_line_naming_field_and_value(cls, values, message):
    with pytest.raises(schema.SettingError) as exc:
        schema.from_mapping(cls, values)
    text = str(exc.value)
    assert message in text and "\n" not in text, text


def test_integers_become_floats_and_flattened_matrices_are_reshaped():
    cfg = schema.from_mapping(PlantConfig, {"dt": 1, "M": list(VESSEL.M.ravel()),
                                            "environment.hs": 2})
    assert isinstance(cfg.dt, float) and cfg.dt == 1.0
    assert cfg.M.shape == (3, 3) and np.array_equal(cfg.M, VESSEL.M)
    assert isinstance(cfg.environment.hs, float)


def test_updated_validates_and_leaves_the_original():
    g = gains_class("rafc")()
    new = schema.updated(g, {"kappa": 0.5})
    assert new.kappa == 0.5 and g.kappa == 0.3
    with pytest.raises(schema.SettingError, match="kappa"):
        schema.updated(g, {"kappa": -1.0})
    with pytest.raises(schema.SettingError, match="unknown setting"):
        schema.updated(g, {"kapa": 1.0})


def test_live_flags():
    assert all(r.spec.live for c in CONTROLLERS for r in schema.settings(gains_class(c)))
    assert not any(r.spec.live for c in (Timing, VesselConfig, PlantConfig, ReferenceConfig)
                   for r in schema.settings(c))


# ---------------------------------------------------------------------- shared helpers
def _old_wrap_array(a):
    """Wrap an array as the controllers did (np.mod), kept here as the oracle."""
    a = np.asarray(a, dtype=float)
    w = np.mod(a + np.pi, 2.0 * np.pi) - np.pi
    w = np.where(w == -np.pi, np.pi, w)
    return np.where((a > -np.pi) & (a <= np.pi), a, w)


def _old_wrap_scalar(a):
    """Wrap a scalar as the reference model did (math.fmod), the other oracle."""
    if -math.pi < a <= math.pi:
        return a
    w = math.fmod(a + math.pi, 2.0 * math.pi)
    if w <= 0.0:
        w += 2.0 * math.pi
    return w - math.pi


def test_one_wrap_angle_equals_both_former_copies_bit_for_bit():
    rng = np.random.default_rng(0)
    edges = np.array([math.pi, -math.pi, 3 * math.pi, -3 * math.pi, 0.0, -0.0, 2 * math.pi,
                      np.nextafter(math.pi, 4), np.nextafter(-math.pi, -4), 1e6, -1e6])
    values = np.concatenate([rng.uniform(-50, 50, 20000), edges,
                             rng.normal(0, 1e-9, 100) + math.pi])
    got = wrap_angle(values)
    assert np.array_equal(got, _old_wrap_array(values))
    for v in values:
        assert wrap_angle(float(v)) == _old_wrap_scalar(float(v)) == float(
            _old_wrap_array(v)), v
    assert isinstance(wrap_angle(4.0), float)


def test_yaw_quaternion_round_trip():
    for psi in np.linspace(-math.pi, math.pi, 721)[1:]:
        x, y, z, w = yaw_to_quaternion(psi)
        assert math.isclose(x * x + y * y + z * z + w * w, 1.0)
        assert quaternion_to_yaw(x, y, z, w) == pytest.approx(psi, abs=1e-15)
    # a general quaternion: 90 deg about z composed of nothing else
    assert quaternion_to_yaw(0.0, 0.0, math.sin(math.pi / 4), math.cos(math.pi / 4)) == \
        pytest.approx(math.pi / 2)


def test_no_second_copy_of_the_shared_helpers_in_the_packages():
    """grep-level check: the former copies are gone (one place per concept)."""
    from pathlib import Path
    src = Path(__file__).resolve().parents[1] / "ros2_ws" / "src"
    text = {p: p.read_text() for p in src.glob("*/*/*.py")}
    expected = {"def _wrap": [], "def wrap_angle": ["marine.py"], "def saturate": ["marine.py"],
                "cos(psi / 2": [], "atan2(q.z": [], "def current_ramp": ["environment.py"],
                "class UsageError": ["cli.py"]}
    for needle, want in expected.items():
        where = sorted(p.name for p, t in text.items() if needle in t)
        assert where == want, (needle, where)


def test_set_gains_applies_from_the_next_update_and_keeps_theta():
    a = make_controller("rafc", VESSEL.M, VESSEL.D, VESSEL.tau_max)
    b = make_controller("rafc", VESSEL.M, VESSEL.D, VESSEL.tau_max)
    args = ([1.0, -2.0, 0.05], [0.1, 0.0, 0.0], np.zeros(3), np.zeros(3))
    for _ in range(30):
        a.update(*args)
        b.update(*args)
    theta = a.theta.copy()
    a.set_gains(schema.updated(a.gains, {"kappa": 0.9, "wn": (0.3, 0.2, 0.1)}))
    assert np.array_equal(a.theta, theta), "the adaptive state is kept"
    fresh = make_controller("rafc", VESSEL.M, VESSEL.D, VESSEL.tau_max, kappa=0.9,
                            wn=(0.3, 0.2, 0.1))
    assert np.array_equal(a.k_rc, fresh.k_rc) and np.array_equal(a.Kp, fresh.Kp)
    assert not np.array_equal(a.update(*args).tau, b.update(*args).tau)
    # a gain the law refuses leaves the controller as it was
    before = (a.Kd.copy(), a.gains)
    with pytest.raises(ValueError, match="Kd"):
        a.set_gains(dataclasses.replace(a.gains, zeta=(0.001, 0.9, 1.0)))
    assert np.array_equal(a.Kd, before[0]) and a.gains is before[1]
