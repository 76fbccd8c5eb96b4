"""Conventions of the pm5dof node graph: topics, QoS, lean nodes, the start handshake, the spin loop.

Every node of the graph imports this; nothing here computes anything of the model.

Start handshake: each node publishes its name on ``/pm5dof/ready`` (latched) once the topics it needs are
matched; the plant starts sample 0 only when every node it waits for has said so. Without it the first
samples could go to subscribers that are not matched yet.
"""
from __future__ import annotations

import time

import rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

NAMESPACE = "/pm5dof"
TOPICS = {
    # name: (topic, ROS type)
    "reference": ("/pm5dof/reference", "pm5dof_msgs/msg/TaskReference"),
    "leg_state": ("/pm5dof/leg_state", "pm5dof_msgs/msg/LegState"),
    "estimate": ("/pm5dof/estimate", "pm5dof_msgs/msg/TaskState"),
    "truth": ("/pm5dof/truth", "pm5dof_msgs/msg/TaskState"),
    "command": ("/pm5dof/command", "pm5dof_msgs/msg/LegForce"),
    "plant_input": ("/pm5dof/plant_input", "pm5dof_msgs/msg/PlantInput"),
    "diagnostics": ("/pm5dof/diagnostics", "pm5dof_msgs/msg/PlantDiagnostics"),
    "clock": ("/clock", "rosgraph_msgs/msg/Clock"),
}
READY_TOPIC = "/pm5dof/ready"
RECORDED = tuple(TOPICS)  # the recorder writes every topic of the graph

# Streams: reliable, and deep enough that a reader lagging by seconds loses nothing (the recorder; the FK
# node while a law that does not wait for it lets the plant run ahead). Measured: best effort on the loop
# was no faster here and would need a resend path.
STREAM_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10000, reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE)
# Realtime mode: the loop's readers keep only the newest sample (a late one is worth nothing).
NEWEST_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE)
# Latched: the last messages reach late joiners (the handshake, diagnostics).
LATCHED_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)


def qos_for(name: str) -> QoSProfile:
    return LATCHED_QOS if name == "diagnostics" else STREAM_QOS


def message_class(type_name: str):
    """The Python class of a ROS type name like ``pm5dof_msgs/msg/LegState``."""
    package, _, name = type_name.split("/")
    module = __import__(f"{package}.msg", fromlist=[name])
    return getattr(module, name)


class GraphNode(Node):
    """A node of the graph: without rosout and the type-description service (cheaper; the parameter services
    stay), its parameters declared from ``specs`` with descriptors and checked on every runtime set.

    ``self.params`` holds the values at start; ``done`` and ``exit_code`` are what ``run_nodes`` watches.
    A subclass that accepts runtime changes overrides ``on_set_parameters`` (calling this one first).
    ``specs`` may be a function of the node, for defaults that depend on another parameter.
    """

    def __init__(self, name: str, specs):
        super().__init__(name, enable_rosout=False,
                         parameter_overrides=[Parameter("start_type_description_service", value=False)])
        self.specs = tuple(specs(self) if callable(specs) else specs)
        self.params = declare_parameters(self, self.specs)
        self.add_on_set_parameters_callback(self.on_set_parameters)
        self.done = False
        self.exit_code = 0

    def on_set_parameters(self, parameters):
        return check_runtime_update(self.specs, parameters)


def make_executor():
    """rclpy's EventsExecutor (about 3x the single-threaded executor's rate here).

    rclpy 7.1.6: its ``spin()`` without a timeout never dispatches; ``run_nodes`` spins with a timeout.
    """
    from rclpy.experimental import EventsExecutor

    return EventsExecutor()


class Readiness:
    """Announce this node's readiness, and (for the plant) collect the others'."""

    def __init__(self, node: Node):
        from std_msgs.msg import String

        self._node = node
        self._string = String
        self._publisher = node.create_publisher(String, READY_TOPIC, LATCHED_QOS)
        self.ready_nodes: set[str] = set()
        node.create_subscription(String, READY_TOPIC, lambda msg: self.ready_nodes.add(msg.data), LATCHED_QOS)

    def announce(self) -> None:
        self._publisher.publish(self._string(data=self._node.get_name()))


def graph_shortfall(node: Node, publishers: dict[str, int] | None = None,
                    subscribers: dict[str, int] | None = None) -> list[str]:
    """The topics that have fewer publishers / subscribers than required (empty when all are there)."""
    short = [f"{t} (publishers {node.count_publishers(t)}/{n})" for t, n in (publishers or {}).items()
             if node.count_publishers(t) < n]
    short += [f"{t} (subscribers {node.count_subscribers(t)}/{n})" for t, n in (subscribers or {}).items()
              if node.count_subscribers(t) < n]
    return short


