"""Where a result comes from: the machine, the git commit and the code that computed it (pure).

- ``machine()``: CPU model, cores, OS, Python, numpy and scipy versions, one line;
- ``git_commit(repo)``: HEAD and the tree of ros2_ws/src (the results cache's key), or HEAD
  "with uncommitted changes" when the code that produces numbers (CODE_PATHS) differs;
- ``git_version(repo)``: (commit, dirty) of the checkout, None where git cannot tell;
- ``code_version()``: a hash of the suite's imported Python sources (every ``dps_*`` package
  on sys.path but the generated dps_msgs), so a row or a cached result names its code;
- ``versions()``: the versions of the packages the numbers depend on (those installed);
- ``record(command, repo)``: what every output directory records (run.yaml, the generated
  pages): command, date (UTC), machine, git commit and dirty flag, versions;
  ``write_record(directory, command)`` writes it as ``directory``/run.yaml.
"""
from __future__ import annotations

import datetime
import hashlib
import importlib
import importlib.metadata
import importlib.util
import os
import platform
import subprocess
from pathlib import Path

from dps_common import yamlio
from dps_common.cli import repo_dir

__all__ = ["CODE_PATHS", "PACKAGES", "machine", "git_commit", "git_version", "code_version",
           "suite_packages", "versions", "record", "write_record", "RUN_YAML"]

#: what produces the numbers: a change here makes a result "with uncommitted changes"
CODE_PATHS = ("ros2_ws/src", "scripts", "requirements.lock")
#: the file of a run or output directory that says where it comes from
RUN_YAML = "run.yaml"
#: distributions whose versions a result records (those installed; numba only if present)
PACKAGES = ("ros-jazzy-rclpy", "ros-jazzy-rmw-fastrtps-cpp", "numpy", "scipy", "rosbags",
            "mcap", "mcap-ros2-support", "numba", "matplotlib", "PyYAML", "dask",
            "distributed", "pandas", "pyarrow", "quadprog")


def machine() -> str:
    """CPU model (lscpu), logical cores, OS and Python/numpy/scipy versions, one line."""
    model = platform.processor() or "unknown CPU"
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, timeout=10).stdout
        for line in out.splitlines():
            if line.startswith("Model name:"):
                model = line.split(":", 1)[1].strip()
    except (OSError, subprocess.SubprocessError):
        pass
    versions = []
    for name in ("numpy", "scipy"):
        try:
            versions.append(f"{name} {importlib.import_module(name).__version__}")
        except ImportError:
            versions.append(f"{name} not installed")
    return (f"{model}, {os.cpu_count()} logical cores, {platform.system()} "
            f"{platform.release()}, Python {platform.python_version()}, "
            + ", ".join(versions))


def git_commit(repo: Path) -> tuple[str, str]:
    """Return the HEAD commit of ``repo`` and the tree hash of ros2_ws/src at HEAD.

    The commit gets " with uncommitted changes" appended when the code that produces the
    numbers (CODE_PATHS) differs from it; the tree hash is "" when the code is not clean. The
    tree hash keys the job cache: commits of documents only keep it valid.
    """
    try:
        def git(*a):
            return subprocess.run(["git", "-C", str(repo), *a], capture_output=True, text=True,
                                  timeout=10, check=True).stdout.strip()
        head = git("rev-parse", "HEAD")
        dirty = git("status", "--porcelain", "--untracked-files=all", "--", *CODE_PATHS)
        tree = git("rev-parse", "HEAD:ros2_ws/src")
    except (OSError, subprocess.SubprocessError):
        return "unknown (not a git work tree)", ""
    if dirty:
        return head + " with uncommitted changes", ""
    return head, tree


def git_version(repo=None):
    """(commit, dirty) of the repository (None, None where git cannot tell).

    Dirty: the code that produces numbers (CODE_PATHS) differs from the commit.
    """
    repo = Path(repo) if repo else repo_dir()
    try:
        commit = subprocess.run(["git", "-C", str(repo), "rev-parse", "HEAD"],
                                capture_output=True, text=True, timeout=30).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(repo), "status", "--porcelain",
                                "--untracked-files=all", "--", *CODE_PATHS],
                               capture_output=True, text=True, timeout=30).stdout.strip() != ""
    except (OSError, subprocess.SubprocessError):
        return None, None
    return (commit or None), (dirty if commit else None)


#: the suite's Python packages (dps_msgs is generated); a plugin's package on sys.path,
#: such as examples/dps_example_law, is not the suite's code
SUITE_PACKAGES = ("dps_bag", "dps_common", "dps_control", "dps_eval", "dps_loop", "dps_sim",
                  "dps_studies", "dps_tools")


def suite_packages():
    """Names of the suite's Python packages that are importable here, sorted.

    One find_spec per name (not a scan of every module on sys.path: a campaign's worker
    asks before every task).
    """
    return [name for name in SUITE_PACKAGES if _is_package(name)]


def _is_package(name):
    """Return True when ``name`` is an importable regular package (no namespace portion)."""
    spec = importlib.util.find_spec(name)
    return (spec is not None and spec.submodule_search_locations is not None
            and spec.origin is not None)


def code_version():
    """Hash (16 hex) of the sources of the suite's packages as imported (*.py, sorted)."""
    h = hashlib.sha256()
    for pkg in suite_packages():
        root = Path(importlib.import_module(pkg).__file__).resolve().parent
        for f in sorted(root.rglob("*.py")):
            h.update(f"{pkg}/{f.relative_to(root).as_posix()}\n".encode())
            h.update(f.read_bytes())
    return h.hexdigest()[:16]


def versions():
    """{distribution: version} of PACKAGES that are installed, and Python's."""
    out = {"python": platform.python_version()}
    for name in PACKAGES:
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            continue
    return out


def record(command, repo=None):
    """Return what an output records of where it comes from (run.yaml, a page).

    {"command", "date" (UTC, ISO 8601 to the second), "machine", "git": {"commit",
    "dirty"}, "versions"}; ``command`` as a user reruns it (dps_common.cli.command_line).
    """
    commit, dirty = git_version(repo)
    return {"command": command,
            "date": datetime.datetime.now(datetime.timezone.utc).strftime(
                "%Y-%m-%dT%H:%M:%SZ"),
            "machine": machine(),
            "git": {"commit": commit, "dirty": dirty},
            "versions": versions()}


def write_record(directory, command, repo=None):
    """Write ``record(command)`` to ``directory``/run.yaml (RUN_YAML); return the record."""
    rec = record(command, repo)
    (Path(directory) / RUN_YAML).write_text(yamlio.dump(rec, flat_lists=True))
    return rec
