"""Nothing given is silently ignored, and every run records where it comes from.

- a node refuses an override naming no parameter it declares (``-p kapa:=0.5``, a params
  file's section of the node), in one line naming the closest valid name, exit 2; names of
  a wildcard section it lacks are left to the other nodes; a list mixing integers and
  floats is taken as floats;
- run_case refuses a params file with an unknown section or name, or a name the run sets
  itself, before any process starts (one line, exit 2, nothing created);
- what each node declares is what its class says (``parameter_names``: the static list
  run_case checks against);
- run.yaml of a run: command, git commit, versions and every node's effective parameters
  (the --params override among them), one process per node and composed;
- score refuses a case or controller that contradicts the bag, and a run too short to
  score says why in one line.
"""
import json
import re
import signal
import subprocess
import time

import numpy as np
import pytest
import yaml
from rosutil import REPO, executable, fresh_domain, require_ros, ros_env, run_once

RUN_CASE = str(REPO / "scripts" / "run_case.sh")


# ------------------------------------------------------------------ pure: dps_common.overrides
def test_ros_arguments_find_rules_and_files_after_ros_args_only():
    from dps_common.overrides import ros_arguments
    argv = ["node", "-p", "x:=1", "--ros-args", "-p", "kappa:=0.5", "--params-file", "a.yaml",
            "-r", "state:=s2", "-p", "rafc_node:gamma:=2", "--", "-p", "y:=3"]
    rules, files = ros_arguments(argv)
    assert rules == [("kappa", "0.5"), ("gamma", "2")] and files == ["a.yaml"]


def test_params_file_sections_flatten_and_bad_files_are_one_line(tmp_path):
    from dps_common.overrides import OverrideError, load_params_file
    f = tmp_path / "p.yaml"
    f.write_text("/**:\n  ros__parameters:\n    dt: 0.1\nobserver_node:\n  ros__parameters:\n"
                 "    observer:\n      k: 2\n    M: [6.3622e6, 0]\n")
    sections = load_params_file(f)
    assert sections == {"/**": {"dt": 0.1}, "observer_node": {"observer.k": 2,
                                                              "M": [6362200.0, 0]}}
    assert isinstance(sections["observer_node"]["M"][0], float), "6.3622e6 reads as rcl does"
    for text, needle in [("rafc_node:\n  kappa: 1\n", "no 'ros__parameters'"),
                         ("[1, 2]\n", "expected node sections"), ("a: [\n", "not YAML")]:
        f.write_text(text)
        with pytest.raises(OverrideError, match=re.escape(needle)) as err:
            load_params_file(f)
        assert "\n" not in str(err.value)


def test_sections_match_their_nodes():
    from dps_common.overrides import section_matches
    assert section_matches("/**", "plant_node") and section_matches("**", "rafc_node")
    assert section_matches("rafc_node", "rafc_node") and section_matches("/rafc_node",
                                                                         "rafc_node")
    assert not section_matches("rafc_nod", "rafc_node")
    assert not section_matches("afc_node", "rafc_node")
    assert section_matches("/*_node", "rafc_node") and not section_matches("/*_node", "x")


def test_origins_leave_wildcard_names_to_the_other_nodes(tmp_path):
    from dps_common.overrides import origins
    f = tmp_path / "p.yaml"
    f.write_text("/**:\n  ros__parameters:\n    kappa: 0.4\n    seed: 2\n"
                 "plant_node:\n  ros__parameters:\n    seed: 3\n    sead: 1\n")
    where, wild = origins(["plant_node", "--ros-args", "--params-file", str(f), "-p",
                           "x:=1"], "plant_node")
    assert wild == {"kappa"}, "seed is the node's own (its section), kappa only wildcard"
    assert where["sead"] == f"section 'plant_node' of {f}" and where["x"] == "-p"
    _, wild = origins(["rafc_node", "--ros-args", "--params-file", str(f)], "rafc_node")
    assert wild == {"kappa", "seed"}