class StartGate:
    """Poll until the graph has what a node needs; then announce readiness once. Times out with a clear message."""

    def __init__(self, node: Node, readiness: Readiness, publishers=None, subscribers=None, nodes=(),
                 timeout: float = 30.0):
        self.node, self.readiness = node, readiness
        self.publishers, self.subscribers, self.nodes = publishers or {}, subscribers or {}, tuple(nodes)
        self.deadline = time.monotonic() + timeout
        self.timeout = timeout
        self.open = False

    def poll(self) -> bool:
        """True once everything is there (and readiness has been announced)."""
        if self.open:
            return True
        short = graph_shortfall(self.node, self.publishers, self.subscribers)
        short += [f"node '{n}' to report ready" for n in self.nodes if n not in self.readiness.ready_nodes]
        if not short:
            self.open = True
            self.readiness.announce()
            return True
        if time.monotonic() > self.deadline:
            raise TimeoutError(f"{self.node.get_name()}: after {self.timeout:g} s still waiting for " + ", ".join(short))
        return False


# ----------------------------------------------------------------------------- parameters
class ParameterError(ValueError):
    """A node parameter has a wrong value; the message names it and what is allowed."""


class ParamSpec:
    """One declared node parameter: default, description, and what values it allows."""

    def __init__(self, name, default, description, choices=None, minimum=None, maximum=None, read_only=True):
        self.name, self.default, self.description = name, default, description
        self.choices, self.minimum, self.maximum, self.read_only = choices, minimum, maximum, read_only

    def descriptor(self):
        from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor

        allowed = self.allowed()
        descriptor = ParameterDescriptor(name=self.name, description=self.description,
                                         additional_constraints=allowed, read_only=self.read_only)
        if isinstance(self.default, bool) or (self.minimum is None and self.maximum is None):
            return descriptor
        if isinstance(self.default, int):
            descriptor.integer_range = [IntegerRange(from_value=int(self.minimum if self.minimum is not None else -2**62),
                                                     to_value=int(self.maximum if self.maximum is not None else 2**62), step=0)]
        elif isinstance(self.default, float):
            descriptor.floating_point_range = [FloatingPointRange(
                from_value=float(self.minimum if self.minimum is not None else -1e300),
                to_value=float(self.maximum if self.maximum is not None else 1e300), step=0.0)]
        return descriptor

    def allowed(self) -> str:
        if self.choices:
            return "one of " + ", ".join(map(str, self.choices))
        if self.minimum is not None and self.maximum is not None:
            return f"from {self.minimum} to {self.maximum}"
        if self.minimum is not None:
            return f">= {self.minimum}"
        if self.maximum is not None:
            return f"<= {self.maximum}"
        return ""

    def check(self, value):
        """Return None if ``value`` is allowed, else the reason."""
        if self.choices and value not in self.choices:
            return f"parameter '{self.name}' = {value!r} is not {self.allowed()}"
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            if value != value or (self.minimum is not None and value < self.minimum) or \
                    (self.maximum is not None and value > self.maximum):
                return f"parameter '{self.name}' = {value!r} is out of range: must be {self.allowed()}"
        return None


# Parameters that several nodes share, declared once here.
START_TIMEOUT = ParamSpec("start_timeout", 60.0, "seconds to wait for the graph at start", minimum=0.1, maximum=600.0)
WITH_RECORDER = ParamSpec("with_recorder", True, "wait for the recorder to subscribe before reporting ready")
MECHANISM_CONFIG = ParamSpec("mechanism_config", "", "path of a mechanism params file; empty: config/mechanism.yaml")


def mode_spec(description: str) -> ParamSpec:
    return ParamSpec("mode", "lockstep", description, choices=("lockstep", "realtime"))


def declare_parameters(node: Node, specs) -> dict:
    """Declare ``specs`` on ``node`` with descriptors; return their values, or raise ParameterError.

    A value of the wrong type given at start is refused by rclpy itself (InvalidParameterTypeException) and
    reported the same way. At runtime a set of a read-only parameter is refused by rclpy; the others are
    checked by ``check_runtime_update``, which the node registers with ``add_on_set_parameters_callback``.
    """
    from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException

    values = {}
    for spec in specs:
        try:
            value = node.declare_parameter(spec.name, spec.default, spec.descriptor()).value
        except (InvalidParameterTypeException, InvalidParameterValueException) as exc:
            raise ParameterError(f"{node.get_name()}: parameter '{spec.name}': {exc}; allowed: "
                                 f"{spec.allowed() or type(spec.default).__name__}") from exc
        problem = spec.check(value)
        if problem:
            raise ParameterError(f"{node.get_name()}: {problem}")
        values[spec.name] = value
    return values


