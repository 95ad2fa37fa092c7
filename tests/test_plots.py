"""Tests of dps_eval.plots, dps_eval.plots_compare and score.write_plots' figures.

The figures are caught as matplotlib objects where they are saved, so the tests read what
is drawn: the titles' text and the error figure's line data, held against values computed
here independently.
"""
import math

import numpy as np
import pytest
from dps_common.thrusters import load_layout
from dps_eval import comparison as C
from dps_eval import metrics as M
from dps_eval import plots as P
from dps_eval import plots_compare as PC
from dps_eval import score
from dps_eval.station import FOOTPRINT_RADIUS_M
from test_metrics import DT, ROWS, T_END, _scored_run, make_run


def _png_ok(p):
    data = open(p, "rb").read()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000


@pytest.fixture
def figures(monkeypatch):
    """{file name: Figure} of every figure saved while the test runs (still written)."""
    caught = {}
    save = P._save

    def keep(fig, out):
        path = save(fig, out)
        caught[path.name] = fig
        return path
    monkeypatch.setattr(P, "_save", keep)
    import dps_eval.plots_compare as pc
    monkeypatch.setattr(pc, "_save", keep)
    return caught


def test_plots_write_pngs(tmp_path):
    t, eta, path = make_run(ROWS, T_END)
    eta_d = eta.copy()
    n = t.size
    tau_max = np.array([2.268e6, 2.272e6, 3.674e6])
    tau = np.clip(np.sin(t[:, None] / 30.0 + np.arange(3)) * tau_max * 1.3, -tau_max, tau_max)
    th = np.outer(np.sin(t / 100.0), tau_max)
    outs = [
        P.plot_pose(t, eta, eta_d, path, tmp_path / "pose.png"),
        P.plot_pose(t, eta, None, path, tmp_path / "pose_nod.png"),
        P.plot_error(t, eta, eta_d, path, tmp_path / "error.png"),
        P.plot_error(t, eta, None, path, tmp_path / "error_fail.png", footprint=5.0,
                     failure_s=400.0),
        P.plot_xy(eta, eta_d, path, tmp_path / "sub" / "xy.png"),
        P.plot_pose(t, eta, None, path, tmp_path / "pose_fail.png", failure_s=400.0),
        P.plot_xy(eta, None, path, tmp_path / "xy_fail.png", footprint=5.0,
                  failure_index=n // 2),
        P.plot_tau(t, tau, tau_max, tmp_path / "tau.png"),
        P.plot_adaptive(t, th - tau_max, th + tau_max, np.abs(th) * 5, (-4 * tau_max, 4 * tau_max),
                        tmp_path / "adapt.png"),
        P.plot_adaptive(t, th - tau_max, th + tau_max, np.abs(th) * 5,
                        out=tmp_path / "adapt_nob.png"),
        PC.plot_overlay({"rafc": (t, eta), "pid": (t[: n // 2], eta[: n // 2] + 0.5)}, path,
                        tmp_path / "overlay.png"),
    ]
    res = _scored_run(offset=0.05, overshoot=0.3, seed=0, load=[1.0e5, 2.0e5, 3.0e6])
    md, data = C.comparison_table({"rafc": [res, res], "afc": [res, res]}, case=1)
    outs += [P.plot_steps(res["per_step"], tmp_path / "steps.png"),
             PC.plot_paired(data["paired"], ["overshoot_m", "disturbance_gain_sway"],
                            ["overshoot", "sway gain"], tmp_path / "paired.png",
                            {"disturbance_gain_sway": 1e6}),
             PC.plot_gains(data, tmp_path / "gains.png")]
    for p in outs:
        _png_ok(p)
    with pytest.raises(ValueError, match="^per_step"):
        P.plot_steps([], tmp_path / "none.png")
    with pytest.raises(ValueError, match="^eta"):
        P.plot_pose(t, eta[:-1], None, path, tmp_path / "bad.png")
    with pytest.raises(ValueError, match="^eta_d"):
        P.plot_error(t, eta, eta_d[:-1], path, tmp_path / "bad.png")


def test_plot_heading_is_continuous_across_180():
    t = np.arange(0.0, 100.0, DT)
    path = np.array([[0.0, 0, 0, math.radians(179.0)], [50.0, 0, 0, math.radians(-179.0)]])
    psi = M.wrap_angle(math.radians(179.0) + math.radians(3.0) * np.sin(t / 5.0))
    shown = P._heading_deg(psi, t, path)
    assert np.max(np.abs(np.diff(shown))) < 1.0
    assert shown[0] == pytest.approx(179.0)
    _, wv = P._waypoint_steps(path, t[-1])
    assert np.degrees(wv[:, 2]) == pytest.approx([179.0, 181.0, 181.0])


def _tracking_run():
    """Return a run near +-180 deg: waypoints, a reference (NaN where none), a vessel."""
    t = np.arange(0.0, 900.0, DT)
    path = np.array([[0.0, 0.0, 0.0, math.radians(178.0)],
                     [300.0, 10.0, -5.0, math.radians(-178.0)]])
    eta_d = np.column_stack([np.clip(t - 300.0, 0, 20) / 2.0, -np.clip(t - 300.0, 0, 10) / 2.0,
                             M.wrap_angle(math.radians(178.0) + np.clip(t - 300, 0, 4) * 0.01)])
    eta_d[:50] = np.nan                                 # no reference yet: the raw waypoint
    rng = np.random.default_rng(1)
    eta = np.nan_to_num(eta_d, nan=0.0) + rng.normal(0.0, 0.2, (t.size, 3)) * [1, 1, 0.05]
    eta[:50, 2] = math.radians(178.0)
    eta[:, 2] = M.wrap_angle(eta[:, 2] + math.radians(3.5))   # crosses +-180 deg
    return t, eta, eta_d, path


def _expected_error(t, eta, eta_d, path):
    """Compute the error by hand: desired = eta_d where known, else the active waypoint."""
    out = np.zeros_like(eta)
    for i, ti in enumerate(t):
        k = max(j for j in range(len(path)) if path[j, 0] <= ti)
        want = eta_d[i] if np.all(np.isfinite(eta_d[i])) else path[k, 1:4]
        d = eta[i] - want
        out[i] = d[0], d[1], math.atan2(math.sin(d[2]), math.cos(d[2]))
    return out


def test_the_error_figure_draws_the_error_against_the_desired_pose(tmp_path, figures):
    t, eta, eta_d, path = _tracking_run()
    want = _expected_error(t, eta, eta_d, path)
    assert np.max(np.abs(want[:, 2])) < math.radians(10.0)     # wrapped, not 356 deg
    assert P.pose_error(t, eta, eta_d, path) == pytest.approx(want, abs=1e-12)
    P.plot_error(t, eta, eta_d, path, tmp_path / "error.png", footprint=FOOTPRINT_RADIUS_M,
                 label="case 3, rafc, seed 4")
    axes = figures["error.png"].axes
    drawn = [ax.get_lines()[0] for ax in axes]
    assert all(np.allclose(line.get_xdata(), t / 60.0) for line in drawn)
    expected = (want[:, 0], want[:, 1], np.hypot(want[:, 0], want[:, 1]),
                np.degrees(want[:, 2]))
    for line, values in zip(drawn, expected):
        assert np.allclose(line.get_ydata(), values, atol=1e-12)
    # scaled to what it shows: the north error, not the 10 m of the path; the distance, not
    # a footprint far above it, which is named with the margin instead
    lo, hi = axes[0].get_ylim()
    assert hi - lo < 3.0 and lo < want[:, 0].min() and hi > want[:, 0].max()
    largest = np.hypot(want[:, 0], want[:, 1]).max()
    assert largest < FOOTPRINT_RADIUS_M / 3 and axes[2].get_ylim()[1] < 2 * largest
    (note,) = axes[2].texts
    assert note.get_text().startswith(f"footprint radius {FOOTPRINT_RADIUS_M:g} m (off scale)")
    assert f"largest distance {largest:.2f} m" in note.get_text()
    P.plot_error(t, eta, eta_d, path, tmp_path / "error_near.png", footprint=largest)
    dist = figures["error_near.png"].axes[2]
    radius = [ln for ln in dist.get_lines() if "footprint" in str(ln.get_label())]
    assert len(radius) == 1 and np.allclose(radius[0].get_ydata(), largest)
    assert not dist.texts


def test_pose_zooms_on_the_latest_hold(tmp_path, figures):
    t, eta, path = make_run(ROWS, T_END)
    eta[:, 0] += 0.05 * np.sin(t / 7.0)               # station-keeping motion of 5 cm
    P.plot_pose(t, eta, None, path, tmp_path / "pose.png")
    axes = np.array(figures["pose.png"].axes).reshape(3, 2)
    full, zoom = axes[0, 0].get_ylim(), axes[0, 1].get_ylim()
    assert full[1] - full[0] > 9.0                     # the whole path: 0 .. 10 m
    assert zoom[1] - zoom[0] < 0.2                     # the 5 cm motion fills the zoom
    assert axes[0, 1].get_xlim() == pytest.approx((720.0 / 60.0, 900.0 / 60.0), abs=0.01)
    one = np.array([[0.0, 0.0, 0.0, 0.3]])             # a single waypoint: one column
    P.plot_pose(t, eta * 0.01, None, one, tmp_path / "pose1.png")
    assert len(figures["pose1.png"].axes) == 3


def test_xy_draws_the_footprint_about_the_held_position(tmp_path, figures):
    t, eta, path = make_run(ROWS, T_END)
    P.plot_xy(eta, None, path, tmp_path / "xy.png", footprint=5.0)
    ax = figures["xy.png"].axes[0]
    circles = [ln for ln in ax.get_lines() if ln.get_linestyle() == ":"]
    assert len(circles) == len(path)                   # one about each waypoint
    for ln, (x0, y0) in zip(circles, path[:, 1:3]):
        r = np.hypot(ln.get_ydata() - x0, ln.get_xdata() - y0)
        assert np.allclose(r, 5.0)
    held = np.array([[0.0, 1.0, 2.0, 0.3]])
    P.plot_xy(eta * 0.01 + [1.0, 2.0, 0.0], None, held, tmp_path / "xy1.png", footprint=5.0)
    (inset,) = figures["xy1.png"].axes[0].child_axes
    assert inset.get_title() == "zoom on the track"
    assert inset.get_lines()[1].get_xdata() == pytest.approx(eta[:, 1] * 0.01 + 2.0)


def _synthetic_bag_run():
    """Return a run as score.load_run gives it, with status, thrusters and observer."""
    t = np.arange(0.0, 900.0, DT)
    _, eta, path = make_run([(0, 0, 0, 20)], 900.0 - DT)
    eta = eta + 0.02 * np.sin(t[:, None] / 9.0)
    lay = load_layout(None)
    m = len(lay.names)
    thrust = np.outer(np.sin(t / 50.0), lay.T_max) * 0.3
    z3 = np.zeros((t.size, 3))
    return {"t": t, "eta": eta, "eta_d": eta * 0.0 + path[0, 1:4], "path": path,
            "tau_t": t, "tau": z3 + 1e5, "info": {"case": "3", "controller": "rafc",
                                                   "seed": "7"},
            "status": {"t": t, "theta_min": z3 - 1.0, "theta_max": z3 + 1.0,
                       "theta_norm": z3 + 2.0},
            "thrusters": {"t": t, "thrust": thrust, "names": list(lay.names),
                          "available": np.ones((t.size, m), bool), "alloc_t": t,
                          "tau_demand": z3, "tau_allocated": z3},
            "eta_hat": eta, "gnss": eta[:, :2]}


def test_every_figure_of_a_run_names_case_controller_and_seed(tmp_path, figures):
    run = _synthetic_bag_run()
    per_step = _scored_run(overshoot=0.2)["per_step"]
    metrics = {"case": 3, "controller": "rafc", "seed": 7, "per_step": per_step,
               "failure": {"time_s": 450.0, "time_outside_m": {"radius_m": 4.0,
                                                               "seconds": 0.0}}}
    score.write_plots(run, tmp_path, metrics)
    assert set(figures) == {"steps.png", "pose.png", "error.png", "xy.png", "tau.png",
                            "thrusters.png", "allocation.png", "estimate.png",
                            "adaptive.png"}
    for name, fig in figures.items():
        title = fig.get_suptitle()
        assert "case 3, rafc, seed 7" in title, (name, title)
        _png_ok(tmp_path / name)
    # the scored footprint radius, on the distance panel and about the held position
    dist = figures["error.png"].axes[2]
    assert dist.texts[0].get_text().startswith("footprint radius 4 m")
    assert any("footprint 4 m" in str(ln.get_label()) for ln in figures["xy.png"].axes[0]
               .get_lines())
    # without metrics the bag's custom_data names the run; a raw-step run says so
    figures.clear()
    score.write_plots(run, tmp_path, None)
    assert "case 3, rafc, seed 7" in figures["pose.png"].get_suptitle()
    assert score.run_label({"case": 1, "controller": "pid", "seed": 0,
                            "reference": "raw_steps", "partial": True}) == \
        "case 1, pid, seed 0, raw waypoint steps (partial run)"
    assert score.run_label({}) == "case ?, ?, seed ?"


def test_comparison_figures_name_their_runs(tmp_path, figures):
    from dps_studies.compare import write_outputs
    runs = [_scored_run(overshoot=0.2 + 0.01 * s, seed=s) for s in range(3)]
    others = [_scored_run(overshoot=0.3 + 0.02 * s, seed=s) for s in range(3)]
    t, eta, _ = make_run(ROWS, T_END)
    write_outputs({"rafc": runs, "afc": others}, {"rafc": (t, eta), "afc": (t, eta)}, 1,
                  tmp_path, raw_steps=True)
    for name in ("overlay.png", "gains.png", "paired.png"):
        title = figures[name].get_suptitle()
        assert "case 1, raw waypoint steps, 3 seeds" in title, (name, title)
    assert "seed 0 of each shown" in figures["overlay.png"].get_suptitle()
