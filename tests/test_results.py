"""scripts/results.sh, the generator of docs/results.md, on a short horizon.

It writes the provenance (date, machine, command, git commit), the summary of the paper's
rankings, the response times of both reference modes and one comparison (with paired
statistics) per case and reference mode, with its files; bad arguments give one line.
"""
import json
import re
import subprocess

import pytest
from rosutil import REPO

RESULTS = str(REPO / "scripts" / "results.sh")


@pytest.fixture(scope="module")
def generated(tmp_path_factory):
    folder = tmp_path_factory.mktemp("results")
    args = ["--seeds", "2", "--controllers", "rafc fuzzy", "--duration", "450", "--out",
            str(folder)]
    res = subprocess.run([RESULTS, *args], capture_output=True, text=True, timeout=1200)
    assert res.returncode == 0, res.stdout[-1500:] + res.stderr[-1500:]
    out = folder / "results.md"           # --out DIR: the page and its tables in DIR
    return out, out.read_text()


def test_results_page_has_provenance_and_every_table(generated):
    out, text = generated
    assert re.search(r"^- Date: \d{4}-\d\d-\d\d \d\d:\d\d \(UTC\)$", text, re.M)
    assert re.search(r"^- Machine: .+, \d+ logical cores, .*Python 3\.11", text, re.M)
    # recorded so that it can be pasted back into a shell: the two names stay one argument
    assert ("- Command: `scripts/results.sh --seeds 2 --controllers 'rafc fuzzy' --duration 450 "
            f"--out {out.parent}`") in text
    assert re.search(r"^- Git commit: [0-9a-f]{40}", text, re.M)
    assert re.search(r"^- Versions: python 3\.11\.\d+, .*numpy \d", text, re.M)
    assert "the first 4500 steps (450 s)" in text
    assert "## Which of the paper's rankings reproduce" in text
    assert "| 1 | raw waypoint steps (paper mode) | Response time (s) |" in text
    assert "| rafc | " in text.split("## Response time with and without")[1]
    for case in (1, 2):
        for mode in ("reference model", "raw waypoint steps (paper mode)"):
            assert f"## Case {case}, {mode}" in text
    assert text.count("Paired differences a - b over the same seeds") == 4
    rows = [line for line in text.splitlines()
            if line.startswith("| Overshoot vs settled value (m) | rafc - fuzzy |")]
    assert len(rows) == 4                      # one per case and mode
    assert sum(r.endswith("| paper: no value |") for r in rows) == 2   # Table 6 has none


def test_results_files_and_modes(generated):
    out, _ = generated
    root = out.parent / "results"
    tables = {}
    for job in ("case1_model", "case1_raw_steps", "case2_model", "case2_raw_steps"):
        for name in ("table.md", "table.json", "overlay.png", "gains.png", "paired.png"):
            assert (root / job / name).stat().st_size > 0, (job, name)
        tables[job] = json.loads((root / job / "table.json").read_text())
        assert tables[job]["reference_mode"] == job.split("_", 1)[1]
        assert set(tables[job]["paired"]["metrics"]) >= {"overshoot_m", "disturbance_gain_yaw"}
        gain = tables[job]["controllers"]["rafc"]["metrics"]["disturbance_gain_surge"]
        assert gain["n"] == 2 and gain["mean"] > 0
    # the paper's mode really steps the raw waypoints: a different (faster) response
    rt = {job: t["controllers"]["rafc"]["metrics"]["response_time_s"]["mean"]
          for job, t in tables.items()}
    assert rt["case1_raw_steps"] < rt["case1_model"] - 1.0, rt


@pytest.mark.parametrize("args, needle", [(["--seeds", "1"], "--seeds"),
                                          (["--controllers", "lqr"], "--controllers"),
                                          (["--cases", "1 3"], "--cases 1 3"),
                                          (["--duration", "-5"], "--duration"),
                                          (["--cache", "c", "--no-cache"], "give one"),
                                          (["--bogus"], "--bogus")])
def test_results_rejects_bad_arguments(tmp_path, args, needle):
    res = subprocess.run([RESULTS, "--out", str(tmp_path / "r"), *args], capture_output=True,
                         text=True, timeout=300)
    assert res.returncode == 2 and needle in res.stderr and len(res.stderr.splitlines()) == 1
    assert not (tmp_path / "r").exists()


def test_results_out_is_a_directory(tmp_path, capsys):
    from dps_studies import results
    assert results.main(["--out", str(tmp_path / "results.md"), "--seeds", "2"]) == 2
    assert capsys.readouterr().err.strip() == (f"results: --out '{tmp_path / 'results.md'}': "
                                               "a directory is expected (it gets results.md "
                                               "and results/)")


