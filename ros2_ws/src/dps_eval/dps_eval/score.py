"""score: metrics (spec section 6) and figures of a recorded run.

    score BAG [OPTIONS]       (the options: dps_eval.score_args)

Writes DIR/metrics.json, DIR/metrics.md (beside the paper's column for the controller) and
the figures pose.png, error.png, xy.png, tau.png, adaptive.png, steps.png (DIR defaults to
the bag's parent), each titled with case, controller and seed. With environment/force in
the bag, metrics.json has the disturbance L2 gain.
The path (raw waypoints) comes from the bag's `path` topic; case, controller and seed from
the bag's metadata (custom_data), else from controller/status, else from the options (an
option that contradicts the bag is refused). A run too short for any waypoint step to be
scored gets ``unscored`` (why, one line) in metrics.json and instead of the table. Bad
input (missing/truncated bag, missing topics) gives one line and exit code 2.
"""
import json
import sys
from pathlib import Path

import numpy as np
import yaml
from dps_bag import METADATA, BagError, arrays_from_messages, bag_summary, read_bag
from dps_common import stamps
from dps_common.cli import UsageError
from dps_common.marine import quaternion_to_yaw
from dps_common.thrusters import load_layout
from dps_common.vessel import default_vessel

from dps_eval import plots
from dps_eval.changeover import changeover_markdown, changeover_metrics, events_from_messages
from dps_eval.estimation import (
    add_core_observer_metrics,
    add_observer_metrics,
    estimation_markdown,
    observer_run,
)
from dps_eval.metrics import (
    AXES,
    METRIC_KEYS,
    PAPER_TABLES,
    compute_metrics,
    markdown_table,
)
from dps_eval.score_args import build_parser
from dps_eval.station import (
    FOOTPRINT_RADIUS_M,
    core_station_metrics,
    held_pose,
    station_metrics,
)

REQUIRED = ("state", "tau", "path")
OPTIONAL = ("reference", "controller/status", "environment/force")  # figures, L2 gain
THRUSTER_TOPICS = ("thrusters/state", "thrusters/allocation")      # thruster runs (case 3)
OPTIONAL += ("state_estimate", "sensors/measurement")  # observer metrics, figure
OPTIONAL += ("selector/status",)    # a redundant controller pair: the changeover


def path_table(path_msg):
    """(M, 4) table (time_s, x_m, y_m, psi_rad) from a recorded nav_msgs/Path message."""
    rows = []
    for p in path_msg.poses:
        stamp = p.header.stamp
        q = p.pose.orientation
        rows.append((stamps.seconds(stamp.sec, stamp.nanosec), p.pose.position.x,
                     p.pose.position.y,
                     quaternion_to_yaw(q.x, q.y, q.z, q.w)))
    if not rows:
        raise BagError("the bag's path message holds no waypoints")
    return np.array(rows, dtype=float)


def _per_state(state_steps, steps, values):
    """Place the rows of ``values`` at the states with the same step; NaN where a state has none.

    One row per message of ``steps``, first of duplicates kept. Returns
    (len(state_steps), 3).
    """
    out = np.full((len(state_steps), 3), np.nan)
    _, first = np.unique(steps, return_index=True)
    index = {int(k): i for i, k in enumerate(state_steps)}
    for k, row in zip(steps[first], values[first]):
        if int(k) in index:
            out[index[int(k)]] = row
    return out


