"""DP capability Level 3 (dps_studies.dnv_level3): pure core, no ROS.

Oracles: hand-made trajectories at the edge of the footprint; a fake run function with a
known limit (the search's result and its exact runs); the spectral moments of the suite's
spectrum integrated numerically (Tp per Tz); the Level 1 load for the direction convention;
bad options refused with one line; and short real runs of the closed loop (controller,
allocation, thrusters) on a test-only table: a weak condition held, an absurd one (far
beyond the attainable set) not held, and the weak one not held with a controller that
gives no force (a check a broken pipeline or controller would fail).
"""
import json
import math
from dataclasses import replace

import numpy as np
import pytest
from dps_control.controllers import ControlOutput
from dps_sim.environment import EnvironmentConfig, pm_spectrum
from dps_sim.seastate import mean_load
from dps_studies.dnv_capability import LEVEL1_TABLE, Level1Condition, level1_load
from dps_studies.dnv_level3 import (
    TP_PER_TZ,
    Level3Criteria,
    check_step,
    combine_realisations,
    footprint,
    level3,
    level3_scenario,
    run_condition,
    sea_state,
    search_dp_number,
    worst_level1_failure,
)
from dps_studies import capability

SHORT = Level3Criteria(duration_s=60.0)    # settle 20 s, window 20..60 s, current ramp 10 s
#: test-only table: DP 1 is weak (Level 1's DP 1), DP 2 absurd (100 m/s wind, 10 m/s current)
TABLE = (Level1Condition(0, 0.0, 0.0, 0.0, 0.0), LEVEL1_TABLE[1],
         Level1Condition(2, 100.0, 1.0, 5.0, 10.0))
#: ... on a hull with ten times the wind areas: DP 2's mean load head-on is then about
#: 8.6 MN of wind alone, five times the 1.6 MN the two main propellers give in surge
BIG = replace(EnvironmentConfig(), area_frontal=2000.0, area_lateral=6000.0)


# ------------------------------------------------------------------ the decision rule
def _track(n=601, dt=0.1):
    return np.arange(n) * dt, np.zeros((n, 3))


def test_footprint_edge_is_held_and_just_beyond_is_not():
    t, eta = _track()                               # 60 s; window from 20 s
    eta[300, :2] = (3.0, 4.0)                       # exactly 5 m
    eta[400, 2] = math.radians(3.0)                 # exactly 3 deg
    res = footprint(t, eta, SHORT)
    assert res["held"] and res["finite"]
    assert res["max_excursion_m"] == 5.0
    assert res["max_heading_error_deg"] == pytest.approx(3.0, abs=1e-12)
    assert res["window_s"] == [20.0, 60.0]
    beyond = eta.copy()
    beyond[300, :2] = (3.0, 4.0 + 1e-6)
    assert not footprint(t, beyond, SHORT)["held"]
    turned = eta.copy()
    turned[400, 2] = -math.radians(3.0) * (1 + 1e-9)
    assert not footprint(t, turned, SHORT)["held"]


def test_footprint_ignores_the_settling_time_and_wraps_the_heading():
    t, eta = _track()
    eta[100, :2] = (50.0, -50.0)                    # t = 10 s < settle 20 s: not evaluated
    eta[150, 2] = 1.0
    eta[500, 2] = 2.0 * math.pi - math.radians(1.0)  # 359 deg: 1 deg off 0
    res = footprint(t, eta, SHORT)
    assert res["held"]
    assert res["max_excursion_m"] == 0.0
    assert res["max_heading_error_deg"] == pytest.approx(1.0, abs=1e-9)
    eta[450, 0] = np.nan
    res = footprint(t, eta, SHORT)
    assert not res["held"] and not res["finite"] and res["max_excursion_m"] is None


def test_footprint_and_criteria_refuse_bad_input():
    t, eta = _track(n=100)                          # ends at 9.9 s: before the window
    with pytest.raises(ValueError, match="settling"):
        footprint(t, eta, SHORT)
    with pytest.raises(ValueError, match="match"):
        footprint(t, eta[:50], SHORT)
    for bad in ({"duration_s": -1.0}, {"duration_s": 0.5}, {"radius_m": 0.0},
                {"heading_deg": math.inf}, {"duration_s": True}, {"realisations": 0},
                {"realisations": 2.0}, {"realisations": True}):
        with pytest.raises(ValueError, match="Level 3"):
            Level3Criteria(**bad)


