"""DP capability Level 1 (dps_studies.dnv_capability): pure, no ROS.

Oracles: a hand-computed three-thruster layout (one main propeller and two tunnels on the
centre line) whose limit follows from the documented wind and current formulas by hand, with
and without the mean wave drift; the drift's spectral integral against scipy's adaptive
quadrature of the spectrum in frequency (an independent integration) and against its
full-reflection limit Hs^2/16 (analytic); the direction grid; monotonicity of "held" in the
DP number; the failure curve never above the intact one; bad input refused with one line.
"""
import json
import math
import re

import numpy as np
import pytest
from dps_common.thrusters import layout_from_mapping, load_layout
from dps_common.vessel import default_vessel
from dps_sim.environment import EnvironmentConfig, pm_spectrum
from dps_studies.dnv_capability import (
    LEVEL1_TABLE,
    TP_PER_TZ,
    Level1Condition,
    directions,
    dp_number,
    drift_reflection,
    level1,
    level1_load,
    margins,
    wave_drift_load,
)
from dps_studies import capability

VESSEL = default_vessel()

T_MAX = 5.0 * 100.0 ** 2          # K n_max^2 = 50 kN per thruster
HAND = {"name": "hand", "thrusters": [
    {"name": "main", "type": "main", "x": 0.0, "y": 0.0, "K": 5.0, "n_max": 100.0},
    {"name": "bow", "type": "tunnel", "x": 10.0, "y": 0.0, "K": 5.0, "n_max": 100.0},
    {"name": "stern", "type": "tunnel", "x": -10.0, "y": 0.0, "K": 5.0, "n_max": 100.0}]}
CFG = EnvironmentConfig()
VC = 0.75


def q(v):
    return 0.5 * CFG.rho_air * v * v


def reflected_by_quadrature(hs, tz, draught):
    """Return int S(w) (1 - exp(-2 w^2 T / g)) dw by scipy.integrate.quad in w (the oracle)."""
    from scipy.integrate import quad
    wp = 2.0 * math.pi / (TP_PER_TZ * tz)

    def f(w):
        return float(pm_spectrum(w, hs, wp)) * (1.0 - math.exp(-2.0 * w * w * draught / CFG.g))
    return quad(f, 0.1 * wp, 100.0 * wp, limit=500, epsabs=0.0, epsrel=1e-10)[0]


def hand_head_on_margin(v, vc=VC, hs=0.0, tz=1.0):
    """Head-on (theta 0): wind, current and waves push aft; only the main thruster opposes X.

    X = -(q cx A_F) - D11 Vc - rho g B I (I: the reflected spectral integral); Y and N
    vanish (to rounding; the tunnels take them).
    """
    drift = CFG.rho * CFG.g * CFG.B * reflected_by_quadrature(hs, tz, CFG.T) if hs else 0.0
    x = q(v) * CFG.wind_cx * CFG.area_frontal + VESSEL.D[0, 0] * vc + drift
    return T_MAX / x


def hand_beam_margin(v, vc=VC):
    """From starboard (theta 90): Y = -q cy A_L - D22 Vc, N = -D32 Vc (D32 < 0).

    The tunnels alone: f_b + f_s = -lam Y, 10 (f_b - f_s) = -lam N, |f| <= T_MAX.
    """
    y = -(q(v) * CFG.wind_cy * CFG.area_lateral + VESSEL.D[1, 1] * vc)
    n = -VESSEL.D[2, 1] * vc
    need = max(abs(-y - n / 10.0), abs(-y + n / 10.0)) / 2.0
    return T_MAX / need


@pytest.fixture(scope="module")
def hand():
    return layout_from_mapping(HAND, "hand")


@pytest.fixture(scope="module")
def clipper():
    return level1(load_layout(None), step_deg=30)   # 12 directions: keeps the test fast


def test_level1_table_current():
    # the table's current: 0.25 m/s at DP 1, 0.50 at DP 2, 0.75 from DP 3 on (calm at DP 0)
    assert [c.current for c in LEVEL1_TABLE] == [0.0, 0.25, 0.5] + [VC] * 9


