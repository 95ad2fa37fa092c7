"""compare: every controller on identical seas, run and tabulated (scripts/compare.sh).

The one entry point of the comparison (options: dps_tools.compare_args). ROS runs: one
``run_case`` process per controller, seed and state kind (true state, observer) into
DIR/runs/<controller>[_observer]_seed<N>; a finished run leaves DIR/runs/.../compare.done
holding its options, so the same command again keeps it and runs only the rest (a directory
holding an unfinished or other run is moved aside, never deleted). Ctrl-C or SIGTERM: the
run under way is stopped and kept as run_case keeps it, then one line and exit 130; a run
that fails: one line, exit 1; the finished runs stay. Then the tables
(dps_studies.compare.ros_results, write_outputs). ``--core``: the in-memory closed loop
instead (dps_studies.compare.core_results); ``--runs``: only the tables of given run
directories. DIR/run.yaml records the command, git commit, dirty flag and versions.
"""
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

from dps_common import provenance
from dps_common.cli import (
    UsageError,
    command_line,
    interrupt_on_signals,
    positive_number,
    repo_dir,
)
from dps_control.laws import LAWS
from dps_control.plugins import law_class
from dps_studies.compare import core_results, horizon_steps, ros_results, write_outputs

from dps_tools.compare_args import build_parser

NAME = "compare.sh"
DONE_MARK = "compare.done"        # in a run directory: the options of the run it finished
HIDDEN = re.compile(r"^run_case: t = |^\|")   # run_case's progress lines and its table


def parse_args(argv):
    """Command line -> namespace with checked values; UsageError (one line)."""
    args = build_parser().parse_args(argv)
    if args.case not in ("1", "2", "3"):
        raise UsageError(f"--case '{args.case}': must be 1, 2 or 3")
    args.case = int(args.case)
    names = " ".join(args.controllers or LAWS).split()
    if not names:
        raise UsageError("--controllers '': give at least one controller")
    for c in (c for c in names if c not in LAWS):
        if not args.core:   # a plugin law runs in memory; a ROS run starts a law's node
            raise UsageError(f"--controllers '{c}': must be one of {', '.join(LAWS)} (a "
                             "plugin, module:Class, runs with --core)")
        try:
            law_class(c)
        except ValueError as exc:
            raise UsageError(f"--controllers '{c}': {exc}") from None
    args.controllers = names
    seeds = args.seeds if args.seeds is not None else "1"
    if not seeds.isdigit() or int(seeds) < 1:
        raise UsageError(f"--seeds '{seeds}': must be a positive integer")
    args.seeds = int(seeds)
    if args.observer not in ("off", "on", "both"):
        raise UsageError(f"--observer '{args.observer}': must be on, off or both")
    if args.duration is not None:
        positive_number(args.duration, "--duration")
    _check_modes(args)
    return args


def _check_modes(args):
    """Refuse an option the chosen mode would ignore (UsageError)."""
    mode = "--core" if args.core else "--runs" if args.runs else None
    if args.core and args.runs:
        raise UsageError("--core and --runs: give one")
    if args.steps is not None and not args.core:
        raise UsageError("--steps: only with --core (ROS runs take --duration)")
    for option, given in (("--composed", args.composed), ("--lean", args.lean)):
        if given and mode:
            raise UsageError(f"{option}: only for ROS runs, not with {mode}")
    if args.runs and (args.duration is not None or args.observer != "off"):
        raise UsageError("--runs: the runs are made already (no --duration or --observer)")
    if args.core:
        steps = None
        if args.steps is not None:
            if not args.steps.isdigit() or int(args.steps) < 1:
                raise UsageError(f"--steps '{args.steps}': must be an integer >= 1")
            steps = int(args.steps)
        args.steps = horizon_steps(steps, args.duration, args.case)


def _out_dir(args):
    if args.out:
        return Path(args.out)
    stamp = time.strftime("%Y%m%d-%H%M%S")
    return repo_dir() / "runs" / f"compare_case{args.case}_{stamp}"


class Interrupted(Exception):
    """Ctrl-C or SIGTERM during the ROS runs."""


class RunFailed(Exception):
    """A run_case process failed (message: the run)."""


