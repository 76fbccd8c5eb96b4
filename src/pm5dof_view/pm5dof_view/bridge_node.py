"""The bridge node (``scripts/run.sh --view``): the graph's topics over the Foxglove WebSocket protocol, served by
Foxglove's own SDK (``foxglove-sdk``; the ROS anchor, foxglove_bridge, is C++ and not on PyPI).

Each topic of the table is a channel with its ``ros2msg`` schema and its CDR bytes as the bag has them. A topic
is read from the graph only while a client subscribes to it (as foxglove_bridge does). The per-sample topics are
read through best-effort subscriptions that keep only the newest message, taken at ``stream_rate`` (so a browser
gets at most that many a second of each, and the 1 kHz loop pays no callback here); the scene, the tracking error
and diagnostics go whole. Nothing here is reliable towards the loop and nothing
waits for a client: a client that lags loses its oldest queued messages (``message_backlog``), never the run's.

The controller's parameters are the protocol's parameters, named ``/<namespace>/controller.<name>``: set from
Foxglove's parameters panel, a value goes to the controller's ``set_parameters`` service exactly as
``scripts/pm5dof-param set`` sends it, and a refused one is refused with the node's reason (a status message).
"""
from __future__ import annotations

import queue
import threading
import time

import foxglove
from foxglove.websocket import Capability, ServerListener, StatusLevel

from pm5dof_bag.schemas import schema_text
from pm5dof_graph import codec, status, topics
from pm5dof_graph.node import GraphNode, ParameterError
from pm5dof_graph.parameter_client import ParameterClient, ValueTypeError, native_value, to_parameter_value
from pm5dof_graph.tap import Tap, best_effort
from pm5dof_graph.topics import PER_SAMPLE

from .bridge_parameters import settable, tls_material

SERVED_TOPIC = "command"  # the view shows and sets the parameters of its publisher's node (the controller)
SERVICE_TIMEOUT = 3.0  # s a parameter call to the controller may take


def parameter_name(namespace: str, node: str, name: str) -> str:
    """The protocol's name of a node's parameter, as foxglove_bridge names it: ``/pm5dof/controller.kp``."""
    return f"{namespace.rstrip('/')}/{node}.{name}"


def split_parameter_name(namespace: str, full: str) -> tuple[str, str] | None:
    """(node, parameter) of a protocol name, or None if it is not one of this graph's."""
    prefix = namespace.rstrip("/") + "/"
    if not full.startswith(prefix) or "." not in full[len(prefix):]:
        return None
    node, _, name = full[len(prefix):].partition(".")
    return node, name


