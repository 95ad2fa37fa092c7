"""Tests of dps_eval.metrics (spec section 6) and dps_eval.comparison on hand-made runs."""
import json
import math

import numpy as np
import pytest
from dps_eval import comparison as C
from dps_eval import metrics as M

DT = 0.1
TC = 5.0  # first-order time constant, s


def make_run(rows, t_end, tc=TC, dt=DT):
    """First-order response of x and y to the waypoint table ``rows`` (time, x, y, psi_deg).

    Each axis moves from its value at t_k toward r_k as y0 + (r_k - y0)(1 - exp(-(t - t_k)/tc));
    heading sits exactly on the waypoint heading.
    """
    path = np.array([[r[0], r[1], r[2], math.radians(r[3])] for r in rows], dtype=float)
    n = int(round(t_end / dt)) + 1
    t = np.arange(n) * dt
    eta = np.zeros((n, 3))
    y = path[0, 1:3].copy()
    for k in range(path.shape[0]):
        t_k = path[k, 0]
        t_next = path[k + 1, 0] if k + 1 < path.shape[0] else np.inf
        m = (t >= t_k - 1e-9) & (t < t_next - 1e-9)
        s = t[m] - t_k
        for a in range(2):
            eta[m, a] = y[a] + (path[k, 1 + a] - y[a]) * (1.0 - np.exp(-s / tc))
        eta[m, 2] = path[k, 3]
        if np.any(m):
            y = eta[np.flatnonzero(m)[-1], 0:2].copy()
    return t, eta, path


def step(res, k, axis):
    hits = [s for s in res["per_step"] if s["k"] == k and s["axis"] == axis]
    assert len(hits) == 1, f"expected one scored step k={k} axis={axis}, got {hits}"
    return hits[0]


# basic case: x steps +10 m at 300 s, y steps 0.5 m (ignored); x steps back -10 m at 600 s
ROWS = [(0, 0, 0, 20), (300, 10, 0.5, 20), (600, 0, 0.5, 20)]
T_END = 900.0


def test_first_order_response_time_is_tc_ln20():
    t, eta, path = make_run(ROWS, T_END)
    res = M.compute_metrics(t, eta, path)
    s = step(res, 1, "x")
    assert s["step_m"] == pytest.approx(10.0)
    assert abs(s["response_time_s"] - TC * math.log(20.0)) <= DT + 1e-9
    assert s["overshoot_m"] == pytest.approx(0.0, abs=1e-9)
    assert s["steady_state_error_m"] == pytest.approx(0.0, abs=1e-6)
    assert s["fluctuation_m"] == pytest.approx(0.0, abs=1e-6)
    s2 = step(res, 2, "x")  # negative step, same shape
    assert s2["step_m"] == pytest.approx(-10.0)
    assert abs(s2["response_time_s"] - TC * math.log(20.0)) <= DT + 1e-9
    assert res["response_time_s"]["n"] == 2
    # a different time constant moves the response time accordingly
    t, eta, path = make_run(ROWS, T_END, tc=12.0)
    s = step(M.compute_metrics(t, eta, path), 1, "x")
    assert abs(s["response_time_s"] - 12.0 * math.log(20.0)) <= DT + 1e-9


def test_overshoot_bump_positive_and_negative_step():
    t, eta, path = make_run(ROWS, T_END)

    def bump(c):
        return 0.3 * np.exp(-(((t - c) / 5.0) ** 2))

    eta[:, 0] += np.where((t >= 300) & (t < 600), bump(380.0), 0.0)   # beyond +10 m
    eta[:, 0] -= np.where(t >= 600, bump(680.0), 0.0)                 # beyond 0 m, downward
    res = M.compute_metrics(t, eta, path)
    assert step(res, 1, "x")["overshoot_m"] == pytest.approx(0.3, abs=1e-4)
    assert step(res, 2, "x")["overshoot_m"] == pytest.approx(0.3, abs=1e-4)
    assert res["overshoot_m"]["mean"] == pytest.approx(0.3, abs=1e-4)
    assert res["overshoot_m"]["max"] == pytest.approx(0.3, abs=1e-4)
    # a bump toward the start (undershoot after settling) is not overshoot
    t, eta, path = make_run(ROWS, T_END)
    eta[:, 0] -= np.where((t >= 300) & (t < 600), bump(380.0), 0.0)
    overshoot = step(M.compute_metrics(t, eta, path), 1, "x")["overshoot_m"]
    assert overshoot == pytest.approx(0.0, abs=1e-9)


