"""Tests of dps_eval.stats and dps_eval.paired: the paired t interval, Holm, the verdicts.

The oracles are independent of scipy: the Student t distribution in closed form for 2 and 4
degrees of freedom, printed table quantiles, Holm's rule applied step by step, and a
worked example by hand.
"""
import math

import numpy as np
import pytest
from dps_eval import paired as PD
from dps_eval import stats as S

#: Student t 0.975 quantiles (printed tables)
T975 = {2: 4.302652729911275, 4: 2.7764451051977987}


def t_cdf(t, df):
    """Student t CDF in closed form for df = 2 and df = 4."""
    if df == 2:
        return 0.5 + t / (2.0 * math.sqrt(2.0 + t * t))
    if df == 4:
        x = t / math.sqrt(1.0 + t * t / 4.0)
        return 0.5 + 0.375 * x * (1.0 - x * x / 12.0)
    raise ValueError(df)


def t_quantile_df2(p):
    """Student t quantile in closed form for df = 2."""
    return (2.0 * p - 1.0) / math.sqrt(2.0 * p * (1.0 - p))


@pytest.mark.parametrize("d", [[0.3, -0.1, 0.5], [-0.02, -0.03, -0.01, -0.05, -0.04],
                               [1.0, 2.0, 4.0, 8.0, 16.0]])
def test_paired_t_matches_the_closed_form_t_distribution(d):
    d = np.array(d)
    n, df = d.size, d.size - 1
    mean, sd = d.mean(), math.sqrt(sum((v - d.mean()) ** 2 for v in d) / df)
    t = mean / (sd / math.sqrt(n))
    q = t_quantile_df2(0.975) if df == 2 else T975[df]
    got = S.paired_t(d)
    assert (got["n"], got["mean"]) == (n, pytest.approx(mean, rel=1e-12))
    assert got["std"] == pytest.approx(sd, rel=1e-12)
    assert got["ci"] == pytest.approx([mean - q * sd / math.sqrt(n),
                                       mean + q * sd / math.sqrt(n)], rel=1e-9)
    assert got["p"] == pytest.approx(2.0 * (1.0 - t_cdf(abs(t), df)), rel=1e-9)
    # another level: the 90 % interval of df = 2 in closed form
    if df == 2:
        q90 = t_quantile_df2(0.95)
        assert S.paired_t(d, 0.90)["ci"] == pytest.approx(
            [mean - q90 * sd / math.sqrt(n), mean + q90 * sd / math.sqrt(n)], rel=1e-9)


def test_paired_t_edge_cases():
    assert S.paired_t([]) == {"n": 0, "mean": None, "std": None, "ci": None, "p": None}
    assert S.paired_t([0.4]) == {"n": 1, "mean": 0.4, "std": None, "ci": None, "p": None}
    same = S.paired_t([0.6, 0.6, 0.6])          # no spread: a zero-width interval
    assert same["ci"] == [0.6, 0.6] and same["p"] == 0.0
    zero = S.paired_t([0.0, 0.0, 0.0])          # no difference at all: no evidence
    assert zero["ci"] == [0.0, 0.0] and zero["p"] == 1.0
    for bad, match in (([1.0, float("nan")], "^differences"), ([[1.0, 2.0]], "^differences")):
        with pytest.raises(ValueError, match=match):
            S.paired_t(bad)
    with pytest.raises(ValueError, match="^level"):
        S.paired_t([1.0, 2.0], level=1.0)


def test_holm_by_hand():
    # sorted 0.005, 0.01, 0.03, 0.04: 4 x 0.005, 3 x 0.01, max(0.03, 2 x 0.03), max(0.06, 0.04)
    assert S.holm([0.01, 0.04, 0.03, 0.005]) == pytest.approx([0.03, 0.06, 0.06, 0.02])
    assert S.holm([0.2]) == [0.2]
    assert S.holm([0.5, 0.9]) == pytest.approx([1.0, 1.0])   # capped at 1
    assert S.holm([]) == []
    with pytest.raises(ValueError, match="^pvalues"):
        S.holm([0.1, 1.2])


def _holm_rejects(p, alpha):
    """Holm's step-down rule itself: walk the sorted p-values, stop at the first too large."""
    order = sorted(range(len(p)), key=lambda i: p[i])
    rejected = set()
    for rank, i in enumerate(order):
        if p[i] > alpha / (len(p) - rank):
            break
        rejected.add(i)
    return rejected


