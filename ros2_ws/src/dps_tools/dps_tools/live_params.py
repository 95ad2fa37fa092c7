"""The running nodes' ROS parameters as the live view's Parameters (rclpy).

    bridge = ParameterBridge(node)          # node: the foxglove node (its context, its name)
    bridge.get(names) / bridge.set(params)  -> (foxglove.Parameter list, refusals)
    bridge.subscribe(names) / unsubscribe(names); bridge.on_event(ParameterEvent) -> values

Names are ``<node>.<parameter>`` with the node's fully qualified name, e.g.
``/rafc_node.kappa`` (the convention of Foxglove's ROS 2 bridge); ``get([])`` lists every
parameter of every node in the graph that has parameter services. A set goes to the node's
``set_parameters`` service, so the node validates it as any ``ros2 param set`` (the suite's
schema, dps_common.params): a number is converted to the parameter's ROS type (1 for a double
becomes 1.0), anything else is passed as given. A refused set keeps the node's value and
gives the refusal ``/rafc_node.kappa = -1: <the node's one-line reason>``. Changes reach
subscribed clients from ``/parameter_events`` (``on_event``), i.e. only what a node applied.

Service calls run on a helper node of the same context with its own executor, in the calling
(server) thread, one at a time, each bounded by CALL_TIMEOUT_S.
"""
import threading

import foxglove
from rcl_interfaces.msg import Parameter as RosParameter
from rcl_interfaces.msg import ParameterType, ParameterValue
from rcl_interfaces.srv import GetParameters, ListParameters, SetParameters
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

CALL_TIMEOUT_S = 5.0

_FIELDS = {ParameterType.PARAMETER_BOOL: "bool_value",
           ParameterType.PARAMETER_INTEGER: "integer_value",
           ParameterType.PARAMETER_DOUBLE: "double_value",
           ParameterType.PARAMETER_STRING: "string_value",
           ParameterType.PARAMETER_BYTE_ARRAY: "byte_array_value",
           ParameterType.PARAMETER_BOOL_ARRAY: "bool_array_value",
           ParameterType.PARAMETER_INTEGER_ARRAY: "integer_array_value",
           ParameterType.PARAMETER_DOUBLE_ARRAY: "double_array_value",
           ParameterType.PARAMETER_STRING_ARRAY: "string_array_value"}
_HINTS = {ParameterType.PARAMETER_DOUBLE: foxglove.ParameterType.Float64,
          ParameterType.PARAMETER_DOUBLE_ARRAY: foxglove.ParameterType.Float64Array,
          ParameterType.PARAMETER_BYTE_ARRAY: foxglove.ParameterType.ByteArray}


def native(value):
    """Return the plain Python value of a ParameterValue (None when not set)."""
    field = _FIELDS.get(value.type)
    if field is None:
        return None
    v = getattr(value, field)
    if value.type == ParameterType.PARAMETER_BYTE_ARRAY:
        return bytes(b if isinstance(b, int) else ord(b) for b in v)
    return list(v) if value.type in (ParameterType.PARAMETER_BOOL_ARRAY,
                                     ParameterType.PARAMETER_INTEGER_ARRAY,
                                     ParameterType.PARAMETER_DOUBLE_ARRAY,
                                     ParameterType.PARAMETER_STRING_ARRAY) else v


def to_foxglove(name, value):
    """Return foxglove.Parameter ``name`` of a ParameterValue (hints keep doubles doubles)."""
    v = native(value)
    if v is None:
        return foxglove.Parameter(name)
    if value.type == ParameterType.PARAMETER_DOUBLE_ARRAY:
        v = [float(x) for x in v]
    return foxglove.Parameter(name, value=v, type=_HINTS.get(value.type))


def _number(x):
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def to_ros(value, ros_type):
    """Return the ParameterValue of a client's ``value`` for a ``ros_type`` parameter."""
    out = ParameterValue()
    if ros_type == ParameterType.PARAMETER_DOUBLE and _number(value):
        value = float(value)
    elif ros_type == ParameterType.PARAMETER_INTEGER and _number(value) and \
            float(value).is_integer():
        value = int(value)
    elif ros_type == ParameterType.PARAMETER_DOUBLE_ARRAY and isinstance(value, list) and \
            all(_number(x) for x in value):
        value = [float(x) for x in value]
    kind = _kind(value)
    if kind is None:
        raise ValueError(f"{value!r} is not a ROS parameter value")
    out.type = kind
    setattr(out, _FIELDS[kind], value)
    return out


def _kind(value):
    """Return the ParameterType of a plain value (None when it has none)."""
    for py, kind in ((bool, ParameterType.PARAMETER_BOOL), (int, ParameterType.PARAMETER_INTEGER),
                     (float, ParameterType.PARAMETER_DOUBLE),
                     (str, ParameterType.PARAMETER_STRING),
                     (bytes, ParameterType.PARAMETER_BYTE_ARRAY)):
        if isinstance(value, py):
            return kind
    if isinstance(value, list) and value:
        kinds = {_kind(x) for x in value}
        arrays = {ParameterType.PARAMETER_BOOL: ParameterType.PARAMETER_BOOL_ARRAY,
                  ParameterType.PARAMETER_INTEGER: ParameterType.PARAMETER_INTEGER_ARRAY,
                  ParameterType.PARAMETER_DOUBLE: ParameterType.PARAMETER_DOUBLE_ARRAY,
                  ParameterType.PARAMETER_STRING: ParameterType.PARAMETER_STRING_ARRAY}
        return arrays.get(kinds.pop()) if len(kinds) == 1 else None
    return None


