"""The plant node's parameters (pm5dof_plant.node), declared without rclpy: the launcher and the studies check
the params files against them before any node starts (the graph's table, ``pm5dof_loop.graph``)."""
from __future__ import annotations

from pm5dof_graph.params import DURATION, START_TIMEOUT, WITH_SCENE, Param, mode_param

from .hardware import HARDWARE
from .parameters import PLANT_ONLY, SHARED
from .physics import PLANT
from .scenario import SCENARIO

PARAMETERS = SHARED + PLANT_ONLY + HARDWARE + SCENARIO + (
    PLANT,
    mode_param("lockstep: wait for each command (sim time); realtime: wall-clock 1 kHz"),
    DURATION,
    Param("command_timeout", default=5.0, minimum=0.01, maximum=600.0,
          description="lockstep: seconds to wait for a command before giving up"),
    START_TIMEOUT,
    WITH_SCENE,
    Param("wait_for", kind=str, default="",
          description="the nodes whose readiness the plant waits for before sample 0, comma-separated, for a partial "
                      "graph (a test's, a machine's driver beside one node); empty: every other node of the run"),
    Param("progress_period", default=1.0, minimum=0.0, description="simulated seconds between progress lines"),
    Param("max_missed_share", default=0.05, minimum=0.0, maximum=1.0,
          description="realtime: stop the run when more than this share of the deadlines so far were missed "
                      "(judged from deadline_window samples on)"),
    Param("deadline_window", kind=int, default=1000, minimum=1,
          description="realtime: samples before the missed share is judged"),
    Param("max_lag", default=0.1, minimum=0.001, maximum=60.0,
          description="realtime: stop the run when the plant falls this many seconds behind the wall clock"),
)
