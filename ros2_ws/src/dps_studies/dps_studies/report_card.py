"""The report card's summary: ranks, paired differences against each baseline, capability.

``summary(items, controller, baselines)`` reads the finished items (dps_studies.report_items)
and returns a JSON-ready dict:

- ``ranks``: per item and quantity, the mean of every controller over the seeds and the
  controller's rank (1 = best; lower is better for every case quantity, higher for the
  Level 3 DP numbers);
- ``paired``: per item, quantity and baseline b, the differences controller - b over the
  same seeds (same seas; < 0: the controller is better) with the 95 % Student-t interval
  and p-value (dps_eval.stats.paired_t), the Holm-adjusted p-value over the whole family
  of these tests (dps_eval.stats.holm), the simultaneous Bonferroni interval at level
  1 - 0.05/m that goes with it (it excludes 0 only where Holm rejects too) and a verdict
  ("better", "worse" where p_holm < 0.05, else "no difference shown");
- ``capability``: per controller the smallest Level 3 DP number, intact and worst failure;
- ``worst``: the controller's worst runs with their reproducing commands.
"""
from __future__ import annotations

import shlex

import numpy as np
from dps_eval.stats import holm, paired_t

__all__ = ["ALPHA", "summary", "CASE_ITEMS"]

#: family-wise error rate of the verdicts
ALPHA = 0.05
#: the items whose quantities are paired over seeds
CASE_ITEMS = ("case1", "case2", "case3", "case4")


def _by_seed(rows, key):
    return {r["seed"]: r["values"][key] for r in rows if r["values"][key] is not None}


def _rank(means, controller, higher_better=False):
    """Rank (1 = best) of ``controller`` among the controllers with a value; None if none."""
    have = {c: v for c, v in means.items() if v is not None}
    if controller not in have:
        return None
    mine = have[controller]
    better = [v for c, v in have.items() if (v > mine if higher_better else v < mine)]
    return 1 + len(better)


def _mean(values):
    v = [x for x in values if x is not None and np.isfinite(x)]
    return float(np.mean(v)) if v else None


def ranks(items, controller):
    """{item: {quantity: {"means": {controller: mean}, "rank", "of"}}}."""
    out = {}
    for name in CASE_ITEMS:
        item = items.get(name)
        if item is None:
            continue
        out[name] = {}
        for key in item["keys"]:
            means = {c: _mean([r["values"][key] for r in rows])
                     for c, rows in item["per_seed"].items()}
            out[name][key] = {"means": means, "rank": _rank(means, controller),
                              "of": sum(v is not None for v in means.values()),
                              "better": "lower"}
    lv = items.get("level3")
    if lv is not None:
        out["level3"] = {}
        for key in ("intact_min_dp_number", "failure_min_dp_number"):
            means = {c: float(p["summary"][key]) for c, p in lv["per_controller"].items()}
            out["level3"][key] = {"means": means, "rank": _rank(means, controller, True),
                                  "of": len(means), "better": "higher"}
    return out


def paired(items, controller, baselines):
    """Return the paired rows controller - baseline of every case item, Holm-adjusted together."""
    rows = []
    for name in CASE_ITEMS:
        item = items.get(name)
        if item is None or controller not in item["per_seed"]:
            continue
        for key in item["keys"]:
            mine = _by_seed(item["per_seed"][controller], key)
            for b in baselines:
                if b not in item["per_seed"]:
                    continue
                theirs = _by_seed(item["per_seed"][b], key)
                seeds = [s for s in mine if s in theirs]
                diffs = [mine[s] - theirs[s] for s in seeds]
                stat = paired_t(diffs) if diffs else {"n": 0, "mean": None, "ci": None,
                                                      "p": None, "std": None}
                rows.append({"item": name, "quantity": key, "controller": controller,
                             "baseline": b, "seeds": seeds, "differences": diffs, **stat,
                             "controller_better": int(sum(d < 0 for d in diffs))})
    tested = [r for r in rows if r["p"] is not None]
    m = len(tested)
    for r, q in zip(tested, holm([r["p"] for r in tested]) if tested else []):
        r["p_holm"] = q
        r["ci_simultaneous"] = paired_t(r["differences"], 1.0 - ALPHA / m)["ci"]
        r["verdict"] = ("no difference shown" if q >= ALPHA
                        else "better" if r["mean"] < 0 else "worse")
    for r in rows:
        r.setdefault("p_holm", None)
        r.setdefault("ci_simultaneous", None)
        r.setdefault("verdict", f"not tested (n = {r['n']})")
    return {"difference": f"{controller} - baseline per seed over the same seeds (same "
                          "seas); lower is better for every quantity, so < 0 means "
                          f"{controller} is better",
            "interval": "two-sided 95 % Student t (scipy.stats.ttest_1samp on the "
                        "differences), df = n - 1",
            "adjustment": {"method": "Holm-Bonferroni step-down over every paired test of "
                                     "this page; simultaneous Bonferroni intervals at "
                                     f"level 1 - {ALPHA:g}/m", "m": m, "alpha": ALPHA},
            "rows": rows}


def capability(items):
    """Return {controller: its Level 3 summary (smallest DP numbers)} of the Level 3 item."""
    lv = items.get("level3")
    if lv is None:
        return {}
    return {c: dict(p["summary"]) for c, p in lv["per_controller"].items()}


def worst(items):
    """Return the controller's worst runs of every case item (with their commands)."""
    out = [w for name in CASE_ITEMS if name in items for w in items[name]["worst"]]
    camp = items.get("campaign")
    if camp is not None:
        out += [{**w, "item": "campaign", "command": shlex.join(w["command"])}
                for w in camp["worst"]]
    return out


def summary(items, controller, baselines):
    """Return the summary card's numbers (module docstring)."""
    return {"controller": controller, "baselines": list(baselines),
            "ranks": ranks(items, controller), "paired": paired(items, controller, baselines),
            "capability": capability(items), "worst": worst(items)}
