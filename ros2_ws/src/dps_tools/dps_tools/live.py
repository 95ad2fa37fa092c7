"""run_case's live mode: ``--live [--port N] [--pace F]`` (the viewer, docs/live.md).

``check(args)`` validates the options dps_tools.live_args adds (UsageError, one line),
``with_viewer(commands, args, ros, executable)`` adds foxglove_node (before the plant,
on the port, with the run's thruster layout) and paces the plant: ``-p pace:=F`` (default 1:
real time; 0: as fast as the loop goes), which only waits, so the trajectory is the run's
without --live bit for bit; the plant then also waits for the viewer's ``state`` reader.
waypoint_node takes operator setpoints (``setpoint``) in every run; a live run is where an
operator gives them.
"""
import math

from dps_common.cli import UsageError

from dps_tools.live_args import DEFAULT_PORT, HOST

LABEL = "foxglove"


def check(args):
    """Validate the live options in place (port int, pace float); UsageError on bad ones."""
    if not args.live:
        for opt in ("port", "pace"):
            if getattr(args, opt) is not None:
                raise UsageError(f"--{opt} is an option of --live")
        return
    port = DEFAULT_PORT if args.port is None else args.port
    if not str(port).isdigit() or not 0 <= int(port) <= 65535:
        raise UsageError(f"--port '{port}': must be an integer in 0..65535")
    args.port = int(port)
    if args.pace is not None and getattr(args, "realtime", None) is not None:
        raise UsageError("--pace with --realtime: a realtime run keeps its own pace "
                         "(--realtime FACTOR)")
    pace = "1" if args.pace is None else args.pace
    try:
        value = float(pace)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value >= 0):
        raise UsageError(f"--pace '{pace}': must be a number >= 0 (0 = unpaced)")
    args.pace = value


def with_viewer(commands, args, ros, executable):
    """Return the run's node commands with the viewer added (see the module docstring)."""
    if not args.live:
        return commands
    viewer = [executable("dps_tools", "foxglove_node"), *ros, "-p", f"port:={args.port}"]
    if getattr(args, "thrusters", None):
        viewer += ["-p", f"thrusters_file:={args.thrusters}"]
    out = []
    for label, name, cmd in commands:
        if label == "plant":
            out.append((LABEL, "foxglove_node", viewer))
            cmd = [_one_more_subscriber(a) for a in cmd]
            if getattr(args, "rate", None) is None:
                cmd = [*cmd, "-p", f"pace:={args.pace!r}"]
        out.append((label, name, cmd))
    return out


def _one_more_subscriber(arg):
    key = "wait_for_subscribers:="
    return f"{key}{int(arg[len(key):]) + 1}" if arg.startswith(key) else arg


def banner(args):
    """Return the line run_case prints for a live run."""
    port = args.port if args.port else "<the port foxglove_node logs>"
    pace = "unpaced" if args.pace == 0 else f"{args.pace:g} x real time"
    return (f"live view: ws://{HOST}:{port} ({pace}); in Foxglove: Open connection -> "
            f"Foxglove WebSocket, then import docs/foxglove/dps.json (docs/live.md)")
