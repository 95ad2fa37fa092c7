"""Paired differences between controllers over the same seeds, and the paper's verdicts.

- ``paired_differences(results, case)``: per compared quantity (lower is better) and pair
  (a, b) in PAPER_ORDER, the per-seed differences a - b with their mean, Student-t interval
  and p-value (dps_eval.stats.paired_t), and, for the pairs the paper ranks, its verdict.
- ``holm_verdicts(paireds, family)``: the verdicts adjusted for the number of rankings
  tested (Holm-Bonferroni over the ranked pairs of the given tables, named ``family``);
  paired_differences adjusts over its own table, dps_studies.results over its whole page.
- ``paired_markdown(paired)``: the two markdown tables of one comparison.

A ranked pair's ``verdict_unadjusted`` is that of its own interval: "reproduces" (it
excludes zero with the paper's sign), "reversed" (the opposite sign) or "not shown" (it
holds zero); ``verdict`` keeps a "reproduces" or "reversed" only where the Holm-adjusted
p-value ``p_holm`` is below 1 - level, else it is "not shown". Units: those of the
quantity (SI; the tables show them as dps_eval.metrics does).
"""
from __future__ import annotations

from typing import Any, Mapping, Sequence

import numpy as np

from dps_eval.metrics import (
    _GETTERS,
    _PAPER_KEY,
    LABELS,
    PAIRED_KEYS,
    PAPER_TABLES,
    _case_key,
    _fmt,
    _ordered,
    _show,
)
from dps_eval.stats import holm, paired_t

__all__ = ["paired_differences", "holm_verdicts", "paired_markdown", "ci_cell"]

#: the verdicts that claim a difference, the ones the adjustment can withdraw
_DECIDED = ("reproduces", "reversed")


def _by_seed(runs: Sequence[Mapping[str, Any]], get) -> dict:
    """Return {seed: value} of one controller's runs.

    Keyed by list position where seeds are missing or repeated; runs whose value is None are
    left out.
    """
    seeds = [m.get("seed") for m in runs]
    if any(s is None for s in seeds) or len(set(seeds)) != len(seeds):
        seeds = list(range(len(runs)))
    return {s: get(m) for s, m in zip(seeds, runs) if get(m) is not None}


def _verdict(paper_diff, ci, n):
    if paper_diff is None:
        return "paper: no value"
    if paper_diff == 0:
        return "paper: tie"
    if ci is None:
        return f"not shown (n = {n})"
    lo, hi = ci
    if lo > 0 or hi < 0:
        return "reproduces" if (lo > 0) == (paper_diff > 0) else "reversed"
    return "not shown"


def _pair_row(a, b, va, vb, level):
    """One pair's row: the per-seed differences a - b over the seeds both have."""
    common = [s for s in va if s in vb]
    diffs = np.array([va[s] - vb[s] for s in common], dtype=float)
    stat = paired_t(diffs, level)
    return {"a": a, "b": b, "n": stat["n"], "seeds": common, "mean": stat["mean"],
            "std": stat["std"], "ci": stat["ci"], "p": stat["p"],
            "a_better": int(np.sum(diffs < 0))}, diffs


def paired_differences(results: Mapping[str, Sequence[Mapping[str, Any]]], case=None,
                       level: float = 0.95, getters=None) -> dict[str, Any]:
    """Paired differences between controllers over the same seeds (same seas).

    For every quantity of PAIRED_KEYS (lower is better for each) and every pair (a, b) of
    the controllers in ``results`` (a before b in PAPER_ORDER), the per-seed differences
    ``a - b`` over the seeds both have: ``n``, ``seeds``, ``mean``, ``std``, ``ci`` and
    ``p`` (dps_eval.stats.paired_t; None where n < 2), ``a_better`` (seeds with a - b < 0)
    and, where the paper ranks both (``case`` given and both have a paper value for the
    quantity), ``paper_diff`` (paper a - paper b), ``agree`` (seeds whose difference has
    the paper's sign), ``verdict_unadjusted``, ``p_holm`` and ``verdict`` (module
    docstring; "not shown (n = 1)", "paper: tie", "paper: no value" where nothing is
    tested), adjusted over the ranked pairs of this result (``holm_verdicts``).
    ``getters`` ({key: metrics -> value}, lower is better) replaces PAIRED_KEYS (case 3:
    dps_studies.compare.CASE3_KEYS).
    """
    if not 0.0 < float(level) < 1.0:
        raise ValueError(f"level: must be in (0, 1), got {level!r}")
    paper_case = PAPER_TABLES[_case_key(case)] if case is not None else {}
    names = _ordered(results)
    out: dict[str, Any] = {
        "method": f"paired Student t (scipy.stats.ttest_1samp on the differences), "
                  f"two-sided {100 * level:g} % interval, df = n - 1",
        "level": float(level),
        "difference": "a - b per seed over the seeds both controllers ran (same seas); "
                      "lower is better for every quantity, so a - b < 0 means a is better",
        "metrics": {},
    }
    for key in (PAIRED_KEYS if getters is None else tuple(getters)):
        get = _GETTERS[key] if getters is None else getters[key]
        values = {c: _by_seed(results[c], get) for c in names}
        rows = []
        for i, a in enumerate(names):
            for b in names[i + 1:]:
                row, diffs = _pair_row(a, b, values[a], values[b], level)
                pk = _PAPER_KEY.get(key)
                if pk is not None and a in paper_case and b in paper_case:
                    pa, pb = paper_case[a].get(pk), paper_case[b].get(pk)
                    pd = None if pa is None or pb is None else float(pa - pb)
                    row["paper_diff"] = pd
                    row["agree"] = (None if not pd else int(np.sum(np.sign(diffs) ==
                                                                    np.sign(pd))))
                    row["verdict_unadjusted"] = _verdict(pd, row["ci"], row["n"])
                rows.append(row)
        out["metrics"][key] = rows
    holm_verdicts([out], "the ranked pairs of this comparison")
    return out


