"""The spin loop of the graph's processes: init rclpy, build the nodes, spin until every one is done.

``run_nodes([...])`` runs the nodes built by each of its builds on one executor: one node per process in the
default layout, several with ``--composed`` (``pm5dof_bringup.composed`` builds them from the graph's table).
Exit codes (``pm5dof_graph.exits``): 0 done, 2 bad parameter or config, 3 the run failed (timeout, blow-up), 130
interrupted. The last line a process prints is its exit line (``pm5dof_graph.lines``: the supervisor reads it).
"""
from __future__ import annotations

import time

import rclpy

from . import exits, lines
from .node import ParameterError


def say(line: str, stderr: bool = False) -> None:
    """Print a line for the supervisor (stdout, or stderr); a log that cannot take it (its disk full, the
    recorder's reason) loses it rather than the process's exit code: the rest of that stream goes nowhere."""
    import os
    import sys

    name = "stderr" if stderr else "stdout"
    try:
        print(line, file=getattr(sys, name), flush=True)
    except OSError:
        setattr(sys, name, open(os.devnull, "w"))  # kept open to the end: the interpreter flushes it at exit


class MemoryTrace:
    """``PM5DOF_TRACEMALLOC=N`` (frames): what the Python heap gained between a process's start of spinning and
    its end, by the line that allocated it, the 15 largest, into its log (a long run's memory growth; the run is
    slower with it)."""

    def __init__(self, frames: int):
        import tracemalloc

        self.tracemalloc = tracemalloc
        tracemalloc.start(frames)

    def begin(self) -> None:
        self.first = self.tracemalloc.take_snapshot()

    def report(self) -> None:
        last = self.tracemalloc.take_snapshot()
        growth = last.compare_to(self.first, "lineno")
        total = sum(stat.size_diff for stat in growth)
        say(f"tracemalloc: the Python heap grew {total / 1e6:.3f} MB while spinning; the largest by line:")
        for stat in growth[:15]:
            say(f"tracemalloc:   {stat.size_diff / 1e3:+10.1f} kB {stat.count_diff:+8d} blocks  {stat.traceback[0]}")


def memory_trace() -> MemoryTrace | None:
    import os

    frames = os.environ.get("PM5DOF_TRACEMALLOC")
    return MemoryTrace(int(frames)) if frames else None


def make_executor():
    """rclpy's EventsExecutor (about 3x the single-threaded executor's rate here).

    rclpy 7.1.6: its ``spin()`` without a timeout never dispatches; ``run_nodes`` spins with a timeout.
    """
    from rclpy.experimental import EventsExecutor

    return EventsExecutor()


def wait_for_acknowledgements(nodes, timeout: float = 30.0) -> None:
    """Block until every reliable reader (the recorder above all) has acknowledged what we published.

    A reader that lags (the recorder runs at a lower priority) may still need retransmissions, which only
    a live writer can send: without this wait, messages published just before the end could be lost.
    """
    from rclpy.duration import Duration

    deadline = time.monotonic() + timeout
    for node in nodes:
        for publisher in list(node.publishers):
            remaining = deadline - time.monotonic()
            if remaining <= 0 or not publisher.wait_for_all_acked(Duration(nanoseconds=int(remaining * 1e9))):
                print(f"{node.get_name()}: warning: {publisher.topic_name} not acknowledged by every reader "
                      f"within {timeout:g} s", flush=True)
                return