# ------------------------------------------------------------------ the search
def _fake(limit=None, held=None):
    probed = []

    def probe(n):
        probed.append(n)
        return n <= limit if held is None else n in held
    return probe, probed


@pytest.mark.parametrize("limit, runs", [
    (11, [11]), (8, [11, 5, 8, 9]), (3, [11, 5, 2, 3, 4]), (0, [11, 5, 2, 1]),
    (10, [11, 5, 8, 9, 10]), (1, [11, 5, 2, 1])])
def test_search_from_the_level1_number_monotone(limit, runs):
    probe, probed = _fake(limit)
    n, order = search_dp_number(probe, 11, 11)
    assert n == limit
    assert probed == runs == [k for k, _ in order]
    assert all(h == (k <= limit) for k, h in order)


def test_search_every_monotone_limit_within_the_bisection_bound():
    for start in range(1, 12):
        for limit in range(0, 12):
            probe, probed = _fake(limit)
            n, _ = search_dp_number(probe, start, 11)
            assert n == limit
            if limit < start:      # the start, then bisection over 0..start
                assert len(probed) <= 1 + math.ceil(math.log2(start))
            else:                  # the start, up one at a time, one not held (or the top)
                assert probed == list(range(start, min(limit + 1, 11) + 1))
            assert len(set(probed)) == len(probed)          # nothing run twice


def test_search_non_monotone_gives_a_held_number_whose_next_is_not():
    # held at 1, 2, 4, 5, 7; not at 3 and 6: bisection stops at 5 (6 not held) and never
    # runs 3 or 7, as stated (monotone assumption)
    probe, probed = _fake(held={1, 2, 4, 5, 7})
    n, order = search_dp_number(probe, 11, 11)
    assert n == 5
    assert probed == [11, 5, 8, 6]
    assert 3 not in probed and 7 not in probed
    with pytest.raises(ValueError, match="search start"):
        search_dp_number(probe, 0, 11)
    with pytest.raises(ValueError, match="search start"):
        search_dp_number(probe, 12, 11)


def test_worst_level1_failure_breaks_ties_by_the_margin():
    fails = [(11, 0, [9.0] * 11), (11, 1, [9.0] * 10 + [1.2]), (11, 2, [9.0] * 10 + [1.1])]
    assert worst_level1_failure(fails) == (11, 2)
    fails.append((7, 3, [2.0] * 7 + [0.9] * 4))
    assert worst_level1_failure(fails) == (7, 3)
    fails.append((7, 4, [2.0] * 6 + [1.5] + [0.9] * 4))
    assert worst_level1_failure(fails) == (7, 4)
    assert worst_level1_failure([(0, 5, [0.5] * 11), (0, 1, [0.5] * 11)]) == (0, 1)


# ------------------------------------------------------------------ seas and directions
def test_tp_per_tz_from_the_spectral_moments():
    from scipy.integrate import quad
    wp = 0.7
    m0 = quad(lambda w: float(pm_spectrum(w, 3.0, wp)), 0.0, np.inf, epsabs=0, limit=200)[0]
    m2 = quad(lambda w: w * w * float(pm_spectrum(w, 3.0, wp)), 0.0, np.inf, epsabs=0,
              limit=200)[0]
    assert m0 == pytest.approx(3.0 ** 2 / 16.0, rel=1e-6)       # Hs = 4 sqrt(m0)
    tz = 2.0 * math.pi * math.sqrt(m0 / m2)
    assert (2.0 * math.pi / wp) / tz == pytest.approx(TP_PER_TZ, rel=1e-7)
    assert TP_PER_TZ == pytest.approx(1.4077, abs=1e-4)


