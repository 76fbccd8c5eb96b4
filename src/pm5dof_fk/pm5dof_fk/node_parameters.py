"""The FK node's parameters (pm5dof_fk.node), declared without rclpy (``pm5dof_graph.nodes``)."""
from __future__ import annotations

from pm5dof_graph.params import START_TIMEOUT, WITH_SCENE, mode_param
from pm5dof_plant.parameters import SHARED
from pm5dof_plant.scenario import SCENARIO

from .estimators import FK

PARAMETERS = SHARED + SCENARIO + FK + (
    mode_param("lockstep: answer every sample; realtime: only the newest"),
    WITH_SCENE,
    START_TIMEOUT,
)