def test_sinusoidal_fluctuation_after_120_s():
    t, eta, path = make_run(ROWS, T_END)
    s_k = t - 300.0
    wave = np.where((s_k >= 120.0) & (s_k < 300.0), 0.2 * np.sin(2 * np.pi * s_k / 7.3), 0.0)
    eta[:, 0] += wave
    # a large disturbance before t_k + 120 s must not count in the fluctuation
    eta[:, 0] += np.where((s_k >= 60.0) & (s_k < 100.0), 0.4 * np.sin(2 * np.pi * s_k / 9.0), 0.0)
    res = M.compute_metrics(t, eta, path)
    s = step(res, 1, "x")
    assert s["fluctuation_m"] == pytest.approx(0.2, rel=0.01)
    assert step(res, 2, "x")["fluctuation_m"] == pytest.approx(0.0, abs=1e-6)
    assert res["fluctuation_m"]["max"] == pytest.approx(0.2, rel=0.01)
    assert res["fluctuation_m"]["mean"] == pytest.approx(0.1, rel=0.01)
    # 0.2 m waves inside the 0.5 m band leave the response time alone
    assert abs(s["response_time_s"] - TC * math.log(20.0)) <= DT + 1e-9


def test_steady_state_offset():
    rows = [(0, 0, 0, 20), (300, 10, 0, 20)]
    t, eta, path = make_run(rows, 600.0)
    m = t >= 300
    eta[m, 0] = 10.05 * (1 - np.exp(-(t[m] - 300) / TC))
    res = M.compute_metrics(t, eta, path)
    s = step(res, 1, "x")
    assert s["steady_state_error_m"] == pytest.approx(0.05, abs=1e-6)
    # a first-order response never passes the value it settles to: no textbook overshoot;
    # against the waypoint it is charged its offset
    assert s["overshoot_m"] == pytest.approx(0.0, abs=1e-9)
    assert s["overshoot_waypoint_m"] == pytest.approx(0.05, abs=1e-6)
    assert s["settled_offset_m"] == pytest.approx(0.05, abs=1e-6)
    assert s["yss_m"] == pytest.approx(10.05, abs=1e-6)
    assert res["steady_state_error_m"] == {"mean": pytest.approx(0.05, abs=1e-6),
                                           "max": pytest.approx(0.05, abs=1e-6), "n": 1}
    # yss is the mean of the last 60 s only: an offset earlier in the window does not matter
    eta[(t >= 400) & (t < 500), 0] += 0.1
    s = step(M.compute_metrics(t, eta, path), 1, "x")
    assert s["steady_state_error_m"] == pytest.approx(0.05, abs=1e-6)