def test_sea_state_convention_matches_level1():
    env = EnvironmentConfig()
    c = LEVEL1_TABLE[6]
    for theta in (0.0, 30.0, 90.0, 250.0):
        cfg = sea_state(env, c, theta, 100.0)
        to = (theta + 180.0) % 360.0
        assert (cfg.wave_direction_deg, cfg.wind_direction_deg,
                cfg.current_direction_deg) == (to, to, to)
        assert cfg.hs == c.hs and cfg.wp == pytest.approx(2 * math.pi / (TP_PER_TZ * c.tz))
        np.testing.assert_allclose(mean_load(cfg, np.zeros(3)),
                                   level1_load(env, theta, c.wind_speed, c.current),
                                   rtol=1e-12, atol=1e-6)
    # from starboard (90 deg): the load pushes the vessel to port (negative sway)
    assert level1_load(env, 90.0, c.wind_speed, c.current)[1] < 0
    with pytest.raises(ValueError, match="Hs"):
        sea_state(env, LEVEL1_TABLE[0], 0.0, 0.0)
    sc = level3_scenario(90.0, c, SHORT, failed=4)
    assert sc.actuation == "thrusters" and sc.n_steps == 600
    assert sc.faults[0].thruster == 4 and sc.faults[0].time_s == 0.0
    assert sc.path.tolist() == [[0.0, 0.0, 0.0, 0.0]] and sc.initial_eta == (0.0, 0.0, 0.0)
    assert sc.environment.current_ramp_s == 10.0


@pytest.mark.parametrize("step", ["7", "0", "-30", "25", "70", "nan", "x", "720"])
def test_bad_step_refused(step):
    with pytest.raises(ValueError, match="--step-deg"):
        check_step(step)


def test_good_steps():
    assert [check_step(s) for s in ("10", 30, "90", "360")] == [10.0, 30.0, 90.0, 360.0]


@pytest.mark.parametrize("extra, what", [
    (["--step-deg", "7"], "--step-deg"), (["--duration", "-1"], "--duration"),
    (["--duration", "nan"], "--duration"), (["--controller", "nope"], "--controller"),
    (["--workers", "0"], "--workers"), (["--level1"], "--level1"),
    (["--realisations", "0"], "--realisations"), (["--realisations", "two"], "--realisations"),
    (["--thrusters", "/nonexistent.yaml"], "nonexistent")])
def test_cli_bad_options_one_line_exit_2(tmp_path, capsys, extra, what):
    out = tmp_path / "o"
    assert capability.main(["--level3", "--out", str(out)] + extra) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("capability: ") and "\n" not in err and what in err, err
    assert not (out / "level3.json").exists()


# ------------------------------------------------------------------ real short runs
class NoForce:
    """A controller that gives no force (negative control), batch 1."""

    batch = 1

    def use_applied_force(self, on=True):
        """Accept the allocation's feedback (ignored)."""

    def applied(self, tau):
        """Ignore the applied force."""

    def update(self, eta, nu, eta_d, eta_d_dot):
        """Return zero force."""
        z = np.zeros((1, 3))
        return ControlOutput(z, z, np.zeros((1, 3), bool),
                             {k: z for k in ("s", "delta_rc", "theta_min", "theta_max",
                                             "theta_norm")})


@pytest.fixture(scope="module")
def short_result():
    """One direction (head-on) on the test table: Level 1, both searches, 60 s runs."""
    return level3(controller="rafc", criteria=SHORT, step_deg=360, serial=True,
                  table=TABLE, environment=BIG, progress=False)


def test_short_real_runs_weak_held_absurd_not(short_result):
    res = short_result
    (row,) = res["directions"]
    assert row["theta_deg"] == 0.0 and row["level1"]["intact"] == 1
    intact = row["intact"]
    assert intact["dp_number"] == 1
    assert [(r["dp_number"], r["held"]) for r in intact["runs"]] == [(1, True), (2, False)]
    weak, absurd = intact["held_run"], intact["not_held_run"]
    assert weak["max_excursion_m"] < 1.0 and weak["max_heading_error_deg"] < 1.0
    assert absurd["max_excursion_m"] > 50.0          # swept away by 10 m/s of current
    assert weak["steps"] == absurd["steps"] == 600
    fail = row["failure"]
    assert fail["thruster"] == row["level1"]["failure_thruster"]
    assert fail["dp_number"] == 1 and fail["start"] == 1
    assert [r["held"] for r in fail["runs"]] == [True, False]
    assert res["summary"]["intact_min_dp_number"] == 1
    assert res["cost"]["runs"] == 4 and res["cost"]["steps"] == 2400
    assert res["wave_drift"] is False and "no wave drift" in res["waves"]
    json.dumps(res, allow_nan=False)                 # JSON-ready