def split_name(name):
    """'/rafc_node.kappa' -> ('/rafc_node', 'kappa'); node names hold no dots."""
    fqn, dot, param = name.partition(".")
    if not dot or not fqn.startswith("/") or not param:
        raise ValueError(f"parameter name {name!r}: expected /<node>.<parameter>")
    return fqn, param


class ParameterBridge:
    """The nodes' parameters through their parameter services (see the module docstring)."""

    def __init__(self, node):
        self.own = node.get_fully_qualified_name()
        self.helper = Node(node.get_name() + "_parameters", context=node.context,
                           start_parameter_services=False, use_global_arguments=False)
        self.executor = SingleThreadedExecutor(context=node.context)
        self.executor.add_node(self.helper)
        self._clients = {}
        self._types = {}           # (node, parameter) -> ParameterType of its last value
        self._subscribed = set()
        self._lock = threading.Lock()

    def close(self):
        """Destroy the helper node."""
        self.executor.shutdown()
        self.helper.destroy_node()

    # -- the graph and the services
    def nodes(self):
        """Return the nodes with parameter services (fully qualified), not the bridge's own."""
        out = []
        for name, ns in self.helper.get_node_names_and_namespaces():
            fqn = ns.rstrip("/") + "/" + name
            if fqn in (self.own, self.helper.get_fully_qualified_name()):
                continue
            services = self.helper.get_service_names_and_types_by_node(name, ns)
            if any(s == fqn + "/list_parameters" for s, _ in services):
                out.append(fqn)
        return sorted(out)

    def _call(self, fqn, srv, suffix, request):
        key = (fqn, suffix)
        client = self._clients.get(key)
        if client is None:
            client = self._clients[key] = self.helper.create_client(srv, fqn + "/" + suffix)
        if not client.wait_for_service(timeout_sec=CALL_TIMEOUT_S):
            raise TimeoutError(f"{fqn}: no {suffix} service")
        future = client.call_async(request)
        self.executor.spin_until_future_complete(future, timeout_sec=CALL_TIMEOUT_S)
        if not future.done():
            client.remove_pending_request(future)
            raise TimeoutError(f"{fqn}: {suffix} did not answer within {CALL_TIMEOUT_S:g} s")
        return future.result()

    def _values(self, fqn, names):
        req = GetParameters.Request(names=names)
        values = self._call(fqn, GetParameters, "get_parameters", req).values
        for n, v in zip(names, values):
            self._types[(fqn, n)] = v.type
        return [to_foxglove(f"{fqn}.{n}", v) for n, v in zip(names, values)]

    def _all(self, fqn):
        req = ListParameters.Request(prefixes=[], depth=0)
        names = sorted(self._call(fqn, ListParameters, "list_parameters", req).result.names)
        return self._values(fqn, names) if names else []

    # -- the server's requests
    def get(self, names):
        """Return the values of ``names`` (every parameter of every node for []), refusals."""
        out, refusals = [], []
        with self._lock:
            try:
                if not names:
                    for fqn in self.nodes():
                        out += self._all(fqn)
                    return out, refusals
                by_node = {}
                for name in names:
                    fqn, param = split_name(name)
                    by_node.setdefault(fqn, []).append(param)
                for fqn, params in by_node.items():
                    out += self._values(fqn, params)
            except (TimeoutError, ValueError) as exc:
                refusals.append(f"parameters: {exc}")
        return out, refusals

    def set(self, parameters):
        """Set each on its node; (the nodes' values after it, refusals)."""
        out, refusals = [], []
        with self._lock:
            for p in parameters:
                try:
                    fqn, name = split_name(p.name)
                    if (fqn, name) not in self._types:
                        self._values(fqn, [name])
                    value = to_ros(p.get_value(), self._types[(fqn, name)])
                    req = SetParameters.Request(parameters=[RosParameter(name=name,
                                                                         value=value)])
                    result = self._call(fqn, SetParameters, "set_parameters", req).results[0]
                    if not result.successful:
                        reason = " ".join(result.reason.split()) or "refused"
                        refusals.append(f"{p.name} = {p.get_value()!r}: {reason}")
                    out += self._values(fqn, [name])
                except (TimeoutError, ValueError) as exc:
                    refusals.append(f"{p.name}: {' '.join(str(exc).split())}")
        return out, refusals

    def subscribe(self, names):
        """Follow these names' changes."""
        with self._lock:
            self._subscribed.update(names)

    def unsubscribe(self, names):
        """Stop following these names."""
        with self._lock:
            self._subscribed.difference_update(names)

    def on_event(self, event):
        """Return the foxglove.Parameter values of a /parameter_events message clients follow."""
        out = []
        with self._lock:
            for p in list(event.new_parameters) + list(event.changed_parameters):
                self._types[(event.node, p.name)] = p.value.type
                name = f"{event.node}.{p.name}"
                if name in self._subscribed:
                    out.append(to_foxglove(name, p.value))
        return out
