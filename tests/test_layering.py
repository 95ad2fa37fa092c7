"""The house's shape: one package per job, imports only downward, no module cycles.

The import graph is built from the sources with ``ast`` (imports inside functions included,
relative imports resolved), so a cycle cannot hide behind a deferred import. The rules:

- a suite package imports only packages of a lower rank (RANKS): dps_common imports no
  suite package; dps_sim, dps_control and dps_bag only dps_common (never each other);
  dps_loop and dps_eval never each other (scores arrays, never runs a loop); dps_studies
  may use both; nothing imports dps_tools (the ROS programs);
- no module cycle, within a package or across;
- no suite import inside a function (a deferred optional dependency is not a suite import);
- rclpy only in the ROS layer: ``*_node.py`` of dps_sim and dps_control, dps_common's node
  contract (node.py, params.py, topics.py) and dps_tools; never in dps_loop, dps_bag,
  dps_eval or dps_studies.

``check(src)`` returns the violations of a source tree; the negative controls run it on
small synthetic trees that break each rule.
"""
import ast
from pathlib import Path

import pytest

from srcpath import SRC

#: package -> rank; a package may import only packages of a strictly lower rank
RANKS = {"dps_common": 0, "dps_sim": 1, "dps_control": 1, "dps_bag": 1, "dps_loop": 2,
         "dps_eval": 2, "dps_studies": 3, "dps_tools": 4}
#: modules of the ROS layer below dps_tools that may import rclpy
ROS_COMMON = {"dps_common.node", "dps_common.params", "dps_common.topics"}
ROS_FREE = ("dps_loop", "dps_bag", "dps_eval", "dps_studies")


def modules(src):
    """{dotted module name: path} of every package under ``src`` (ros2_ws/src layout)."""
    out = {}
    for pkgdir in sorted(Path(src).iterdir()):
        inner = pkgdir / pkgdir.name
        if not (pkgdir / "setup.py").is_file() or not inner.is_dir():
            continue
        for f in sorted(inner.rglob("*.py")):
            parts = f.relative_to(pkgdir).with_suffix("").parts
            name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
            out[name] = f
    return out


def imports(name, path):
    """Return [(imported module or name, lineno, inside_function)] of one module."""
    tree = ast.parse(path.read_text(), str(path))
    inside = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            inside.update(id(n) for n in ast.walk(node) if n is not node)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = package.split(".")
                parts = parts[:len(parts) - node.level + 1]
                base = ".".join(parts + ([node.module] if node.module else []))
            targets = [base] + [f"{base}.{a.name}" for a in node.names]
        else:
            continue
        out += [(t, node.lineno, id(node) in inside) for t in targets]
    return out


def _cycles(graph):
    """Strongly connected components with more than one module (Tarjan, iterative)."""
    index, low, on, stack, out, counter = {}, {}, set(), [], [], [0]
    for root in graph:
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = counter[0]
        counter[0] += 1
        stack.append(root)
        on.add(root)
        while work:
            v, it = work[-1]
            w = next(it, None)
            if w is not None:
                if w not in index:
                    index[w] = low[w] = counter[0]
                    counter[0] += 1
                    stack.append(w)
                    on.add(w)
                    work.append((w, iter(sorted(graph[w]))))
                elif w in on:
                    low[v] = min(low[v], index[w])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[v])
            if low[v] == index[v]:
                comp = []
                while True:
                    w = stack.pop()
                    on.discard(w)
                    comp.append(w)
                    if w == v:
                        break
                if len(comp) > 1:
                    out.append(sorted(comp))
    return out


def check(src):
    """Return the rule violations of the source tree ``src`` (one line each)."""
    mods = modules(src)
    graph = {m: set() for m in mods}
    problems = []
    for m, path in mods.items():
        pkg = m.split(".")[0]
        for target, line, local in imports(m, path):
            root = target.split(".")[0]
            where = f"{path.relative_to(src)}:{line}"
            if root == "rclpy" and pkg != "dps_tools" and m not in ROS_COMMON and not (
                    pkg in ("dps_sim", "dps_control") and m.endswith("_node")):
                problems.append(f"{where}: {m} imports rclpy (only the ROS layer may)")
            if target not in mods or target == m:
                continue
            graph[m].add(target)
            if local:
                problems.append(f"{where}: {m} imports {target} inside a function")
            if root != pkg and RANKS.get(root, 99) >= RANKS.get(pkg, -1):
                problems.append(f"{where}: {m} imports {target}: {pkg} (rank "
                                f"{RANKS.get(pkg)}) may only import lower-ranked packages")
    for comp in _cycles(graph):
        problems.append(f"module cycle: {' -> '.join(comp)}")
    unranked = sorted({m.split(".")[0] for m in mods} - set(RANKS))
    problems += [f"package {p} has no rank in RANKS" for p in unranked]
    return problems


def test_the_suite_imports_only_downward_without_cycles():
    problems = check(SRC)
    assert not problems, "\n".join(problems)


def test_every_package_is_ranked_and_the_graph_is_not_empty():
    mods = modules(SRC)
    assert {m.split(".")[0] for m in mods} == set(RANKS)
    edges = sum(1 for m, p in mods.items() for t, _, _ in imports(m, p) if t in mods)
    assert edges > 100, f"only {edges} suite imports found: the scan missed the sources"


def _tree(tmp_path, files):
    for rel, text in files.items():
        f = tmp_path / rel
        f.parent.mkdir(parents=True, exist_ok=True)
        f.write_text(text)
    for pkg in {Path(rel).parts[0] for rel in files}:
        (tmp_path / pkg / "setup.py").write_text("")
        (tmp_path / pkg / pkg / "__init__.py").touch()
    return tmp_path


@pytest.mark.parametrize("files,needle", [
    ({"dps_eval/dps_eval/a.py": "from dps_eval import b\n",
      "dps_eval/dps_eval/b.py": "def f():\n    from dps_eval import a\n"},
     "module cycle: dps_eval.a -> dps_eval.b"),
    ({"dps_sim/dps_sim/a.py": "import dps_control.b\n",
      "dps_control/dps_control/b.py": ""}, "dps_sim (rank 1) may only import"),
    ({"dps_common/dps_common/a.py": "from dps_loop.c import x\n",
      "dps_loop/dps_loop/c.py": "x = 1\n"}, "dps_common (rank 0) may only import"),
    ({"dps_eval/dps_eval/a.py": "def f():\n    from dps_common import b\n",
      "dps_common/dps_common/b.py": ""}, "imports dps_common.b inside a function"),
    ({"dps_eval/dps_eval/a.py": "import rclpy\n"}, "imports rclpy"),
    ({"dps_control/dps_control/core.py": "from rclpy.node import Node\n"}, "imports rclpy"),
    ({"dps_extra/dps_extra/a.py": ""}, "package dps_extra has no rank"),
])
def test_the_check_flags_each_broken_rule(tmp_path, files, needle):
    problems = check(_tree(tmp_path, files))
    assert any(needle in p for p in problems), problems


def test_the_check_passes_a_clean_tree_and_the_ros_layer(tmp_path):
    src = _tree(tmp_path, {
        "dps_common/dps_common/a.py": "import numpy\n",
        "dps_control/dps_control/law.py": "from dps_common import a\n",
        "dps_control/dps_control/law_node.py": "import rclpy\nfrom dps_control import law\n",
        "dps_tools/dps_tools/run.py": "import rclpy\nfrom dps_control.law_node import x\n"})
    assert check(src) == []
