"""Capability of a thruster layout: its attainable force set and the worst single failure.

    scripts/capability.sh [--out DIR] ...             (DIR/thrusters_capability.md)
    scripts/capability.sh --level1 [--out DIR] ...    (DIR/level1.json, level1.png)
    scripts/capability.sh --level3 [--out DIR] ...    (DIR/level3.json, level3.md, *.png)

(options: dps_studies.capability_args; pure core: numpy, scipy's linear programming; no
ROS.) Without a level: the attainable set per DOF and as the scale of the paper's tau box
that fits, and the worst single failure for case 3 (the smallest holding margin against the
mean load at case 3's held pose; ``--simulate`` adds one in-memory case-3 run per failed
thruster), as DIR/thrusters_capability.md (docs/ is made with ``scripts/capability.sh --out
docs``). ``--level1``: DP capability Level 1 (dps_studies.dnv_capability). ``--level3``:
Level 3 (dps_studies.dnv_level3, on Dask); finished directions kept in
DIR/level3_directions/ (resumable). Every option: docs/capability.md ("The command").
"""
from __future__ import annotations

import json
import math
import os
import platform
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
from dps_common import provenance
from dps_common.cli import UsageError, command_line, interrupt_on_signals, repo_dir
from dps_common.faults import Fault
from dps_common.marine import DOFS
from dps_common.thrusters import load_layout
from dps_common.vessel import default_vessel
from dps_control.attainable import (
    box_scale,
    extreme_forces,
    failure_margins,
    holding_margin,
    worst_single_failure,
)
from dps_control.plugins import law_class
from dps_eval.station import core_station_metrics
from dps_loop.core import run_core
from dps_loop.scenario import scenario
from dps_sim.environment import EnvironmentConfig
from dps_sim.seastate import mean_load

from dps_studies.capability_args import REPORT, build_parser
from dps_studies.dnv_capability import level1, plot_level1
from dps_studies.dnv_level3 import (
    DEFAULT_DURATION_S,
    Level3Criteria,
    check_step,
    level3,
    level3_markdown,
    plot_level3,
    plot_levels,
)

__all__ = ["report", "main"]

#: Level 3: the directory below --out where finished directions are kept (resume).
KEEP_DIR = "level3_directions"


# ------------------------------------------------------------------------------- report
def _simulate(layout_file, controller, seed):
    """{thruster: max deviation after the failure (m)} from in-memory case-3 runs."""
    base = scenario(3, thrusters_file=layout_file or "")
    out = {}
    for i in range(len(load_layout(layout_file))):
        sc = replace(base, faults=(Fault(time_s=base.faults[0].time_s, mode="zero",
                                         thruster=i),))
        run = run_core(sc, controller, [seed])
        m = core_station_metrics(run, sc, load_layout(layout_file))
        out[i] = m["failure"]["max_deviation_m"]
        print(f"capability: failure of thruster {i}: max deviation "
              f"{out[i]:.3f} m", file=sys.stderr, flush=True)
    return out


