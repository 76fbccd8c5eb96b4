"""The trajectory node's parameters (pm5dof_trajectory.node), declared without rclpy (``pm5dof_graph.nodes``)."""
from __future__ import annotations

from pm5dof_graph.params import DURATION, START_TIMEOUT, WITH_SCENE, Param
from pm5dof_plant.parameters import SHARED
from pm5dof_plant.scenario import SCENARIO

from .signals import SIGNAL

# the signal kind's own parameters (signal.<param>) are added by the node table's plugin_parameters
PARAMETERS = SHARED + SCENARIO + SIGNAL + (
    DURATION,
    Param("lead", kind=int, default=2000, minimum=200, maximum=5000,
          description="samples published ahead of the plant"),
    Param("preflight_checked", kind=bool, default=False,
          description="the launcher has checked this signal over the whole run before starting the nodes "
                      "(scripts/run.sh sets it): the node does not check it again, so its start does not grow "
                      "with the duration"),
    WITH_SCENE,
    START_TIMEOUT,
)
