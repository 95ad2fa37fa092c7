"""The registry of the suite's control laws: one entry per law (stdlib only).

``LAWS`` maps a law's name to ``"module:Class"`` of its controller class, in the order of
every table (the paper's laws in its column order, then the extra baseline). Everything
else derives from it: the executables ``<name>_node`` (setup.py), the composed components,
the default controllers of compare and results, the order of the tables. It is plain data
so that setup.py and the scripts' ``--help`` read it without numpy; dps_control.plugins
loads the classes (and a law of your own, named ``module:Class``).
"""

__all__ = ["LAWS", "node_name"]

LAWS = {
    "rafc": "dps_control.kernel_laws:RAFCController",
    "afc": "dps_control.kernel_laws:AFCController",
    "mcf": "dps_control.kernel_laws:MCFController",
    "fuzzy": "dps_control.kernel_laws:FuzzyController",
    "pid": "dps_control.kernel_laws:PIDController",
}


def node_name(law):
    """Name of the executable and ROS node of a registered law (``rafc`` -> ``rafc_node``)."""
    return f"{law}_node"