def test_hand_head_on_limit_and_margins(hand):
    lam = margins(hand, CFG, 0.0, wave_drift=False)
    rows = [c for c in LEVEL1_TABLE if c.dp_number > 0]
    np.testing.assert_allclose(lam, [hand_head_on_margin(c.wind_speed, c.current)
                                     for c in rows], rtol=1e-6)
    # by hand: 85.75 V^2 + 37681.5 <= 50000  <=>  V <= 11.99 m/s: DP 5 (10.7) yes, 6 (13.8) no
    expected = max(c.dp_number for c in LEVEL1_TABLE
                   if c.dp_number == 0 or hand_head_on_margin(c.wind_speed, c.current) >= 1.0)
    assert expected == 5
    assert dp_number(lam) == 5


def test_hand_head_on_with_wave_drift(hand):
    rows = [c for c in LEVEL1_TABLE if c.dp_number > 0]
    lam = margins(hand, CFG, 0.0)                       # the default: with the drift
    np.testing.assert_allclose(lam, [hand_head_on_margin(c.wind_speed, c.current, c.hs, c.tz)
                                     for c in rows], rtol=1e-6)
    # by hand (N): DP 3: 2500 + 37681 + 4291 (drift) <= 50000 held; DP 4: 5351 + 37681 +
    # 9373 (drift) > 50000 not held (5 without the drift)
    assert dp_number(lam) == 3
    assert lam[3] < 1.0 <= margins(hand, CFG, 0.0, wave_drift=False)[3]


@pytest.mark.parametrize("c", [c for c in LEVEL1_TABLE if c.dp_number > 0],
                         ids=lambda c: f"dp{c.dp_number}")
def test_drift_integral_against_quadrature(c):
    reflected, m0 = drift_reflection(c.hs, c.tz, CFG.T)
    assert m0 == c.hs ** 2 / 16.0
    assert reflected == pytest.approx(reflected_by_quadrature(c.hs, c.tz, CFG.T), rel=1e-6)
    assert 0.0 < reflected < m0
    # full reflection (a wall reaching far below every wave's depth) and none (no draught)
    assert drift_reflection(c.hs, c.tz, 1.0e5)[0] == pytest.approx(m0, rel=1e-9)
    assert drift_reflection(c.hs, c.tz, 0.0)[0] == pytest.approx(0.0, abs=1e-15 * m0)


def test_drift_load_directions_by_hand():
    hs, tz = 4.0, 8.0
    i = reflected_by_quadrature(hs, tz, CFG.T)
    beam, head = CFG.rho * CFG.g * i * CFG.L, CFG.rho * CFG.g * i * CFG.B
    np.testing.assert_allclose(wave_drift_load(CFG, 90.0, hs, tz), [0.0, -beam, 0.0],
                               rtol=1e-6, atol=1e-6 * beam)       # from starboard: to port
    np.testing.assert_allclose(wave_drift_load(CFG, 270.0, hs, tz), [0.0, beam, 0.0],
                               rtol=1e-6, atol=1e-6 * beam)
    np.testing.assert_allclose(wave_drift_load(CFG, 0.0, hs, tz), [-head, 0.0, 0.0],
                               rtol=1e-6, atol=1e-6 * beam)       # head-on: aft
    np.testing.assert_allclose(wave_drift_load(CFG, 135.0, hs, tz),
                               [head / 2, -beam / 2, 0.0], rtol=1e-6)
    assert not wave_drift_load(CFG, 45.0, 0.0, 0.0).any()         # calm
    for bad in ({"hs": -1.0, "tz": 8.0}, {"hs": 1.0, "tz": 0.0}, {"hs": math.nan, "tz": 8.0}):
        with pytest.raises(ValueError, match="wave drift"):
            wave_drift_load(CFG, 0.0, **bad)