def _tested(paired):
    """Return the ranked rows of one paired_differences result that carry a p-value."""
    return [row for rows in paired["metrics"].values() for row in rows
            if "verdict_unadjusted" in row and row["paper_diff"] and row["p"] is not None]


def holm_verdicts(paireds: Sequence[dict[str, Any]], family: str) -> int:
    """Adjust the verdicts of every ranked pair of ``paireds`` as one family; return its size.

    ``paireds``: paired_differences results (same level), changed in place: every ranked
    row gets ``p_holm`` (None where nothing is tested) and ``verdict``, every result
    ``adjustment`` ({"method", "family", "m", "alpha"}). ``family`` says in words which
    rankings were tested together (it is printed with the tables).
    """
    paireds = list(paireds)
    levels = {p["level"] for p in paireds}
    if len(levels) > 1:
        raise ValueError(f"paireds: one family needs one level, got {sorted(levels)}")
    alpha = 1.0 - (levels.pop() if levels else 0.95)
    tested = [row for p in paireds for row in _tested(p)]
    for p in paireds:
        for rows in p["metrics"].values():
            for row in rows:
                if "verdict_unadjusted" in row:
                    row["p_holm"], row["verdict"] = None, row["verdict_unadjusted"]
    for row, q in zip(tested, holm([row["p"] for row in tested])):
        row["p_holm"] = q
        if q >= alpha and row["verdict"] in _DECIDED:
            row["verdict"] = "not shown"
    for p in paireds:
        p["adjustment"] = {"method": "Holm-Bonferroni step-down adjusted p-values of the "
                                     "two-sided paired t tests",
                           "family": family, "m": len(tested), "alpha": alpha}
    return len(tested)


def ci_cell(key, row, count_key="a_better"):
    """Mean [interval] (count / n) of one paired row, in the quantity's display units."""
    if row["mean"] is None:
        return "-"
    cell = _show(key, row["mean"])
    if row["ci"] is not None:
        cell += f" [{_show(key, row['ci'][0])}, {_show(key, row['ci'][1])}]"
    return cell + f" ({row[count_key]}/{row['n']})"


def _p_cell(p):
    return "-" if p is None else "< 0.0001" if p < 1e-4 else f"{p:.2g}"


def _verdict_cell(row):
    v, v0 = row["verdict"], row["verdict_unadjusted"]
    return v if v == v0 else f"{v} (unadjusted: {v0})"


def _method_text(paired):
    level = 100 * paired.get("level", 0.95)
    adj = paired["adjustment"]
    return (f"Paired differences a - b over the same seeds: mean [{level:g} % Student-t "
            "interval, unadjusted] (seeds agreeing / seeds), the two-sided p-value of the "
            f"paired t test and its Holm-Bonferroni adjustment over {adj['family']} "
            f"(m = {adj['m']} tests, family-wise error rate {100 * adj['alpha']:g} %). A "
            "ranking of the paper **reproduces** only where the adjusted p-value is below "
            f"{adj['alpha']:g} and the difference has the paper's sign; \"reversed\" where "
            "it is below with the opposite sign; \"not shown\" otherwise. Where the "
            "unadjusted interval alone decides otherwise, its verdict is given in brackets.")


def paired_markdown(paired: Mapping[str, Any]) -> str:
    """Format the paired statistics of ``paired_differences`` as two markdown tables.

    The paper's rankings with verdicts, then the project's other quantities for every pair.
    """
    lines = [_method_text(paired), "",
             "| Quantity | a - b | ours a - b [CI] (seeds with the paper's sign / n) | "
             "paper a - b | p | Holm p | verdict |", "|---|---|---|---|---|---|---|"]
    tally = {}
    for key in ("response_time_s", "fluctuation_m", "overshoot_m", "overshoot_waypoint_m"):
        for row in paired["metrics"].get(key, []):
            if "verdict" not in row:
                continue
            pd = row.get("paper_diff")
            cell = ci_cell(key, row, "agree") if row.get("agree") is not None else \
                ci_cell(key, row)
            lines.append(f"| {LABELS[key]} | {row['a']} - {row['b']} | {cell} | "
                         f"{_fmt(pd, 0 if key == 'response_time_s' else 2)} | "
                         f"{_p_cell(row['p'])} | {_p_cell(row['p_holm'])} | "
                         f"{_verdict_cell(row)} |")
            tally.setdefault(key, []).append(row)
    lines.append("")
    for key, rows in tally.items():
        ranked = [r["verdict"] for r in rows if not r["verdict"].startswith("paper:")]
        before = sum(r["verdict_unadjusted"] == "reproduces" for r in rows)
        lines.append(f"- {LABELS[key]}: {ranked.count('reproduces')} of {len(ranked)} "
                     f"ranked pairs reproduce ({before} unadjusted), "
                     f"{ranked.count('reversed')} reversed, "
                     f"{sum(v.startswith('not shown') for v in ranked)} not shown")
    others = [k for k in PAIRED_KEYS if k not in _PAPER_KEY]
    lines += ["", "Other quantities (no paper value): mean a - b [unadjusted interval] "
              "(seeds where a is better / n).", "",
              "| a - b | " + " | ".join(LABELS.get(k, "Yaw RMS (deg)") for k in others) + " |",
              "|" + "---|" * (len(others) + 1)]
    first = paired["metrics"].get(others[0], [])
    for i, row0 in enumerate(first):
        cells = [ci_cell(k, paired["metrics"][k][i]) for k in others]
        lines.append(f"| {row0['a']} - {row0['b']} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"
