"""Paired comparison of each controller on the observer against itself on the true state.

``observer_comparison(results)``: for compare's results holding "<c>" and "<c>+observer"
runs on the same seeds, the per-seed difference observer - true of every case metric of
OBSERVER_KEYS (mean, 95 % Student-t interval and p-value of dps_eval.stats.paired_t), the
thrust-variation factor and the observer's estimation errors, as markdown and as a mapping.
"""
import numpy as np

from dps_eval.metrics import compared_values
from dps_eval.stats import paired_t

#: case metrics compared between a controller on the true state and on the observer
OBSERVER_KEYS = ("response_time_s", "fluctuation_m", "overshoot_m", "overshoot_waypoint_m",
                 "settled_offset_m", "steady_state_error_m", "yaw_rms_deg")


#: signed metrics (a run's largest settled offset can be near zero or negative): no relative change
SIGNED_KEYS = ("settled_offset_m",)


def observer_comparison(results):
    """Paired per-seed comparison of each controller on the observer vs on the true state.

    ``results``: compare's {name: [metrics per seed]} holding "<c>" and "<c>+observer".
    Returns (markdown, {c: {...}}) or ("", None) when no such pair is there: for every
    case metric of OBSERVER_KEYS the per-seed difference observer - true (mean, 95 %
    Student-t interval, relative to the true-state mean except for the signed
    SIGNED_KEYS), the thrust-variation factor
    true / observer per DOF (mean and interval over seeds) and the observer's estimation
    errors (whole run, mean over seeds). Each run's value of a metric is the one the
    comparison tables use (``metrics.compared_values``: the settled offset its largest).
    """
    out = {}
    lines = []
    for c in list(results):
        obs_name = f"{c}+observer"
        if obs_name not in results or c.endswith("+observer"):
            continue
        true_by = {m.get("seed"): m for m in results[c]}
        obs_by = {m.get("seed"): m for m in results[obs_name]}
        seeds = [s for s in true_by if s in obs_by]
        row = {"seeds": seeds, "metrics": {}, "thrust_variation_factor": {},
               "estimation": {}}
        # per run, the values the comparison tables use (metrics.compared_values)
        values = [(compared_values(true_by[s]), compared_values(obs_by[s])) for s in seeds]
        for key in OBSERVER_KEYS:
            pairs = [(a[key], b[key]) for a, b in values]
            pairs = [(a, b) for a, b in pairs if a is not None and b is not None]
            if not pairs:
                continue
            diff = paired_t([b - a for a, b in pairs])
            ref = float(np.mean([a for a, _ in pairs]))
            diff["true_mean"] = ref
            diff["observer_mean"] = float(np.mean([b for _, b in pairs]))
            diff["relative"] = (diff["mean"] / ref if ref and key not in SIGNED_KEYS
                                else None)
            row["metrics"][key] = diff
        for i, dof in enumerate(("X", "Y", "N")):
            f = [true_by[s]["thrust_variation"]["sum_abs_dtau"][i]
                 / obs_by[s]["thrust_variation"]["sum_abs_dtau"][i] for s in seeds
                 if "thrust_variation" in true_by[s] and "thrust_variation" in obs_by[s]]
            if f:
                row["thrust_variation_factor"][dof] = paired_t(f)
        for key in ("position_m", "heading_deg", "u_m_s", "v_m_s", "r_deg_s"):
            vals = [obs_by[s]["estimation"]["whole_run"][key] for s in seeds
                    if "estimation" in obs_by[s]]
            if vals:
                row["estimation"][key] = {
                    "rms_mean": float(np.mean([v["rms"] for v in vals])),
                    "max_max": float(np.max([v["max"] for v in vals]))}
        out[c] = row
        lines += ["", f"## {c}: on the observer vs on the true state ({len(seeds)} seeds, "
                  "paired, same seas)", "",
                  "| Quantity | true state | observer | observer - true [95 % CI] | relative |",
                  "|---|---|---|---|---|"]
        for key, d in row["metrics"].items():
            ci = "" if d["ci"] is None else f" [{d['ci'][0]:.4g}, {d['ci'][1]:.4g}]"
            rel = "-" if d["relative"] is None else f"{100 * d['relative']:+.1f} %"
            lines.append(f"| {key} | {d['true_mean']:.4g} | {d['observer_mean']:.4g} | "
                         f"{d['mean']:+.4g}{ci} | {rel} |")
        for dof, d in row["thrust_variation_factor"].items():
            ci = "" if d["ci"] is None else f" [{d['ci'][0]:.3g}, {d['ci'][1]:.3g}]"
            lines.append(f"| thrust variation factor {dof} (true / observer) | | | "
                         f"{d['mean']:.3g}{ci} | |")
        for key, d in row["estimation"].items():
            lines.append(f"| estimation error {key}: RMS (mean over seeds), max | | "
                         f"{d['rms_mean']:.4g}, {d['max_max']:.4g} | | |")
    return "\n".join(lines), (out or None)

