"""The user-facing scripts: one help system, and one-line refusals.

Every scripts/*.sh ``--help`` (and ``-h``) prints the help of its Python entry point's
argparse parser (the module the script names in ``dps_help_if_asked``; setup.sh, test.sh
and env.sh print their usage), exits 0 and installs nothing: it runs in a copy of the
checkout without .venv or build, with a PATH that holds no virtual environment, and that
copy holds exactly the same files afterwards. A bad command line is one line on stderr with
exit 2 (bench.sh, which takes one option).
"""
import importlib.util
import os
import re
import shutil
import signal
import subprocess

import pytest
from rosutil import REPO

SCRIPTS = REPO / "scripts"
NAMES = sorted(p.name for p in SCRIPTS.glob("*.sh"))
#: scripts without a Python entry point: their usage comes from their header
USAGE_ONLY = {"setup.sh", "test.sh", "env.sh"}
_PARSER = re.compile(r"dps_(?:help_if_asked|print_help) ([^\s;]+) ([^\s;]+)(?: (\w+))?")


def _parser_of(script):
    """(prog, file, function) the script hands to scripts/lib/help.sh."""
    text = (SCRIPTS / script).read_text().replace("\\\n", " ")
    m = _PARSER.search(text)
    assert m, f"{script} names no parser module"
    return m.group(1), m.group(2), m.group(3) or "build_parser"


@pytest.fixture(scope="module")
def fresh(tmp_path_factory):
    """Copy the checkout's files (tracked and new), no .venv or build; return it, an env."""
    files = subprocess.run(["git", "-C", str(REPO), "ls-files", "-co", "--exclude-standard",
                            "-z"], capture_output=True, text=True, check=True).stdout
    root = tmp_path_factory.mktemp("fresh") / "clone"
    for name in filter(None, files.split("\0")):
        if (REPO / name).is_file():
            (root / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(REPO / name, root / name)
    venvs = [os.environ.get("VIRTUAL_ENV", ""), str(REPO / ".venv")]
    path = os.pathsep.join(d for d in os.environ["PATH"].split(os.pathsep)
                           if d and not any(v and d.startswith(v) for v in venvs)
                           and not os.path.isfile(os.path.join(d, "activate")))
    env = {"PATH": path, "HOME": os.environ.get("HOME", "/root"), "LANG": "C.UTF-8"}
    python = shutil.which("python3", path=path)
    assert python, "no python3 outside a virtual environment on PATH"
    probe = subprocess.run([python, "-c", "import sys; print(sys.prefix == sys.base_prefix)"],
                           capture_output=True, text=True, env=env)
    assert probe.stdout.strip() == "True", f"{python} is a virtual environment's"
    return root, env


def _run(script, *args, env):
    """Run a script in its own session; on a timeout kill all of it (a bootstrap it began)."""
    proc = subprocess.Popen([str(script), *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env,
                            cwd=script.parent.parent, start_new_session=True)
    try:
        out, err = proc.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        out, err = proc.communicate()
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, err)


def _snapshot(root):
    return sorted(str(p.relative_to(root)) for p in root.rglob("*"))


def _options(script):
    """Return the prog and every option string and positional name of its parser."""
    prog, file, function = _parser_of(script)
    spec = importlib.util.spec_from_file_location(f"_help_{script}", REPO / file)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    parser = getattr(module, function)(prog=prog)
    names = []
    for action in parser._actions:
        names += action.option_strings or [action.metavar or action.dest]
    return prog, names


@pytest.mark.parametrize("flag", ["--help", "-h"])
@pytest.mark.parametrize("script", NAMES)
def test_help_comes_from_the_parser_and_installs_nothing(fresh, script, flag):
    root, env = fresh
    before = _snapshot(root)
    res = _run(root / "scripts" / script, flag, env=env)
    assert res.returncode == 0, res.stderr
    assert res.stderr == "" and "setup:" not in res.stdout, "no bootstrap for a help text"
    assert _snapshot(root) == before and not (root / ".venv").exists(), "nothing installed"
    if script in USAGE_ONLY:
        assert "Usage:" in res.stdout and f"scripts/{script}" in res.stdout, res.stdout
        return
    prog, names = _options(script)
    assert prog == f"scripts/{script}" and res.stdout.startswith(f"usage: {prog} ")
    for name in names:
        assert name in res.stdout, (script, name)


def test_run_node_help_lists_every_executable(fresh):
    """Each console script of every package's setup.py, dps_control's from the laws registry."""
    root, env = fresh
    from dps_control.laws import LAWS, node_name
    res = _run(root / "scripts" / "run_node.sh", "--help", env=env)
    rows = {tuple(line.split()) for line in res.stdout.splitlines()
            if re.fullmatch(r"  dps_\w+ +\w+", line)}
    assert {("dps_control", node_name(law)) for law in LAWS} <= rows
    assert {("dps_sim", "plant_node"), ("dps_tools", "run_case"), ("dps_bag", "baginfo"),
            ("dps_control", "thrust_allocator"), ("dps_eval", "score")} <= rows
    installed = {(p.parent.parent.parent.name, p.name)
                 for p in (REPO / "ros2_ws" / "install").glob("*/lib/*/*") if p.is_file()
                 and os.access(p, os.X_OK)}
    if installed:                       # the build's executables are exactly those listed
        assert rows == installed, rows ^ installed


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