def _run_one(d, run, state):
    """Run one run_case into ``d`` showing its lines but the progress and table; its code.

    A Ctrl-C reaches run_case with ours (same process group); a SIGTERM sent to us alone
    is passed on as SIGINT, so it stops, scores what it has and keeps it.
    """
    env = dict(os.environ, PYTHONOPTIMIZE="1")   # as scripts/run_case.sh runs the nodes
    proc = subprocess.Popen([sys.executable, "-m", "dps_tools.run_case", "--out", str(d),
                             *run], stdout=subprocess.PIPE, text=True, env=env)
    state["proc"] = proc
    try:
        for line in proc.stdout:
            if not HIDDEN.match(line):
                print(line, end="", flush=True)
        return proc.wait()
    finally:
        state["proc"] = None


def _runs(args, out):
    """(seed, controller, kind, run directory, run_case options) of every ROS run."""
    kinds = {"off": ("true",), "on": ("observer",), "both": ("true", "observer")}
    duration = ["--duration", args.duration] if args.duration is not None else []
    flags = [f for f, on in (("--raw-steps", args.raw_steps), ("--composed", args.composed),
                             ("--lean", args.lean)) if on]
    for s in range(args.seeds):
        for c in args.controllers:
            for kind in kinds[args.observer]:
                extra = duration + (["--observer"] if kind == "observer" else [])
                name = f"{c}_observer_seed{s}" if kind == "observer" else f"{c}_seed{s}"
                yield (s, c, extra, out / "runs" / name,
                       ["--case", str(args.case), "--controller", c, "--seed", str(s),
                        *extra, *flags])


def ros_runs(args, out):
    """Run (or keep) every ROS run of the comparison; return their directories in order."""
    state = {"proc": None, "interrupted": False}

    def on_signal(signum, frame):
        state["interrupted"] = True
        if signum == signal.SIGTERM and state["proc"] is not None:
            state["proc"].send_signal(signal.SIGINT)
    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    dirs = []
    for s, c, extra, d, run in _runs(args, out):
        if state["interrupted"]:
            raise Interrupted
        dirs.append(d)
        mark = d / DONE_MARK
        if mark.is_file() and mark.read_text().rstrip("\n") == " ".join(run):
            print(f"{NAME}: case {args.case}, {c}, seed {s}: finished before, kept ({d})")
            continue
        if d.exists():
            aside = d.with_name(f"{d.name}.unfinished-{time.strftime('%Y%m%d-%H%M%S')}")
            d.rename(aside)
            print(f"{NAME}: {d} held an unfinished or other run: moved to {aside}")
        print(f"{NAME}: case {args.case}, {c}, seed {s}{''.join(' ' + e for e in extra)}",
              flush=True)
        code = _run_one(d, run, state)
        if code == 130 or state["interrupted"]:
            raise Interrupted
        if code != 0:
            raise RunFailed(f"run {c} seed {s}")
        mark.write_text(" ".join(run) + "\n")
    return dirs


def _tables(args, out):
    """Make or collect the runs and write the tables; the exit code."""
    if args.core:
        interrupt_on_signals()   # Ctrl-C / kill: also when started in the background
        try:
            results, traces = core_results(args.case, args.controllers,
                                           list(range(args.seeds)), args.steps,
                                           args.raw_steps, args.observer)
        except KeyboardInterrupt:
            print(f"{NAME}: interrupted; the tables in {out} are not written (nothing "
                  "is recorded with --core)", file=sys.stderr)
            return 130
    else:
        kept = f"{out}/runs (the same command resumes)"
        try:
            dirs = args.runs or ros_runs(args, out)
        except Interrupted:
            print(f"{NAME}: interrupted; the runs finished before are kept in {kept}",
                  file=sys.stderr)
            return 130
        except RunFailed as exc:
            print(f"{NAME}: {exc} failed; the runs finished before it are kept in {kept}",
                  file=sys.stderr)
            return 1
        results, traces = ros_results(dirs, args.raw_steps)
    print(write_outputs(results, traces, args.case, out, args.raw_steps))
    print(f"{NAME}: results in {out}")
    return 0


def main(argv=None):
    """Entry point of scripts/compare.sh (see the module docstring)."""
    argv = sys.argv[1:] if argv is None else list(argv)
    try:
        args = parse_args(argv)
        out = _out_dir(args)
        if out.exists() and not out.is_dir():
            raise UsageError(f"--out '{out}' is not a directory")
    except UsageError as exc:
        print(f"{NAME}: {exc}", file=sys.stderr)
        return 2
    out.mkdir(parents=True, exist_ok=True)
    provenance.write_record(out, command_line("scripts/compare.sh", argv))
    try:
        return _tables(args, out)
    except (OSError, ValueError, KeyError) as exc:
        if args.core and not isinstance(exc, OSError):
            raise
        print(f"{NAME}: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