def load_run(bag):
    """Load the arrays of a recorded run.

    t, eta, nu (states, in step order, duplicates dropped), path table, tau/saturated per
    state step, status columns, disturbance per state step (wave + wind + current of
    environment/force, NaN where none; None without the topic), run info.
    """
    summary = bag_summary(bag)
    present = {t.lstrip("/") for t in summary["topics"]}
    wanted = list(REQUIRED) + [t for t in OPTIONAL + THRUSTER_TOPICS if t in present]
    # one pass over the bag for every topic scored or plotted
    data = {name.lstrip("/"): msgs for name, msgs in read_bag(bag, wanted).items()}
    missing = [t for t in REQUIRED if not data.get(t)]
    if missing:
        raise BagError(f"bag {bag}: no messages on {', '.join(missing)}")
    state = arrays_from_messages(data["state"])
    _, first = np.unique(state["step"], return_index=True)
    run = {"t": state["t"][first], "step": state["step"][first], "eta": state["eta"][first],
           "nu": state["nu"][first]}
    eta_d = None
    if data.get("reference"):
        ref = arrays_from_messages(data["reference"])
        eta_d = _per_state(run["step"], ref["step"], ref["eta_d"])
    run["disturbance"] = None
    if data.get("environment/force"):
        env = arrays_from_messages(data["environment/force"])
        if "current" in env:
            d = env["wave"] + env["wind"] + env["current"]   # same sum as dps_loop.core.run_core
            run["disturbance"] = _per_state(run["step"], env["step"], d)
    run["path"] = path_table(data["path"][-1][1])
    run["eta_d"] = eta_d  # reference-model output per state step (NaN where none), or None
    tau = arrays_from_messages(data["tau"])
    _, tfirst = np.unique(tau["step"], return_index=True)
    run["tau_t"] = tau["t"][tfirst]
    run["tau"] = tau["tau"][tfirst]
    run["saturated"] = tau["saturated"][tfirst]
    run["info"] = _custom_data(bag)
    run["thrusters"] = _thruster_arrays(run["step"], data)
    run["log_span_s"] = summary["duration_s"]  # receive-time span of the recording
    run["status"] = None
    if data.get("controller/status"):
        run["status"] = arrays_from_messages(data["controller/status"])
        run["info"].setdefault("controller", str(run["status"]["controller"][-1]))
    run.update(observer_run(data, run["step"]))
    run["selector"] = (events_from_messages(data["selector/status"])
                       if data.get("selector/status") else None)
    return run


def _thruster_arrays(state_steps, data):
    """thrusters/state per state step (first copy kept) and thrusters/allocation, or None."""
    if not data.get("thrusters/state"):
        return None
    ts = arrays_from_messages(data["thrusters/state"])
    _, first = np.unique(ts["step"], return_index=True)
    keep = [i for i in first if ts["step"][i] in set(state_steps.tolist())]
    out = {"t": ts["t"][keep], "step": ts["step"][keep], "thrust": ts["thrust"][keep],
           "available": ts["available"][keep].astype(bool),
           "names": [str(v) for v in ts["name"][keep[0]]] if keep else []}
    if data.get("thrusters/allocation"):
        al = arrays_from_messages(data["thrusters/allocation"])
        _, af = np.unique(al["step"], return_index=True)
        out.update(alloc_t=al["t"][af], tau_demand=al["tau_demand"][af],
                   tau_allocated=al["tau_allocated"][af])
    return out


def thruster_scores(run, layout_file=None):
    """metrics.json ``failure`` and ``thrusters`` entries of a bag's thruster run.

    Scored on the states a step followed (all but the run's last state, as the in-memory
    core scores them: dps_eval.station.core_station_metrics), against
    dps_eval.station.held_pose (the path's only waypoint, else eta_d at each state). T_max
    comes from the layout (``layout_file``, '' or None: the Northern Clipper), whose
    thruster names must be the bag's.
    """
    th = run["thrusters"]
    lay = load_layout(layout_file or None)
    if list(lay.names) != th["names"]:
        raise ValueError(f"the bag's thrusters {th['names']} are not those of the layout "
                         f"{lay.source} {list(lay.names)}: give the run's thrusters file")
    index = {int(k): i for i, k in enumerate(run["step"])}
    last = int(run["step"][-1])
    keep = [j for j, k in enumerate(th["step"]) if int(k) < last]
    rows = [index[int(th["step"][j])] for j in keep]
    eta_d = None if run["eta_d"] is None else run["eta_d"][rows]
    return station_metrics(run["t"][rows], run["eta"][rows], held_pose(run["path"], eta_d),
                           th["available"][keep], th["thrust"][keep], lay.T_max,
                           names=lay.names)


def _custom_data(bag):
    """Return the bag's metadata custom_data (run_case stores case, controller, seed there)."""
    meta = Path(bag) / METADATA
    if not meta.is_file():
        return {}
    info = yaml.safe_load(meta.read_text()).get("rosbag2_bagfile_information", {})
    return dict(info.get("custom_data") or {})


