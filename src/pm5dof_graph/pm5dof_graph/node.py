"""The base node of the graph and its parameters: declared from ``pm5dof_graph.params.Param``, validated one way.

One validation path: each parameter is declared with the rclpy ``ParameterDescriptor`` its ``Param`` gives (type,
range, read-only), which rclpy enforces at declaration (the params files' values) and on every runtime set; the
one check rclpy has no descriptor for, a value among allowed names, is ``Param.check_choice``, in the node's on-set
callback. A subclass that acts on a runtime change applies it in ``on_parameters_set`` (rclpy's post-set
callback), as rclpy separates validating from applying. The parameters without a default (``REQUIRED``: the
mechanism, friction, gains, scenario, signal) must come from the params files the supervisor hands every node.
"""
from __future__ import annotations

import json

from rclpy.node import Node
from rclpy.parameter import Parameter

from . import codec, exits
from .params import REQUIRED
from .probe import Probe
from .topics import DEFAULT_NAMESPACE, LATCHED, message_class, newest_qos, qos_for, topic_name, type_name


class ParameterError(ValueError):
    """A node parameter has a wrong value; the message names it and what is allowed."""


class GraphNode(Node):
    """A node of the graph: in the namespace ``/pm5dof`` unless remapped (``-r __ns:=/cell2``), without rosout and
    the type-description service (cheaper; the parameter services stay), its parameters declared from ``params``.

    ``self.params`` holds the values at start (dotted names, lists for arrays) and is printed as the node's first
    line (``NAME: parameters {...}``). The protocol ``spin.run_nodes`` drives, with what a node does by default:
    ``poll()`` at 100 Hz until ``done``; ``exit_code`` (``pm5dof_graph.exits``); ``linger`` seconds of serving
    after done; ``on_interrupt()`` at a signal before done; ``settled()`` until its work after a signal is over;
    ``close()`` at the end.
    """

    linger = 0.0

    def poll(self) -> None:
        """Called at 100 Hz until the node is done: start gates, timeouts. Nothing by default."""

    def on_interrupt(self) -> None:
        """A SIGINT or SIGTERM came before the node was done. Nothing by default."""

    def settled(self) -> bool:
        """False while the node still has work after a signal (the recorder writing what reached it)."""
        return True

    def close(self) -> None:
        """The spin is over: release what the node holds. Nothing by default."""

    def __init__(self, graph, name: str):
        super().__init__(name, namespace=DEFAULT_NAMESPACE, enable_rosout=False,
                         parameter_overrides=[Parameter("start_type_description_service", value=False)])
        self.graph, self.row = graph, graph.row(name)  # the table of the graph, handed down; this node's row
        self.declared = {param.name: param for param in graph.parameters(name)}
        self.params = declare_parameters(self, self.declared.values())
        if self.row.plugin_parameters is not None:  # then the parameters of the plug-ins its values choose
            from .params import ConfigError

            try:
                more = graph.plugin_parameters(name, self.params)
            except ConfigError as exc:
                raise ParameterError(f"{name}: {exc}") from exc
            self.declared.update({param.name: param for param in more})
            self.params.update(declare_parameters(self, more))
        print(f"{name}: parameters {json.dumps(self.params, sort_keys=True)}", flush=True)
        self.add_on_set_parameters_callback(self.validate_parameters)
        self.add_post_set_parameters_callback(self.on_parameters_set)
        self.done = False
        self.exit_code = exits.DONE
        self.probe = Probe(name)  # off unless PM5DOF_PROBE is set (benchmarks/loop_cost.py)

    def publisher(self, name: str):
        """A publisher of the topic table's entry ``name``, one of those this node's row publishes, with the QoS
        of the table (``topics.qos_for``)."""
        if name not in self.row.publishes:
            raise ValueError(f"node {self.row.name} publishes {', '.join(self.row.publishes) or 'nothing'}, "
                             f"not {name!r} (the graph's table, pm5dof_loop.graph)")
        return self.create_publisher(message_class(type_name(name)), topic_name(name), qos_for(name))

    def reader(self, name: str, callback, newest: bool = False):
        """A subscription to the topic table's entry ``name``, one of those this node's row reads, its messages
        handed to ``callback`` as CDR bytes (``self.decode``); with the QoS of the table, or with ``newest`` (a
        realtime reader of a stream) only the newest message kept."""
        if name not in self.row.subscribes and name not in self.row.listens:
            raise ValueError(f"node {self.row.name} reads {', '.join(self.row.subscribes) or 'nothing'}, "
                             f"not {name!r} (the graph's table, pm5dof_loop.graph)")
        qos = newest_qos() if newest and name not in LATCHED else qos_for(name)
        return self.create_subscription(message_class(type_name(name)), topic_name(name), callback, qos, raw=True)

    def resolved(self, name: str) -> str:
        """The absolute topic of the table's entry ``name`` as this node resolves it (for messages)."""
        return self.resolve_topic_name(topic_name(name))

    def decode(self, name: str, data: bytes) -> dict:
        """A message of the topic table's entry ``name`` from its CDR bytes (timed as ``decode NAME``)."""
        started = self.probe.start()
        message = codec.decode(type_name(name), data)
        self.probe.stop("decode", name, message.get("sample", -1), started)
        return message

    def send(self, publisher, name: str, fields: dict, sample: int | None = None) -> None:
        """Encode ``fields`` as the topic table's entry ``name`` and publish them (timed as ``encode NAME`` and
        ``publish NAME``, for ``sample``: by default the message's own)."""
        sample = fields["sample"] if sample is None else sample
        started = self.probe.start()
        data = codec.encode(type_name(name), fields)
        started = self.probe.stop("encode", name, sample, started)
        publisher.publish(data)
        self.probe.stop("publish", name, sample, started)

    def validate_parameters(self, parameters):
        return check_choices(self.declared, parameters)

    def on_parameters_set(self, parameters) -> None:
        """Act on parameters already validated and set (rclpy's post-set callback); nothing by default."""


