"""What a table of the graph's nodes is, and what follows from one: ``NodeRow`` and ``Graph``.

The table itself is not here: it names the packages that implement the nodes, which all sit above this one, so it
lives above them (``pm5dof_loop.graph.GRAPH``) and is handed down. A node gets it at construction
(``pm5dof_graph.node.GraphNode``) and asks it for its own row: the topics it may publish and read, what it waits
for before it says ready (``Graph.gate``), its parameters and those of its plug-ins. The launcher, the composed
layout, the supervisor, the studies and ``pm5dof-param`` ask the same object. Adding a node is one row and one file.

Nothing here imports rclpy; a row's class is named as ``module:Class`` and imported only when asked for
(``Graph.node_class``), so that checking a run's parameters does not load ROS.
"""
from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import Any, Callable, Mapping, Sequence

from .topics import LATCHED, RECORDED, TOPICS

LOOP, BACKGROUND = "loop", "background"  # roles: on the lockstep loop's critical path, or beside it


@dataclass(frozen=True)
class NodeRow:
    """One node of the graph.

    name: the node's ROS name (its log is ``logs/<name>.log``, its params-file section ``/**/<name>``, its
    process ``lib/pm5dof_bringup/node <name>``);
    node_class: ``module:Class`` of its rclpy class, built as ``Class(graph, name)``;
    parameters: the parameters it declares (``pm5dof_graph.params.Param``, from a module without rclpy);
    role: ``LOOP`` (plant -> fk -> controller -> plant: realtime priority, named first when several fail) or
    ``BACKGROUND`` (started at nice 10, off the loop's path);
    publishes, subscribes: entries of ``topics.TOPICS``: the only topics the node may publish and read;
    starts_run: the node that waits for every other node's readiness and then starts sample 0 (the plant);
    plugin_parameters: the parameters its plug-ins add (``function(values) -> Params``, given the node's other
    values: the laws, the estimator or the signal kind they name), or None;
    switch: a boolean parameter that leaves the node out of a run when false (``with_scene``), or "";
    optional: the launcher's option that starts it (``view``: ``scripts/run.sh --view``), or "" for a node of every
    run. An optional node is nobody's gate: the run neither waits for it nor counts it as a reader, it runs in its
    own process (also ``--composed``) and joins the graph whenever it comes;
    listens: topics the node reads only in some runs, nobody's gate (the trajectory node reads ``estimate`` only in
    a run that takes jobs, for a job's tracking error): no publisher waits for it and it waits for none.
    """

    name: str
    node_class: str
    parameters: tuple
    role: str
    publishes: tuple[str, ...]
    subscribes: tuple[str, ...]
    starts_run: bool = False
    plugin_parameters: Callable[[Mapping[str, Any]], Sequence] | None = None
    switch: str = ""
    optional: str = ""
    listens: tuple[str, ...] = ()