def _decision(held, dist, yaw, finite=True):
    return {"held": held, "max_excursion_m": dist if finite else None,
            "max_heading_error_deg": yaw if finite else None, "window_s": [20.0, 60.0],
            "finite": finite}


def test_realisations_combined_by_hand():
    both = combine_realisations([_decision(True, 2.0, 2.5), _decision(False, 6.0, 1.0)])
    assert both == _decision(False, 6.0, 2.5)            # one not held: not held; the largest
    assert combine_realisations([_decision(True, 2.0, 2.5), _decision(True, 4.0, 1.0)]) == (
        _decision(True, 4.0, 2.5))
    assert combine_realisations([_decision(True, 2.0, 2.5), _decision(False, 0, 0, False)]) == (
        _decision(False, 0, 0, False))
    assert Level3Criteria(realisations=3).seeds == (0, 1, 2) and Level3Criteria().seeds == (0,)


def test_realisations_run_as_one_batch_equal_single_runs():
    """Two realisations in one batch: each as its own single run, the decision combined."""
    crit = replace(SHORT, realisations=2)
    c = LEVEL1_TABLE[6]
    two = run_condition(90.0, c, "pid", crit)
    singles = [run_condition(90.0, c, "pid", SHORT, seeds=[s]) for s in (0, 1)]
    assert two["steps"] == 2 * singles[0]["steps"] == 1200
    for each, one in zip(two["realisations"], singles):
        assert each == {"seed": each["seed"], **{k: one[k] for k in (
            "held", "max_excursion_m", "max_heading_error_deg", "finite")}}
    assert [r["seed"] for r in two["realisations"]] == [0, 1]
    # the seas differ (a batch that repeated one realisation would not)
    assert singles[0]["max_excursion_m"] != singles[1]["max_excursion_m"]
    keys = ("held", "max_excursion_m", "max_heading_error_deg", "finite", "window_s")
    assert {k: two[k] for k in keys} == combine_realisations(
        [{k: s[k] for k in keys} for s in singles])
    assert "realisations" not in singles[0]


def test_level3_with_two_realisations(short_result):
    """level3() with two realisations: every run has both, the JSON and the tables say so."""
    from dps_studies.dnv_level3 import level3_markdown
    res = level3(controller="rafc", criteria=replace(SHORT, realisations=2), step_deg=360,
                 serial=True, table=TABLE, environment=BIG, progress=False)
    assert res["criteria"]["seeds"] == [0, 1] and short_result["criteria"]["seeds"] == [0]
    runs = [r for kind in ("intact", "failure") for r in res["directions"][0][kind]["runs"]]
    assert all([e["seed"] for e in r["realisations"]] == [0, 1] for r in runs)
    assert all(r["held"] == all(e["held"] for e in r["realisations"]) for r in runs)
    assert res["cost"]["steps"] == 2 * short_result["cost"]["steps"]
    # the weak condition is held in both seas, the absurd one in neither: same numbers
    assert res["summary"] == short_result["summary"]
    res["generated"] = {}
    assert "2 wave realisations each" in level3_markdown(res)


def test_weak_condition_not_held_without_control():
    # DP 3: the first row with the full 0.75 m/s current, under which a vessel left alone
    # drifts out of the footprint within the short run
    res = run_condition(0.0, LEVEL1_TABLE[3], NoForce(), SHORT)
    assert res["finite"] and not res["held"]
    assert res["max_excursion_m"] > SHORT.radius_m


def test_plots_write_png(short_result, tmp_path):
    from dps_studies.dnv_level3 import plot_level3, plot_levels
    plot_level3(short_result, tmp_path / "l3.png")
    plot_levels(short_result, tmp_path / "l13.png")
    for name in ("l3.png", "l13.png"):
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_markdown_tables_carry_the_result(short_result):
    """level3.md: the capability numbers and each direction's deciding runs, from the result."""
    from dps_studies.dnv_level3 import level3_markdown
    text = level3_markdown(short_result)
    (row,) = short_result["directions"]
    held, up = row["intact"]["held_run"], row["intact"]["not_held_run"]
    assert "| intact | **1** (0 deg) |" in text, text
    line = next(ln for ln in text.splitlines() if ln.startswith("| 0 |"))
    cells = [c.strip() for c in line.strip("|").split("|")]
    assert cells[1] == f"{row['level1']['intact']} / {row['level1']['failure']}"
    assert cells[2] == "**1**" and cells[6] == f"**{row['failure']['dp_number']}**"
    assert cells[3] == f"{held['max_excursion_m']:.2f} m, {held['max_heading_error_deg']:.2f} deg"
    assert cells[4] == f"{up['max_excursion_m']:.2f} m, {up['max_heading_error_deg']:.2f} deg"
    assert cells[5] == row["failure"]["name"] and cells[9] == "2 + 2"


