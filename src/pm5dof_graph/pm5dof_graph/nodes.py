"""The one table of the graph: its nodes, what each is, what it publishes and reads, and what it waits for.

Everything that needs to know the graph's nodes derives from ``GRAPH``: the launcher (which processes to start,
in which order, at which priority), the composed layout (which classes to build in one process), the parameter
tables the params files are checked against, the supervisor (which node is which), ``scripts/pm5dof-param``,
and each node's start gate (``gate``: the publishers and subscribers it waits for, counted from the topics the
rows say each node publishes and reads). Adding a node is adding a row (and writing the node).

Importable without rclpy: the classes and the parameter tables are named here as ``module:attribute`` and
imported only when asked for (``node_class``, ``parameters``).
"""
from __future__ import annotations

import importlib
from dataclasses import dataclass
from functools import lru_cache

from .topics import RECORDED, TOPICS

LOOP, BACKGROUND = "loop", "background"  # roles: on the lockstep loop's critical path, or beside it


@dataclass(frozen=True)
class NodeRow:
    """One node of the graph.

    name: the node's ROS name (its log is ``logs/<name>.log``, its params-file section ``/**/<name>``);
    package, executable: its console-script entry point (``lib/<package>/<executable>``);
    node_class, parameters: ``module:attribute`` of its rclpy class and of its declared parameters (a tuple of
    ``pm5dof_graph.params.Param``, in a module without rclpy);
    role: ``LOOP`` (plant -> fk -> controller -> plant: realtime priority, named first when several fail) or
    ``BACKGROUND`` (started at nice 10, off the loop's path);
    publishes, subscribes: entries of ``topics.TOPICS``;
    starts_run: the node that waits for every other node's readiness and then starts sample 0 (the plant);
    plugin_parameters: ``module:function`` of the parameters its plug-ins add (``function(values) -> Params``,
    given the node's other values: the laws, the estimator or the signal kind they name), or "";
    optional: the launcher's option that starts it (``view``: ``scripts/run.sh --view``), or "" for a node of every
    run. An optional node is nobody's gate: the run neither waits for it nor counts it as a reader, it runs in its
    own process (also ``--composed``) and joins the graph whenever it comes.
    """

    name: str
    package: str
    executable: str
    node_class: str
    parameters: str
    role: str
    publishes: tuple[str, ...]
    subscribes: tuple[str, ...]
    starts_run: bool = False
    plugin_parameters: str = ""
    optional: str = ""


GRAPH = (  # in start order: the recorder first, so that it is subscribed before anything flows
    NodeRow("recorder", "pm5dof_bag", "recorder", "pm5dof_bag.recorder:RecorderNode",
            "pm5dof_bag.recorder_parameters:PARAMETERS", BACKGROUND, publishes=(), subscribes=RECORDED),
    NodeRow("plant", "pm5dof_plant", "plant", "pm5dof_plant.node:PlantNode",
            "pm5dof_plant.node_parameters:PARAMETERS", LOOP,
            publishes=("leg_state", "truth", "plant_input", "diagnostics", "clock"), subscribes=("command",),
            starts_run=True),
    NodeRow("fk", "pm5dof_fk", "fk", "pm5dof_fk.node:FkNode", "pm5dof_fk.node_parameters:PARAMETERS", LOOP,
            publishes=("estimate",), subscribes=("leg_state", "diagnostics"),
            plugin_parameters="pm5dof_fk.estimators:estimator_parameters"),
    NodeRow("controller", "pm5dof_control", "controller", "pm5dof_control.node:ControllerNode",
            "pm5dof_control.node_parameters:PARAMETERS", LOOP,
            publishes=("command",), subscribes=("reference", "leg_state", "estimate", "diagnostics"),
            plugin_parameters="pm5dof_control.laws:law_parameters"),
    NodeRow("trajectory", "pm5dof_trajectory", "trajectory", "pm5dof_trajectory.node:TrajectoryNode",
            "pm5dof_trajectory.node_parameters:PARAMETERS", BACKGROUND,
            publishes=("reference",), subscribes=("diagnostics",),
            plugin_parameters="pm5dof_trajectory.signals:signal_parameters"),
    NodeRow("scene", "pm5dof_view", "scene", "pm5dof_view.node:SceneNode", "pm5dof_view.node_parameters:PARAMETERS",
            BACKGROUND, publishes=("scene", "tracking_error"),
            subscribes=("truth", "estimate", "command", "diagnostics")),
    NodeRow("bridge", "pm5dof_view", "bridge", "pm5dof_view.bridge_node:BridgeNode",
            "pm5dof_view.bridge_parameters:PARAMETERS", BACKGROUND, publishes=(), subscribes=RECORDED, optional="view"),
)
NAMES = tuple(row.name for row in GRAPH)
ROWS = {row.name: row for row in GRAPH}
ALWAYS = tuple(row.name for row in GRAPH if not row.optional)  # the nodes of every run
LOOP_NODES = tuple(row.name for row in GRAPH if row.role == LOOP)
RECORDER = next(row.name for row in GRAPH  # the node that keeps the record
                if not row.optional and set(row.subscribes) == set(RECORDED))
