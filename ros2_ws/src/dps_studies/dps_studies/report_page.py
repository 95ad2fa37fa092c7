"""The report card as one self-contained HTML page (no network, no external file).

``render(report, items_dir)`` returns the page of a dps_studies.report report: the summary
card (the controller's rank per quantity, the paired differences against each baseline with
their Holm-adjusted verdicts and simultaneous intervals, the Level 3 capability against the
baselines), every item's figures (PNG inlined as base64 data URIs) and tables, the worst
cases with the commands that reproduce them, and the provenance (commit, machine, date,
command). A small inline script marks ``<body data-images="ok N">`` once every image has
decoded (``broken ...`` naming any that did not) and counts script errors in
``data-script-errors``: what the browser test reads.
"""
from __future__ import annotations

import base64
import html
import math
from pathlib import Path

from dps_eval.metrics import _SHOW, LABELS

__all__ = ["render"]

STYLE = """
body{font-family:sans-serif;max-width:1200px;margin:1em auto;padding:0 1em;color:#222}
table{border-collapse:collapse;margin:.5em 0 1em}td,th{border:1px solid #bbb;padding:2px 6px;
font-size:13px;text-align:right}th{background:#eee}td.l,th.l{text-align:left}
.card{border:2px solid #336;border-radius:6px;padding:.5em 1em;background:#f7f8fc}
.better{background:#d8f0d8}.worse{background:#f6d6d6}img{max-width:100%;display:block;
margin:.5em 0}code{font-size:12px;word-break:break-all}
"""
CHECK = """
window.__errors = 0;
window.addEventListener('error', function () {
  window.__errors += 1;
  document.body.setAttribute('data-script-errors', String(window.__errors));
});
window.addEventListener('load', function () {
  var imgs = Array.prototype.slice.call(document.images);
  var bad = imgs.filter(function (i) { return !(i.complete && i.naturalWidth > 0); });
  document.body.setAttribute('data-images', bad.length ? 'broken ' +
    bad.map(function (i) { return i.alt; }).join(', ') : 'ok ' + imgs.length);
  document.body.setAttribute('data-script-errors', String(window.__errors));
});
"""
ITEM_TITLES = {"case1": "Case 1: paper Table 3 path", "case2": "Case 2: paper Table 5 "
               "path, 20 % model uncertainty", "case3": "Case 3: worst single thruster "
               "failure", "case4": "Case 4: redundant controller pair, the online one "
               "crashes", "level3": "DP capability Level 3 (DNV-ST-0111 method)",
               "campaign": "Sea-state campaign (case 1, three seas)"}
LEVEL3_LABELS = {"intact_min_dp_number": "Level 3 smallest DP number, intact",
                 "failure_min_dp_number": "Level 3 smallest DP number, worst single failure"}


def _e(text):
    return html.escape(str(text))


def _f(v, digits=4, key=None):
    """Format a number: 4 significant digits, in the display unit of quantity ``key``."""
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    if key is not None and isinstance(v, (int, float)):
        v = float(v) * _SHOW.get(key, (1.0, 0))[0]
    return f"{v:.{digits}g}" if isinstance(v, float) else str(v)


def _label(items, item, key):
    own = (items.get(item) or {}).get("labels") or {}
    return own.get(key) or LABELS.get(key) or LEVEL3_LABELS.get(key) or key


def _img(path, alt):
    data = base64.b64encode(Path(path).read_bytes()).decode()
    return f'<img alt="{_e(alt)}" src="data:image/png;base64,{data}">'


def _table(head, rows, table_id=None):
    tid = f' id="{table_id}"' if table_id else ""
    out = [f"<table{tid}><tr>" + "".join(f'<th class="{"l" if i == 0 else ""}">{_e(h)}</th>'
                                        for i, h in enumerate(head)) + "</tr>"]
    for cls, cells in rows:
        out.append(f'<tr class="{cls}">' + "".join(
            f'<td class="{"l" if i == 0 else ""}">{c}</td>' for i, c in enumerate(cells))
            + "</tr>")
    return "\n".join(out + ["</table>"])


def _ranks(report):
    s, items = report["summary"], report["items"]
    ctrls = [report["controller"], *report["baselines"]]
    rows = []
    for item, quantities in s["ranks"].items():
        for key, r in quantities.items():
            cells = [f"{_e(item)}: {_e(_label(items, item, key))} ({r['better']} is better)",
                     f"<b>{r['rank'] or '-'}</b> / {r['of']}"]
            cells += [_f(r["means"].get(c), key=key) for c in ctrls]
            rows.append(("better" if r["rank"] == 1 else "", cells))
    return _table(["quantity", f"rank of {report['controller']}", *ctrls], rows, "summary")


