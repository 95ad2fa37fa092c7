"""run.yaml of a run directory: where the run comes from and what its nodes ran with.

- ``start(out, command)`` writes DIR/run.yaml before any node starts: the command as a user
  reruns it, the date, machine, git commit and dirty flag and the package versions
  (dps_common.provenance.record);
- ``node_environment(out)``: the environment of the run's node processes: each node writes
  its effective parameters (after every override) to DIR/logs/parameters/<node>.yaml once
  it is constructed (dps_common.node, DPS_PARAMETERS_DIR), in a composed run too;
- ``finish(out, nodes, outcome)`` adds them under ``nodes`` (in start order; a node that
  never got that far is listed under ``nodes_not_reported``) and the run's ``outcome``.

The nodes write their own parameters, rather than the supervisor reading them from their
parameter services, because the plant starts stepping as soon as its readers match: a short
run can be over before a service call is answered, and a record must not depend on timing.
"""
import os
import shutil
from pathlib import Path

import yaml
from dps_common import provenance, yamlio
from dps_common.node import PARAMETERS_DIR_ENV
from dps_common.provenance import RUN_YAML

__all__ = ["start", "node_environment", "finish"]

PARAMETERS_SUBDIR = Path("logs") / "parameters"


def start(out, command):
    """Write ``out``/run.yaml with the provenance of the run; return its content."""
    return provenance.write_record(out, command)


def node_environment(out):
    """Return the environment of the run's node processes (parameters go to ``out``)."""
    return dict(os.environ, **{PARAMETERS_DIR_ENV: str(Path(out) / PARAMETERS_SUBDIR)})


def finish(out, nodes, outcome):
    """Add the nodes' effective parameters and the outcome to ``out``/run.yaml."""
    path = Path(out) / RUN_YAML
    record = yaml.safe_load(path.read_text()) if path.is_file() else {}
    folder = Path(out) / PARAMETERS_SUBDIR
    reported, missing = {}, []
    for node in nodes:
        f = folder / f"{node}.yaml"
        if f.is_file():
            reported[node] = yaml.safe_load(f.read_text())["parameters"]
        else:
            missing.append(node)
    record["outcome"] = outcome
    record["nodes"] = reported
    if missing:
        record["nodes_not_reported"] = missing
    path.write_text(yamlio.dump(record, flat_lists=True))
    shutil.rmtree(folder, ignore_errors=True)
    return record
