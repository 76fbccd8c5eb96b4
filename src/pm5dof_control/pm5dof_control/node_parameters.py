"""The controller node's parameters (pm5dof_control.node), declared without rclpy (``pm5dof_graph.nodes``)."""
from __future__ import annotations

from pm5dof_graph.params import START_TIMEOUT, WITH_SCENE, mode_param
from pm5dof_plant.parameters import SHARED
from pm5dof_plant.scenario import SCENARIO

from .laws import CONTROL

PARAMETERS = SHARED + SCENARIO + CONTROL + (
    mode_param("lockstep: answer every sample in order; realtime: only the newest"),
    WITH_SCENE,
    START_TIMEOUT,
)
