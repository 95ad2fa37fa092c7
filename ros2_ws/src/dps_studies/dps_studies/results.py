"""results: regenerate docs/results.md, every measured table and figure the README quotes.

``scripts/results.sh [--out DIR] ...`` (options: dps_studies.results_args) runs, for every
case (1, 2) and reference mode (the reference model, and the paper's raw waypoint steps),
the in-memory closed loop of every controller on identical seas (seeds 0 .. N-1;
dps_studies.compare.core_results, which scores exactly as a recorded ROS lockstep run does)
and writes:

- ``DIR/results.md``: provenance, definitions, which paper rankings reproduce, the response
  times beside Tables 4 and 6, per case and mode the comparison table with its paired
  statistics;
- ``DIR/results/<case>_<mode>/``: table.md, table.json, overlay.png, gains.png, paired.png.

The page's summary says which paper rankings reproduce: paired t tests, Holm-adjusted over
every ranked pair of the page, the unadjusted verdict beside. The cache (runs/results_cache
by default) keeps every finished job of unchanged sources, so an interrupted generation
resumes. Nothing in it is typed by hand: rerun the command to refresh it. Manual:
docs/comparing.md.
"""
from __future__ import annotations

import datetime as _dt
import json
import multiprocessing
import os
import pickle
import sys
import time
from pathlib import Path

from dps_common.cli import (
    UsageError,
    command_line,
    interrupt_on_signals,
    repo_dir,
    worker_ignores_signals,
)
from dps_common.provenance import git_commit, machine, versions
from dps_control.controllers import CONTROLLERS
from dps_eval.metrics import (
    LABELS,
    PAPER_TABLES,
    _fmt,  # the tables' number format
)
from dps_eval.paired import holm_verdicts
from dps_loop.scenario import scenario

from dps_studies.compare import comparison, core_results, horizon_steps, write_outputs
from dps_studies.results_args import build_parser

PAGE = "results.md"             # the page --out DIR gets (its tables in DIR/results/)
MODES = ("model", "raw_steps")
_MODE_TITLE = {"model": "reference model", "raw_steps": "raw waypoint steps (paper mode)"}
_RANKED = ("response_time_s", "fluctuation_m", "overshoot_m", "overshoot_waypoint_m")


def _job(args):
    """One (case, mode, controller) in a worker process: metrics per seed and seed 0's trace.

    With a cache directory and clean sources, a finished job is stored there under its key
    (tree hash of ros2_ws/src, case, mode, controller, seeds, steps) and reused by a later run
    of the same sources, so an interrupted generation resumes; modified sources never
    cache.
    """
    case, mode, name, seeds, steps, cache, code = args
    key = None
    if cache is not None and len(code) == 40:
        key = f"{code[:12]}_case{case}_{mode}_{name}_seeds{len(seeds)}_steps{steps}"
        f = Path(cache) / f"{key}.pkl"
        if f.is_file():
            with open(f, "rb") as fh:
                got = pickle.load(fh)
            if got.get("key") == key:
                print(f"results: reused {f.name}", flush=True)
                return case, mode, name, got["metrics"], got["trace"], got["wall"]
    start = time.perf_counter()
    results, traces = core_results(case, [name], seeds, steps, raw_steps=(mode == "raw_steps"))
    wall = time.perf_counter() - start
    if key is not None:
        Path(cache).mkdir(parents=True, exist_ok=True)
        tmp = Path(cache) / f"{key}.tmp"
        with open(tmp, "wb") as fh:
            pickle.dump({"key": key, "metrics": results[name], "trace": traces[name],
                         "wall": wall}, fh)
        tmp.replace(Path(cache) / f"{key}.pkl")
    return case, mode, name, results[name], traces[name], wall


def run_all(cases, controllers, seeds, steps=None, jobs=1, cache=None, code=""):
    """{(case, mode): ({controller: [metrics]}, {controller: trace})} and wall s per job."""
    # the longest paths first (case 2: 11100 s, case 1: 8700 s), so no worker idles long at
    # the end; the results are keyed, the order of the tasks changes nothing else
    tasks = [(c, m, n, list(seeds), steps, cache, code)
             for c in sorted(cases, reverse=True) for m in MODES for n in controllers]
    out = {(c, m): ({}, {}) for c in cases for m in MODES}
    walls = {}
    if jobs > 1:
        # on an interrupt the with block terminates the workers (Pool.__exit__)
        with multiprocessing.Pool(jobs, initializer=worker_ignores_signals) as pool:
            done = pool.map(_job, tasks, chunksize=1)
    else:
        done = [_job(t) for t in tasks]
    for case, mode, name, metrics, trace, wall in done:
        out[(case, mode)][0][name] = metrics
        out[(case, mode)][1][name] = trace
        walls[(case, mode, name)] = wall
    # keep the controllers in the order asked for
    for key, (res, tr) in out.items():
        out[key] = ({n: res[n] for n in controllers}, {n: tr[n] for n in controllers})
    return out, walls