# ------------------------------------------------------------------ on the observer
def test_observer_criteria_put_a_filter_tuned_to_the_sea_in_the_loop():
    """Level3Criteria.observer: measurement 'observer', the filter tuned per condition."""
    from dps_sim.seastate import wave_motion_std
    on = replace(SHORT, observer=True)
    plain = level3_scenario(90.0, LEVEL1_TABLE[3], SHORT)
    assert plain.measurement == "true"
    wps = set()
    for n in (3, 6):
        sc = level3_scenario(90.0, LEVEL1_TABLE[n], on)
        sea = sc.environment
        assert sc.measurement == "observer" and sea.hs == LEVEL1_TABLE[n].hs
        assert sc.observer.wave_frequency == (sea.wp,) * 3
        sx, sy, spsi = wave_motion_std(sea, psi=0.0)
        assert sc.observer.wave_motion_std == pytest.approx((sx, sy, math.degrees(spsi)))
        wps.add(sea.wp)
    assert len(wps) == 2
    with pytest.raises(ValueError, match="observer 'yes'"):
        Level3Criteria(observer="yes")


def test_observer_runs_differ_from_true_state_runs_and_are_kept_apart():
    """The same condition on the observer is another run (the filter is in the loop).

    Head-on, the weak condition: both held and finite, but not the same motion; the keep
    key tells them apart (a kept true-state direction is never reused for the observer).
    """
    from dps_studies.dnv_level3 import direction_key
    on = replace(SHORT, observer=True)
    a = run_condition(0.0, TABLE[1], "rafc", SHORT, environment=BIG)
    b = run_condition(0.0, TABLE[1], "rafc", on, environment=BIG)
    assert a["held"] and b["held"] and a["finite"] and b["finite"]
    assert a["steps"] == b["steps"] == 600
    assert (a["max_excursion_m"], a["max_heading_error_deg"]) != (
        b["max_excursion_m"], b["max_heading_error_deg"])
    assert (direction_key(0.0, "rafc", SHORT, TABLE, "", BIG, code="c")
            != direction_key(0.0, "rafc", on, TABLE, "", BIG, code="c"))


def test_observer_level3_says_so_in_json_markdown(monkeypatch):
    """The result names the controller input; the titles say 'on the observer'."""
    from dps_studies.dnv_level3 import level3_markdown
    from dps_studies import dnv_level3
    monkeypatch.setattr(dnv_level3, "direction_level3", _fake_direction([]))
    kw = dict(controller="rafc", step_deg=180, serial=True, table=TABLE, progress=False)
    on = level3(criteria=replace(SHORT, observer=True), **kw)
    off = level3(criteria=SHORT, **kw)
    assert on["criteria"]["observer"] is True and off["criteria"]["observer"] is False
    assert on["controller_input"].startswith("the wave-filtering observer")
    assert off["controller_input"].startswith("the true state")
    assert level3_markdown(on).startswith("# DP capability Level 3 (rafc on the observer,")
    assert level3_markdown(off).startswith("# DP capability Level 3 (rafc, ")


def test_cli_observer_reaches_the_criteria_and_only_with_level3(monkeypatch, tmp_path,
                                                                 capsys):
    seen = []

    def fake_level3(thrusters, controller, criteria, *args, **kwargs):
        seen.append(criteria.observer)
        raise KeyboardInterrupt
    monkeypatch.setattr(capability, "level3", fake_level3)
    out = str(tmp_path / "o")
    assert capability.main(["--level3", "--observer", "--out", out]) == 130
    assert capability.main(["--level3", "--out", out]) == 130
    assert seen == [True, False]
    capsys.readouterr()
    assert capability.main(["--level1", "--observer", "--out", out]) == 2
    assert capsys.readouterr().err.strip() == "capability: --observer: only with --level3"


