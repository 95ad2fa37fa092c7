"""The benchmarks still run (never timed here): a few steps of each, their JSON lines parse.

scripts/bench.sh is never run by the tests; this keeps its scripts from rotting when an API
they use changes (the ping-pong floor once called a QoS helper that no longer existed).
"""
import json
import os
import signal
import subprocess
import sys

import pytest
from rosutil import REPO, fresh_domain, require_ros, ros_env


def _bench(script, *args, timeout=600):
    """Run a benchmark in a session of its own; a timeout kills it with every node it started.

    (Killing only the benchmark left its node processes running in a released domain, where
    a later test could pick them up.)
    """
    env = ros_env(fresh_domain())
    env["PYTHONOPTIMIZE"] = "1"
    proc = subprocess.Popen([sys.executable, str(REPO / "bench" / script), *args], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        out, err = proc.communicate()
        pytest.fail(f"{script} did not finish in {timeout} s: {err[-1500:]}")
    assert proc.returncode == 0, err[-1500:]
    rows = [json.loads(line.split(" ", 1)[1]) for line in out.splitlines()
            if line.startswith("BENCH_JSON ")]
    assert rows, out[-1500:]
    return rows


def test_loop_bench_runs_every_variant():
    require_ros()
    (row,) = _bench("bench_loop.py", "--steps", "30", "--repeat", "1")
    assert set(row["wall_s"]) == {"floor", "floor composed", "suite", "suite+recorder",
                                  "composed", "composed+recorder", "suite+recorder lean",
                                  "composed+recorder lean"}
    assert all(v > 0 for v in row["wall_s"].values())


@pytest.mark.parametrize("script, args", [
    ("bench_sim.py", ["--steps", "50", "--batch", "4"]),
    ("bench_control.py", ["--quick", "--repeat", "1"]),
    ("bench_core.py", ["--steps", "30", "--batch", "4", "--repeat", "1"]),
    ("bench_plugin.py", ["--steps", "50", "--repeat", "1"]),
])
def test_core_benches_run(script, args):
    assert _bench(script, *args)


def test_studies_bench_runs_each_study_from_nothing(tmp_path):
    """bench_studies on small settings: one row per study, each read from what it wrote."""
    out = tmp_path / "studies"
    (row,) = _bench("bench_studies.py", "--seeds", "2", "--steps", "300", "--step-deg", "90",
                    "--campaign", "campaigns/example.yaml", "--out", str(out))
    results, level3, campaign = row["rows"]
    assert results["met"] is None and (out / "results" / "results.md").is_file()
    assert level3["met"] is None and level3["runs"] >= 4 and level3["run_wall_s"] > 0
    assert campaign["runs"] == 12 and campaign["runs_per_min"] > 0
    assert campaign["met"] == (campaign["runs_per_min"] >= 1000)
    assert all(r["wall_s"] > 0 and r["cpu_s"] > 0 for r in row["rows"])
