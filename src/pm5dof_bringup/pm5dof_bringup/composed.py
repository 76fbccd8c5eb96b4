"""The processes of the graph's nodes, built from its table (``pm5dof_loop.graph.GRAPH``).

``node NAME --ros-args ...`` runs one node of the table in a process of its own (the default layout: the
launcher starts one per node). ``composed [--without NAME ...] --ros-args ...`` runs the nodes of every run (an
optional one, the live view's bridge, runs in its own process), but those named, as separate Node objects on one
executor: the same nodes, topics and messages as the default, for speed (no process hops on the lockstep loop).
Parameters go per node in a params file's ``/**/<node>`` section, as the launcher writes them (rcl ranks a file's
node rule above a ``-p`` for every node, and its ``-p node:name`` form does not take a node in a namespace).
"""
from __future__ import annotations

import sys
from functools import partial

from pm5dof_graph import exits, spin
from pm5dof_loop.graph import GRAPH


def builds(names) -> list:
    """How to build each of the nodes ``names``: its class from the table, handed the table."""
    return [partial(GRAPH.node_class(name), GRAPH, name) for name in names]


def main(args=None) -> int:
    """``composed [--without NAME ...] --ros-args ...``: the graph's nodes of every run, but those named."""
    argv = list(sys.argv if args is None else args)
    without = {argv[i + 1] for i, word in enumerate(argv[:-1]) if word == "--without"}
    return spin.run_nodes(builds([name for name in GRAPH.always if name not in without]), argv)


def node(args=None) -> int:
    """``node NAME --ros-args ...``: node NAME of the graph's table, alone in this process."""
    argv = list(sys.argv if args is None else args)
    name = argv[1] if len(argv) > 1 and not argv[1].startswith("-") else ""
    if name not in GRAPH.names:
        print(f"node: name a node of the graph ({', '.join(GRAPH.names)}), then its --ros-args; got "
              f"{name or 'none'!r}", file=sys.stderr)
        return exits.CONFIG
    return spin.run_nodes(builds([name]), [argv[0], *argv[2:]])


if __name__ == "__main__":
    sys.exit(main())
