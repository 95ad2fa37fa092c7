"""Parameter overrides a user gives a node, checked against what it declares (pure: PyYAML).

- ``ros_arguments(argv)``: the ``-p NAME:=VALUE`` rules and ``--params-file`` paths of the
  ROS arguments (``--ros-args ... [--]``) of a command line;
- ``load_params_file(path)``: a ROS parameter file as ``{section: {name: value}}`` (nested
  mappings flattened to dotted names, as rcl reads them); OverrideError (one line);
- ``is_wildcard(section)``, ``section_matches(section, node_name)``: which nodes a section
  applies to (``/**``, ``/*``, ``name`` or ``/name``);
- ``origins(argv, node_name)``: where each override of a node came from (``-p``, or a section
  of a file), and which names came only from wildcard sections (meant for other nodes too);
- ``closest(name, names)``, ``unknown_parameter(name, names)``: the one-line refusal, naming
  the closest valid name (difflib);
- ``float_lists(argv, workdir)``: the command line with every list mixing integers and floats
  (``M:=[1.0,0,...]``, which rcl refuses) written as a list of floats, in ``-p`` rules and in
  params files (a corrected copy in ``workdir``).
"""
import difflib
import re
from pathlib import Path

import yaml

from dps_common import yamlio

__all__ = ["OverrideError", "ros_arguments", "load_params_file", "is_wildcard",
           "section_matches", "origins", "closest", "unknown_parameter", "float_lists"]

#: ROS arguments that take a value (everything else after --ros-args is a flag)
_WITH_VALUE = {"-p", "--param", "--params-file", "-r", "--remap", "--log-level",
               "--log-config-file", "-e", "--enclave", "--log-file-name"}


class OverrideError(ValueError):
    """A parameter file or rule that cannot be used (message: one line)."""


class _Loader(yaml.SafeLoader):
    """SafeLoader reading numbers as rcl does: ``6.3622e6`` is a float (YAML 1.1: a string)."""


_Loader.add_implicit_resolver("tag:yaml.org,2002:float",
                              re.compile(r"^[-+]?[0-9]+(?:\.[0-9]*)?[eE][-+]?[0-9]+$"),
                              list("-+0123456789"))


def _load(path):
    return yaml.load(Path(path).read_text(), Loader=_Loader)  # noqa: S506 (a SafeLoader)


def ros_arguments(argv):
    """Return ([(name, value text)] of the -p rules, [params file paths]) of ``argv``.

    Only what follows ``--ros-args`` (up to ``--``) counts; a node-prefixed rule
    (``-p node:name:=value``) keeps its plain name; a rule without ``:=`` has value None.
    """
    rules, files, inside, i = [], [], False, 0
    argv = list(argv)
    while i < len(argv):
        a = argv[i]
        if a == "--ros-args":
            inside = True
        elif a == "--":
            inside = False
        elif inside and a in _WITH_VALUE and i + 1 < len(argv):
            i += 1
            if a in ("-p", "--param"):
                name, sep, value = argv[i].partition(":=")
                rules.append((name.rpartition(":")[2], value if sep else None))
            elif a == "--params-file":
                files.append(argv[i])
        i += 1
    return rules, files


