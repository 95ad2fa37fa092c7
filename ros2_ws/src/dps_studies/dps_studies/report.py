"""The report card of one controller (scripts/report.sh): the benchmark, resumable, one page.

``run_report(controller, baselines, settings, out, command)`` runs every item of the
benchmark (dps_studies.report_items.ITEMS, BENCHMARK_VERSION) that DIR/items/ does not
already hold under the same key (benchmark version, item, controllers, the item's settings,
the suite's code version and the plugin's source), keeps each finished item as
DIR/items/<item>.json (written atomically: an interrupted report loses nothing finished),
then writes DIR/report.json (every number: the items, the summary card of
dps_studies.report_card, the provenance of dps_common.provenance) and DIR/index.html (one
self-contained page, dps_studies.report_page). ``main`` is the command line
(dps_studies.report_args). Manual: docs/report.md.
"""
from __future__ import annotations

import hashlib
import importlib
import json
import sys
import time
from pathlib import Path

from dps_common.cli import UsageError, command_line, interrupt_on_signals
from dps_common.provenance import code_version, record
from dps_control.laws import LAWS
from dps_control.plugins import law_class

from dps_studies import report_card, report_page
from dps_studies.report_args import build_parser
from dps_studies.report_items import (BENCHMARK_VERSION, ITEMS, full_settings, item_settings,
                                      quick_settings)

__all__ = ["run_report", "main", "item_key"]


def _law_source(name):
    """Hash (16 hex) of a plugin's module source ('' for a registered law)."""
    if name in LAWS:
        return ""
    cls = law_class(name)
    module = importlib.import_module(cls.__module__)
    path = getattr(module, "__file__", None)
    data = Path(path).read_bytes() if path else cls.__qualname__.encode()
    return hashlib.sha256(data).hexdigest()[:16]


def item_key(name, controllers, settings, code):
    """Key (16 hex) of an item: what decides its numbers."""
    text = json.dumps({"benchmark": BENCHMARK_VERSION, "item": name,
                       "controllers": list(controllers),
                       "plugins": [_law_source(c) for c in controllers],
                       "settings": item_settings(name, settings), "code": code},
                      sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _write_json(path, data):
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(data, indent=1, allow_nan=False) + "\n")
    tmp.replace(path)


def run_items(controllers, settings, out):
    """Run (or reuse) every item; return ({item: data}, {item: wall_s}, [reused items])."""
    items_dir = Path(out) / "items"
    items_dir.mkdir(parents=True, exist_ok=True)
    code = code_version()
    items, walls, reused = {}, {}, []
    for name, fn in ITEMS.items():
        key = item_key(name, controllers, settings, code)
        path = items_dir / f"{name}.json"
        if path.is_file():
            kept = json.loads(path.read_text())
            if kept.get("key") == key:
                items[name], walls[name] = kept["data"], kept["wall_s"]
                reused.append(name)
                print(f"report: {name}: kept ({path})", flush=True)
                continue
        print(f"report: {name}: running", flush=True)
        start = time.monotonic()
        data = fn(list(controllers), settings, _fresh(items_dir / name))
        wall = round(time.monotonic() - start, 1)
        _write_json(path, {"key": key, "item": name, "benchmark_version": BENCHMARK_VERSION,
                           "settings": item_settings(name, settings), "wall_s": wall,
                           "data": data})
        items[name], walls[name] = data, wall
        print(f"report: {name}: done in {wall:.0f} s", flush=True)
    return items, walls, reused


def _fresh(d):
    d.mkdir(parents=True, exist_ok=True)
    return d


def run_report(controller, baselines, settings, out, command, quick=False):
    """Run the benchmark and write DIR/report.json and DIR/index.html; return the report."""
    out = Path(out)
    controllers = [controller, *baselines]
    start = time.monotonic()
    items, walls, reused = run_items(controllers, settings, out)
    report = {"benchmark_version": BENCHMARK_VERSION, "controller": controller,
              "baselines": list(baselines), "form": "quick" if quick else "full",
              "settings": {k: v for k, v in vars(settings).items()},
              "provenance": record(command),
              "wall_s": {"total_this_run": round(time.monotonic() - start, 1),
                         "items": walls, "reused": reused},
              "summary": report_card.summary(items, controller, baselines),
              "items": items}
    _write_json(out / "report.json", report)
    (out / "index.html").write_text(report_page.render(report, out / "items"))
    return report


def _options(argv):
    args = build_parser().parse_args(argv)
    for name in [args.controller] + (args.baselines or "").split():
        try:
            law_class(name)
        except ValueError as exc:
            raise UsageError(str(exc)) from None
    if args.baselines is None:
        pool = ("rafc", "pid", "afc") if args.quick else tuple(LAWS)
        baselines = [c for c in pool if c != args.controller][:2 if args.quick else None]
    else:
        baselines = args.baselines.split()
    if not baselines:
        raise UsageError("--baselines '': give at least one baseline")
    if args.controller in baselines or len(set(baselines)) != len(baselines):
        raise UsageError(f"--baselines '{' '.join(baselines)}': repeats a controller")
    seeds = None
    if args.seeds is not None:
        if not args.seeds.isdigit() or int(args.seeds) < 2:
            raise UsageError(f"--seeds '{args.seeds}': must be an integer >= 2 (paired "
                             "intervals)")
        seeds = int(args.seeds)
    if not args.workers.isdigit() or int(args.workers) < 1:
        raise UsageError(f"--workers '{args.workers}': must be an integer >= 1")
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise UsageError(f"--out '{args.out}': exists and is not a directory")
    make = quick_settings if args.quick else full_settings
    return args, baselines, make(seeds, int(args.workers))


def main(argv=None):
    """Command line (dps_studies.report_args); one line and exit 2 on bad input."""
    interrupt_on_signals()
    argv = sys.argv[1:] if argv is None else list(argv)
    try:
        args, baselines, settings = _options(argv)
    except UsageError as exc:
        print(f"report: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    command = command_line("scripts/report.sh", argv)
    try:
        run_report(args.controller, baselines, settings, args.out, command, args.quick)
    except KeyboardInterrupt:
        print(f"report: interrupted; the finished items are kept in {args.out}/items (the "
              "same command resumes)", file=sys.stderr)
        return 130
    print(f"report: wrote {Path(args.out) / 'index.html'} and {Path(args.out) / 'report.json'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