def score_arrays(t, eta, path, saturated=None, disturbance=None, **info):
    """metrics.json content from arrays (the same function scores bags and core runs).

    ``disturbance`` (N, 3): the applied load d per state (NaN rows unknown), for the L2 gain;
    ``info``: case, controller, seed, reference, wall_time_s.
    """
    m = compute_metrics(t, eta, path, saturated=saturated, disturbance=disturbance)
    out = {"case": info.get("case"), "controller": info.get("controller"),
           "seed": info.get("seed"), "reference": info.get("reference")}
    for key in METRIC_KEYS:
        out[key] = {k: m[key][k] for k in ("mean", "max", "min", "n") if k in m[key]}
    out["disturbance_gain"] = m["disturbance_gain"]
    out["yaw_rms_deg"] = m["yaw_rms_deg"]
    out["yaw_max_deg"] = m["yaw_max_deg"]
    out["saturation_fraction"] = m["saturation_fraction"]
    out["sim_time_s"] = m["sim_time_s"]
    out["wall_time_s"] = info.get("wall_time_s")
    out["unscored"] = unscored_reason(m, path, info.get("case"))
    out["per_step"] = m["per_step"]
    return out


def score_core_run(run, b, sc, **info):
    """metrics.json content of vessel ``b`` of a dps_loop.core.run_core result of ``sc``.

    What score_bag gives the recorded run of the same scenario: score_arrays with ``info``
    (saturation and disturbance of the steps 0..n-1 placed at their states; the last state
    has no step: not saturated, load unknown), thrust_variation and, with the observer, its
    estimation errors (dps_eval.estimation.add_core_observer_metrics), and with thrusters the
    ``failure`` and ``thrusters`` entries (dps_eval.station.core_station_metrics).
    """
    n = len(run["t"])
    sat = np.zeros((n, 3), dtype=bool)
    sat[:-1] = run["saturated"][b]
    dist = np.full((n, 3), np.nan)   # the last state has no step, hence no load
    dist[:-1] = run["disturbance"][b]
    metrics = score_arrays(run["t"], run["eta"][b], sc.path, saturated=sat, disturbance=dist,
                           **info)
    add_core_observer_metrics(run, b, metrics)
    if sc.actuation == "thrusters":
        metrics.update(core_station_metrics(run, sc, load_layout(sc.thrusters_file), b))
    if "changeovers" in run:   # the states a step followed, as a bag is scored
        k = len(run["eta_d"])
        metrics["changeover"] = changeover_metrics(
            run["t"][:k], run["eta"][b, :k], held_pose(sc.path, run["eta_d"]),
            run["changeovers"][b])
    return metrics


def check_labels(recorded, **given):
    """Refuse a given case, controller or seed that contradicts the bag's (ValueError).

    ``recorded``: the bag's custom_data (run_case writes case, controller and seed there; the
    controller may come from controller/status); None in ``given``: not given.
    """
    for key, value in given.items():
        if value is None or recorded.get(key) in (None, ""):
            continue
        if str(value) != str(recorded[key]):
            raise ValueError(f"--{key} {value} contradicts the bag, which records {key} "
                             f"{recorded[key]} (its metadata); leave --{key} out")


def unscored_reason(m, path, case=None):
    """Why a run scored no waypoint step (one line), or None (a step scored, or none to score).

    ``m``: compute_metrics' result; ``path``: the (M, 4) waypoint table. A path without steps
    (station keeping) has nothing to score and gets None.
    """
    if m["per_step"]:
        return None
    p = np.asarray(path, dtype=float)
    least = compute_metrics.__kwdefaults__["min_step_m"]     # what counts as a step
    axes = slice(1, 1 + len(AXES))
    steps = [k for k in range(1, len(p)) if np.any(np.abs(p[k, axes] - p[k - 1, axes])
                                                     >= least - 1e-9)]
    if not steps:
        return None
    k = steps[0]
    end = f"{p[k + 1, 0]:g} s" if k + 1 < len(p) else "the end of the path"
    whose = f"case {case}'s" if case else "the path's"
    why = f" ({m['skipped'][0]['reason']})" if m["skipped"] else ""
    return (f"no waypoint step settled in the {m['sim_time_s']:g} s run: {whose} first step "
            f"is scored from {p[k, 0]:g} s to {end}{why}")


def _int_or_none(value):
    try:
        return int(value)
    except (TypeError, ValueError):
        return None


