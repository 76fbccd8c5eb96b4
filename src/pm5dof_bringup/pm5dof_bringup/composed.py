"""The whole graph in one process: the five nodes as separate Node objects on one executor.

The same nodes, topics and messages as the default (one process per node), for speed: no process hops on
the lockstep loop. Parameters go per node: ``--ros-args -p plant:duration:=5 -p controller:controller:=pd``.
"""
from __future__ import annotations

import sys

from pm5dof_bag.recorder import RecorderNode
from pm5dof_control.node import ControllerNode
from pm5dof_fk.node import FkNode
from pm5dof_graph import spin
from pm5dof_plant.node import PlantNode
from pm5dof_trajectory.node import TrajectoryNode


def main(args=None) -> int:
    return spin.run_nodes([RecorderNode, PlantNode, FkNode, ControllerNode, TrajectoryNode], args)


if __name__ == "__main__":
    sys.exit(main())