def _paired(report):
    p, items = report["summary"]["paired"], report["items"]
    rows = []
    for r in p["rows"]:
        k = r["quantity"]
        ci = "-" if r["ci"] is None else f"[{_f(r['ci'][0], key=k)}, {_f(r['ci'][1], key=k)}]"
        sim = ("-" if r["ci_simultaneous"] is None else
               f"[{_f(r['ci_simultaneous'][0], key=k)}, {_f(r['ci_simultaneous'][1], key=k)}]")
        cls = r["verdict"] if r["verdict"] in ("better", "worse") else ""
        rows.append((cls, [f"{_e(r['item'])}: {_e(_label(items, r['item'], r['quantity']))}",
                           _e(r["baseline"]), _f(r["mean"], key=k), ci, sim, _f(r["p_holm"], 3),
                           f"{r['controller_better']}/{r['n']}", _e(r["verdict"])]))
    adj = p["adjustment"]
    note = (f"<p>{_e(p['difference'])}. Interval: {_e(p['interval'])}. {_e(adj['method'])} "
            f"(m = {adj['m']} tests, alpha = {adj['alpha']:g}).</p>")
    return note + _table(["quantity", "baseline", "mean difference", "95 % interval",
                          "simultaneous interval", "p (Holm)", "seeds better / n",
                          "verdict"], rows, "paired")


def _capability(report):
    cap = report["summary"]["capability"]
    rows = [("better" if c == report["controller"] else "",
             [_e(c), _f(v.get("intact_min_dp_number")), _f(v.get("intact_min_wind_speed_m_s")),
              _f(v.get("failure_min_dp_number")), _f(v.get("failure_min_wind_speed_m_s"))])
            for c, v in cap.items()]
    return _table(["controller", "intact: smallest DP number", "its wind (m/s)",
                   "worst failure: smallest DP number", "its wind (m/s)"], rows,
                  "capability")


def _worst(report):
    rows = []
    for w in report["summary"]["worst"]:
        item = w.get("item") or f"case{w['case']}"
        cmd = (f"<code>{_e(w['command'])}</code>" if w.get("command")
               else "(in memory only: the ROS pair runs the suite's registered laws)")
        rows.append(("", [f"{_e(item)}: {_e(_label(report['items'], item, w['quantity']))}",
                          _e(w["controller"]), _e(w.get("seed")),
                          _f(w.get("value"), key=w["quantity"]), cmd]))
    return _table(["quantity (worst run)", "controller", "seed", "value", "reproduce"], rows,
                  "worst")


def _item_section(name, data, items_dir):
    parts = [f'<h2 id="{name}">{_e(ITEM_TITLES.get(name, name))}</h2>']
    facts = {k: data[k] for k in ("duration_s", "seeds", "faults", "runs", "step_deg")
             if k in data}
    parts.append(f"<p>{_e(', '.join(f'{k}: {v}' for k, v in facts.items()))}</p>")
    if "wall_s" in data and isinstance(data["wall_s"], dict):
        parts.append("<p>run wall time per controller (s): " + _e(", ".join(
            f"{c} {w:.1f}" for c, w in data["wall_s"].items())) + "</p>")
    for img in data.get("images", []):
        f = Path(items_dir) / name / img
        if f.is_file():
            parts.append(_img(f, f"{name}/{img}"))
    if name == "campaign":
        parts.append(f"<pre>{_e(data['summary_md'])}</pre>")
    return "\n".join(parts)


def _provenance(report):
    p = report["provenance"]
    git = p.get("git") or {}
    rows = [("", ["command", f"<code>{_e(p['command'])}</code>"]),
            ("", ["date (UTC)", _e(p["date"])]), ("", ["machine", _e(p["machine"])]),
            ("", ["commit", _e(git.get("commit")) + (" (uncommitted changes)"
                                                     if git.get("dirty") else "")]),
            ("", ["benchmark version", _e(report["benchmark_version"])]),
            ("", ["form", _e(report["form"])]),
            ("", ["settings", _e(report["settings"])]),
            ("", ["wall time of this run (s)", _e(report["wall_s"]["total_this_run"])]),
            ("", ["items' wall times (s)", _e(report["wall_s"]["items"])]),
            ("", ["items reused from an earlier run", _e(report["wall_s"]["reused"])]),
            ("", ["versions", _e(p.get("versions"))])]
    return _table(["", ""], rows, "provenance")


def render(report, items_dir):
    """Return the page of ``report`` (report.run_report), images from ``items_dir``."""
    c = report["controller"]
    title = f"Report card: {c} against {', '.join(report['baselines'])}"
    body = [f"<h1>{_e(title)}</h1>",
            f"<p>DPS suite benchmark version {_e(report['benchmark_version'])}, "
            f"{_e(report['form'])} form, generated {_e(report['provenance']['date'])}. "
            "Every number is in report.json beside this page.</p>",
            '<div class="card"><h2>Summary</h2>', _ranks(report),
            "<h3>Paired differences against each baseline</h3>", _paired(report),
            "<h3>DP capability (Level 3) against the baselines</h3>", _capability(report),
            "</div>"]
    for name, data in report["items"].items():
        body.append(_item_section(name, data, items_dir))
    body += ["<h2>Worst cases and how to reproduce them</h2>", _worst(report),
             "<h2>Provenance</h2>", _provenance(report)]
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>{_e(title)}</title><style>{STYLE}</style><script>{CHECK}</script>"
            "</head>\n<body>\n" + "\n".join(body) + "\n</body></html>\n")
