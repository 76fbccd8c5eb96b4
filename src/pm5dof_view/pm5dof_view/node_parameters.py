"""The scene node's parameters (pm5dof_view.node), declared without rclpy (``pm5dof_graph.nodes``)."""
from __future__ import annotations

from pm5dof_graph.params import DURATION, START_TIMEOUT, WITH_SCENE, Param
from pm5dof_plant.parameters import SHARED

DISPLAY_RATE = Param("display_rate", default=30.0, minimum=1.0, maximum=200.0,
                     description="frames of the scene a second (Hz): live, of wall time (each draws the newest "
                                 "truth sample); rebuilt from a bag, of simulated time")

PARAMETERS = SHARED + (
    DURATION,
    DISPLAY_RATE,
    Param("ahead", default=1.0, minimum=0.0, maximum=5.0,
          description="seconds of the reference drawn ahead of the machine (as far as the trajectory node "
                      "has published it: its lead)"),
    Param("trail", default=3.0, minimum=0.0, maximum=60.0, description="seconds of the path travelled drawn"),
    Param("path_points", kind=int, default=60, minimum=2, maximum=1000,
          description="points of the path drawn ahead"),
    WITH_SCENE,
    START_TIMEOUT,
)