def score_bag(bag, out_dir=None, case=None, controller=None, seed=None, wall_time_s=None,
              partial=False, plots=True, reference=None, thrusters_file=None):
    """Score a bag and write metrics.json, metrics.md and figures; return the metrics.

    ``reference`` names the reference mode ("model" or "raw_steps") for metrics.json. A bag
    with thrusters/state (actuation thrusters, case 3) also gets ``failure`` and
    ``thrusters`` (dps_eval.station; layout ``thrusters_file``) and thrusters.png.
    """
    run = load_run(bag)
    info = run["info"]
    check_labels(info, case=case, controller=controller, seed=seed)
    reference = reference or info.get("reference")
    case = _int_or_none(case if case is not None else info.get("case"))
    controller = controller or info.get("controller")
    seed = _int_or_none(seed if seed is not None else info.get("seed"))
    # saturation per state step: commands answering the states scored
    sat = np.zeros((len(run["t"]), 3), dtype=bool)
    n = min(len(run["saturated"]), len(sat))
    sat[:n] = run["saturated"][:n]
    metrics = score_arrays(run["t"], run["eta"], run["path"], saturated=sat,
                           disturbance=run["disturbance"], case=case,
                           controller=controller, seed=seed, reference=reference,
                           wall_time_s=wall_time_s if wall_time_s is not None
                           else round(run["log_span_s"], 3))
    add_observer_metrics(run, metrics)
    metrics["partial"] = bool(partial)
    metrics["bag"] = str(bag)
    paper = PAPER_TABLES.get(f"case{case}", {}).get(controller) if case else None
    metrics["paper"] = paper
    if run["thrusters"] is not None:
        metrics.update(thruster_scores(run, thrusters_file))
        metrics["thrusters_file"] = thrusters_file or ""
    if run["selector"] is not None:
        metrics["changeover"] = changeover_metrics(run["t"], run["eta"],
                                                   held_pose(run["path"], run["eta_d"]),
                                                   run["selector"])
    out = Path(out_dir) if out_dir else Path(bag).resolve().parent
    out.mkdir(parents=True, exist_ok=True)
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2, allow_nan=False) + "\n")
    table = metrics_markdown(metrics, run_label(metrics), paper)
    (out / "metrics.md").write_text(table + "\n")
    if metrics["unscored"]:
        table = metrics["unscored"]
    if plots:
        write_plots(run, out, metrics)
    return metrics, table


def metrics_markdown(metrics, title, paper=None):
    """Return metrics.md of a run: the metrics, failure and observer blocks.

    The blocks are separated by blank lines: a line right under a table reads as a row.
    """
    blocks = [f"# Metrics: {title}", metrics.get("unscored")
              or markdown_table(metrics, paper=paper).strip("\n")]
    if "failure" in metrics:
        blocks.append(failure_table(metrics))
    if "changeover" in metrics:
        blocks.append(changeover_markdown(metrics["changeover"]))
    blocks.append(estimation_markdown(metrics).strip("\n"))
    return "\n\n".join(b for b in blocks if b)


def failure_table(metrics):
    """Markdown lines of the ``failure`` and ``thrusters`` entries."""
    f, th = metrics["failure"], metrics["thrusters"]
    rows = ["| failure / thrusters | value |", "|---|---|"]

    def num(v, fmt):
        return "-" if v is None else format(v, fmt)
    rows += [f"| failed thruster | {f['thruster']} ({f['name']}) at t = "
             f"{num(f['time_s'], 'g')} s |" if f["thruster"] is not None
             else "| failed thruster | none |",
             f"| max deviation before / after the failure | "
             f"{num(f['max_deviation_before_m'], '.3f')} m / "
             f"{num(f['max_deviation_m'], '.3f')} m |",
             f"| time beyond {f['time_outside_m']['radius_m']:g} m after the failure | "
             f"{f['time_outside_m']['seconds']:.1f} s |",
             f"| max heading error after the failure | "
             f"{num(f['max_heading_error_deg'], '.3f')} deg |",
             f"| thrust utilisation (mean) | {th['utilisation']['mean']:.3f} |",
             f"| power proxy (mean sum (T/T_max)^1.5) | {th['power_proxy']:.3f} |",
             f"| thrust variation sum abs(dT) | {th['thrust_variation_N']['total'] / 1e6:.1f} "
             f"MN |"]
    return "\n".join(rows)


