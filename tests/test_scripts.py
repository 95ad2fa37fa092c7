"""The user-facing scripts: ``--help`` shows their header without bootstrapping anything.

And a bad command line is one line on stderr with exit 2 (bench.sh, which takes one option).
"""
import subprocess

import pytest
from rosutil import REPO

SCRIPTS = REPO / "scripts"


@pytest.mark.parametrize("name", ["bench", "campaign", "capability", "compare", "results",
                                  "run_case"])
def test_help_prints_the_header_and_runs_nothing(name):
    script = SCRIPTS / f"{name}.sh"
    res = subprocess.run([str(script), "--help"], capture_output=True, text=True, timeout=60)
    assert res.returncode == 0, res.stderr
    header = [ln[1:].strip() for ln in script.read_text().splitlines()[1:]
              if ln.startswith("#")][:2]
    assert res.stdout.splitlines()[0].strip() == header[0]
    assert f"scripts/{name}.sh" in res.stdout
    assert "setup:" not in res.stdout + res.stderr            # no bootstrap for a help text


@pytest.mark.parametrize("args", [["--quick", "--full"], ["--fast"]])
def test_bench_refuses_a_bad_command_line_in_one_line(args):
    res = subprocess.run([str(SCRIPTS / "bench.sh"), *args], capture_output=True, text=True,
                         timeout=60)
    assert res.returncode == 2 and len(res.stderr.splitlines()) == 1, res.stderr
    assert res.stderr.startswith("bench.sh: ") and args[-1] in res.stderr


def test_test_sh_names_the_failing_tests_last(tmp_path):
    """scripts/test.sh on a file with one failing and one erroring test: both named last.

    The probe lives in a directory of its own under tests/ only while this test runs (the
    suite's collection is over by then), so the outer run never collects it.
    """
    import os
    import shutil
    probe = REPO / "tests" / f"_probe_{os.getpid()}"
    probe.mkdir()
    try:
        (probe / "test_probe.py").write_text(
            '"""Probe for scripts/test.sh."""\nimport pytest\n\n\n'
            '@pytest.fixture\ndef broken():\n    """Fail in setup."""\n'
            '    raise RuntimeError("setup broke")\n\n\n'
            'def test_passes():\n    """Pass."""\n\n\n'
            'def test_fails():\n    """Fail."""\n    assert 1 == 2, "one is not two"\n\n\n'
            'def test_errors(broken):\n    """Error in setup."""\n')
        env = dict(os.environ, DPS_SETUP_QUIET="1", DPS_TEST_RESULTS=str(tmp_path / "r.xml"))
        res = subprocess.run([str(SCRIPTS / "test.sh"), f"tests/{probe.name}/test_probe.py"],
                             capture_output=True, text=True, timeout=600, env=env)
    finally:
        shutil.rmtree(probe)
    assert res.returncode == 1, res.stdout[-1500:] + res.stderr[-1500:]
    tail = res.stderr.strip().splitlines()[-3:]
    assert tail[0] == "test.sh: 2 test(s) failed or errored:", tail
    assert tail[1].startswith(f"test.sh: FAILURE tests/{probe.name}/test_probe.py::test_fails: ")
    assert "one is not two" in tail[1]
    assert tail[2].startswith(f"test.sh: ERROR tests/{probe.name}/test_probe.py::test_errors: ")