STARTER = next(row.name for row in GRAPH if row.starts_run)  # the node whose sample 0 starts the run
SCENE = "scene"  # the node that draws the machine (scripts/run.sh --no-scene leaves it out)
OPTIONAL = tuple(row.name for row in GRAPH if row.optional)


def is_optional_endpoint(node_name: str) -> bool:
    """Whether an endpoint of ROS node ``node_name`` is an optional node's: the node itself or one of its own
    (``<name>_tap``, the node whose subscriptions it takes from)."""
    return any(node_name == name or node_name.startswith(name + "_") for name in OPTIONAL)

PUBLISHED_BY = {topic: row.name for row in GRAPH for topic in row.publishes}
SUBSCRIBED_BY = {topic: tuple(row.name for row in GRAPH if topic in row.subscribes and row.name != RECORDER
                              and not row.optional)
                 for topic in TOPICS}  # besides the recorder and the optional nodes


def present(values) -> tuple[str, ...]:
    """The nodes of a run, by a node's parameter ``values``: those of every run, without the scene if
    ``with_scene`` is off (an optional node is nobody's gate)."""
    return tuple(name for name in ALWAYS if name != SCENE or values.get("with_scene", True))


def _check_table() -> None:
    """The table is consistent: every topic has one publisher, every name is a topic of ``topics.TOPICS``."""
    for row in GRAPH:
        unknown = [topic for topic in (*row.publishes, *row.subscribes) if topic not in TOPICS]
        if unknown:
            raise ValueError(f"node table: {row.name} names unknown topics {unknown}")
        if row.role not in (LOOP, BACKGROUND):
            raise ValueError(f"node table: {row.name}: role must be {LOOP!r} or {BACKGROUND!r}")
        if row.optional and (row.role == LOOP or row.starts_run or row.publishes):
            raise ValueError(f"node table: {row.name}: an optional node is off the loop and publishes nothing")
    publishers = [topic for row in GRAPH for topic in row.publishes]
    twice = sorted({topic for topic in publishers if publishers.count(topic) > 1})
    if twice or set(publishers) != set(TOPICS):
        raise ValueError(f"node table: each topic needs exactly one publisher (twice: {twice}, none: "
                         f"{sorted(set(TOPICS) - set(publishers))})")


_check_table()


def streams(names) -> tuple[str, ...]:
    """The per-sample stream topics among ``names`` (the latched diagnostics reach late joiners: no gate)."""
    return tuple(name for name in names if name != "diagnostics")


def gate(name: str, present) -> tuple[dict[str, int], dict[str, int]]:
    """What node ``name`` waits for before it says ready, when the nodes ``present`` run beside it: (publishers,
    subscribers), each a topic's table name -> how many must be matched. Every stream it reads needs its
    publisher (if present); every stream it publishes needs each present node that reads it."""
    row, present = ROWS[name], (set(present) | {name}) - set(OPTIONAL)
    publishers = {topic: 1 for topic in streams(row.subscribes) if PUBLISHED_BY[topic] in present}
    subscribers = {}
    for topic in streams(row.publishes):
        readers = sum(1 for other in GRAPH if other.name in present and topic in other.subscribes)
        if readers:
            subscribers[topic] = readers
    return publishers, subscribers


def _attribute(reference: str):
    module, _, attribute = reference.partition(":")
    return getattr(importlib.import_module(module), attribute)


def node_class(name: str):
    """The rclpy class of node ``name`` (imports rclpy)."""
    return _attribute(ROWS[name].node_class)


@lru_cache(maxsize=None)
def parameters(name: str) -> tuple:
    """The parameters node ``name`` declares (without rclpy)."""
    return tuple(_attribute(ROWS[name].parameters))


def plugin_parameters(name: str, values) -> tuple:
    """The parameters node ``name``'s plug-ins add, given its other ``values`` (none for a node without)."""
    reference = ROWS[name].plugin_parameters
    return tuple(_attribute(reference)(values)) if reference else ()


def parameter_tables(given=None) -> dict:
    """Every node's declared parameters, by name: what the params files are checked against. With ``given``
    (``given(node, params) -> the values of params in the files read``), each node's plug-in parameters are those
    its values choose; without, those of the defaults."""
    tables = {}
    for name in NAMES:
        table = parameters(name)
        if ROWS[name].plugin_parameters:
            values = given(name, table) if given is not None else {param.name: param.default for param in table}
            table = table + plugin_parameters(name, values)
        tables[name] = table
    return tables
