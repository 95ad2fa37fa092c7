"""The bootstrap and the node launcher.

A second run of the bootstrap changes nothing and says so; a bad environment gives one line
naming the failed step; the node launcher names a missing executable.
"""
import importlib.util
import os
import subprocess
import sysconfig
from pathlib import Path

from rosutil import REPO

SETUP = str(REPO / "scripts" / "setup.sh")


def _run(cmd, **env):
    return subprocess.run(cmd, capture_output=True, text=True, timeout=600,
                          env={**os.environ, **env})


def test_second_setup_run_reinstalls_and_rebuilds_nothing():
    _run([SETUP])  # whatever the state, bring it up to date first
    res = _run([SETUP])
    assert res.returncode == 0, res.stderr
    assert "nothing reinstalled" in res.stdout
    assert "already applied" in res.stdout
    assert "nothing rebuilt" in res.stdout
    assert "installing" not in res.stdout and "building" not in res.stdout
    assert "-O bytecode: up to date" in res.stdout and "writing" not in res.stdout
    # run_case.sh's nodes run with -O: they find their libraries' and packages' -O bytecode
    purelib = Path(sysconfig.get_paths()["purelib"])
    install = REPO / "ros2_ws" / "install" / "dps_loop" / "lib" / "python3.11" / "site-packages"
    for source in (purelib / "rclpy" / "__init__.py", purelib / "numba" / "__init__.py",
                   install / "dps_loop" / "core.py"):
        cached = importlib.util.cache_from_source(str(source), optimization=1)
        assert os.path.isfile(cached), cached


def test_missing_python_311_is_one_line_naming_the_step(tmp_path):
    fake = tmp_path / "python3.11"
    fake.write_text("#!/bin/sh\nexit 1\n")
    fake.chmod(0o755)
    res = _run([SETUP], DPS_PYTHON=str(fake))
    lines = res.stderr.strip().splitlines()
    assert res.returncode == 1 and len(lines) == 1
    assert "step 'python'" in lines[0] and str(fake) in lines[0]


def test_failed_build_is_one_line_naming_the_step(tmp_path):
    """A broken package in a copy of the workspace: the colcon step fails loudly."""
    copy = tmp_path / "repo"
    subprocess.run(["cp", "-a", str(REPO / "scripts"), str(REPO / "requirements.lock"),
                    str(tmp_path)], check=True)
    copy.mkdir()
    for name in ("scripts", "requirements.lock"):
        (tmp_path / name).rename(copy / name)
    (copy / ".venv").symlink_to(REPO / ".venv")
    src = copy / "ros2_ws" / "src" / "broken_msgs"
    src.mkdir(parents=True)
    (src / "package.xml").write_text(
        '<?xml version="1.0"?><package format="3"><name>broken_msgs</name>'
        '<version>0.0.0</version><description>x</description>'
        '<maintainer email="a@example.com">a</maintainer><license>MIT</license>'
        '<buildtool_depend>ament_cmake</buildtool_depend>'
        '<export><build_type>ament_cmake</build_type></export></package>')
    (src / "CMakeLists.txt").write_text("cmake_minimum_required(VERSION 3.8)\n"
                                        "project(broken_msgs)\nthis_is_not_cmake(\n")
    res = _run([str(copy / "scripts" / "setup.sh")])
    lines = res.stderr.strip().splitlines()
    assert res.returncode == 1 and len(lines) == 1, res.stderr
    assert "step 'colcon-build'" in lines[0] and "log/setup/colcon-build.log" in lines[0]


def test_run_node_names_a_missing_executable():
    res = _run([str(REPO / "scripts" / "run_node.sh"), "dps_sim", "no_such_node"])
    assert res.returncode == 2 and "no_such_node" in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1