# ------------------------------------------------------------------ keep and resume
def _fake_direction(calls):
    """Return a direction_level3 stand-in recording its directions (the keep logic only)."""
    def fake(theta, controller, criteria, table, thrusters_file, environment):
        calls.append(theta)
        run = {"dp_number": 1, "held": True, "steps": 10, "wall_s": 0.5,
               "max_excursion_m": 1.0, "max_heading_error_deg": 1.0}
        chain = {"dp_number": 1 + int(theta) % 3, "runs": [run], "held_run": run,
                 "not_held_run": None}
        return {"theta_deg": theta, "level1": {"intact": 1, "failure": 1},
                "intact": chain, "failure": {"thruster": 4, "name": "t4", **chain}}
    return fake


def test_level3_keeps_each_direction_and_resumes_only_the_missing(tmp_path, monkeypatch):
    from dps_studies import dnv_level3
    calls = []
    monkeypatch.setattr(dnv_level3, "direction_level3", _fake_direction(calls))
    keep = tmp_path / "keep"
    kw = dict(controller="rafc", criteria=SHORT, step_deg=90, serial=True, table=TABLE,
              progress=False, keep_dir=keep)
    first = level3(**kw)
    assert calls == [0.0, 90.0, 180.0, 270.0]
    assert sorted(p.name for p in keep.iterdir()) == [
        "theta_0.json", "theta_180.json", "theta_270.json", "theta_90.json"]
    (keep / "theta_180.json").unlink()                       # interrupted before it
    (keep / "theta_90.json").write_text("{not json")          # or while writing it
    del calls[:]
    again = level3(**kw)
    assert calls == [90.0, 180.0], "kept directions must be reused, the others run"
    assert again["cost"]["directions_reused"] == 2
    assert json.dumps(again["directions"]) == json.dumps(first["directions"])
    assert again["summary"] == first["summary"]
    del calls[:]
    assert level3(**kw)["cost"]["directions_reused"] == 4 and calls == []
    level3(**{**kw, "controller": "pid"})                   # another key: everything again
    assert calls == [0.0, 90.0, 180.0, 270.0]
    level3(**{**kw, "criteria": replace(SHORT, radius_m=4.0)})
    assert len(calls) == 8


def test_a_kept_real_direction_gives_the_same_result(short_result, tmp_path, monkeypatch):
    """A real row survives the JSON keep: the resumed result equals the fresh one."""
    from dps_studies import dnv_level3
    kw = dict(controller="rafc", criteria=SHORT, step_deg=360, serial=True, table=TABLE,
              environment=BIG, progress=False)
    (row,) = short_result["directions"]
    key = dnv_level3.direction_key(0.0, "rafc", SHORT, TABLE, "", BIG)
    dnv_level3._keep(tmp_path, 0.0, key, row)

    def must_not_run(*args):
        raise AssertionError("a kept direction was run again")
    monkeypatch.setattr(dnv_level3, "direction_level3", must_not_run)
    resumed = level3(keep_dir=tmp_path, **kw)
    for k in ("directions", "summary"):
        assert json.dumps(resumed[k]) == json.dumps(short_result[k]), k
    assert resumed["cost"]["runs"] == short_result["cost"]["runs"]


def test_interrupted_level3_ends_in_one_line_and_keeps_its_directions(tmp_path):
    """SIGINT (started with SIGINT ignored, as a background job) ends Level 3 with exit 130.

    One line names the kept directions; they are in DIR/level3_directions and a later call
    with the same options reuses them (fails without interrupt_on_signals: the signal is
    then ignored and the run goes on to the end).
    """
    import signal
    import subprocess
    import sys
    import time

    import srcpath
    out = tmp_path / "l3"
    keep = out / capability.KEEP_DIR
    env = srcpath.environment()

    def ignore_sigint():
        signal.signal(signal.SIGINT, signal.SIG_IGN)
    # 36 directions of 900 s runs: after the first is kept, the rest take a minute or more
    # even compiled, so the signal comes long before the end
    proc = subprocess.Popen([sys.executable, "-m", "dps_studies.capability", "--level3", "--out",
                             str(out), "--step-deg", "10", "--duration", "900", "--workers",
                             "1"], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, preexec_fn=ignore_sigint)
    deadline = time.monotonic() + 600
    while (not list(keep.glob("theta_*.json")) and proc.poll() is None
           and time.monotonic() < deadline):
        time.sleep(0.01)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    kept = sorted(keep.glob("theta_*.json"))
    if proc.returncode == 0:
        pytest.fail(f"Level 3 ran on to the end through SIGINT ({len(kept)} kept)")
    assert proc.returncode == 130, err[-2000:]
    assert err.strip().splitlines()[-1] == (
        f"capability: interrupted; {len(kept)} finished direction(s) are kept in {keep} "
        "(the same command resumes)"), err[-2000:]
    assert 1 <= len(kept) < 36 and not (out / "level3.json").exists()
    from dps_studies import dnv_level3
    criteria = Level3Criteria(duration_s=900.0)
    for f in kept:
        theta = float(f.stem.split("_")[1])
        key = dnv_level3.direction_key(theta, "rafc", criteria, LEVEL1_TABLE, "", None)
        assert dnv_level3._read_kept(keep, theta, key)["theta_deg"] == theta