def test_holm_adjusted_values_decide_as_the_step_down_rule():
    rng = np.random.default_rng(3)
    for _ in range(200):
        p = list(rng.uniform(0.0, 0.2, size=int(rng.integers(1, 12))))
        adjusted = S.holm(p)
        assert all(q >= v for q, v in zip(adjusted, p))
        for alpha in (0.01, 0.05, 0.1):
            # strictly inside: the rule and the adjusted values may differ at equality only
            alpha = float(alpha) * (1 + 1e-9)
            assert {i for i, q in enumerate(adjusted) if q <= alpha} == _holm_rejects(p, alpha)


# ----------------------------------------------------------------------------- verdicts
def _fake(values, key="overshoot_m", seeds=None):
    seeds = range(len(values)) if seeds is None else seeds
    return [{"seed": s, key: {"mean": v}} for s, v in zip(seeds, values)]


def _pair(paired, key, a, b):
    rows = [r for r in paired["metrics"][key] if (r["a"], r["b"]) == (a, b)]
    assert len(rows) == 1, rows
    return rows[0]


def test_paired_differences_t_interval_and_verdicts():
    rafc = [0.10, 0.11, 0.09, 0.12, 0.10]
    afc = [0.20, 0.21, 0.21, 0.19, 0.20]
    mcf = [0.30, 0.33, 0.29, 0.31, 0.30]
    fuzzy = [0.25, 0.24, 0.26, 0.25, 0.22]          # better than mcf: the paper says worse
    pid = [0.11, 0.09, 0.12, 0.10, 0.13]
    results = {"fuzzy": _fake(fuzzy), "pid": _fake(pid), "mcf": _fake(mcf),
               # afc given in another order: pairing goes by seed, not by position
               "afc": _fake(afc[::-1], seeds=[4, 3, 2, 1, 0]), "rafc": _fake(rafc)}
    p = PD.paired_differences(results, case=1)
    assert "Student t" in p["method"] and p["level"] == 0.95
    assert p["adjustment"]["m"] == 6 and p["adjustment"]["alpha"] == pytest.approx(0.05)
    r = _pair(p, "overshoot_m", "rafc", "afc")
    diffs = np.array(rafc) - np.array(afc)
    half = T975[4] * diffs.std(ddof=1) / math.sqrt(5)
    assert r["n"] == 5 and r["seeds"] == [0, 1, 2, 3, 4]
    assert r["mean"] == pytest.approx(diffs.mean())
    assert r["ci"] == pytest.approx([diffs.mean() - half, diffs.mean() + half], rel=1e-9)
    assert r["paper_diff"] == pytest.approx(0.22 - 0.25)
    assert (r["agree"], r["a_better"], r["verdict"]) == (5, 5, "reproduces")
    assert r["verdict_unadjusted"] == "reproduces" and r["p"] <= r["p_holm"] < 0.05
    r = _pair(p, "overshoot_m", "mcf", "fuzzy")    # mcf worse on every seed; paper: better
    assert r["ci"][0] > 0 and r["agree"] == 0 and r["verdict"] == "reversed"
    r = _pair(p, "overshoot_m", "rafc", "pid")     # noise around zero; PID is not ranked
    assert r["ci"][0] < 0 < r["ci"][1] and "verdict" not in r and "paper_diff" not in r
    assert "p_holm" not in r and r["p"] > 0.05
    # the waypoint variant is held against the same paper column; seeds without a value
    # and fewer than 2 seeds are handled
    results = {"rafc": _fake([0.1, 0.2, 0.4], "overshoot_waypoint_m"),
               "afc": _fake([0.2, 0.2, 0.3], "overshoot_waypoint_m")}
    r = _pair(PD.paired_differences(results, case=1), "overshoot_waypoint_m", "rafc", "afc")
    d = np.array([-0.1, 0.0, 0.1])
    assert r["ci"] == pytest.approx([d.mean() - T975[2] * d.std(ddof=1) / math.sqrt(3),
                                     d.mean() + T975[2] * d.std(ddof=1) / math.sqrt(3)])
    assert r["verdict"] == "not shown" and r["agree"] == 1 and r["a_better"] == 1
    one = PD.paired_differences({"rafc": _fake([0.1]), "afc": _fake([0.2])}, case=1)
    r = _pair(one, "overshoot_m", "rafc", "afc")
    assert r["ci"] is None and r["verdict"] == "not shown (n = 1)" and r["p_holm"] is None
    assert one["adjustment"]["m"] == 0
    # case 2 has no RAFC overshoot in the paper
    r = _pair(PD.paired_differences({"rafc": _fake(rafc), "afc": _fake(afc)}, case=2),
              "overshoot_m", "rafc", "afc")
    assert r["paper_diff"] is None and r["verdict"] == "paper: no value"
    with pytest.raises(ValueError, match="^level"):
        PD.paired_differences(results, case=1, level=1.5)


def _runs(rows):
    """Return the runs of one controller from {quantity: [value per seed]}."""
    n = len(next(iter(rows.values())))
    return [{"seed": s, **{k: {"mean": v[s]} for k, v in rows.items()}} for s in range(n)]


