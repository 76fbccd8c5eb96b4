"""The table of the graph: its nodes, what each is, what it publishes and reads, and who implements it.

Everything that needs to know the graph's nodes asks ``GRAPH`` (a ``pm5dof_graph.nodes.Graph``): the launcher
(which processes to start, in which order, at which priority), the composed layout (which classes to build in one
process), a run's parameter check (``load_config``), the supervisor (which node is which), ``pm5dof-param``, the
studies, and each node, which gets it at construction and asks it for its row (its topics and start gate). The
table sits here, above the packages it names, and is handed down; the packages below name none above them. Adding
a node is adding a row (and writing the node: a ``pm5dof_graph.node.GraphNode`` built as ``Class(graph, name)``).
"""
from __future__ import annotations

from typing import Any, Iterable, Mapping, Sequence

from pm5dof_bag.recorder_parameters import PARAMETERS as RECORDER
from pm5dof_control.laws import law_parameters
from pm5dof_control.node_parameters import PARAMETERS as CONTROLLER
from pm5dof_fk.estimators import estimator_parameters
from pm5dof_fk.node_parameters import PARAMETERS as FK
from pm5dof_graph import params
from pm5dof_graph.nodes import BACKGROUND, LOOP, Graph, NodeRow
from pm5dof_graph.topics import RECORDED
from pm5dof_plant.node_parameters import PARAMETERS as PLANT
from pm5dof_plant.physics import plant_parameters
from pm5dof_trajectory.node_parameters import PARAMETERS as TRAJECTORY
from pm5dof_trajectory.signals import signal_parameters
from pm5dof_view.bridge_parameters import PARAMETERS as BRIDGE
from pm5dof_view.node_parameters import PARAMETERS as SCENE

GRAPH = Graph((  # in start order: the recorder first, so that it is subscribed before anything flows
    NodeRow("recorder", "pm5dof_bag.recorder:RecorderNode", RECORDER, BACKGROUND, publishes=(), subscribes=RECORDED),
    NodeRow("plant", "pm5dof_plant.node:PlantNode", PLANT, LOOP,
            publishes=("leg_state", "truth", "plant_input", "joint_states", "diagnostics", "clock"),
            subscribes=("command",),
            starts_run=True, plugin_parameters=plant_parameters),
    NodeRow("fk", "pm5dof_fk.node:FkNode", FK, LOOP, publishes=("estimate",), subscribes=("leg_state", "diagnostics"),
            plugin_parameters=estimator_parameters),
    NodeRow("controller", "pm5dof_control.node:ControllerNode", CONTROLLER, LOOP,
            publishes=("command",), subscribes=("reference", "leg_state", "estimate", "diagnostics"),
            plugin_parameters=law_parameters),
    NodeRow("trajectory", "pm5dof_trajectory.node:TrajectoryNode", TRAJECTORY, BACKGROUND,
            publishes=("reference", "jobs"), subscribes=("diagnostics",), plugin_parameters=signal_parameters,
            listens=("estimate",)),  # a run that takes jobs: each job's tracking error, as the machine measures it
    NodeRow("scene", "pm5dof_view.node:SceneNode", SCENE, BACKGROUND, publishes=("scene", "tracking_error"),
            subscribes=("truth", "estimate", "command", "diagnostics"), switch="with_scene",
            listens=("jobs",)),  # a run that takes jobs: the path ahead of each
    NodeRow("bridge", "pm5dof_view.bridge_node:BridgeNode", BRIDGE, BACKGROUND, publishes=(), subscribes=RECORDED,
            optional="view"),
))
# the nodes of the loop's parts, by what they do in the table (a section of a params file names them)
PLANT = GRAPH.starter                        # the machine: its values are the plant's
CONTROLLER = GRAPH.published_by["command"]   # the laws
ESTIMATOR = GRAPH.published_by["estimate"]   # forward kinematics
TRAJECTORY = GRAPH.published_by["reference"]  # the signal


def load_config(files: Sequence, namespace: str = "/pm5dof",
                require: Mapping[str, Iterable[str]] | None = None) -> dict[str, dict[str, Any]]:
    """A run's configuration: every node's checked values from ``files``, every key of every file checked against
    the graph's declarations (each node's plug-in parameters those its values choose): ``params.load_config``
    with ``GRAPH``'s tables."""
    return params.load_config(files, GRAPH.parameter_tables, namespace, require)