def _ranked_pair(row) -> str:
    """Return the paper's ranking of one paired row, lower first: 'a < b' or 'b < a'."""
    a, b = row["a"], row["b"]
    return f"{a} < {b}" if row["paper_diff"] < 0 else f"{b} < {a}"


def _verdict_summary(tables) -> list[str]:
    """Markdown table: per case, mode and ranked metric, the verdicts of the paper's pairs.

    The counts are those after the Holm adjustment; "unadjusted" gives the reproduced
    count of the intervals alone, and the pairs that reproduce only without the adjustment
    are named after the others.
    """
    lines = ["| Case | Reference | Quantity | reproduce | not shown | reversed | reproduce "
             "unadjusted | pairs with the paper's ranking reproduced |",
             "|---|---|---|---|---|---|---|---|"]
    for (case, mode), data in tables.items():
        for key in _RANKED:
            rows = [r for r in data["paired"]["metrics"][key]
                    if "verdict" in r and not r["verdict"].startswith("paper:")]
            rep = [_ranked_pair(r) for r in rows if r["verdict"] == "reproduces"]
            raw = [r for r in rows if r["verdict_unadjusted"] == "reproduces"]
            only = [_ranked_pair(r) for r in raw if r["verdict"] != "reproduces"]
            named = ", ".join(rep) or "-"
            if only:
                named += f"; unadjusted only: {', '.join(only)}"
            lines.append(
                f"| {case} | {_MODE_TITLE[mode]} | {LABELS[key]} | {len(rep)} | "
                f"{sum(r['verdict'].startswith('not shown') for r in rows)} | "
                f"{sum(r['verdict'] == 'reversed' for r in rows)} | {len(raw)} | {named} |")
    return lines


def _adjustment_note(tables) -> list[str]:
    """One line: reproduced rankings with and without the adjustment, over the whole page."""
    rows = [r for data in tables.values() for key in _RANKED
            for r in data["paired"]["metrics"][key] if r.get("p_holm") is not None]
    count = {v: (sum(r["verdict"] == v for r in rows),
                 sum(r["verdict_unadjusted"] == v for r in rows))
             for v in ("reproduces", "reversed")}
    return [f"Over the {len(rows)} ranked pairs of the page: {count['reproduces'][0]} "
            f"reproduce after the adjustment ({count['reproduces'][1]} without it), "
            f"{count['reversed'][0]} are reversed after it ({count['reversed'][1]} "
            "without it)."]