#: RAFC - AFC in case 1: overshoot lower on every seed (p about 0.02, the paper's sign),
#: the other three ranked quantities indistinguishable (p about 0.8 and 1)
RAFC = {"overshoot_m": [0.10, 0.125, 0.11, 0.15, 0.10],
        "overshoot_waypoint_m": [0.30, 0.31, 0.29, 0.30, 0.30],
        "fluctuation_m": [0.20, 0.22, 0.18, 0.21, 0.19],
        "response_time_s": [30.0, 31.0, 29.0, 30.0, 30.0]}
AFC = {"overshoot_m": [0.13, 0.13, 0.14, 0.16, 0.13],
       "overshoot_waypoint_m": [0.30, 0.30, 0.30, 0.31, 0.29],
       "fluctuation_m": [0.21, 0.20, 0.20, 0.20, 0.20],
       "response_time_s": [30.0, 30.0, 30.0, 31.0, 29.0]}


def test_a_pair_reproduced_only_without_the_adjustment_is_shown_so():
    p = PD.paired_differences({"rafc": _runs(RAFC), "afc": _runs(AFC)}, case=1)
    r = _pair(p, "overshoot_m", "rafc", "afc")
    d = np.array(RAFC["overshoot_m"]) - np.array(AFC["overshoot_m"])
    t = d.mean() / (d.std(ddof=1) / math.sqrt(5))
    p_raw = 2.0 * (1.0 - t_cdf(abs(t), 4))
    assert r["p"] == pytest.approx(p_raw, rel=1e-9) and p_raw < 0.05
    assert r["ci"][1] < 0 and r["verdict_unadjusted"] == "reproduces"
    others = sorted(_pair(p, k, "rafc", "afc")["p"] for k in RAFC if k != "overshoot_m")
    assert p["adjustment"]["m"] == 4 and others[0] > p_raw
    # the smallest of 4 p-values: Holm multiplies it by 4
    assert r["p_holm"] == pytest.approx(min(1.0, 4 * p_raw), rel=1e-9) and r["p_holm"] > 0.05
    assert r["verdict"] == "not shown"
    md = PD.paired_markdown(p)
    row = next(line for line in md.splitlines()
               if line.startswith("| Overshoot vs settled value (m) | rafc - afc |"))
    assert row.endswith("| not shown (unadjusted: reproduces) |"), row
    assert "Holm-Bonferroni" in md and "m = 4 tests" in md
    assert "- Overshoot vs settled value (m): 0 of 1 ranked pairs reproduce (1 unadjusted)" in md
    # alone in its family (no other ranked quantity measured) the same pair reproduces
    alone = PD.paired_differences({"rafc": _fake(RAFC["overshoot_m"]),
                                   "afc": _fake(AFC["overshoot_m"])}, case=1)
    r1 = _pair(alone, "overshoot_m", "rafc", "afc")
    assert alone["adjustment"]["m"] == 1 and r1["p_holm"] == pytest.approx(r1["p"])
    assert r1["verdict"] == "reproduces"


def test_holm_verdicts_over_a_larger_family_and_back():
    """One family over several tables: a verdict its own table keeps can fall on the page."""
    clear = {"rafc": _fake([0.10, 0.11, 0.09, 0.12, 0.10]),
             "afc": _fake([0.20, 0.21, 0.21, 0.19, 0.20])}
    weak = {"rafc": _fake(RAFC["overshoot_m"]), "afc": _fake(AFC["overshoot_m"])}
    tables = [PD.paired_differences(clear, case=1), PD.paired_differences(weak, case=1)]
    weak_row = _pair(tables[1], "overshoot_m", "rafc", "afc")
    assert weak_row["verdict"] == "reproduces"            # alone in its table
    pad = [PD.paired_differences({"rafc": _fake([0.1, 0.2, 0.3]),
                                  "afc": _fake([0.2, 0.1, 0.3])}, case=1) for _ in range(3)]
    assert PD.holm_verdicts(tables + pad, "these five tables") == 5
    assert weak_row["verdict"] == "not shown" and weak_row["verdict_unadjusted"] == "reproduces"
    assert _pair(tables[0], "overshoot_m", "rafc", "afc")["verdict"] == "reproduces"
    assert all(t["adjustment"]["family"] == "these five tables" for t in tables)
    PD.holm_verdicts(tables[1:2], "one table")       # re-adjusting starts from the p-values
    assert weak_row["verdict"] == "reproduces"
    other = PD.paired_differences(clear, case=1, level=0.9)
    with pytest.raises(ValueError, match="one level"):
        PD.holm_verdicts([tables[0], other], "mixed")