def report(layout_file=None, simulate=False, controller="rafc", seed=0, command=""):
    """Markdown report of the layout's capability and the case-3 failure study."""
    lay = load_layout(layout_file)
    sc = scenario(3, thrusters_file=layout_file or "")
    eta = np.array([0.0, 0.0, sc.path[0, 3]])
    load = mean_load(sc.environment, eta)
    rec = provenance.record(command)
    dirty = " (with uncommitted changes)" if rec["git"]["dirty"] else ""
    lines = [f"# Thruster capability: {lay.name}", "",
             f"Generated {time.strftime('%Y-%m-%d')} on {platform.node()} "
             f"({platform.machine()}, Python {platform.python_version()}) by `{command}` at "
             f"commit {rec['git']['commit']}{dirty}; versions: "
             f"{', '.join(f'{k} {v}' for k, v in rec['versions'].items())}.",
             f"Layout file: `{Path(lay.source).name}`. Method: dps_studies/capability.py "
             "(linear programs, scipy HiGHS).", "",
             "## Thrusters", "", "| # | name | type | x (m) | y (m) | T_max (kN) |",
             "|---|---|---|---|---|---|"]
    for i, c in enumerate(lay.thrusters):
        lines.append(f"| {i} | {c.name} | {c.type} | {c.x:g} | {c.y:g} | "
                     f"{c.T_max / 1e3:.0f} |")
    ext = extreme_forces(lay)
    tau_box = default_vessel().tau_max
    units = {"surge": ("MN", 1e6), "sway": ("MN", 1e6), "yaw": ("MN m", 1e6)}
    lines += ["", "## Attainable set against the paper's tau box", "",
              "Largest force per DOF with the other two DOFs zero (all thrusters available):",
              "", "| DOF | largest + | largest - | paper box | attainable / box |",
              "|---|---|---|---|---|"]
    for j, dof in enumerate(DOFS):
        u, s = units[dof]
        hi, lo = ext[dof]
        lines.append(f"| {dof} | {hi / s:.3f} {u} | {lo / s:.3f} {u} | +-{tau_box[j] / s:.3f}"
                     f" {u} | {min(hi, -lo) / tau_box[j]:.2f} |")
    s_box = box_scale(lay)
    lines += ["", f"Largest fraction of the paper's box (every corner) that is attainable: "
              f"s = {s_box:.3f}. The controllers' saturation box (eq. 4) is therefore far "
              "larger than what these thrusters give in surge and sway, and smaller in yaw.",
              "", "## Worst single failure (case 3)", "",
              f"Held pose: (0 m, 0 m, {math.degrees(eta[2]):g} deg); mean environmental load "
              f"(current at full strength + mean wind; first-order waves have zero mean): "
              f"X = {load[0] / 1e3:.1f} kN, Y = {load[1] / 1e3:.1f} kN, "
              f"N = {load[2] / 1e6:.3f} MN m.", "",
              "Holding margin lambda: the largest multiple of that load the thrusters left can "
              "hold (lambda >= 1: it is held, lambda - 1 in reserve). All thrusters: "
              f"lambda = {holding_margin(lay, load):.2f}.", ""]
    rows = failure_margins(lay, load)
    worst = worst_single_failure(lay, load)
    sims = _simulate(layout_file, controller, seed) if simulate else None
    head = "| failed thruster | lambda | largest surge / sway / yaw left |"
    sep = "|---|---|---|"
    if sims is not None:
        head += f" max deviation after the failure ({controller}, seed {seed}) |"
        sep += "---|"
    lines += [head, sep]
    for i, lam in rows:
        av = np.ones(lay.m, bool)
        av[i] = False
        e = extreme_forces(lay, av)
        left = " / ".join(f"{min(e[d][0], -e[d][1]) / 1e6:.2f}" for d in DOFS)
        mark = " **(worst)**" if i == worst else ""
        row = f"| {i} {lay.names[i]}{mark} | {lam:.2f} | {left} MN, MN, MN m |"
        if sims is not None:
            row += f" {sims[i]:.3f} m |"
        lines.append(row)
    lines += ["", f"Case 3 fails thruster {worst} ({lay.names[worst]}) at t = "
              f"{sc.faults[0].time_s:g} s (the smallest margin)."]
    if sims is not None:
        by_sim = max(sims, key=lambda i: (sims[i], -i))
        same = "the same thruster" if by_sim == worst else f"thruster {by_sim} instead"
        lines.append(f"Simulating each failure ({controller}, seed {seed}) ranks {same} "
                     f"worst by the largest deviation after the failure.")
    return "\n".join(lines) + "\n"