def test_settled_offset_is_charged_only_by_the_waypoint_overshoot():
    """The fixed fuzzy controller's case (spec section 6).

    A response that settles 0.3 m north and 0.3 m east of every waypoint (a current's offset)
    has no textbook overshoot; the waypoint variant charges the offset on the +x step and
    nothing on the -y step; the signed settled offset is +0.3 m (beyond, in the step's
    direction) and -0.3 m (short of it).
    """
    rows = [(0, 0, 0, 20), (300, 10, 0, 20), (600, 10, -10, 20)]
    t, eta, path = make_run(rows, 900.0)
    eta[:, 0:2] += 0.3 * (1.0 - np.exp(-t / 20.0))[:, None]   # the offset builds up slowly
    res = M.compute_metrics(t, eta, path)
    sx, sy = step(res, 1, "x"), step(res, 2, "y")
    assert sx["step_m"] == pytest.approx(10.0) and sy["step_m"] == pytest.approx(-10.0)
    assert sx["overshoot_m"] == pytest.approx(0.0, abs=1e-9)
    assert sy["overshoot_m"] == pytest.approx(0.0, abs=1e-9)
    assert sx["overshoot_waypoint_m"] == pytest.approx(0.3, abs=1e-6)
    assert sy["overshoot_waypoint_m"] == pytest.approx(0.0, abs=1e-9)
    assert sx["settled_offset_m"] == pytest.approx(0.3, abs=1e-6)
    assert sy["settled_offset_m"] == pytest.approx(-0.3, abs=1e-6)
    assert res["settled_offset_m"] == {"mean": pytest.approx(0.0, abs=1e-6),
                                       "max": pytest.approx(0.3, abs=1e-6),
                                       "min": pytest.approx(-0.3, abs=1e-6), "n": 2}
    assert res["overshoot_waypoint_m"]["mean"] == pytest.approx(0.15, abs=1e-6)
    assert res["overshoot_m"]["max"] == pytest.approx(0.0, abs=1e-9)
    # the comparison shows the run's largest offset, not the mean that cancels it
    assert M.compared_values(res)["settled_offset_m"] == pytest.approx(0.3, abs=1e-6)
    md, data = C.comparison_table({"fuzzy": [res]}, case=1)
    s = data["controllers"]["fuzzy"]["metrics"]["settled_offset_m"]
    assert s["mean"] == pytest.approx(0.3, abs=1e-6)
    assert "Largest settled offset, signed (m)" in md
    # a real overshoot past the settled value counts in both, measured from each reference
    bump = np.where((t >= 300) & (t < 600), 0.2 * np.exp(-(((t - 400.0) / 4.0) ** 2)), 0.0)
    eta[:, 0] += bump
    sx = step(M.compute_metrics(t, eta, path), 1, "x")
    assert sx["overshoot_m"] == pytest.approx(0.2, abs=1e-3)
    assert sx["overshoot_waypoint_m"] == pytest.approx(0.5, abs=1e-3)


def test_small_steps_are_ignored_threshold_inclusive():
    rows = [(0, 0, 0, 20), (300, 0.99, 1.0, 20), (600, 0.99 + 3.0, 1.0, 20)]
    t, eta, path = make_run(rows, 900.0)
    res = M.compute_metrics(t, eta, path)
    keys = {(s["k"], s["axis"]) for s in res["per_step"]}
    assert keys == {(1, "y"), (2, "x")}
    assert res["response_time_s"]["n"] == 2
    res = M.compute_metrics(t, eta, path, min_step_m=2.0)
    assert {(s["k"], s["axis"]) for s in res["per_step"]} == {(2, "x")}


def test_truncated_last_window():
    rows = [(0, 0, 0, 20), (300, 10, 0, 20), (600, 20, 0, 20)]
    # data ends 80 s into the last window: scored on what exists
    # (fast response so that yss over the last 60 s of the 80 s is already settled)
    t, eta, path = make_run(rows, 680.0, tc=2.0)
    res = M.compute_metrics(t, eta, path, end_time=900.0)
    s = step(res, 2, "x")
    assert s["truncated"] is True
    assert s["t_end"] == pytest.approx(680.1)
    assert abs(s["response_time_s"] - 2.0 * math.log(20.0)) <= DT + 1e-9
    assert s["fluctuation_m"] is None  # nothing after t_k + 120 s
    assert res["fluctuation_m"]["n"] == 1
    # data ends 30 s into the last window: not scored, listed as skipped
    t, eta, path = make_run(rows, 630.0)
    res = M.compute_metrics(t, eta, path, end_time=900.0)
    assert [(s["k"], s["axis"]) for s in res["per_step"]] == [(1, "x")]
    assert [(s["k"], s["axis"]) for s in res["skipped"]] == [(2, "x")]
    # end_time cuts the last window short of the data
    t, eta, path = make_run(rows, 900.0, tc=2.0)
    full = step(M.compute_metrics(t, eta, path), 2, "x")
    assert full["t_end"] == pytest.approx(900.0)
    eta[t >= 700, 0] += 1.0  # only after end_time
    cut = step(M.compute_metrics(t, eta, path, end_time=700.0), 2, "x")
    assert cut["t_end"] == pytest.approx(700.0)
    assert cut["steady_state_error_m"] == pytest.approx(0.0, abs=1e-6)