@pytest.mark.parametrize("drift, level1_number", [(False, 1), (True, 0)],
                         ids=["paper_waves", "wave_drift"])
def test_level3_balances_the_loads_it_simulates(monkeypatch, drift, level1_number):
    """Level 3's Level 1 (start and failure choice) is that of its runs' loads.

    Beam-on in a 12 m sea with a light wind, the drift alone (about 1.5 MN) is more than the
    tunnels' 0.8 MN: Level 1 with the drift holds nothing there, without it DP 1. Runs that
    simulate no drift start from DP 1, runs that simulate it (wave_drift_enabled) from 0.
    """
    from dps_common.thrusters import load_layout
    from dps_studies.dnv_capability import level1_direction
    from dps_studies import dnv_level3
    table = (TABLE[0], Level1Condition(1, 1.5, 12.0, 10.0, 0.75))
    env = EnvironmentConfig(wave_drift_enabled=drift)
    layout = load_layout(None)
    assert level1_direction(layout, env, 90.0, table)[0] == 0
    assert level1_direction(layout, env, 90.0, table, wave_drift=False)[0] == 1
    starts = []

    def chain(theta, table, start, controller, criteria, failed, thrusters_file, env):
        starts.append((start, env.wave_drift_enabled))
        return {"dp_number": 0}
    monkeypatch.setattr(dnv_level3, "_chain", chain)
    row = dnv_level3.direction_level3(90.0, table=table, environment=env)
    assert row["level1"]["intact"] == level1_number
    assert starts == [(level1_number, drift), (0, drift)]   # failure: min(Level 1, intact 0)


def test_cli_realisations_reach_the_criteria(monkeypatch, tmp_path):
    """--realisations N gives the runs' criteria N realisations; the default is one."""
    seen = []

    def fake_level3(thrusters, controller, criteria, *args, **kwargs):
        seen.append(criteria)
        raise KeyboardInterrupt
    monkeypatch.setattr(capability, "level3", fake_level3)
    out = str(tmp_path / "o")
    assert capability.main(["--level3", "--realisations", "3", "--out", out]) == 130
    assert capability.main(["--level3", "--out", out]) == 130
    assert [c.seeds for c in seen] == [(0, 1, 2), (0,)]


def test_cli_wave_drift_reaches_the_level3_runs(monkeypatch, tmp_path):
    """--wave-drift gives the runs an environment with the drift; without it, the suite's."""
    seen = {}

    def fake_level3(*args, environment=None, **kwargs):
        seen["environment"] = environment
        raise KeyboardInterrupt
    monkeypatch.setattr(capability, "level3", fake_level3)
    assert capability.main(["--level3", "--wave-drift", "--out", str(tmp_path / "o")]) == 130
    assert seen["environment"].wave_drift_enabled
    assert not seen["environment"].wave_drift_slowly_varying
    for argv in (["--slow-drift"], ["--wave-drift", "--slow-drift"]):
        assert capability.main(["--level3", *argv, "--out", str(tmp_path / "o")]) == 130
        assert seen["environment"].wave_drift_enabled
        assert seen["environment"].wave_drift_slowly_varying
    assert capability.main(["--level3", "--out", str(tmp_path / "o")]) == 130
    assert seen["environment"] is None
    assert capability.main(["--level1", "--slow-drift", "--out", str(tmp_path / "o")]) == 2