def test_mixed_int_float_lists_become_float_lists(tmp_path):
    from dps_common.overrides import float_lists
    f = tmp_path / "p.yaml"
    f.write_text("rafc_node:\n  ros__parameters:\n    M: [1.0, 0, 2]\n    n: [1, 2]\n")
    kept = tmp_path / "kept.yaml"
    kept.write_text("rafc_node:\n  ros__parameters:\n    M: [1.0, 0.0]\n")
    argv = ["x", "--ros-args", "-p", "M:=[1.0,0,0]", "-p", "n:=[1,2]", "-p", "s:=[a, 1]",
            "--params-file", str(f), "--params-file", str(kept)]
    out = float_lists(argv, tmp_path / "work")
    assert out[3] == "M:=[1.0,0.0,0.0]" and out[5] == "n:=[1,2]" and out[7] == "s:=[a, 1]"
    assert out[-1] == str(kept), "a file without a mixed list is passed as it is"
    fixed = yaml.safe_load(open(out[9]))
    assert fixed == {"rafc_node": {"ros__parameters": {"M": [1.0, 0.0, 2.0], "n": [1, 2]}}}
    assert out[9] != str(f) and all(isinstance(v, float) for v in
                                    fixed["rafc_node"]["ros__parameters"]["M"])


def test_unknown_parameter_names_the_closest_valid_name():
    from dps_common.overrides import unknown_parameter
    names = {"kappa", "gamma_factor", "dt", "delta_min"}
    assert unknown_parameter("kapa", names, "-p") == ("unknown parameter 'kapa' (given with "
                                                      "-p); the closest valid name is 'kappa'")
    assert unknown_parameter("dtt", names).endswith("the closest valid name is 'dt'")