class BridgeNode(GraphNode):
    def __init__(self, graph, name: str = "bridge"):
        super().__init__(graph, name)
        p = self.params
        self.namespace = self.get_namespace()
        self.served = graph.published_by[SERVED_TOPIC]
        self.settable = settable(p["host"], p["allow_set"])  # read-only to a network unless asked
        self.tap = Tap(name)
        self.qos = {topic: topics.qos_for(topic) if topic in topics.LATCHED
                    else best_effort(1 if topic in PER_SAMPLE else 100) for topic in self.row.subscribes}
        self.channels, self.by_topic, self.subscribed = {}, {}, {}
        # a client's subscriptions arrive on the SDK's threads; the taps are made, taken from and destroyed on the
        # executor's alone (``forward``), so no lock is held across a call into the SDK
        self.requests: queue.SimpleQueue = queue.SimpleQueue()
        for entry in self.row.subscribes:
            topic, type_name = self.resolved(entry), topics.type_name(entry)
            schema = foxglove.Schema(name=type_name, encoding="ros2msg", data=schema_text(type_name).encode())
            self.channels[entry] = foxglove.Channel(topic, message_encoding="cdr", schema=schema)
            self.by_topic[topic] = entry
        self.offsets = {entry: codec.stamp_offset(topics.type_name(entry)) for entry in self.row.subscribes}
        self.parameters = ParameterClient(self, f"{self.namespace.rstrip('/')}/{self.served}")
        try:
            tls = tls_material(p["tls_cert"], p["tls_key"])
        except ValueError as exc:
            raise ParameterError(f"{name}: {exc}") from None
        try:
            self.server = foxglove.start_server(
                name=f"pm5dof {self.namespace}", host=p["host"], port=p["port"],
                capabilities=[Capability.Parameters], server_listener=Listener(self),
                supported_encodings=["cdr"], message_backlog_size=p["message_backlog"],
                **({"tls_cert": tls[0], "tls_key": tls[1]} if tls else {}))
        except Exception as exc:  # noqa: BLE001 - the SDK raises its own error types for a port in use
            if tls:
                raise ParameterError(f"{name}: cannot serve TLS on {p['host']}:{p['port']} with "
                                     f"{p['tls_cert']} and {p['tls_key']} ({exc}): are they a certificate and its "
                                     f"key? or choose another --view-port") from exc
            raise ParameterError(f"{name}: cannot serve on {p['host']}:{p['port']} ({exc}); choose another "
                                 f"--view-port") from exc
        scheme = "wss" if tls else "ws"
        print(f"{name}: serving {scheme}://{p['host']}:{self.server.port} (Foxglove: Open connection, Foxglove "
              f"WebSocket){'' if self.settable else '; read-only: its clients cannot set parameters'}", flush=True)
        self.create_timer(1.0 / p["stream_rate"], self.forward)
        self.reader("diagnostics", self.on_diagnostics)
        self.sent = {topic: 0 for topic in self.row.subscribes}
        self.ended_at = None
        self.linger_seconds = p["linger"]

    # ------------------------------------------------------------------ topics
    def tap_on(self, topic: str) -> None:
        """A client subscribed to ``topic`` (an SDK thread): read it from the graph from the next ``forward``."""
        if topic in self.by_topic:
            self.requests.put((self.by_topic[topic], +1))

    def tap_off(self, topic: str) -> None:
        if topic in self.by_topic:
            self.requests.put((self.by_topic[topic], -1))

    def retap(self) -> None:
        """The clients' subscriptions so far: a topic is read from the graph while one client or more subscribes
        to it (once, however many), as foxglove_bridge subscribes to a ROS topic only while a client does: a topic
        nobody watches costs the machine nothing (DDS delivers every sample of a topic to each process that
        reads it)."""
        while not self.requests.empty():
            name, change = self.requests.get()
            self.subscribed[name] = self.subscribed.get(name, 0) + change
            if self.subscribed[name] > 0 and name not in self.tap.subscriptions:
                self.tap.subscribe(name, self.qos[name])
            elif self.subscribed[name] <= 0 and name in self.tap.subscriptions:
                self.tap.unsubscribe(name)

    def forward(self) -> None:
        self.retap()
        for name in self.tap.subscriptions:
            for data in self.tap.take(name):
                self.channels[name].log(data, log_time=codec.stamp_of(data, self.offsets[name]))
                self.sent[name] += 1

    def on_diagnostics(self, data: bytes) -> None:
        if self.ended_at is None and status.ended(self.decode("diagnostics", data)["status"]):
            self.ended_at = time.monotonic()  # the run is over: serve ``linger`` seconds more, then stop

    def poll(self) -> None:
        if self.ended_at is not None and time.monotonic() - self.ended_at >= self.linger_seconds:
            self.done = True

    def close(self) -> None:
        self.server.stop()
        print(f"bridge: sent {dict(self.sent)}", flush=True)
        self.tap.close()

    # ------------------------------------------------------------------ parameters (called on the SDK's threads)
    def call(self, ask):
        """The served node's answer to ``ask(client)`` (a Future of the one parameter client: the executor,
        spinning on the main thread, completes it), or None after SERVICE_TIMEOUT or when its services are not
        there."""
        if not self.parameters.ready():
            return None
        done = threading.Event()
        future = ask(self.parameters)
        future.add_done_callback(lambda _future: done.set())
        done.wait(SERVICE_TIMEOUT)
        return future.result() if future.done() else None

    def current(self, names=None) -> dict:
        """The served node's parameters (all, or ``names``) -> rcl_interfaces ParameterValue."""
        if not names:
            names = self.call(lambda client: client.list()) or []
        return self.call(lambda client: client.get(names)) or {}

    def set(self, name: str, native) -> str | None:
        """Set the served node's ``name`` to ``native``: None when it was set, else the node's reason."""
        declared = self.current([name]).get(name)
        if declared is None:
            return f"{self.served} has no parameter {name!r}"
        try:
            value = to_parameter_value(native, declared.type)
        except ValueTypeError as exc:
            return f"{name}: {exc}"
        answer = self.call(lambda client: client.set(name, value))
        if answer is None:
            return f"{self.served} did not answer within {SERVICE_TIMEOUT:g} s"
        successful, reason = answer
        return None if successful else (reason or "refused")


class Listener(ServerListener):
    """The SDK's server listener: a client's subscriptions (the topics the bridge reads), the protocol's
    getParameters and setParameters on the controller (the rest as the SDK's defaults: nothing)."""

    def __init__(self, node: BridgeNode):
        self.node = node

    def on_subscribe(self, client, channel) -> None:
        self.node.tap_on(channel.topic)

    def on_unsubscribe(self, client, channel) -> None:
        self.node.tap_off(channel.topic)

    def _parameters(self, names=None):
        wanted = None
        if names:
            wanted = [split[1] for split in (split_parameter_name(self.node.namespace, n) for n in names)
                      if split is not None and split[0] == self.node.served]
            if not wanted:
                return []
        return [foxglove.Parameter(parameter_name(self.node.namespace, self.node.served, name),
                                   value=native_value(value)) for name, value in self.node.current(wanted).items()]

    def on_get_parameters(self, client, param_names, request_id=None):
        return self._parameters(param_names)

    def on_set_parameters(self, client, parameters, request_id=None):
        if not self.node.settable:
            self.node.server.publish_status(
                "the live view is read-only on this address (any client that reaches the port sees the run): "
                "scripts/run.sh --view-allow-set lets its clients set the controller's parameters", StatusLevel.Error)
            return self._parameters([parameter.name for parameter in parameters])
        names = []
        for parameter in parameters:
            split = split_parameter_name(self.node.namespace, parameter.name)
            if split is None or split[0] != self.node.served:
                self.node.server.publish_status(f"{parameter.name}: only {self.node.served}'s parameters are served "
                                                f"({parameter_name(self.node.namespace, self.node.served, 'NAME')})",
                                                StatusLevel.Error)
                continue
            refused = self.node.set(split[1], parameter.get_value())
            if refused:
                self.node.server.publish_status(f"{self.node.served} refused {split[1]} = {parameter.get_value()!r}: "
                                                f"{refused}", StatusLevel.Error)
            names.append(parameter.name)
        return self._parameters(names) if names else []
