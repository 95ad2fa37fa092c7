"""ROS parameters derived from the suite's settings dataclasses (dps_common.schema).

``declare_settings(node, cls, prefix)`` declares one ROS parameter per schema field (name
``prefix + field``; nested groups as ``group.field``), with a ParameterDescriptor built from
the field (description with unit, range, read-only unless the field is live), and returns the
validated settings instance. A bad value raises :class:`ParameterError`, one line naming the
parameter and the value; the node runner turns it into exit code 2.

``LiveSettings`` keeps instances in sync while the node runs: a parameter set on a live field
is validated by the same schema (plus the node's own check) and, when valid, applied through
the node's callback before the next step; an invalid one is refused with its reason. Fields
that are not live are declared read-only, so rclpy refuses a set of them.
"""
from __future__ import annotations

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.exceptions import (
    InvalidParameterTypeException,
    InvalidParameterValueException,
    ParameterException,
)

from dps_common import schema

__all__ = ["ParameterError", "declare_settings", "descriptor", "ros_default", "plain",
           "LiveSettings"]


class ParameterError(ValueError):
    """A parameter value the node refuses to start with (message: one line)."""


def ros_default(row: schema.Setting):
    """Return a field's default as a ROS parameter value (vectors as lists, matrices row-major)."""
    d = row.default
    if row.kind == "matrix":
        return [float(v) for v in d.ravel()]
    if row.kind == "vector":
        return [float(v) for v in d]
    return d


def descriptor(row: schema.Setting, name: str | None = None) -> ParameterDescriptor:
    """Build the ParameterDescriptor of a field: description, range, read-only unless live.

    Floating-point kinds take integers too (``duration_s:=120``): dynamically typed, the
    schema converts and checks.
    """
    s = row.spec
    desc = ParameterDescriptor(name=name or row.name, description=row.text,
                               read_only=not s.live,
                               dynamic_typing=row.kind in ("float", "vector", "matrix"))
    lo = s.min if s.min is not None else s.above
    if lo is not None and s.max is not None:
        if row.kind == "int":
            desc.integer_range = [IntegerRange(from_value=int(lo), to_value=int(s.max),
                                               step=0)]
        elif row.kind == "float":
            desc.floating_point_range = [FloatingPointRange(from_value=float(lo),
                                                            to_value=float(s.max), step=0.0)]
    return desc


def plain(value):
    """Convert a ROS parameter value to plain Python (arrays as lists)."""
    if isinstance(value, (list, tuple)) or type(value).__name__ == "array":
        return list(value)
    return value


def _ros_error(prefix, exc: schema.SettingError) -> ParameterError:
    return ParameterError(f"parameter '{prefix}{exc.path}' = "
                          f"{schema.format_value(exc.value)}: {exc.reason}")


def declare_settings(node, cls, prefix: str = ""):
    """Declare every field of settings class ``cls`` on ``node`` (names ``prefix + field``).

    Returns the validated instance built from the parameter values.
    """
    values = {}
    for row in schema.settings(cls):
        name = prefix + row.name
        try:
            param = node.declare_parameter(name, ros_default(row), descriptor(row, name))
        except (InvalidParameterTypeException, InvalidParameterValueException,
                ParameterException) as exc:
            text = " ".join(str(exc).split())
            raise ParameterError(f"parameter '{name}': {text}") from None
        values[row.name] = plain(param.value)
    try:
        return schema.from_mapping(cls, values)
    except schema.SettingError as exc:
        raise _ros_error(prefix, exc) from None


class LiveSettings:
    """Live parameter changes of a node, validated by the schema and applied between steps.

    ``bind(prefix, cls, current, apply, check=None)``: parameters ``prefix + field`` of the
    live fields of ``cls``; ``current()`` returns the instance in use, ``check(new)`` may
    raise ValueError to refuse a valid-looking value the node cannot use, ``apply(new)``
    makes the node use it (called from the executor, so before the next message).
    """

    def __init__(self, node):
        self._groups = []
        self._pending = []
        node.add_on_set_parameters_callback(self._on_set)
        node.add_post_set_parameters_callback(self._on_post_set)

    def bind(self, prefix, cls, current, apply, check=None):
        """Register a settings group (see the class docstring)."""
        names = {r.name for r in schema.settings(cls)}
        self._groups.append((prefix, names, current, apply, check))

    def _on_set(self, params):
        self._pending = []
        for prefix, names, current, apply, check in self._groups:
            changes = {}
            for p in params:
                if p.name.startswith(prefix) and p.name[len(prefix):] in names:
                    changes[p.name[len(prefix):]] = plain(p.value)
            if not changes:
                continue
            try:
                new = schema.updated(current(), changes)
                if check is not None:
                    check(new)
            except schema.SettingError as exc:
                return SetParametersResult(successful=False,
                                           reason=str(_ros_error(prefix, exc)))
            except ValueError as exc:
                return SetParametersResult(successful=False,
                                           reason=" ".join(str(exc).split()))
            self._pending.append((apply, new))
        return SetParametersResult(successful=True)

    def _on_post_set(self, params):
        pending, self._pending = self._pending, []
        for apply, new in pending:
            apply(new)