def test_hand_beam_is_not_held_and_failure_of_the_main(hand):
    lam = margins(hand, CFG, 90.0, wave_drift=False)
    rows = [c for c in LEVEL1_TABLE if c.dp_number > 0]
    np.testing.assert_allclose(lam, [hand_beam_margin(c.wind_speed, c.current) for c in rows],
                               rtol=1e-6)
    res = level1(hand, step_deg=90, wave_drift=False)
    row0 = res["directions"][0]
    assert row0["intact"]["dp_number"] == 5 and row0["intact"]["wind_speed_m_s"] == 10.7
    # without the main nothing opposes X head-on: DP number 0, and the worst is the main
    assert row0["failure"] == {**row0["failure"], "thruster": 0, "name": "main",
                               "dp_number": 0}
    assert res["directions"][1]["theta_deg"] == 90.0
    assert res["directions"][1]["intact"]["dp_number"] == 0
    assert res["summary"]["intact_min_dp_number"] == 0


def test_load_directions_match_the_model():
    # following sea (from astern): wind and current push forward, no sway
    load = level1_load(CFG, 180.0, 10.0, VC)
    expect_x = q(10.0) * CFG.wind_cx * CFG.area_frontal + VESSEL.D[0, 0] * VC
    np.testing.assert_allclose(load, [expect_x, 0.0, 0.0], atol=1e-6 * expect_x)


def test_direction_grid(clipper):
    grid = directions()
    np.testing.assert_array_equal(grid, np.arange(0.0, 360.0, 10.0))
    assert len(grid) == 36
    assert [r["theta_deg"] for r in clipper["directions"]] == list(directions(30))
    assert len(directions(90)) == 4


def test_held_is_monotone_in_the_dp_number(clipper):
    # a stronger DP number is never held where a weaker one fails (raw margins, all numbers)
    for r in clipper["directions"]:
        for case in ("intact", "failure"):
            held = [lam >= 1.0 for lam in r[case]["margins"]]
            assert held == sorted(held, reverse=True), (r["theta_deg"], case, held)
            assert r[case]["dp_number"] == sum(held)


def test_failure_never_exceeds_intact(clipper):
    rows = clipper["directions"]
    assert all(r["failure"]["dp_number"] <= r["intact"]["dp_number"] for r in rows)
    assert all(f <= i * (1 + 1e-9) for r in rows
               for f, i in zip(r["failure"]["margins"], r["intact"]["margins"]))
    s = clipper["summary"]
    assert s["failure_min_dp_number"] <= s["intact_min_dp_number"]
    assert s["intact_min_dp_number"] == min(r["intact"]["dp_number"] for r in rows)
    # a failure must cost something somewhere (a curve that ignored the failure would not)
    assert any(f < i * (1 - 1e-6) for r in rows
               for f, i in zip(r["failure"]["margins"], r["intact"]["margins"]))


def test_dp_number_stops_at_the_first_failure():
    assert dp_number([2.0, 1.5, 0.9, 1.2]) == 2
    assert dp_number([0.5] * 11) == 0
    assert dp_number([math.inf] * 11) == 11


@pytest.mark.parametrize("step", [0, -10, 7, 361, float("nan")])
def test_bad_direction_step_refused(step):
    with pytest.raises(ValueError, match="direction step"):
        directions(step)


def test_bad_load_and_table_refused(hand):
    with pytest.raises(ValueError, match="wind speed"):
        level1_load(CFG, 0.0, -1.0, VC)
    with pytest.raises(ValueError, match="theta"):
        level1_load(CFG, float("nan"), 1.0, VC)
    bad = (LEVEL1_TABLE[0], Level1Condition(1, 5.0, 0.1, 3.5, VC),
           Level1Condition(2, 4.0, 0.4, 4.5, VC))
    with pytest.raises(ValueError, match="wind speeds"):
        level1(hand, table=bad)


def _hand_file(tmp_path):
    import yaml
    f = tmp_path / "hand.yaml"
    f.write_text(yaml.safe_dump(HAND))
    return f