def main(argv=None):
    """Command line (see the module docstring); bad input: one line, exit 2."""
    interrupt_on_signals()   # Ctrl-C / kill -INT / kill: also when started in the background
    ap = build_parser()
    try:
        args = _check_mode_options(ap.parse_args(argv))
    except UsageError as exc:
        print(f"capability: {exc}", file=sys.stderr)
        return 2
    command = command_line("scripts/capability.sh", argv)
    if args.level3:
        return _main_level3(args, command)
    if args.level1:
        return _main_level1(args, command)
    out = Path(args.out) if args.out else None
    if out is not None and (out.suffix == ".md" or out.is_file()):
        print(f"capability: --out {args.out}: a directory is expected (it gets {REPORT})",
              file=sys.stderr)
        return 2
    try:
        text = report(args.thrusters, args.simulate, args.controller, args.seed, command)
    except ValueError as exc:
        print(f"capability: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("capability: interrupted; nothing written", file=sys.stderr)
        return 130
    if out is None:
        print(text)
        return 0
    out.mkdir(parents=True, exist_ok=True)
    (out / REPORT).write_text(text)
    print(f"capability: wrote {out / REPORT}")
    return 0


def _generated(command, layout, **extra):
    """Return the ``generated`` entry of level1.json / level3.json (where it comes from)."""
    rec = provenance.record(command)
    return {"date": time.strftime("%Y-%m-%d"), "machine": platform.node(),
            "arch": platform.machine(), **extra, "python": platform.python_version(),
            "command": command, "layout_file": Path(layout.source).name,
            "git": rec["git"], "versions": rec["versions"]}


#: Options that only some modes take: (option, attribute, modes, default); given in another
#: mode they are refused (one line), not ignored.
_MODE_OPTIONS = (
    ("--seed", "seed", ("simulate",), 0),
    ("--controller", "controller", ("simulate", "level3"), "rafc"),
    ("--direction-step", "direction_step", ("level1",), 10.0),
    ("--no-wave-drift", "no_wave_drift", ("level1",), False),
    ("--step-deg", "step_deg", ("level3",), "10"),
    ("--duration", "duration", ("level3",), None),
    ("--workers", "workers", ("level3",), "2"),
    ("--wave-drift", "wave_drift", ("level3",), False),
    ("--slow-drift", "slow_drift", ("level3",), False),
    ("--realisations", "realisations", ("level3",), "1"),
    ("--observer", "observer", ("level3",), False),
)


def _check_mode_options(args):
    """Refuse an option its mode does not take (UsageError); fill in the defaults."""
    if args.level1 and args.level3:
        raise UsageError("--level1 and --level3: give one of them")
    mode = ("level1" if args.level1 else "level3" if args.level3
            else "simulate" if args.simulate else "report")
    if args.simulate and mode != "simulate":
        raise UsageError(f"--simulate cannot be combined with --{mode}")
    for option, attr, modes, default in _MODE_OPTIONS:
        value = getattr(args, attr)
        if value is None or value is False:
            setattr(args, attr, default)
        elif mode not in modes:
            raise UsageError(f"{option}: only with {' or '.join('--' + m for m in modes)}")
    if args.out is None and mode in ("level1", "level3"):
        args.out = str(repo_dir() / "runs" / f"capability_{mode}")
    return args


def _main_level1(args, command):
    """Write DIR/level1.json and DIR/level1.png; bad input: one line, exit 2."""
    if not args.out:
        print("capability: --level1 needs --out DIR", file=sys.stderr)
        return 2
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        print(f"capability: --out {args.out}: exists and is not a directory", file=sys.stderr)
        return 2
    try:
        lay = load_layout(args.thrusters)
        result = level1(lay, step_deg=args.direction_step, wave_drift=not args.no_wave_drift)
    except ValueError as exc:
        print(f"capability: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    result["generated"] = _generated(command, lay)
    out.mkdir(parents=True, exist_ok=True)
    (out / "level1.json").write_text(json.dumps(result, indent=1) + "\n")
    plot_level1(result, out / "level1.png")
    s = result["summary"]
    print(f"capability: wrote {out / 'level1.json'} and {out / 'level1.png'}: min DP number "
          f"intact {s['intact_min_dp_number']}, worst single failure "
          f"{s['failure_min_dp_number']}")
    return 0


def _level3_options(args):
    """Return the validated (criteria, step, workers) of --level3; ValueError: one line."""
    if not args.out:
        raise ValueError("--level3 needs --out DIR")
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {args.out}: exists and is not a directory")
    try:
        law_class(args.controller)      # registered, a plugin or module:Class
    except ValueError as exc:
        raise ValueError(f"--controller {args.controller!r}: {exc}") from None
    step = check_step(args.step_deg)
    duration = DEFAULT_DURATION_S
    if args.duration is not None:
        try:
            duration = float(args.duration)
        except ValueError:
            duration = math.nan
        if not (math.isfinite(duration) and duration >= 1.0):
            raise ValueError(f"--duration {args.duration!r}: must be a number of seconds >= 1")
    for option, value in (("--workers", args.workers), ("--realisations", args.realisations)):
        if not value.isdigit() or int(value) < 1:
            raise ValueError(f"{option} {value!r}: must be an integer >= 1")
    load_layout(args.thrusters)
    return (Level3Criteria(duration_s=duration, realisations=int(args.realisations),
                           observer=bool(args.observer)), step, int(args.workers))


def _level3_environment(args):
    """Return the Level 3 runs' environment: None (the suite's), or it with the wave drift.

    ``--slow-drift``: the drift in its slowly varying form (with or without --wave-drift).
    """
    if not (args.wave_drift or args.slow_drift):
        return None
    return EnvironmentConfig(wave_drift_enabled=True,
                             wave_drift_slowly_varying=bool(args.slow_drift))


def _main_level3(args, command):
    """Write DIR/level3.json, level3.md, level3.png, level1_level3.png; bad input: exit 2."""
    try:
        criteria, step, workers = _level3_options(args)
    except ValueError as exc:
        print(f"capability: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    keep = out / KEEP_DIR
    try:
        result = level3(args.thrusters or "", args.controller, criteria, step, workers,
                        keep_dir=keep, environment=_level3_environment(args))
    except KeyboardInterrupt:
        kept = len(list(keep.glob("theta_*.json"))) if keep.is_dir() else 0
        print(f"capability: interrupted; {kept} finished direction(s) are kept in {keep} "
              "(the same command resumes)", file=sys.stderr)
        return 130
    lay = load_layout(args.thrusters)
    result["generated"] = _generated(command, lay, cpus=os.cpu_count())
    (out / "level3.json").write_text(json.dumps(result, indent=1) + "\n")
    (out / "level3.md").write_text(level3_markdown(result))
    plot_level3(result, out / "level3.png")
    plot_levels(result, out / "level1_level3.png")
    s, c = result["summary"], result["cost"]
    reused = f", {c['directions_reused']} direction(s) reused" if c["directions_reused"] else ""
    print(f"capability: wrote {out / 'level3.json'}, level3.md, {out / 'level3.png'} and "
          f"{out / 'level1_level3.png'}: min DP number intact {s['intact_min_dp_number']}, "
          f"worst single failure {s['failure_min_dp_number']} ({c['runs']} runs, "
          f"{c['wall_s']:.0f} s wall on {c['workers']} worker(s){reused}, {c['ms_per_step']} "
          "ms per vessel-step)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
