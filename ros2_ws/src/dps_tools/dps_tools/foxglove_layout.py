"""The Foxglove layout of the live view and of converted bags: docs/foxglove/dps.json.

    python -m dps_tools.foxglove_layout [OUT]      (default docs/foxglove/dps.json)

Built with foxglove-sdk's ``foxglove.layouts`` (Foxglove's layout schema, version 1). Tabs:
``Live`` (3D: display frame VIEW_FRAME (ENU), following the body frame, hull, desired pose,
path, footprint and thruster arrows; its pose tool publishes the operator ``/setpoint``;
x, y, psi against eta_d and the raw waypoint), ``Control`` (the errors of /scene/errors;
tau and tau_cmd of X, Y, N on axes spanning the vessel's limits +-tau_max), ``Thrusters and
adaptation`` (thrust per thruster of the vessel file's layout; the fuzzy consequents' norm,
min and max per DOF) and ``Tune`` (Parameters, a Publish panel for /setpoint, Raw Messages
of /state). Plots use the messages' header stamps (simulated time), so a live run and its
bag plot alike. ``series()`` lists every message path the layout plots (tests check them
against the message definitions).
"""
import json
import sys
from pathlib import Path

import foxglove.layouts as fl
from dps_common import topics
from dps_common.cli import repo_dir
from dps_common.thrusters import load_layout
from dps_common.vessel import default_vessel

from dps_tools import scene

OUT = Path("docs") / "foxglove" / "dps.json"      # under the repository
COLORS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b")
SETPOINT_TEMPLATE = ('{"header": {"frame_id": "odom_ned"}, "pose": {"position": '
                     '{"x": 50.0, "y": -20.0, "z": 0.0}, "orientation": '
                     '{"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}}}')


def _t(name):
    return "/" + name.lstrip("/")


def _plot(title, rows, unit, limits=None):
    """Return a Plot panel of [(message path, label)] against header stamps."""
    paths = [fl.PlotSeries(value=path, label=label, timestamp_method="headerStamp",
                           color=COLORS[i % len(COLORS)]) for i, (path, label) in
             enumerate(rows)]
    lo, hi = limits if limits is not None else (None, None)
    return fl.PlotPanel(title=title, config=fl.PlotConfig(
        paths=paths, show_legend=True, legend_display="top", y_axis_label=unit,
        min_y_value=lo, max_y_value=hi, x_axis_val="timestamp"))


def _pose_plots():
    st, ref = _t(topics.STATE), _t(topics.REFERENCE)
    names = (("x (north)", "m"), ("y (east)", "m"), ("psi", "rad"))
    return [_plot(name, [(f"{st}.eta[{i}]", name.split()[0]),
                         (f"{ref}.eta_d[{i}]", "desired eta_d"),
                         (f"{ref}.eta_target[{i}]", "waypoint")], unit)
            for i, (name, unit) in enumerate(names)]


def _tau_plots():
    tau, tau_max = _t(topics.TAU), default_vessel().tau_max
    names = (("X (surge)", "N"), ("Y (sway)", "N"), ("N (yaw)", "N m"))
    return [_plot(f"tau {name}, limits +-{tau_max[i]:.4g}", [
        (f"{tau}.tau[{i}]", "tau (saturated)"), (f"{tau}.tau_cmd[{i}]", "tau_cmd")], unit,
        (-float(tau_max[i]), float(tau_max[i]))) for i, (name, unit) in enumerate(names)]


def _error_plot():
    err = scene.ERRORS
    return _plot("errors eta - eta_d (earth frame)", [
        (f"{err}.vector.x", "x m"), (f"{err}.vector.y", "y m"), (f"{err}.vector.z", "psi rad")],
        "m, rad")


def _thruster_plot():
    lay, th = load_layout(None), _t(topics.THRUSTER_STATE)
    return _plot("thrust per thruster (thrusters in the loop)",
                 [(f"{th}.thrust[{i}]", name) for i, name in enumerate(lay.names)], "N")


def _adaptive_plot():
    st = _t(topics.STATUS)
    rows = []
    for i, dof in enumerate(("surge", "sway", "yaw")):
        rows += [(f"{st}.theta_norm[{i}]", f"|theta| {dof}"),
                 (f"{st}.theta_min[{i}]", f"min {dof}"), (f"{st}.theta_max[{i}]", f"max {dof}")]
    return _plot("adaptive parameters (fuzzy consequents)", rows, "N, N m")


def _three_d():
    return fl.ThreeDeePanel(title="vessel (ENU view; NED frames)", config=fl.ThreeDeeConfig(
        follow_tf=topics.BODY_FRAME, fixed_frame=topics.VIEW_FRAME, follow_mode="follow-position",
        camera_state=fl.ThreeDeeCameraState(distance=250.0, perspective=False, phi=0.0,
                                            theta_offset=0.0),
        publish=fl.ThreeDeePublishSettings(type="pose", pose_topic=_t(topics.SETPOINT))))


def _column(panels, weights=None):
    weights = weights or [1] * len(panels)
    return fl.SplitContainer(direction="column", items=[
        fl.SplitItem(proportion=w, content=p) for p, w in zip(panels, weights)])


def _row(items):
    return fl.SplitContainer(direction="row", items=[
        fl.SplitItem(proportion=w, content=c) for c, w in items])


def layout():
    """Return the layout (foxglove.layouts.Layout)."""
    live = _row([(_three_d(), 3), (_column(_pose_plots()), 2)])
    control = _row([(_column([_error_plot()]), 1), (_column(_tau_plots()), 1)])
    adapt = _column([_thruster_plot(), _adaptive_plot()])
    tune = _row([(fl.ParametersPanel(title="parameters"), 2), (_column([
        fl.PublishPanel(title="operator setpoint", config=fl.PublishConfig(
            topic_name=_t(topics.SETPOINT), datatype="geometry_msgs/msg/PoseStamped",
            button_text="send setpoint", value=SETPOINT_TEMPLATE)),
        fl.RawMessagesPanel(title="state", config=fl.RawMessagesConfig(
            topic_path=_t(topics.STATE)))], [1, 2]), 2)])
    return fl.Layout(content=fl.TabContainer(tabs=[
        fl.TabItem(title="Live", content=live), fl.TabItem(title="Control", content=control),
        fl.TabItem(title="Thrusters and adaptation", content=adapt),
        fl.TabItem(title="Tune", content=tune)]))


def series():
    """Return every message path the layout plots."""
    panels = [*_pose_plots(), *_tau_plots(), _error_plot(), _thruster_plot(), _adaptive_plot()]
    return [p.value for panel in panels for p in panel.config.paths]


def text():
    """Return the layout file's text (indented JSON, one trailing newline)."""
    return json.dumps(json.loads(layout().to_json()), indent=2) + "\n"


def main(argv=None):
    """Write the layout file."""
    argv = sys.argv[1:] if argv is None else argv
    out = Path(argv[0]) if argv else repo_dir() / OUT
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text())
    print(f"foxglove_layout: wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