def test_yaw_wrap_and_skip():
    rows = [(0, 0, 0, 179.0), (300, 0, 0, -179.0)]
    t, eta, path = make_run(rows, 2000.0)
    # 2 deg off, across +-180
    eta[:, 2] = np.where(t < 300, math.radians(-179.0), math.radians(179.0))
    eta[t < 900, 2] += 1.0  # huge error before yaw_skip_s is ignored
    res = M.compute_metrics(t, eta, path)
    assert res["yaw_rms_deg"] == pytest.approx(2.0, abs=1e-9)
    assert res["yaw_max_deg"] == pytest.approx(2.0, abs=1e-9)
    early = M.compute_metrics(t, eta, path, yaw_skip_s=0.0)  # now the +1 rad error counts
    assert early["yaw_max_deg"] == pytest.approx(2.0 + math.degrees(1.0), abs=1e-6)
    # half the samples at 0 error, half at 4 deg -> RMS sqrt(8)
    eta[:, 2] = math.radians(-179.0)
    eta[(t >= 900) & (np.arange(t.size) % 2 == 0), 2] = math.radians(177.0)
    res = M.compute_metrics(t, eta, path)
    assert res["yaw_max_deg"] == pytest.approx(4.0, abs=1e-9)
    assert res["yaw_rms_deg"] == pytest.approx(math.sqrt(8.0), rel=1e-3)
    assert M.wrap_angle(math.pi) == pytest.approx(math.pi)
    assert M.wrap_angle(-math.pi) == pytest.approx(math.pi)