def _response_table(tables, cases, controllers) -> list[str]:
    """Response time (mean over seeds) of both reference modes beside the paper."""
    head = ["Controller"]
    for case in cases:
        head += [f"case {case} model", f"case {case} raw steps", f"case {case} paper"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for name in controllers:
        row = [name]
        for case in cases:
            for mode in MODES:
                s = tables[(case, mode)]["controllers"][name]["metrics"]["response_time_s"]
                row.append("-" if s["mean"] is None else
                           f"{_fmt(s['mean'], 1)} +- {_fmt(s['std'], 1)}")
            paper = PAPER_TABLES[f"case{case}"].get(name, {}).get("response_time_s")
            row.append(_fmt(paper, 0))
        lines.append("| " + " | ".join(row) + " |")
    return lines


DEFINITIONS = """\
Definitions (authoritative text: `../shared/design/rafc-spec.md` sections 4 and 6, the team's
shared directory beside the checkout; code:
`dps_eval.metrics`). Per waypoint step k and earth axis with |step| >= 1 m, over
W_k = [t_k, t_k+1): y0 = eta(t_k), yss = mean of eta over the last 60 s of W_k.

- **Response time**: last time |eta - yss| > 0.05 |yss - y0|, minus t_k (s).
- **Overshoot vs settled value** (`overshoot_m`, textbook): max(0, max sign(step)(eta - yss)).
  It includes the wave motion's peak in the settled part of the window.
- **Overshoot vs waypoint** (`overshoot_waypoint_m`): max(0, max sign(step)(eta - r_k)); a
  controller that settles beyond the waypoint in the step's direction is charged its offset.
- **Settled offset** (`settled_offset_m`): sign(step)(yss - r_k), signed.
- **Fluctuation**: half the peak-to-peak of eta over [t_k + 120 s, t_k+1). **Steady-state
  error**: |yss - r_k|. **Yaw RMS**: wrapped heading error after 900 s.
- **Disturbance L2 gain** (`disturbance_gain`, per body DOF): sqrt(sum e_i^2 / sum d_i^2)
  over the samples of the settled windows [t_k + 120 s, end of W_k) of every scored step
  (union over steps), e = J(psi)^T (eta - r_k) the body-frame error against the raw waypoint
  (heading wrapped), d = tau_wave + tau_wind + D_true nu_c the load the plant really applied
  (M nu_dot + D nu = tau + d). SI units m/N, m/N, rad/(N m) in the JSON; shown here in m/MN
  and mrad/(MN m). Lower is better: less error per unit of disturbance.
- **Per run** a quantity is the run's mean over its step-axis pairs (yaw: its RMS; gains:
  its gain). **Paired statistics**: for two controllers a, b the per-seed differences a - b
  on the same seas, their mean, a two-sided 95 % Student-t interval (df = seeds - 1) and
  the two-sided p-value of the paired t test (`scipy.stats.ttest_1samp` on the
  differences; `dps_eval.stats.paired_t`). **Verdicts, adjusted for the number of
  rankings tested**: the family is every ranked pair of this page (each pair of controllers
  the paper ranks, in each of the four ranked quantities, both cases and both reference
  modes; its size m is given with each table); the p-values are adjusted by the
  Holm-Bonferroni step-down method (family-wise error rate 5 %, valid under any dependence
  between the tests). A ranking of the paper *reproduces* only where the adjusted p-value is
  below 0.05 and the difference has the paper's sign; *reversed* where it is below 0.05
  with the opposite sign; *not shown* otherwise. The unadjusted interval stands beside each
  verdict, and where it alone would decide otherwise (it excludes zero) its verdict is given
  in brackets, "not shown (unadjusted: reproduces)". The paper does not define its
  overshoot; both variants are held against it.
- The paper's absolute fluctuation depends on its wave model (spec section 6): expect its
  ranking, not its values, to reproduce.
"""


def _write_job(args):
    """write_outputs of one (case, mode) in a worker process (its tables and figures)."""
    results, traces, case, job_dir, raw_steps, data = args
    return write_outputs(results, traces, case, job_dir, raw_steps=raw_steps, data=data)


def write_jobs(fig_root: Path, runs, data, jobs=1):
    """Write every (case, mode) directory, ``jobs`` at a time; {(case, mode): markdown}."""
    tasks = [(results, traces, case, fig_root / f"case{case}_{mode}", mode == "raw_steps",
              data[(case, mode)]) for (case, mode), (results, traces) in runs.items()]
    if jobs > 1 and len(tasks) > 1:
        # the figures are most of this time; on an interrupt the with block ends the workers
        with multiprocessing.Pool(min(jobs, len(tasks)),
                                  initializer=worker_ignores_signals) as pool:
            markdowns = pool.map(_write_job, tasks, chunksize=1)
    else:
        markdowns = [_write_job(t) for t in tasks]
    return dict(zip(runs, markdowns))


def write_results(out: Path, runs, walls, *, cases, controllers, seeds, steps, command,
                  started, t0, commit, machine_line, jobs=1):
    """Write the per-job directories and the results page; return the page's text.

    ``t0``: time.perf_counter() at the command's start; the page's wall time runs from it
    to the last figure (simulations, scoring and figures).
    """
    fig_root = out.parent / out.stem
    tables, sections = {}, []
    data = {key: comparison(results, key[0], raw_steps=(key[1] == "raw_steps"))
            for key, (results, _) in runs.items()}
    family = (f"every ranked pair of {out.name}: cases {', '.join(map(str, cases))}, both "
              "reference modes, the four ranked quantities")
    m = holm_verdicts([d["paired"] for d in data.values()], family)
    markdowns = write_jobs(fig_root, runs, data, jobs)
    wall_s = time.perf_counter() - t0
    for case, mode in runs:
        job_dir = fig_root / f"case{case}_{mode}"
        markdown = markdowns[(case, mode)]
        tables[(case, mode)] = json.loads((job_dir / "table.json").read_text())
        rel = os.path.relpath(job_dir, out.parent)
        wall = sum(w for (c, m, _), w in walls.items() if (c, m) == (case, mode))
        sections += [f"## Case {case}, {_MODE_TITLE[mode]}", "",
                     f"Simulated {len(seeds)} seed(s) x {len(controllers)} controllers in "
                     f"{wall:.0f} s wall (sum over the jobs). Files: "
                     f"[{rel}/table.json]({rel}/table.json), "
                     f"[table.md]({rel}/table.md).", "", markdown.strip(), "",
                     f"![paired differences]({rel}/paired.png)", "",
                     f"![disturbance gains]({rel}/gains.png)", "",
                     f"![seed 0 of every controller]({rel}/overlay.png)", ""]
    horizon = ("the full paths (case 1: 8700 s, case 2: 11100 s)" if steps is None
               else f"the first {steps} steps ({steps * scenario(1).dt:g} s) of each path")
    lines = [
        "# Measured results (generated)", "",
        "Generated by `scripts/results.sh`; do not edit by hand, rerun the command.", "",
        f"- Date: {started} (UTC)",
        f"- Machine: {machine_line}",
        f"- Command: `{command}`",
        f"- Git commit: {commit}",
        f"- Versions: {', '.join(f'{k} {v}' for k, v in versions().items())}",
        f"- Wall time: {wall_s:.0f} s for this command (simulations, scoring and figures); "
        f"each section gives the simulation wall time of its jobs (a job reused from the "
        f"cache keeps the time it took)",
        f"- Runs: in-memory closed loop (`dps_loop.core.run_core`, bit-identical to a "
        f"recorded ROS lockstep run), seeds {seeds[0]} .. {seeds[-1]} ({len(seeds)} seeds, "
        f"identical seas for every controller), controllers {', '.join(controllers)}, "
        f"{horizon}.", "",
        DEFINITIONS,
        "## Which of the paper's rankings reproduce", "",
        "Pairs of the controllers the paper ranks (RAFC, AFC, MCF, fuzzy; 6 pairs per "
        "quantity, fewer where the paper has no value), by the paired t tests below, "
        f"Holm-adjusted over the m = {m} ranked pairs of this page; \"reproduce "
        "unadjusted\" counts the pairs whose 95 % interval alone excludes zero with the "
        "paper's sign.",
        "", *_verdict_summary(tables), "",
        *_adjustment_note(tables), "",
        "## Response time with and without the reference model (Tables 4 and 6)", "",
        "Mean +- std over seeds of each run's mean response time (s). The paper stepped raw "
        "waypoints; the suite's default reference model limits the speed to 0.5 m/s.", "",
        *_response_table(tables, cases, controllers), "",
        *sections,
    ]
    text = "\n".join(lines).rstrip() + "\n"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text)
    return text


