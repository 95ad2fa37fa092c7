"""The report card: every benchmark item, the summary's numbers, resuming, the page in a browser.

One report of RAFC against PID with test-sized settings (the quick form's items, shorter:
2 seeds, 700 s of cases 1 and 2, 400 s of cases 3 and 4, a 180 deg Level 3 grid of 120 s
runs, a 700 s campaign) is made once for the module. Checked: report.json holds every item,
the summary's paired rows recomputed from the per-seed values, Holm's adjustment, the
capability and the worst cases with commands; a rerun reuses every item; the page is
self-contained; headless Chromium renders it (the summary table, every image decoded, no
script error; a screenshot is kept in the test's tmp dir), and the same check flags a page
with a broken image or a script error.
"""
import json
import re
import shutil
import subprocess
import sys

import numpy as np
import pytest
from dps_studies import report as report_mod
from dps_studies.report_items import ITEMS, Settings, item_settings

TEST = Settings(seeds=2, case12_s=700.0, case34_s=400.0, level3_step_deg=180.0,
                level3_s=120.0, campaign_seeds=2, campaign_s=700.0, workers=2)


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    rep = report_mod.run_report("rafc", ["pid"], TEST, out, command="tests/test_report.py",
                                quick=True)
    return out, rep


def test_report_json_holds_every_item_and_the_summary(made):
    out, rep = made
    data = json.loads((out / "report.json").read_text())
    assert list(data["items"]) == list(ITEMS)
    assert data["controller"] == "rafc" and data["baselines"] == ["pid"]
    s = data["summary"]
    assert set(s["ranks"]) == {"case1", "case2", "case3", "case4", "level3"}
    for item in ("case1", "case2", "case3", "case4"):
        for key, r in s["ranks"][item].items():
            means = {c: v for c, v in r["means"].items() if v is not None}
            if "rafc" in means:
                expected = 1 + sum(v < means["rafc"] for v in means.values())
                assert r["rank"] == expected, (item, key, r)
    rows = s["paired"]["rows"]
    assert rows and all(r["baseline"] == "pid" for r in rows)
    tested = [r for r in rows if r["p"] is not None]
    assert s["paired"]["adjustment"]["m"] == len(tested) > 10
    for r in tested:
        per = data["items"][r["item"]]["per_seed"]
        mine = {x["seed"]: x["values"][r["quantity"]] for x in per["rafc"]}
        pid = {x["seed"]: x["values"][r["quantity"]] for x in per["pid"]}
        diffs = [mine[k] - pid[k] for k in r["seeds"]]
        assert r["mean"] == pytest.approx(float(np.mean(diffs)), rel=1e-12, abs=1e-15)
        assert r["p_holm"] >= r["p"] - 1e-15
        lo, hi = r["ci"]
        slo, shi = r["ci_simultaneous"]
        assert slo <= lo + 1e-12 and shi >= hi - 1e-12, "the simultaneous interval is wider"
        decided = r["p_holm"] < 0.05
        assert r["verdict"] == (("better" if r["mean"] < 0 else "worse") if decided
                                else "no difference shown")
    assert set(s["capability"]) == {"rafc", "pid"}
    for c, cap in s["capability"].items():
        assert cap["intact_min_dp_number"] >= 0 and cap["failure_min_dp_number"] >= 0
    worst = [w for w in s["worst"] if w.get("item") is None]
    assert {w["case"] for w in worst} == {1, 2, 3, 4}
    assert all(w["command"].startswith("scripts/run_case.sh --case") for w in worst)
    prov = data["provenance"]
    assert prov["command"] == "tests/test_report.py" and prov["machine"] and prov["date"]
    assert prov["git"]["commit"]