def run_label(info):
    """Title of a run's table and figures: "case 1, rafc, seed 0" (metrics or custom_data).

    ", raw waypoint steps" is added for the paper's mode, " (partial run)" for a partial
    run; a missing field reads "?".
    """
    def field(key):
        v = info.get(key)
        return "?" if v is None or v == "" else v
    text = f"case {field('case')}, {field('controller')}, seed {field('seed')}"
    if info.get("reference") == "raw_steps":
        text += ", raw waypoint steps"
    return text + (" (partial run)" if info.get("partial") else "")


def _footprint(path, metrics):
    """(radius for xy.png, radius for error.png or None) of a run.

    The radius its station keeping was scored against (metrics ``failure``), else
    dps_eval.station.FOOTPRINT_RADIUS_M; error.png marks it for station keeping only (a
    thruster run or a single-waypoint path).
    """
    scored = ((metrics.get("failure") or {}).get("time_outside_m") or {}).get("radius_m")
    radius = FOOTPRINT_RADIUS_M if scored is None else scored
    keeping = scored is not None or len(np.asarray(path)) == 1
    return radius, (radius if keeping else None)


def write_plots(run, out, metrics=None):
    """Write pose.png, error.png, xy.png, tau.png, adaptive.png (with status), steps.png.

    steps.png shows the scored steps: overshoot against the settled value and the waypoint,
    settled offset; thruster runs add thrusters.png and allocation.png, observer runs
    estimate.png. Every title names case, controller and seed (``run_label``).
    """
    metrics = metrics or {}
    t, eta, path = run["t"], run["eta"], run["path"]
    label = run_label({**run.get("info", {}), **{k: v for k, v in metrics.items()
                                                 if v is not None}})
    if metrics.get("per_step"):
        plots.plot_steps(metrics["per_step"], out / "steps.png", label=label)
    fail_s = (metrics.get("failure") or {}).get("time_s")
    fail_i = None if fail_s is None else min(int(np.searchsorted(t, fail_s)), len(t) - 1)
    radius, keeping = _footprint(path, metrics)
    plots.plot_pose(t, eta, run["eta_d"], path, out / "pose.png", failure_s=fail_s,
                    label=label)
    plots.plot_error(t, eta, run["eta_d"], path, out / "error.png", footprint=keeping,
                     failure_s=fail_s, label=label)
    plots.plot_xy(eta, run["eta_d"], path, out / "xy.png", footprint=radius,
                  failure_index=fail_i, label=label)
    plots.plot_tau(run["tau_t"], run["tau"], default_vessel().tau_max, out / "tau.png",
                   label=label)
    th = run.get("thrusters")
    if th is not None and len(th["t"]):
        lay = load_layout(metrics.get("thrusters_file") or None)
        plots.plot_thrusters(th["t"], th["thrust"], lay.T_max, th["names"],
                             out / "thrusters.png", failure_s=fail_s,
                             t_alloc=th.get("alloc_t"), tau_demand=th.get("tau_demand"),
                             tau_allocated=th.get("tau_allocated"), label=label)
    if run.get("eta_hat") is not None:   # observer estimate beside the truth
        plots.plot_estimate(t, eta, run["eta_hat"], out / "estimate.png", gnss=run.get("gnss"),
                            label=label)
    st = run["status"]
    if st is not None and len(st["t"]):
        plots.plot_adaptive(st["t"], st["theta_min"], st["theta_max"], st["theta_norm"],
                            out=out / "adaptive.png", label=label)


def main(argv=None):
    """Score a bag from the command line; print the table. Bad input: one line, exit 2."""
    try:
        args = build_parser().parse_args(argv)
    except UsageError as exc:
        print(f"score: {exc}", file=sys.stderr)
        return 2
    try:
        metrics, table = score_bag(args.bag, args.out, args.case, args.controller, args.seed,
                                   args.wall_time, args.partial, not args.no_plots,
                                   thrusters_file=args.thrusters)
    except (BagError, ValueError, OSError) as exc:
        print(f"score: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    if metrics["unscored"]:
        print(f"score: {args.bag}: {metrics['unscored']}", file=sys.stderr)
        return 2
    print(table)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