def declare_parameters(node: Node, params) -> dict:
    """Declare ``params`` on ``node`` with their descriptors; return their values, or raise ParameterError.

    rclpy refuses a value of the wrong type (InvalidParameterTypeException) or outside the descriptor's range
    (InvalidParameterValueException); both are reported naming the parameter and what it allows, as is a
    required parameter no params file gave.
    """
    from rclpy.exceptions import (
        InvalidParameterTypeException,
        InvalidParameterValueException,
        ParameterUninitializedException,
    )

    values = {}
    for param in params:
        initial = Parameter.Type(param.parameter_type()) if param.default is REQUIRED else param.default
        try:
            value = node.declare_parameter(param.name, initial, param.descriptor()).value
        except (InvalidParameterTypeException, InvalidParameterValueException) as exc:
            raise ParameterError(f"{node.get_name()}: parameter '{param.name}': {exc}; allowed: "
                                 f"{param.allowed() or getattr(param.kind, '__name__', param.kind)}") from exc
        except ParameterUninitializedException:
            value = None
        if value is None:
            raise ParameterError(f"{node.get_name()}: parameter '{param.name}' was given no value: pass the "
                                 f"config files with --params-file (scripts/run.sh does)")
        if not isinstance(value, (str, bytes)) and hasattr(value, "__len__"):
            value = list(value)
        problem = param.check_choice(value)
        if isinstance(value, float) and value != value:
            problem = f"parameter '{param.name}' is NaN"
        if problem:
            raise ParameterError(f"{node.get_name()}: {problem}")
        values[param.name] = value
    return values


def check_choices(declared: dict, parameters):
    """An on-set-parameters callback body: refuse a name that is not among the allowed ones."""
    from rcl_interfaces.msg import SetParametersResult

    for parameter in parameters:
        param = declared.get(parameter.name)
        problem = param.check_choice(parameter.value) if param is not None else None
        if problem:
            return SetParametersResult(successful=False, reason=problem)
    return SetParametersResult(successful=True)