def _options(argv):
    """Parse and check the command line; the namespace (UsageError: one line)."""
    args = build_parser().parse_args(argv)
    args.steps = horizon_steps(args.steps, args.duration)
    args.controllers = " ".join(args.controllers or CONTROLLERS).split()
    cases = " ".join(args.cases or ["1 2"]).split()
    bad = [c for c in args.controllers if c not in CONTROLLERS]
    if bad:
        raise UsageError(f"--controllers {' '.join(bad)}: unknown "
                         f"(expected {', '.join(CONTROLLERS)})")
    if not args.controllers:
        raise UsageError("--controllers '': give at least one controller")
    if not cases or any(c not in ("1", "2") for c in cases):
        raise UsageError(f"--cases {' '.join(cases) or repr('')}: each must be 1 or 2")
    args.cases = [int(c) for c in cases]
    if args.seeds < 2:
        raise UsageError(f"--seeds {args.seeds}: need at least 2 for paired intervals")
    if args.steps is not None and args.steps < 1:
        raise UsageError(f"--steps {args.steps}: must be >= 1")
    if args.jobs < 1:
        raise UsageError(f"--jobs {args.jobs}: must be >= 1")
    if args.no_cache and args.cache:
        raise UsageError("--cache and --no-cache: give one")
    out = Path(args.out) if args.out else repo_dir() / "docs"
    if out.suffix == ".md" or out.is_file():
        raise UsageError(f"--out '{args.out}': a directory is expected (it gets {PAGE} and "
                         f"{Path(PAGE).stem}/)")
    args.page = out.resolve() / PAGE
    args.cache = None if args.no_cache else (args.cache or
                                             str(repo_dir() / "runs" / "results_cache"))
    return args


def main(argv=None):
    """Command line (see the module docstring); exit code 2 with one line on bad input."""
    interrupt_on_signals()   # Ctrl-C / kill -INT / kill: also when started in the background
    argv = sys.argv[1:] if argv is None else list(argv)
    try:
        args = _options(argv)
    except UsageError as exc:
        print(f"results: {exc}", file=sys.stderr)
        return 2
    out = args.page
    commit, code = git_commit(repo_dir())
    started = _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M")
    command = command_line("scripts/results.sh", argv)
    seeds = list(range(args.seeds))
    t0 = time.perf_counter()
    try:
        runs, walls = run_all(args.cases, args.controllers, seeds, args.steps, args.jobs,
                              args.cache, code)
        text = write_results(out, runs, walls, cases=args.cases, controllers=args.controllers,
                             seeds=seeds, steps=args.steps, command=command, started=started,
                             t0=t0, commit=commit, machine_line=machine(), jobs=args.jobs)
    except KeyboardInterrupt:
        kept = (f"the finished simulations are kept in {args.cache} (the same command "
                "resumes)" if args.cache and code else "nothing kept (no cache, or "
                "uncommitted sources)")
        print(f"results: interrupted; {out} not written, {kept}", file=sys.stderr)
        return 130
    print(text.split("## Response time")[0])
    print(f"results: wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