def test_cli_writes_json_and_png(tmp_path, capsys):
    out = tmp_path / "out"
    assert capability.main(["--level1", "--thrusters", str(_hand_file(tmp_path)),
                            "--direction-step", "90", "--out", str(out)]) == 0
    res = json.loads((out / "level1.json").read_text())
    assert [r["theta_deg"] for r in res["directions"]] == [0.0, 90.0, 180.0, 270.0]
    assert res["directions"][0]["intact"]["dp_number"] == 3          # with the drift
    drift = res["wave_drift"]["per_dp_number"]
    assert [d["dp_number"] for d in drift] == list(range(1, 12))
    assert drift[3]["head_on_N"] == pytest.approx(
        CFG.rho * CFG.g * CFG.B * reflected_by_quadrature(1.3, 6.5, CFG.T), rel=1e-6)
    assert res["generated"]["command"].startswith("scripts/capability.sh --level1")
    assert (out / "level1.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert capability.main(["--level1", "--thrusters", str(_hand_file(tmp_path)),
                            "--direction-step", "90", "--no-wave-drift", "--out",
                            str(out)]) == 0
    res = json.loads((out / "level1.json").read_text())
    assert res["directions"][0]["intact"]["dp_number"] == 5 and res["wave_drift"] == "left out"


def test_cli_level1_writes_to_runs_by_default(tmp_path, monkeypatch):
    monkeypatch.setenv("DPS_REPO", str(tmp_path))
    assert capability.main(["--level1", "--thrusters", str(_hand_file(tmp_path)),
                            "--direction-step", "90"]) == 0
    res = json.loads((tmp_path / "runs" / "capability_level1" / "level1.json").read_text())
    assert re.fullmatch(r"[0-9a-f]{40}", res["generated"]["git"]["commit"] or "0" * 40)
    assert res["generated"]["versions"]["scipy"]


def test_cli_report_writes_into_the_out_directory(tmp_path, capsys):
    out = tmp_path / "docs"
    assert capability.main(["--thrusters", str(_hand_file(tmp_path)), "--out", str(out)]) == 0
    text = (out / "thrusters_capability.md").read_text()
    assert f"by `scripts/capability.sh --thrusters {tmp_path / 'hand.yaml'} --out {out}` at " \
           "commit " in text and "versions: python 3.11" in text
    assert capability.main(["--out", str(out / "x.md")]) == 2
    assert capsys.readouterr().err.strip().endswith(
        "x.md: a directory is expected (it gets thrusters_capability.md)")


@pytest.mark.parametrize("extra", [["--simulate"], ["--thrusters", "/nonexistent.yaml"],
                                   ["--direction-step", "7"], ["--out-file"]])
def test_cli_bad_input_one_line_exit_2(tmp_path, capsys, extra):
    args = ["--level1"]
    if extra == ["--out-file"]:
        f = tmp_path / "file"
        f.write_text("x")
        args += ["--out", str(f)]
    elif extra:
        args += extra + ["--out", str(tmp_path / "o")]
    assert capability.main(args) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("capability: ") and "\n" not in err, err
    assert not (tmp_path / "o" / "level1.json").exists()


@pytest.mark.parametrize("args, what", [
    (["--no-wave-drift"], "--no-wave-drift: only with --level1"),
    (["--level3", "--no-wave-drift"], "--no-wave-drift: only with --level1"),
    (["--level1", "--step-deg", "30"], "--step-deg: only with --level3"),
    (["--level1", "--workers", "3"], "--workers: only with --level3"),
    (["--realisations", "2"], "--realisations: only with --level3"),
    (["--level1", "--controller", "pid"], "--controller: only with --simulate or --level3"),
    (["--seed", "3"], "--seed: only with --simulate"),
    (["--level3", "--direction-step", "30"], "--direction-step: only with --level1"),
    (["--level3", "--simulate"], "--simulate cannot be combined with --level3")])
def test_cli_option_of_another_mode_is_refused_not_ignored(tmp_path, capsys, args, what):
    out = tmp_path / "o"
    assert capability.main(args + ["--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err == f"capability: {what}", err
    assert not out.exists()