def check_runtime_update(specs, parameters):
    """An on-set-parameters callback body: refuse values ``specs`` do not allow, naming them."""
    from rcl_interfaces.msg import SetParametersResult

    by_name = {spec.name: spec for spec in specs}
    for parameter in parameters:
        spec = by_name.get(parameter.name)
        if spec is None:
            continue
        problem = spec.check(parameter.value)
        if problem:
            return SetParametersResult(successful=False, reason=problem)
    return SetParametersResult(successful=True)


def wait_for_acknowledgements(nodes, timeout: float = 30.0) -> None:
    """Block until every reliable reader (the recorder above all) has acknowledged what we published.

    A reader that lags (the recorder runs at a lower priority) may still need retransmissions, which only
    a live writer can send: without this wait, messages published just before the end could be lost.
    """
    from rclpy.duration import Duration

    deadline = time.monotonic() + timeout
    for node in nodes:
        for publisher in list(node.publishers):
            remaining = deadline - time.monotonic()
            if remaining <= 0 or not publisher.wait_for_all_acked(Duration(nanoseconds=int(remaining * 1e9))):
                print(f"{node.get_name()}: warning: {publisher.topic_name} not acknowledged by every reader "
                      f"within {timeout:g} s", flush=True)
                return


def run_node(build, args=None) -> int:
    """Run one node in this process until it is done (see run_nodes)."""
    return run_nodes([build], args)


def run_nodes(builds, args=None) -> int:
    """Init rclpy, build the nodes (each ``build() -> node``), spin them on one executor until all are done.

    The executor dispatches events in its own C++ loop (``spin_until_future_complete``); a 100 Hz timer calls
    each node's ``poll()`` (start-up gates, timeouts), notices when every node is ``done`` or a SIGINT/SIGTERM
    came, and ends the spin. A node may have ``poll()``, ``exit_code``, ``linger`` (seconds to keep serving
    after done), ``on_interrupt()`` (a signal before done) and ``close()``.

    Exit codes: 0 done, 2 bad parameter or config, 3 the run failed (timeout, blow-up), 130 interrupted; with
    several nodes the first non-zero one.
    """
    import resource
    import signal
    import sys

    from rclpy.signals import SignalHandlerOptions
    from rclpy.task import Future

    from .config import ConfigError

    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    executor = make_executor()
    nodes = []
    code = 0
    state = {"signal": None, "error": None}

    def on_signal(number, _frame):
        state["signal"] = number

    signal.signal(signal.SIGTERM, on_signal)
    signal.signal(signal.SIGINT, on_signal)

    def spin_until(stop) -> None:
        future = Future()

        def tick():
            if future.done():
                return
            try:
                if stop():
                    future.set_result(True)
            except Exception as exc:  # an error in poll(): end the spin and raise it below
                state["error"] = exc
                future.set_result(False)

        timer = nodes[0].create_timer(0.01, tick)
        while not future.done() and rclpy.ok():
            executor.spin_until_future_complete(future, timeout_sec=1.0)
        nodes[0].destroy_timer(timer)
        if state["error"] is not None:
            raise state["error"]

    def all_done():
        if state["signal"] is not None:
            return True
        for node in nodes:
            if not node.done and hasattr(node, "poll"):
                node.poll()
        return all(node.done for node in nodes)

    try:
        for build in builds:
            nodes.append(build())
            executor.add_node(nodes[-1])
        spin_until(all_done)
        codes = []
        for node in nodes:
            if state["signal"] is not None and not node.done:
                codes.append(130)
                if hasattr(node, "on_interrupt"):
                    node.on_interrupt()
            else:
                codes.append(node.exit_code)
        code = next((c for c in codes if c), 0)
        linger_end = time.monotonic() + max(getattr(node, "linger", 0.0) for node in nodes)
        spin_until(lambda: time.monotonic() >= linger_end)
        wait_for_acknowledgements(nodes)
    except (ParameterError, ConfigError) as exc:
        print(f"error: {exc}", file=sys.stderr, flush=True)
        code = 2
    except TimeoutError as exc:
        print(f"error: {exc}", file=sys.stderr, flush=True)
        code = 3
    finally:
        for node in nodes:
            if hasattr(node, "close"):
                node.close()
        usage = resource.getrusage(resource.RUSAGE_SELF)
        names = ", ".join(node.get_name() for node in nodes) or "node"
        print(f"{names}: exit {code}, cpu {usage.ru_utime + usage.ru_stime:.2f} s", flush=True)
        for node in nodes:
            node.destroy_node()
        executor.shutdown()
        if rclpy.ok():
            rclpy.shutdown()
    return code