class Graph:
    """A table of the graph's nodes (``rows``, in start order), checked, and what follows from it."""

    def __init__(self, rows: Sequence[NodeRow]):
        self.rows = tuple(rows)
        self._check()
        self.names = tuple(row.name for row in self.rows)
        self.by_name = {row.name: row for row in self.rows}
        self.always = tuple(row.name for row in self.rows if not row.optional)  # the nodes of every run
        self.optional = tuple(row.name for row in self.rows if row.optional)
        self.loop_nodes = tuple(row.name for row in self.rows if row.role == LOOP)
        self.recorder = next(row.name for row in self.rows  # the node that keeps the record
                             if not row.optional and set(row.subscribes) == set(RECORDED))
        self.starter = next(row.name for row in self.rows if row.starts_run)  # whose sample 0 starts the run
        self.published_by = {topic: row.name for row in self.rows for topic in row.publishes}
        self.subscribed_by = {topic: tuple(row.name for row in self.rows if topic in row.subscribes
                                           and row.name != self.recorder and not row.optional)
                              for topic in TOPICS}  # besides the recorder and the optional nodes

    def _check(self) -> None:
        """Every topic has one publisher, every name is a topic of ``topics.TOPICS``, one node starts the run."""
        names = [row.name for row in self.rows]
        if len(set(names)) != len(names):
            raise ValueError(f"node table: a name is given twice: {names}")
        for row in self.rows:
            unknown = [topic for topic in (*row.publishes, *row.subscribes, *row.listens) if topic not in TOPICS]
            if unknown:
                raise ValueError(f"node table: {row.name} names unknown topics {unknown}")
            if row.role not in (LOOP, BACKGROUND):
                raise ValueError(f"node table: {row.name}: role must be {LOOP!r} or {BACKGROUND!r}")
            if row.optional and (row.role == LOOP or row.starts_run or row.publishes or row.switch):
                raise ValueError(f"node table: {row.name}: an optional node is off the loop and publishes nothing")
            if row.switch and (row.role == LOOP or row.starts_run):
                raise ValueError(f"node table: {row.name}: a node of the loop cannot be left out")
        if sum(row.starts_run for row in self.rows) != 1:
            raise ValueError("node table: exactly one node starts the run")
        publishers = [topic for row in self.rows for topic in row.publishes]
        twice = sorted({topic for topic in publishers if publishers.count(topic) > 1})
        if twice or set(publishers) != set(TOPICS):
            raise ValueError(f"node table: each topic needs exactly one publisher (twice: {twice}, none: "
                             f"{sorted(set(TOPICS) - set(publishers))})")

    def row(self, name: str) -> NodeRow:
        if name not in self.by_name:
            raise ValueError(f"no node '{name}' in the graph (its nodes: {', '.join(self.names)})")
        return self.by_name[name]

    def present(self, values: Mapping[str, Any]) -> tuple[str, ...]:
        """The nodes of a run, by a node's parameter ``values``: those of every run, without each whose switch
        (``with_scene``) is off."""
        return tuple(name for name in self.always
                     if not self.by_name[name].switch or values.get(self.by_name[name].switch, True))

    def is_optional_endpoint(self, node_name: str) -> bool:
        """Whether an endpoint of ROS node ``node_name`` is an optional node's: the node itself or one of its own
        (``<name>_tap``, the node whose subscriptions it takes from)."""
        return any(node_name == name or node_name.startswith(name + "_") for name in self.optional)

    def gate(self, name: str, present) -> tuple[dict[str, int], dict[str, int]]:
        """What node ``name`` waits for before it says ready, when the nodes ``present`` run beside it:
        (publishers, subscribers), each a topic's table name -> how many must be matched. Every stream it reads
        needs its publisher (if present); every stream it publishes needs each present node that reads it (the
        latched diagnostics reach late joiners: no gate)."""
        row, present = self.row(name), (set(present) | {name}) - set(self.optional)
        publishers = {topic: 1 for topic in streams(row.subscribes) if self.published_by[topic] in present}
        subscribers = {}
        for topic in streams(row.publishes):
            readers = sum(1 for other in self.rows if other.name in present and topic in other.subscribes)
            if readers:
                subscribers[topic] = readers
        return publishers, subscribers

    def node_class(self, name: str):
        """The rclpy class of node ``name`` (imports rclpy)."""
        module, _, attribute = self.row(name).node_class.partition(":")
        return getattr(importlib.import_module(module), attribute)

    def parameters(self, name: str) -> tuple:
        """The parameters node ``name`` declares (without rclpy)."""
        return tuple(self.row(name).parameters)

    def plugin_parameters(self, name: str, values) -> tuple:
        """The parameters node ``name``'s plug-ins add, given its other ``values`` (none for a node without)."""
        function = self.row(name).plugin_parameters
        return tuple(function(values)) if function is not None else ()

    def parameter_tables(self, given=None) -> dict:
        """Every node's declared parameters, by name: what a run's params files are checked against. With
        ``given`` (``given(node, params) -> the values of params in the files read``), each node's plug-in
        parameters are those its values choose; without, those of the defaults."""
        tables = {}
        for row in self.rows:
            table = self.parameters(row.name)
            if row.plugin_parameters is not None:
                values = given(row.name, table) if given is not None else {p.name: p.default for p in table}
                table = table + self.plugin_parameters(row.name, values)
            tables[row.name] = table
        return tables


def streams(names) -> tuple[str, ...]:
    """The per-sample stream topics among ``names`` (the latched diagnostics reach late joiners: no gate)."""
    return tuple(name for name in names if name not in LATCHED)
