"""The suite's paired statistics: one interval from scipy.stats and its Holm adjustment.

- ``paired_t(differences, level)``: mean, sample std (ddof 1), two-sided Student-t
  confidence interval at ``level`` (df = n - 1) and two-sided p-value of H0 "mean
  difference 0" of paired differences a - b, from ``scipy.stats.ttest_1samp`` on the
  differences (the same test as ``scipy.stats.ttest_rel`` on the pairs). Every paired
  interval of the suite comes from here (dps_eval.paired, dps_eval.observer_compare and,
  through dps_eval.paired, dps_studies.campaign_report).
- ``holm(pvalues)``: Holm-Bonferroni step-down adjusted p-values; rejecting where the
  adjusted value is below alpha keeps the family-wise error rate at alpha under any
  dependence between the tests (Holm 1979, Scand. J. Statist. 6, 65-70).

Units are those of the differences. Pure numpy and scipy, no rclpy.
"""
from __future__ import annotations

import warnings
from typing import Any, Sequence

import numpy as np
from scipy import stats as _st

__all__ = ["paired_t", "holm"]


def paired_t(differences: Sequence[float], level: float = 0.95) -> dict[str, Any]:
    """{"n", "mean", "std", "ci", "p"} of paired differences (see the module docstring).

    ``mean`` is None for n = 0; ``std``, ``ci`` ([low, high]) and ``p`` are None for n < 2.
    All-equal differences have a zero-width interval at their value: p = 0 when that value
    is not zero, p = 1 when it is (scipy leaves 0/0 undefined).
    """
    if not 0.0 < float(level) < 1.0:
        raise ValueError(f"level: must be in (0, 1), got {level!r}")
    d = np.asarray(differences, dtype=float)
    if d.ndim != 1 or not np.all(np.isfinite(d)):
        raise ValueError(f"differences: expected finite values of shape (n,), got {d!r}")
    n = int(d.size)
    out: dict[str, Any] = {"n": n, "mean": float(d.mean()) if n else None, "std": None,
                           "ci": None, "p": None}
    if n < 2:
        return out
    out["std"] = float(np.std(d, ddof=1))
    with warnings.catch_warnings():
        # nearly equal differences (e.g. identical response times): scipy warns that the
        # variance loses precision; the interval is then as narrow as the data say
        warnings.filterwarnings("ignore", "Precision loss", RuntimeWarning)
        res = _st.ttest_1samp(d, 0.0)
        ci = res.confidence_interval(confidence_level=float(level))
    p = float(res.pvalue)
    if np.isnan(p):            # every difference exactly zero: no evidence of a difference
        p = 1.0
    out["ci"] = [float(ci.low), float(ci.high)]
    out["p"] = p
    return out


def holm(pvalues: Sequence[float]) -> list[float]:
    """Holm-Bonferroni adjusted p-values, in the order given.

    With the m values sorted ascending, p_(1) <= ... <= p_(m), the adjusted value of the
    i-th is max_{j <= i} min(1, (m - j + 1) p_(j)); ties keep their given order.
    """
    p = np.asarray(pvalues, dtype=float)
    if p.ndim != 1 or np.any(~np.isfinite(p)) or np.any((p < 0) | (p > 1)):
        raise ValueError(f"pvalues: expected values in [0, 1] of shape (m,), got {p!r}")
    m = p.size
    order = np.argsort(p, kind="stable")
    scaled = np.minimum(1.0, (m - np.arange(m)) * p[order])
    adjusted = np.empty(m)
    adjusted[order] = np.maximum.accumulate(scaled)
    return [float(v) for v in adjusted]