class Spin:
    """One process's nodes on one executor: the 100 Hz tick that polls them, the signal that came, their exit
    codes. Each node is a ``GraphNode``, whose protocol this drives: ``poll()``, ``done``, ``exit_code``,
    ``linger`` (seconds to keep serving after done), ``on_interrupt()`` (a signal before done), ``settled()``
    (False while it still has work after the signal: the spin goes on until every node is settled; the node bounds
    its own time) and ``close()``. Each node is told how many others share its process (``companions``)."""

    def __init__(self, executor):
        self.executor = executor
        self.nodes: list = []
        self.signal: int | None = None
        self.error: Exception | None = None

    def catch_signals(self) -> None:
        """SIGINT and SIGTERM end the spin at the next tick (rclpy's own handlers are off)."""
        import signal

        def on_signal(number, _frame):
            self.signal = number

        signal.signal(signal.SIGTERM, on_signal)
        signal.signal(signal.SIGINT, on_signal)

    def build(self, builds) -> None:
        """Build each node (``build() -> node``) and add it to the executor."""
        for build in builds:
            self.nodes.append(build())
            self.executor.add_node(self.nodes[-1])
        for node in self.nodes:
            node.companions = len(self.nodes) - 1  # the other nodes of this process (the composed layout's)

    def until(self, stop) -> None:
        """Spin until ``stop()`` (asked at every tick) is true; an error ``stop`` raises ends the spin, raised
        here. The executor dispatches events in its own C++ loop (``spin_until_future_complete``)."""
        from rclpy.task import Future

        future = Future()

        def tick():
            if future.done():
                return
            try:
                if stop():
                    future.set_result(True)
            except Exception as exc:  # an error in poll(): end the spin and raise it below
                self.error = exc
                future.set_result(False)

        timer = self.nodes[0].create_timer(0.01, tick)
        while not future.done() and rclpy.ok():
            self.executor.spin_until_future_complete(future, timeout_sec=1.0)
        self.nodes[0].destroy_timer(timer)
        if self.error is not None:
            raise self.error

    def all_done(self) -> bool:
        """Poll every node not yet done; true once all are, or a signal came."""
        if self.signal is not None:
            return True
        for node in self.nodes:
            if not node.done:
                node.poll()
        return all(node.done for node in self.nodes)

    def exit_code(self) -> int:
        """The process's exit code, the first non-zero of its nodes' (INTERRUPTED for a node a signal found not
        done, which is told so)."""
        codes = []
        for node in self.nodes:
            if self.signal is not None and not node.done:
                codes.append(exits.INTERRUPTED)
                node.on_interrupt()
            else:
                codes.append(node.exit_code)
        return next((code for code in codes if code), exits.DONE)

    def linger(self) -> None:
        """Serve the longest ``linger`` of the nodes, and on until each is settled; then wait until every reliable
        reader has acknowledged what they published."""
        linger_end = time.monotonic() + max(node.linger for node in self.nodes)
        self.until(lambda: time.monotonic() >= linger_end and all(node.settled() for node in self.nodes))
        wait_for_acknowledgements(self.nodes)

    def close(self, code: int) -> None:
        """Close every node, save its probes, print the process's exit line, tear rclpy down."""
        import resource

        for node in self.nodes:
            node.close()
            node.probe.save()
        usage = resource.getrusage(resource.RUSAGE_SELF)
        names = ", ".join(node.get_name() for node in self.nodes) or "node"
        say(lines.exit_line(names, code, usage.ru_utime + usage.ru_stime))
        for node in self.nodes:
            node.destroy_node()
        self.executor.shutdown()
        if rclpy.ok():
            rclpy.shutdown()


def run_nodes(builds, args=None) -> int:
    """Init rclpy, build the nodes (each ``build() -> node``), spin them on one executor until all are done
    (``Spin``), let them linger, close them; the process's exit code (``pm5dof_graph.exits``): DONE, CONFIG for
    a bad parameter or config, FAILED when the run failed, INTERRUPTED; with several nodes the first non-zero one.
    """
    import sys

    from rclpy.signals import SignalHandlerOptions

    from .params import ConfigError

    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    spin = Spin(make_executor())
    spin.catch_signals()
    code = exits.DONE
    traced = memory_trace()
    try:
        spin.build(builds)
        if traced is not None:
            traced.begin()
        spin.until(spin.all_done)
        if traced is not None:
            traced.report()
        code = spin.exit_code()
        spin.linger()
    except (ParameterError, ConfigError) as exc:
        print(lines.error(str(exc)), file=sys.stderr, flush=True)
        code = exits.CONFIG
    except TimeoutError as exc:
        print(lines.error(str(exc)), file=sys.stderr, flush=True)
        code = exits.FAILED
    finally:
        spin.close(code)
    return code