def test_provenance_record_names_commit_dirty_flag_and_versions():
    from dps_common.provenance import record
    rec = record("scripts/x.sh --a 'b c'", REPO)
    assert rec["command"] == "scripts/x.sh --a 'b c'"
    assert re.fullmatch(r"[0-9a-f]{40}", rec["git"]["commit"]), rec["git"]
    assert rec["git"]["dirty"] in (True, False)
    assert rec["versions"]["numpy"] == np.__version__ and "python" in rec["versions"]
    assert re.fullmatch(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ", rec["date"])


# ------------------------------------------------------------------- pure: score's checks
def test_score_refuses_labels_that_contradict_the_bag():
    from dps_eval.score import check_labels
    bag = {"case": "1", "controller": "rafc", "seed": "3"}
    check_labels(bag, case=1, controller="rafc", seed=3)      # agreeing: fine
    check_labels(bag, case=None, controller=None, seed=None)
    check_labels({}, case=2, controller="pid", seed=1)        # a bag that says nothing
    for given, needle in [({"case": 2}, "--case 2 contradicts the bag, which records case 1"),
                          ({"controller": "pid"}, "--controller pid contradicts"),
                          ({"seed": 0}, "--seed 0 contradicts")]:
        with pytest.raises(ValueError, match=re.escape(needle)):
            check_labels(bag, **given)


def test_a_run_too_short_to_score_says_why():
    from dps_eval.score import score_arrays
    from dps_loop.scenario import scenario
    sc = scenario(1)
    for end, why in [(120.0, ""), (330.0, " (window holds 30.0 s of data")]:
        t = np.arange(0.0, end + 0.05, 0.1)
        eta = np.zeros((t.size, 3))
        m = score_arrays(t, eta, sc.path, case=1)
        assert m["unscored"].startswith(f"no waypoint step settled in the {end:g} s run: "
                                        "case 1's first step is scored from 300 s to 600 s"
                                        + why), m["unscored"]
    t = np.arange(0.0, 700.05, 0.1)
    assert score_arrays(t, np.zeros((t.size, 3)), sc.path, case=1)["unscored"] is None
    station = scenario(3)                    # one held pose: nothing to score, nothing said
    t = np.arange(0.0, 60.05, 0.1)
    assert score_arrays(t, np.zeros((t.size, 3)), station.path, case=3)["unscored"] is None


# ------------------------------------------------------------------------- nodes (ROS)
def _node(pkg, exe, *args):
    return [executable(pkg, exe), "--ros-args", *args]


@pytest.mark.parametrize("args, needle", [
    (["-p", "kapa:=0.5"], "unknown parameter 'kapa' (given with -p); the closest valid name "
                          "is 'kappa'"),
    (["--params-file", "{own}"], "unknown parameter 'dtt' (in section 'rafc_node' of"),
    (["--params-file", "/nonexistent.yaml"], "/nonexistent.yaml: cannot read it"),
    (["-p", "kappa"], "-p 'kappa': expected NAME:=VALUE"),
])
def test_a_node_refuses_what_it_would_ignore_in_one_line(tmp_path, args, needle):
    require_ros()
    own = tmp_path / "own.yaml"
    own.write_text("rafc_node:\n  ros__parameters:\n    dtt: 0.1\n")
    args = [a.format(own=own) for a in args]
    rc, _, err = run_once(_node("dps_control", "rafc_node", *args), fresh_domain())
    lines = [line for line in err.strip().splitlines() if line.strip()]
    assert rc == 2 and len(lines) == 1 and needle in lines[0], err
    assert lines[0].startswith("rafc_node: ") and "Traceback" not in err


def test_composed_nodes_refuse_unknown_names_too():
    require_ros()
    rc, _, err = run_once([executable("dps_tools", "composed"), "--node", "waypoint_node",
                           "--node", "rafc_node", "--ros-args", "-p", "gamma_factr:=2.0"],
                          fresh_domain())
    lines = err.strip().splitlines()
    assert rc == 2 and lines[-1] == ("rafc_node: unknown parameter 'gamma_factr' (given with "
                                     "-p); the closest valid name is 'gamma_factor'"), err


def test_a_node_takes_mixed_lists_and_leaves_wildcard_names_to_others(tmp_path):
    """M:=[1.0,0,...] (rcl refuses it) runs as floats; /** kappa does not stop the plant."""
    require_ros()
    shared = tmp_path / "shared.yaml"
    shared.write_text("/**:\n  ros__parameters:\n    kappa: 0.4\n")
    folder = tmp_path / "params"
    mixed = "[6362200.0,0,0,0,8302100,0,0,0,3745400000.0]"
    domain = fresh_domain()
    env = dict(ros_env(domain), DPS_PARAMETERS_DIR=str(folder))
    proc = subprocess.Popen(_node("dps_sim", "plant_node", "--params-file", str(shared), "-p",
                                  f"M:={mixed}"), env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60           # a bound for a broken node, not a speed test
    while not (folder / "plant_node.yaml").is_file() and proc.poll() is None \
            and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(0.2)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 0, err
    values = yaml.safe_load((folder / "plant_node.yaml").read_text())["parameters"]
    assert values["M"] == [6362200.0, 0.0, 0.0, 0.0, 8302100.0, 0.0, 0.0, 0.0, 3745400000.0]
    assert "kappa" not in values and "left to the others (wildcard section): kappa" in err


def test_what_each_node_declares_is_what_its_class_says(tmp_path):
    """SuiteNode.parameter_names (run_case's check) equals each component's declarations."""
    require_ros()
    import rclpy
    from rclpy.node import Node
    from rclpy.parameter import Parameter

    from dps_common.node import ROS_PARAMETERS
    from dps_tools.composed import COMPONENTS
    context = rclpy.Context()
    rclpy.init(context=context, args=[], domain_id=fresh_domain())
    try:
        bare = Node("bare", context=context)
        assert set(bare._parameters) == set(ROS_PARAMETERS)
        bare.destroy_node()
        for name, (cls, fixed) in COMPONENTS.items():
            extra = [Parameter("output", value=str(tmp_path / name))] \
                if name == "recorder_node" else []
            node = cls(context=context, parameter_overrides=extra, **fixed)
            try:
                assert set(node._parameters) == cls.parameter_names(**fixed), name
            finally:
                node.close()
                node.destroy_node()
    finally:
        rclpy.shutdown(context=context)


# --------------------------------------------------------------------- run_case (ROS)
def _run_case(out, *args, timeout=600):
    return subprocess.run([RUN_CASE, "--out", str(out), *args], env=ros_env(fresh_domain()),
                          capture_output=True, text=True, timeout=timeout)


@pytest.mark.parametrize("text, needle", [
    ("rafc_nod:\n  ros__parameters:\n    kappa: 0.5\n",
     "section 'rafc_nod' names no node of the suite; the closest is 'rafc_node'"),
    ("rafc_node:\n  ros__parameters:\n    kapa: 0.5\n",
     "section 'rafc_node': unknown parameter 'kapa'; the closest valid name is 'kappa'"),
    ("/**:\n  ros__parameters:\n    dtt: 0.1\n",
     "section '/**': unknown parameter 'dtt'; the closest valid name is 'dt'"),
    ("waypoint_node:\n  ros__parameters:\n    path: case2\n",
     "'path' is set by the run itself on waypoint_node (path:=case1"),
    ("pid_node:\n  ros__parameters:\n    kappa: 0.5\n",
     "section 'pid_node': unknown parameter 'kappa'"),
    ("rafc_node:\n  kappa: 0.5\n", "section 'rafc_node' holds no 'ros__parameters'"),
])
def test_run_case_refuses_a_params_file_before_any_process_starts(tmp_path, text, needle):
    require_ros()
    f = tmp_path / "p.yaml"
    f.write_text(text)
    res = _run_case(tmp_path / "run", "--params", str(f), "--duration", "10", timeout=120)
    assert res.returncode == 2 and len(res.stderr.splitlines()) == 1, res.stderr
    assert res.stderr.startswith(f"run_case.sh: --params {f}: ") and needle in res.stderr
    assert not (tmp_path / "run").exists(), "nothing created"


@pytest.fixture(scope="module", params=["processes", "composed"])
def recorded(request, tmp_path_factory):
    """Run 30 s (too short to score a step) with a --params file; its output."""
    require_ros()
    base = tmp_path_factory.mktemp(f"rec_{request.param}")
    params = base / "p.yaml"
    params.write_text("rafc_node:\n  ros__parameters:\n    kappa: 0.4375\n"
                      "/**:\n  ros__parameters:\n    dt: 0.1\n"
                      "observer_node:\n  ros__parameters:\n    dt: 0.1\n")
    extra = ["--composed"] if request.param == "composed" else []
    out = base / "run"
    res = _run_case(out, "--duration", "30", "--params", str(params), *extra)
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]
    return out, res, params, extra


def test_run_yaml_holds_command_commit_versions_and_every_node(recorded):
    out, res, params, extra = recorded
    run = yaml.safe_load((out / "run.yaml").read_text())
    assert run["command"] == " ".join(["scripts/run_case.sh", "--out", str(out), "--duration",
                                       "30", "--params", str(params), *extra])
    assert re.fullmatch(r"[0-9a-f]{40}", run["git"]["commit"]) and "dirty" in run["git"]
    assert run["versions"]["ros-jazzy-rclpy"] and run["versions"]["numpy"] == np.__version__
    assert run["outcome"] == "finished" and "nodes_not_reported" not in run
    assert list(run["nodes"]) == ["recorder_node", "rafc_node", "waypoint_node", "plant_node"]
    assert run["nodes"]["rafc_node"]["kappa"] == 0.4375, "the --params override"
    assert run["nodes"]["plant_node"]["duration_s"] == 30.0 and \
        run["nodes"]["plant_node"]["seed"] == 0, "run_case's own -p values"
    assert "kappa" not in run["nodes"]["plant_node"]
    assert run["nodes"]["recorder_node"]["output"] == str(out / "bag")
    assert not (out / "logs" / "parameters").exists(), "gathered into run.yaml"
    assert f"run_case: --params {params}: section 'observer_node': observer_node is not a " \
           "node of this run; its parameters are not used" in res.stdout


def test_a_run_too_short_to_score_says_why_and_score_refuses_contradictions(recorded):
    out, res, _, _ = recorded
    why = ("no waypoint step settled in the 30 s run: case 1's first step is scored from "
           "300 s to 600 s")
    assert f"run_case: {why}" in res.stdout and "| paper |" not in res.stdout
    assert json.loads((out / "metrics.json").read_text())["unscored"] == why
    assert why in (out / "metrics.md").read_text()
    score = executable("dps_eval", "score")
    for args, needle in [([], f"score: {out / 'bag'}: {why}"),
                         (["--case", "2"], "score: --case 2 contradicts the bag, which "
                                           "records case 1 (its metadata); leave --case out"),
                         (["--controller", "pid"], "score: --controller pid contradicts the "
                                                   "bag, which records controller rafc")]:
        r = subprocess.run([score, str(out / "bag"), "--out", str(out / "rescored"),
                            "--no-plots", *args], capture_output=True, text=True, timeout=120)
        lines = r.stderr.strip().splitlines()
        assert r.returncode == 2 and len(lines) == 1 and lines[0].startswith(needle), r.stderr


def test_compare_records_its_provenance(tmp_path):
    """The output directory of compare has run.yaml (--core: no ROS needed)."""
    from dps_tools import compare_runs
    out = tmp_path / "cmp"
    assert compare_runs.main(["--core", "--controllers", "pid", "--steps", "20", "--out",
                              str(out)]) == 0
    run = yaml.safe_load((out / "run.yaml").read_text())
    assert run["command"] == f"scripts/compare.sh --core --controllers pid --steps 20 --out {out}"
    assert re.fullmatch(r"[0-9a-f]{40}", run["git"]["commit"]) and run["versions"]["scipy"]
    assert (out / "table.json").is_file()