def _flatten(mapping, prefix=""):
    out = {}
    for key, value in mapping.items():
        if isinstance(value, dict):
            out.update(_flatten(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


def load_params_file(path):
    """Return ``{section: {dotted name: value}}`` of a ROS parameter file; OverrideError."""
    try:
        data = _load(path)
    except OSError as exc:
        raise OverrideError(f"{path}: cannot read it ({exc.strerror})") from None
    except yaml.YAMLError as exc:
        raise OverrideError(f"{path}: not YAML ({' '.join(str(exc).split())})") from None
    if not isinstance(data, dict):
        raise OverrideError(f"{path}: expected node sections (name: {{ros__parameters: "
                            f"...}}), got {type(data).__name__}")
    out = {}
    for section, body in data.items():
        params = body.get("ros__parameters") if isinstance(body, dict) else None
        if not isinstance(params, dict):
            raise OverrideError(f"{path}: section '{section}' holds no 'ros__parameters' "
                                "mapping")
        out[str(section)] = _flatten(params)
    return out


def is_wildcard(section):
    """Return True for a section naming nodes by a pattern (``/**``, ``/*``, ``/**/x``)."""
    return "*" in section


def section_matches(section, node_name):
    """Return True when ``section`` applies to the node ``node_name`` (no namespace)."""
    pattern = "/" + section.strip("/")
    if not is_wildcard(section):
        return pattern == "/" + node_name
    regex = "".join(".*" if part == "**" else "[^/]*" if part == "*" else re.escape(part)
                    for part in re.split(r"(\*\*|\*)", pattern))
    return re.fullmatch(regex, "/" + node_name) is not None or pattern == "/**"


def origins(argv, node_name):
    """Return ({name: where it was given}, {names given only in wildcard sections}).

    ``where`` reads "-p" or "section 'S' of FILE". A file that cannot be read is skipped
    (rcl has refused it before a node exists).
    """
    rules, files = ros_arguments(argv)
    where = {name: "-p" for name, _ in rules}
    own, wild = set(where), set()
    for f in files:
        try:
            sections = load_params_file(f)
        except OverrideError:
            continue
        for section, params in sections.items():
            if not section_matches(section, node_name):
                continue
            mine = not is_wildcard(section)
            for name in params:
                (own if mine else wild).add(name)
                if mine or name not in where:
                    where[name] = f"section '{section}' of {f}"
    return where, wild - own


def closest(name, names):
    """Return the valid name closest to ``name`` (difflib), None when there is none."""
    names = sorted(names)
    best = difflib.get_close_matches(name, names, n=1, cutoff=0.0)
    return best[0] if best else None


def unknown_parameter(name, names, where=None):
    """Return the one-line refusal of unknown parameter ``name`` (``names``: valid)."""
    best = closest(name, names)
    hint = f"; the closest valid name is '{best}'" if best else ""
    given = f" (given with {where})" if where == "-p" else f" (in {where})" if where else ""
    return f"unknown parameter '{name}'{given}{hint}"


def _is_mixed(value):
    if not isinstance(value, list) or not value:
        return False
    kinds = {type(v) for v in value}
    return kinds == {int, float}


def _floats(value):
    return [float(v) for v in value]


def _fix_file(path, workdir, index):
    """Return a corrected copy of params file ``path`` in ``workdir``, or None if none needed."""
    try:
        data = _load(path)
    except (OSError, yaml.YAMLError):
        return None      # rcl gives its own error

    changed = []

    def walk(node):
        if isinstance(node, dict):
            for key, value in node.items():
                if _is_mixed(value):
                    node[key] = _floats(value)
                    changed.append(key)
                else:
                    walk(value)
    walk(data)
    if not changed:
        return None
    workdir.mkdir(parents=True, exist_ok=True)
    copy = Path(workdir) / f"{index}_{Path(path).name}"
    copy.write_text(yamlio.dump(data))
    return str(copy)


def float_lists(argv, workdir):
    """Return ``argv`` with the lists mixing integers and floats made float lists.

    ``-p M:=[1.0,0,0]`` becomes ``-p M:=[1.0,0.0,0.0]``; a ``--params-file`` holding such a
    list is replaced by a corrected copy written in ``workdir`` (created when needed).
    Anything else is passed as it was (rcl reports its own errors).
    """
    out, inside = [], False
    argv = list(argv)
    i = 0
    while i < len(argv):
        a = argv[i]
        out.append(a)
        if a == "--ros-args":
            inside = True
        elif a == "--":
            inside = False
        elif inside and a in _WITH_VALUE and i + 1 < len(argv):
            i += 1
            value = argv[i]
            if a in ("-p", "--param"):
                name, sep, text = value.partition(":=")
                try:
                    parsed = yaml.load(text, Loader=_Loader) if sep else None  # noqa: S506
                except yaml.YAMLError:
                    parsed = None
                if _is_mixed(parsed):
                    value = f"{name}:=[{','.join(repr(v) for v in _floats(parsed))}]"
            elif a == "--params-file":
                value = _fix_file(value, Path(workdir), i) or value
            out.append(value)
        i += 1
    return out
