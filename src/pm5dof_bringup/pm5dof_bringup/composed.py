"""The whole graph in one process: the nodes of the graph's table (those of every run: an optional one, the live
view's bridge, runs in its own process) as separate Node objects on one executor.

The same nodes, topics and messages as the default (one process per node), for speed: no process hops on
the lockstep loop. Parameters go per node: ``--ros-args -p plant:duration:=5 -p controller:controller:=pd``.
"""
from __future__ import annotations

import sys

from pm5dof_graph import nodes, spin


def main(args=None) -> int:
    """``composed [--without NAME ...] --ros-args ...``: the graph's nodes of every run, but those named."""
    argv = list(sys.argv if args is None else args)
    without = {argv[i + 1] for i, word in enumerate(argv[:-1]) if word == "--without"}
    return spin.run_nodes([nodes.node_class(name) for name in nodes.ALWAYS if name not in without], argv)


if __name__ == "__main__":
    sys.exit(main())