def test_a_rerun_reuses_every_item_and_a_changed_setting_reruns_only_its_item(made):
    out, rep = made
    items, _, reused = report_mod.run_items(["rafc", "pid"], TEST, out)
    assert reused == list(ITEMS)
    assert items["case1"] == rep["items"]["case1"]
    code = "c0de"
    other = Settings(**{**vars(TEST), "campaign_seeds": 3})
    for name in ITEMS:
        same = (report_mod.item_key(name, ["rafc", "pid"], TEST, code)
                == report_mod.item_key(name, ["rafc", "pid"], other, code))
        assert same == (name != "campaign"), name
    assert item_settings("campaign", other) != item_settings("campaign", TEST)


def test_the_page_is_self_contained(made):
    out, _ = made
    page = (out / "index.html").read_text()
    srcs = re.findall(r'<img [^>]*src="([^"]*)"', page)
    assert len(srcs) >= 10
    assert all(s.startswith("data:image/png;base64,") for s in srcs)
    assert not re.search(r'(src|href)="(https?:)?//', page) and "<link" not in page
    assert 'id="summary"' in page and 'id="paired"' in page and 'id="capability"' in page


def _chromium():
    return shutil.which("chromium") or shutil.which("chromium-browser")


def _dom(browser, page, tmp_path, shot=None):
    """Return the DOM Chromium ends with after the page's load event (and a screenshot)."""
    base = [browser, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
            f"--user-data-dir={tmp_path / 'chromium-profile'}", "--virtual-time-budget=10000"]
    url = page.resolve().as_uri()
    if shot is not None:
        subprocess.run(base + ["--window-size=1280,3000", f"--screenshot={shot}", url],
                       capture_output=True, text=True, timeout=300)
    res = subprocess.run(base + ["--dump-dom", url], capture_output=True, text=True,
                         timeout=300)
    assert res.returncode == 0, res.stderr[-800:]
    return res.stdout


def _body(dom):
    return re.search(r"<body([^>]*)>", dom).group(1)


def test_headless_chromium_renders_the_summary_and_every_image(made, tmp_path):
    browser = _chromium()
    if browser is None:
        pytest.skip("no chromium binary (Debian package chromium; scripts/setup.sh installs "
                    "it when run as root)")
    out, _ = made
    page = out / "index.html"
    n_img = len(re.findall(r"<img ", page.read_text()))
    shot = tmp_path / "report.png"
    dom = _dom(browser, page, tmp_path, shot)
    body = _body(dom)
    assert f'data-images="ok {n_img}"' in body, body
    assert 'data-script-errors="0"' in body, body
    summary = re.search(r'<table id="summary">(.*?)</table>', dom, re.S).group(1)
    assert summary.count("<tr") > 20 and "rafc" in summary
    assert shot.is_file() and shot.stat().st_size > 10000, "the screenshot was taken"
    # the same check flags a broken image and a script error (negative controls)
    text = page.read_text()
    broken = tmp_path / "broken.html"
    broken.write_text(text.replace("data:image/png;base64,", "data:image/png;base64,AAAA", 1))
    assert 'data-images="broken ' in _body(_dom(browser, broken, tmp_path))
    erring = tmp_path / "erring.html"
    erring.write_text(text.replace("</body>", "<script>no_such_function();</script></body>"))
    assert 'data-script-errors="1"' in _body(_dom(browser, erring, tmp_path))


@pytest.mark.parametrize("args, needle", [
    (["--controller", "no_such_pkg.mod:Law", "--out", "x"], "no_such_pkg"),
    (["--controller", "rafc", "--baselines", "rafc pid", "--out", "x"], "--baselines"),
    (["--controller", "rafc", "--seeds", "1", "--out", "x"], "--seeds '1'"),
    (["--controller", "rafc"], "--out"),
])
def test_bad_arguments_are_one_line_exit_2(args, needle, tmp_path):
    res = subprocess.run([sys.executable, "-m", "dps_studies.report", *args],
                         capture_output=True, text=True, timeout=120, cwd=tmp_path)
    lines = res.stderr.strip().splitlines()
    assert res.returncode == 2 and len(lines) == 1 and needle in lines[0], res.stderr
    assert not (tmp_path / "x").exists()
