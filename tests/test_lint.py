"""The suite's lint rules: ruff with ruff.toml finds nothing anywhere in the repository.

ruff.toml mirrors ament_flake8 and ament_pep257 (pycodestyle errors and warnings, pyflakes,
lines <= 99, pep257 docstrings). ruff comes from the lock (requirements.lock pins it), so a
missing ruff is a failure, not a skip. The checked set must hold the packages, tests and
benchmarks, and the rules must flag a deliberately bad file, so an exclusion or a rule
selection that quietly checked nothing would fail here too.
"""
import importlib.util
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
CONFIG = REPO / "ruff.toml"
TIMEOUT_S = 600


def ruff(*args, cwd=REPO):
    """Run the interpreter's ruff (``python -m ruff``) with the suite's config and no cache."""
    assert importlib.util.find_spec("ruff") is not None, (
        f"ruff is not installed for {sys.executable}; requirements.lock pins it "
        "(run scripts/setup.sh)")
    return subprocess.run([sys.executable, "-m", "ruff", *args, "--no-cache", "--config",
                           str(CONFIG)], cwd=cwd, capture_output=True, text=True,
                          timeout=TIMEOUT_S)


def test_repository_passes_the_lint_rules():
    proc = ruff("check", "--output-format", "concise", ".")
    assert proc.returncode == 0, (
        f"ruff check found problems (exit {proc.returncode}):\n{proc.stdout}{proc.stderr}")


def test_lint_covers_packages_tests_and_benchmarks():
    proc = ruff("check", "--show-files", ".")
    assert proc.returncode == 0, proc.stderr
    files = {Path(line.strip()).resolve() for line in proc.stdout.splitlines() if line.strip()}
    expected = [REPO / "ros2_ws/src/dps_control/dps_control/controllers.py",
                REPO / "ros2_ws/src/dps_sim/dps_sim/plant_node.py",
                REPO / "ros2_ws/src/dps_bag/dps_bag/writer.py",
                REPO / "ros2_ws/src/dps_common/dps_common/schema.py",
                REPO / "ros2_ws/src/dps_control/setup.py",
                REPO / "tests/test_lint.py",
                REPO / "bench/bench_sim.py"]
    missing = [str(p.relative_to(REPO)) for p in expected if p not in files]
    assert not missing, f"ruff does not check {missing}"
    built = [p for p in files if "build" in p.relative_to(REPO).parts[:2]
             or ".venv" in p.relative_to(REPO).parts]
    assert not built, f"ruff checks generated or installed files: {built[:5]}"


def test_rules_flag_a_bad_file(tmp_path):
    bad = tmp_path / "bad.py"
    bad.write_text('"""A module whose summary line runs on\nto a second line."""\n'
                   "import os\n\n\n"
                   "def f():\n    l = 1\n    return 2\n\n\n"
                   'def g():\n    """Returns two."""\n    return 2\n\n\n'
                   "x = '" + "y" * 100 + "'\n")
    proc = ruff("check", "--output-format", "concise", str(bad), cwd=tmp_path)
    assert proc.returncode == 1, proc.stdout + proc.stderr
    for code in ("D205", "D209", "D401", "D103", "F401", "E741", "F841", "E501"):
        assert f" {code} " in proc.stdout, f"{code} not reported:\n{proc.stdout}"