def test_saturation_fraction():
    t, eta, path = make_run(ROWS, T_END)
    n = t.size
    sat = np.zeros((n, 3), dtype=bool)
    sat[: n // 4, 0] = True
    sat[: n // 2, 2] = True
    res = M.compute_metrics(t, eta, path, saturated=sat)
    assert res["saturation_fraction"] == pytest.approx([(n // 4) / n, 0.0, (n // 2) / n])
    tau_max = np.array([2.268e6, 2.272e6, 3.674e6])
    tau = np.zeros((n, 3))
    tau[: n // 10, 1] = -tau_max[1]
    tau[n // 10: n // 5, 1] = tau_max[1] * 0.999  # below the limit: not saturated
    res = M.compute_metrics(t, eta, path, tau=tau, tau_max=tau_max)
    assert res["saturation_fraction"] == pytest.approx([0.0, (n // 10) / n, 0.0])
    assert M.compute_metrics(t, eta, path, tau=tau)["saturation_fraction"] is None
    assert res["sim_time_s"] == pytest.approx(T_END)


@pytest.mark.parametrize("mutate, match", [
    (lambda t, e, p: (t, e[:, :2], p), r"^eta: expected shape \(N, 3\)"),
    (lambda t, e, p: (t, e[:-1], p), r"^eta: .* rows but t has"),
    (lambda t, e, p: (t, np.where(np.arange(len(t))[:, None] == 5, np.nan, e), p),
     r"^eta: contains NaN"),
    (lambda t, e, p: (np.array([]), e, p), r"^t: empty"),
    (lambda t, e, p: (np.r_[t[:10], t[9], t[11:]], e, p), r"^t: not strictly increasing"),
    (lambda t, e, p: (t, e, p[:, :3]), r"^path: expected shape \(N, 4\)"),
    (lambda t, e, p: (t, e, p[::-1]), r"^path: time_s not strictly increasing"),
    (lambda t, e, p: (t, e, np.zeros((0, 4))), r"^path: empty"),
])
def test_bad_input_raises_one_line(mutate, match):
    t, eta, path = make_run(ROWS, T_END)
    with pytest.raises(ValueError, match=match) as info:
        M.compute_metrics(*mutate(t, eta, path))
    assert "\n" not in str(info.value)


def test_bad_saturation_inputs():
    t, eta, path = make_run(ROWS, T_END)
    with pytest.raises(ValueError, match=r"^saturated: expected shape"):
        M.compute_metrics(t, eta, path, saturated=np.zeros((3, 3), bool))
    with pytest.raises(ValueError, match=r"^tau_max:"):
        M.compute_metrics(t, eta, path, tau=np.zeros((t.size, 3)), tau_max=[1.0, -1.0, 1.0])
    with pytest.raises(ValueError, match=r"^settle_window_s:"):
        M.compute_metrics(t, eta, path, settle_window_s=0.0)


def test_paper_tables():
    assert M.PAPER_TABLES["case1"]["rafc"] == {"response_time_s": 21, "fluctuation_m": 0.21,
                                               "overshoot_m": 0.22}
    assert M.PAPER_TABLES["case1"]["fuzzy"]["response_time_s"] == 24
    assert M.PAPER_TABLES["case2"]["afc"] == {"response_time_s": 18, "fluctuation_m": 0.23,
                                              "overshoot_m": 0.22}
    assert M.PAPER_TABLES["case2"]["rafc"]["overshoot_m"] is None
    assert (set(M.PAPER_TABLES["case1"]) == set(M.PAPER_TABLES["case2"])
            == {"fuzzy", "mcf", "afc", "rafc"})


def _scored_run(offset=0.0, overshoot=0.0, seed=None, load=None):
    t, eta, path = make_run(ROWS, T_END)
    eta[t >= 300, 0] += offset
    eta[:, 0] += np.where((t >= 300) & (t < 600),
                          overshoot * np.exp(-(((t - 380) / 5.0) ** 2)), 0.0)
    d = None if load is None else np.tile(load, (t.size, 1))
    m = M.compute_metrics(t, eta, path, saturated=np.zeros((t.size, 3), bool), disturbance=d)
    m["seed"] = seed
    return m


def test_comparison_table_paired_verdicts_and_gains():
    """Three seeds per controller: paired verdicts and disturbance gains in the tables.

    RAFC's overshoot is below fuzzy's on every seed (the paper's ranking reproduces), its
    settled offset too; the tables carry the gains.
    """
    load = [1.0e5, 2.0e5, 3.0e6]
    results = {"fuzzy": [_scored_run(0.1, 0.4 + 0.05 * i, i, load) for i in range(3)],
               "rafc": [_scored_run(0.01 * i, 0.2 + 0.04 * i, i, load) for i in range(3)]}
    md, data = C.comparison_table(results, case=1, reference="raw waypoint steps")
    json.dumps(data, allow_nan=False)
    assert list(data["controllers"]) == ["rafc", "fuzzy"]          # the paper's order
    assert data["reference"] == "raw waypoint steps" and "raw waypoint steps" in md
    r = data["paired"]["metrics"]["overshoot_m"][0]
    assert (r["a"], r["b"], r["n"], r["verdict"], r["agree"]) == ("rafc", "fuzzy", 3,
                                                                  "reproduces", 3)
    assert r["ci"][1] < 0
    # identical response times: a zero-width interval at zero shows nothing
    r = data["paired"]["metrics"]["response_time_s"][0]
    assert r["mean"] == 0.0 and r["verdict"] == "not shown"
    row = next(line for line in md.splitlines()
               if line.startswith("| Overshoot vs settled value (m) | rafc - fuzzy"))
    assert row.endswith("| reproduces |") and "(3/3)" in row
    g = data["controllers"]["fuzzy"]["metrics"]["disturbance_gain_surge"]
    # 0.1 m north at psi = 20 deg is 0.1 cos(20 deg) m of surge, under 1e5 N of surge load
    assert g["mean"] == pytest.approx(0.1 * math.cos(math.radians(20.0)) / 1.0e5, rel=1e-6)
    assert "| fuzzy | 0.940 +- " in md                          # shown in m/MN
    assert data["disturbance_gain_units"]["yaw"] == "rad/(N*m)"
    gains = data["paired"]["metrics"]["disturbance_gain_surge"][0]
    assert gains["a_better"] == 3 and "verdict" not in gains


def test_markdown_table_has_ours_and_paper():
    res = _scored_run(overshoot=0.3)
    md = M.markdown_table(res, paper=M.PAPER_TABLES["case1"]["rafc"])
    assert "paper" in md.splitlines()[0]
    assert "0.22" in md and "0.21" in md and "21" in md
    row = next(line for line in md.splitlines() if line.startswith("| Overshoot"))
    assert "0.150" in row and "0.300" in row  # mean over 2 steps, max
    assert "paper" not in M.markdown_table(res)


def test_comparison_table_spread_and_paper():
    results = {"rafc": [_scored_run(overshoot=0.2), _scored_run(overshoot=0.4)],
               "pid": [_scored_run(overshoot=0.6)]}
    md, data = C.comparison_table(results, case=1)
    json.dumps(data, allow_nan=False)
    ov = data["controllers"]["rafc"]["metrics"]["overshoot_m"]
    assert ov["mean"] == pytest.approx(0.15, abs=1e-4)   # (0.1 + 0.2) / 2
    assert ov["min"] == pytest.approx(0.1, abs=1e-4)
    assert ov["max"] == pytest.approx(0.2, abs=1e-4)
    assert ov["std"] == pytest.approx(np.std([0.1, 0.2], ddof=1), abs=1e-4)
    assert ov["paper"] == 0.22
    assert data["controllers"]["pid"]["metrics"]["overshoot_m"]["paper"] is None
    assert data["controllers"]["pid"]["metrics"]["overshoot_m"]["std"] == 0.0
    assert data["ranking"]["overshoot_m"]["ours"] == ["rafc", "pid"]
    rafc_row = next(line for line in md.splitlines() if line.startswith("| rafc"))
    assert ("0.150" in rafc_row and "0.22" in rafc_row and "0.21" in rafc_row
            and "| 21 |" in rafc_row)
    # paired statistics: pairs in the paper's order, rafc before pid; one seed each here
    pairs = [(r["a"], r["b"]) for r in data["paired"]["metrics"]["overshoot_m"]]
    assert pairs == [("rafc", "pid")]
    assert "Paired differences" in md and "| rafc - pid |" in md
    md2, data2 = C.comparison_table(results, case="case2")
    assert data2["controllers"]["rafc"]["metrics"]["overshoot_m"]["paper"] is None
    assert "| 20 |" in next(line for line in md2.splitlines() if line.startswith("| rafc"))
    with pytest.raises(ValueError, match="^case:"):
        C.comparison_table(results, case=3)


# ----------------------------------------------------------------------------- disturbance
def _settled_run(rows, t_end=900.0):
    """make_run settled exactly on the waypoints (first order, tc = 5 s), with its windows."""
    return make_run(rows, t_end)


def test_disturbance_gain_constant_body_error_over_settled_windows_only():
    """Oracle: a constant error and load inside the settled windows give the gain exactly.

    A constant body-frame error e and a constant load d inside the settled windows give gain
    |e_i| / |d_i| exactly; what happens outside the windows, and samples whose d is unknown
    (NaN), do not count.
    """
    rows = [(0, 0, 0, 20), (300, 10, 0, 20), (600, 10, -10, 20)]
    t, eta, path = _settled_run(rows)
    e_body = np.array([0.1, -0.2, 0.01])
    psi = math.radians(20.0) + e_body[2]          # the vessel's heading: J(psi) of the vessel
    eta[:, 0:2] += (rotation_2d(psi) @ e_body[:2])[None, :]
    eta[:, 2] += e_body[2]
    d = np.tile([1.0e5, -2.0e5, 3.0e6], (t.size, 1))
    res = M.compute_metrics(t, eta, path, disturbance=d)
    g = res["disturbance_gain"]
    assert g["n_samples"] == 2 * 1800            # [420, 600) and [720, 900) at 10 Hz
    assert g["surge"] == pytest.approx(0.1 / 1.0e5, rel=1e-6)
    assert g["sway"] == pytest.approx(0.2 / 2.0e5, rel=1e-6)
    assert g["yaw"] == pytest.approx(0.01 / 3.0e6, rel=1e-6)
    assert g["e_rms"] == pytest.approx([0.1, 0.2, 0.01], rel=1e-6)
    assert g["d_rms"] == pytest.approx([1.0e5, 2.0e5, 3.0e6])
    assert g["units"] == {"surge": "m/N", "sway": "m/N", "yaw": "rad/(N*m)"}
    assert "sqrt(sum e_i^2 / sum d_i^2)" in g["definition"]
    json.dumps(res, allow_nan=False)
    # outside the settled windows (transients, the first 120 s of a step) nothing counts
    early = (t >= 300) & (t < 419.95)
    eta[early, 0:2] += 50.0
    d[early] *= 100.0
    d[(t >= 800) & (t < 850)] = np.nan          # unknown loads: left out
    g2 = M.compute_metrics(t, eta, path, disturbance=d)["disturbance_gain"]
    assert g2["n_samples"] == 2 * 1800 - 500
    for dof in M.DOFS:
        assert g2[dof] == pytest.approx(g[dof], rel=1e-6)
    # without a disturbance there is no gain; a bad one is a one-line error
    assert M.compute_metrics(t, eta, path)["disturbance_gain"] is None
    with pytest.raises(ValueError, match=r"^disturbance: expected shape"):
        M.compute_metrics(t, eta, path, disturbance=d[:-1])
    d[5, 1] = np.inf
    with pytest.raises(ValueError, match=r"^disturbance: contains inf"):
        M.compute_metrics(t, eta, path, disturbance=d)


def rotation_2d(psi):
    """J(psi)'s north-east block, written out independently of dps_common.marine."""
    return np.array([[math.cos(psi), -math.sin(psi)], [math.sin(psi), math.cos(psi)]])


def test_disturbance_gain_uses_body_frame_and_wrapped_heading():
    """The disturbance gain uses body-frame errors and the wrapped heading error.

    At psi = 90 deg an error of 0.3 m north is -0.3 m of sway (body frame); a heading of
    -179 deg against a waypoint at 179 deg is a 2 deg error, not 358 deg.
    """
    rows = [(0, 0, 0, 90.0), (300, 10, 0, 90.0)]
    t, eta, path = _settled_run(rows, 600.0)
    eta[:, 0] += 0.3
    d = np.tile([1.0e5, 1.0e5, 1.0e6], (t.size, 1))
    g = M.compute_metrics(t, eta, path, disturbance=d)["disturbance_gain"]
    assert g["surge"] == pytest.approx(0.0, abs=1e-12)
    assert g["sway"] == pytest.approx(0.3 / 1.0e5, rel=1e-6)
    rows = [(0, 0, 0, 179.0), (300, 10, 0, 179.0)]
    t, eta, path = _settled_run(rows, 600.0)
    eta[:, 2] = math.radians(-179.0)
    g = M.compute_metrics(t, eta, path, disturbance=d)["disturbance_gain"]
    assert g["yaw"] == pytest.approx(math.radians(2.0) / 1.0e6, rel=1e-9)


def test_plant_disturbance_is_the_load_in_the_equation_of_motion():
    """Oracle for d = wave + wind + D_true nu_c (Plant.last_loads): the equation of motion.

    Over one tiny step the plant obeys M_true nu_dot + D_true nu = tau + d (finite
    difference, O(h) error), with the case-2 perturbed M, D and the full current (no ramp).
    """
    from dps_sim.environment import EnvironmentConfig
    from dps_sim.plant import Plant, PlantConfig
    h = 1.0e-4
    cfg = PlantConfig(dt=h, uncertainty=0.2, environment=EnvironmentConfig(current_ramp_s=0.0))
    plant = Plant(cfg, seeds=[5, 6])
    plant.eta = np.array([[3.0, -2.0, 0.4], [1.0, 1.0, -2.5]])
    plant.nu = np.array([[0.3, -0.1, 0.002], [-0.2, 0.4, -0.001]])
    nu0 = plant.nu.copy()
    tau = np.array([[2.0e5, -1.0e5, 1.0e6], [-3.0e5, 2.0e5, -2.0e6]])
    plant.step(tau)
    loads = plant.last_loads
    d = loads["wave"] + loads["wind"] + loads["current"]
    for b in range(2):
        assert np.allclose(loads["current"][b], plant.D_true[b] @ loads["current_velocity"][b])
        lhs = plant.M_true[b] @ ((plant.nu[b] - nu0[b]) / h) + plant.D_true[b] @ nu0[b]
        rhs = tau[b] + d[b]
        assert np.all(np.abs(lhs - rhs) <= 1e-3 * np.abs(rhs) + 1.0), (lhs, rhs)
        assert np.all(np.abs(loads["current"][b]) > 1e3)   # the current is really there