def test_jobs_in_worker_processes_give_the_serial_result():
    """run_all with two worker processes (multiprocessing.Pool) equals the serial run."""
    from dps_studies.results import run_all
    kw = dict(cases=[1], controllers=["pid", "rafc"], seeds=[0, 1], steps=60)
    serial, _ = run_all(jobs=1, **kw)
    pooled, _ = run_all(jobs=2, **kw)
    assert list(serial) == list(pooled)

    def measured(metrics):              # everything but the wall time the run took
        return json.dumps({c: [{k: v for k, v in m.items() if k != "wall_time_s"} for m in ms]
                           for c, ms in metrics.items()})
    for job in serial:
        assert measured(serial[job][0]) == measured(pooled[job][0]), job


def test_figures_written_in_worker_processes_equal_the_serial_ones(tmp_path):
    """write_results with jobs=2 (the figures in a pool) writes what jobs=1 writes."""
    import time

    from dps_studies.results import run_all, write_results
    kw = dict(cases=[1], controllers=["pid", "rafc"], seeds=[0, 1])
    runs, walls = run_all(steps=4500, **kw)
    pages = {}
    for jobs in (1, 2):
        out = tmp_path / f"jobs{jobs}" / "results.md"
        pages[jobs] = write_results(out, runs, walls, steps=4500, command="c", started="s",
                                    t0=time.perf_counter(), commit="x", machine_line="m",
                                    jobs=jobs, **kw)
    assert [line for line in pages[1].splitlines() if "Wall time" not in line] == \
        [line for line in pages[2].splitlines() if "Wall time" not in line]
    for job in ("case1_model", "case1_raw_steps"):
        a, b = (tmp_path / f"jobs{j}" / "results" / job for j in (1, 2))
        for name in ("table.md", "table.json", "overlay.png", "gains.png", "paired.png"):
            assert (b / name).stat().st_size > 0, (job, name)
            assert (a / name).read_bytes() == (b / name).read_bytes(), (job, name)


@pytest.mark.parametrize("tool", ["results", "compare"])
def test_an_interrupt_ends_the_tool_in_one_line(tmp_path, monkeypatch, capsys, tool):
    """Ctrl-C while simulating: exit 130, one line saying what is kept, nothing written."""
    import signal

    from dps_studies import results
    from dps_tools import compare_runs

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt
    old = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    out = tmp_path / "out"
    try:
        if tool == "results":
            monkeypatch.setattr(results, "run_all", interrupted)
            rc = results.main(["--out", str(out), "--seeds", "2", "--cache", str(tmp_path)])
        else:
            monkeypatch.setattr(compare_runs, "core_results", interrupted)
            rc = compare_runs.main(["--core", "--out", str(out)])
    finally:
        for s, handler in old.items():
            signal.signal(s, handler)
    err = capsys.readouterr().err.strip()
    name = {"results": "results", "compare": "compare.sh"}[tool]
    assert rc == 130 and len(err.splitlines()) == 1, err
    assert err.startswith(f"{name}: interrupted; ") and str(out) in err, err
    assert not (out / "results.md").exists() and not (out / "table.md").exists()


def test_the_summary_names_each_reproduced_ranking_in_the_papers_direction():
    """'a < b' where the paper has a - b < 0, 'b < a' where it has a - b > 0.

    Case 1's response times: the paper has RAFC 21 s against AFC 20 s, so a reproduced
    rafc - afc pair reads "afc < rafc"; rafc - fuzzy (21 against 24 s) reads "rafc < fuzzy".
    """
    from dps_studies.results import _verdict_summary

    def row(a, b, pd, verdict, unadjusted=None):
        return {"a": a, "b": b, "paper_diff": pd, "verdict": verdict,
                "verdict_unadjusted": unadjusted or verdict}
    rows = [row("rafc", "afc", 1.0, "reproduces"), row("rafc", "fuzzy", -3.0, "reproduces"),
            row("afc", "fuzzy", -4.0, "reversed"), row("mcf", "fuzzy", -2.0, "not shown"),
            # reproduced by its own interval only, not after the Holm adjustment
            row("mcf", "afc", 2.0, "not shown", "reproduces")]
    empty = row("rafc", "afc", -0.1, "not shown (n = 1)")
    metrics = {k: [empty] for k in ("fluctuation_m", "overshoot_m", "overshoot_waypoint_m")}
    tables = {(1, "model"): {"paired": {"metrics": {"response_time_s": rows, **metrics}}}}
    (line,) = [ln for ln in _verdict_summary(tables) if "| Response time (s) |" in ln]
    assert line.endswith("| 2 | 2 | 1 | 3 | afc < rafc, rafc < fuzzy; unadjusted only: "
                         "afc < mcf |"), line
