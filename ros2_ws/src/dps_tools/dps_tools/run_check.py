"""The parameters a run_case run gives its nodes, checked before any process starts.

``check_run(commands, params_file)`` takes the run's node commands ([(label, ROS node name,
command)], dps_tools.run_case.node_commands) and its ``--params`` file, and refuses in one
line (UsageError) what no node would take, or what would be silently overridden:

- a section naming no node of the suite (the closest name given), a wildcard section
  matching no node of the run, a section without ``ros__parameters``;
- a name no node of the section declares (the closest valid name given); under ``/**`` a
  name that no node of the run declares;
- a name the run sets itself on that node with ``-p`` (seed, duration_s, path, ...: they come
  from run_case's options, and the ``-p`` would win over the file).

What each node declares comes from its class (``SuiteNode.parameter_names``, its settings
classes in dps_common.schema) through the components registry of dps_tools.composed; the
``-p`` rules run_case writes are checked against it too. Returns the notes to print: a
section of a suite node that this run does not start (its names are still checked).
"""
from pathlib import Path

from dps_common import overrides
from dps_common.cli import UsageError

from dps_tools.composed import COMPONENTS

__all__ = ["declared", "check_run"]


def declared(executable):
    """Names of the parameters the suite's node ``executable`` declares."""
    node_class, fixed = COMPONENTS[executable]
    return node_class.parameter_names(**fixed)


def _own_rules(commands):
    """{node: ({valid names}, {name: value} of run_case's -p rules)}; UsageError if bad."""
    nodes = {}
    for _, node, cmd in commands:
        valid = declared(Path(cmd[0]).name)
        rules = dict(overrides.ros_arguments(cmd)[0])
        for name in rules:
            if name not in valid:
                raise UsageError(f"{node}: {overrides.unknown_parameter(name, valid, '-p')}")
        nodes[node] = (valid, rules)
    return nodes


def _section_nodes(section, nodes, where, notes):
    """{node: valid names} a section applies to (its suite node when not in the run)."""
    if overrides.is_wildcard(section):
        matched = {n: v for n, (v, _) in nodes.items() if overrides.section_matches(section, n)}
        if not matched:
            raise UsageError(f"{where}: section '{section}' matches no node of this run "
                             f"({', '.join(nodes)})")
        return matched
    name = section.strip("/")
    if name in nodes:
        return {name: nodes[name][0]}
    if name not in COMPONENTS:
        best = overrides.closest(name, [*nodes, *COMPONENTS])
        raise UsageError(f"{where}: section '{section}' names no node of the suite; the "
                         f"closest is '{best}'")
    notes.append(f"{where}: section '{section}': {name} is not a node of this run; its "
                 "parameters are not used")
    return {name: declared(name)}


def check_run(commands, params_file=None):
    """Check a run's parameters (see the module docstring); return the notes to print."""
    nodes = _own_rules(commands)
    if not params_file:
        return []
    where = f"--params {params_file}"
    try:
        sections = overrides.load_params_file(params_file)
    except overrides.OverrideError as exc:
        raise UsageError(f"--params {exc}") from None
    notes = []
    for section, params in sections.items():
        targets = _section_nodes(section, nodes, where, notes)
        valid = set().union(*targets.values())
        for name in params:
            if name not in valid:
                raise UsageError(f"{where}: section '{section}': "
                                 f"{overrides.unknown_parameter(name, valid)}")
            for node in targets:
                rules = nodes[node][1] if node in nodes else {}
                if name in rules:
                    raise UsageError(f"{where}: section '{section}': '{name}' is set by the "
                                     f"run itself on {node} ({name}:={rules[name]}, from "
                                     "run_case's options), which would override the file")
    return notes
