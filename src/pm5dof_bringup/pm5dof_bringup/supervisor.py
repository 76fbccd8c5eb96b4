"""The supervisor of a run: start the graph's processes, watch them, stop them, say what happened.

``scripts/run.sh`` (``pm5dof_bringup.launch``) builds the command lines; this starts each node as a process of
its own session with its log in ``<out>/logs/<node>.log``, watches the exit codes and the lines the nodes print
for it (``pm5dof_graph.lines``: ready, started, progress, error, exit), stops every node when one fails or on
SIGINT / SIGTERM, and reports progress. Which node is which comes from the graph's table (``pm5dof_loop.graph``);
the rules of this application (which failure names the cause) are ``cause_order`` and ``watch`` below.
"""
from __future__ import annotations

import codecs
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from pm5dof_graph import exits, lines
from pm5dof_graph.scheduling import RT_PRIORITY_VARIABLE
from pm5dof_loop.graph import GRAPH


def background_priority() -> None:
    """The recorder and the trajectory are off the lockstep loop's critical path (plant -> fk -> controller ->
    plant): a lower priority (nice 10) lets the loop's nodes run first; the others catch up in the gaps
    (their queues are deep enough: see pm5dof_graph.topics.qos_profiles). SCHED_IDLE measured no faster and
    could starve the recorder for longer than its queue covers."""
    os.nice(10)


RECORDER_GRACE = 60.0  # seconds the recorder may take to close the bag after every other node has ended
TEARDOWN_GRACE = 15.0  # seconds a node that has said it is done ('NAME: exit 0, cpu ...') may take to exit
START_GRACE = 10.0  # seconds past the nodes' start_timeout before the supervisor ends a run that has not started
CAUSE_GRACE = 5.0  # seconds to wait for the plant's exit after the recorder's (which it causes)
LOG_PROGRESS_PERIOD = 5.0  # wall seconds between progress lines when stderr is not a terminal


COMPOSED = "graph"  # the process of the composed layout (pm5dof_bringup.composed), all nodes in one


def cause_order() -> list[str]:
    """Which failed node names the cause when several failed: the loop's nodes first (when the plant stops, the
    others fail as a consequence), the background nodes after them, the recorder last (its incomplete bag is
    always a consequence), the composed process after all."""
    background = [name for name in GRAPH.names if name not in GRAPH.loop_nodes and name != GRAPH.recorder]
    return [*GRAPH.loop_nodes, *background, GRAPH.recorder, COMPOSED]


def terminate(process: subprocess.Popen, grace: float) -> None:
    """SIGTERM, then SIGKILL if ``process`` has not exited ``grace`` seconds later."""
    process.terminate()
    try:
        process.wait(timeout=grace)
    except subprocess.TimeoutExpired:
        process.kill()
        process.wait()


def executable(package: str, name: str) -> list[str]:
    """A console script (``lib/<package>/<name>``: a node's is ``lib/pm5dof_bringup/node NAME``), run by this
    Python: a plug-in installed in the environment the launcher runs in (a virtual environment layered on the
    project's) is seen by every node."""
    from ament_index_python.packages import get_package_prefix

    path = Path(get_package_prefix(package)) / "lib" / package / name
    if not path.exists():
        raise FileNotFoundError(f"{path} not found: run scripts/setup.sh (colcon build) first")
    return [sys.executable, str(path)]


class Supervisor:
    def __init__(self, out: Path, environment: dict, quiet: bool, start_timeout: float | None = None,
                 external: str = ""):
        """``start_timeout``: the nodes' own (they give up waiting for the graph after it, naming what they
        waited for); a run that has not started ``START_GRACE`` s after it is ended here all the same.
        ``external``: the run's plant is not one of its processes (``--plant external``): what it waits for, said
        when none came."""
        self.out, self.environment, self.quiet = out, environment, quiet
        self.external = external
        self.start_timeout, self.began = start_timeout, None
        self.processes: dict[str, subprocess.Popen] = {}
        self.logs: dict[str, Path] = {}
        self.said_done: dict[str, float] = {}  # when a still-running node's log first showed its exit line
        self.assumed: dict[str, int] = {}      # nodes stopped in their teardown: the exit code they had printed
        self._logs_read: dict[str, dict] = {}  # each log read so far (read_log): where it stopped, the text

    def start(self, name: str, command: list[str], background: bool = False, priority: int | None = None) -> None:
        """Start a node's process: ``background`` at nice 10; ``priority``: at SCHED_FIFO from its start on (the
        realtime loop; ``enter_realtime``)."""
        environment = {**self.environment, RT_PRIORITY_VARIABLE: str(priority)} if priority else self.environment
        log = self.out / "logs" / f"{name}.log"
        self.logs[name] = log
        self._logs_read.pop(name, None)  # a new log: read from its start
        if self.began is None:
            self.began, self.began_wall = time.monotonic(), time.time()
        with open(log, "w") as handle:
            handle.write("$ " + " ".join(command) + "\n")
            handle.flush()
            self.processes[name] = subprocess.Popen(
                command, stdout=handle, stderr=subprocess.STDOUT, env=environment, start_new_session=True,
                preexec_fn=background_priority if background else None)

    def stop_all(self, grace: float = 10.0) -> None:
        for process in self.processes.values():
            if process.poll() is None:
                process.send_signal(signal.SIGINT)
                process.send_signal(signal.SIGCONT)  # a stopped process (SIGSTOP, a debugger) hears it too
        deadline = time.monotonic() + grace
        for process in self.processes.values():
            try:
                process.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                terminate(process, 3.0)

    def printed_exit(self, name: str) -> int | None:
        """The exit code a node printed when it had finished its work (``run_nodes``' last line, written before
        rclpy's teardown), or None if its log does not end with one."""
        try:
            with open(self.logs[name], "rb") as handle:
                handle.seek(0, os.SEEK_END)
                handle.seek(max(0, handle.tell() - 512))
                last = handle.read().decode(errors="replace").splitlines()
        except OSError:
            return None
        return lines.printed_exit(last[-1]) if last else None

    def exit_codes(self) -> dict[str, int | None]:
        """Each node's exit code, None while it runs. A node that printed its exit line but has not exited
        within ``TEARDOWN_GRACE`` s hangs in its DDS teardown (seen with Fast DDS: ``destroy_participant``
        spinning in ``set_listener``): its work is done and published, so it is killed and counted with the
        code it printed, and a warning says so."""
        codes = {}
        for name, process in self.processes.items():
            code = self.assumed.get(name, process.poll())
            if code is None:
                printed = self.printed_exit(name)
                if printed is not None:
                    since = self.said_done.setdefault(name, time.monotonic())
                    if time.monotonic() - since > TEARDOWN_GRACE:
                        process.kill()
                        process.wait()
                        self.assumed[name] = code = printed
                        print(f"warning: node '{name}' had finished (exit {printed}) but did not exit within "
                              f"{TEARDOWN_GRACE:g} s (hung in its DDS teardown); killed it, its work is kept",
                              file=sys.stderr, flush=True)
            codes[name] = code
        return codes

    def tail(self, name: str, lines: int = 8, width: int = 240) -> str:
        """The last lines of a node's log, each cut to ``width`` characters (its command and parameter lines are
        long; the whole log is in the file)."""
        last = self.read_log(name).splitlines()[-lines:]
        return "\n".join(line if len(line) <= width else line[:width] + " [...]" for line in last)

    def read_log(self, name: str) -> str:
        """A node's log so far. Each call reads only what was written since the last one (the supervisor looks
        ten times a second: a long run's logs are not read again in full each time)."""
        held = self._logs_read.setdefault(name, {"at": 0, "text": "",
                                                 "decoder": codecs.getincrementaldecoder("utf-8")("replace")})
        try:
            with open(self.logs[name], "rb") as handle:
                handle.seek(held["at"])
                new = handle.read()
        except OSError:
            return held["text"]
        if new:
            held["at"] += len(new)
            held["text"] += held["decoder"].decode(new)
        return held["text"]

    def not_started(self) -> str | None:
        """None while the run may still start (or has), else why it has not: the nodes that never said ready,
        each with its last lines."""
        if self.start_timeout is None or self.began is None:
            return None
        logs = {name: self.read_log(name) for name in self.logs}
        if any(lines.started_at(text) is not None for text in logs.values()):
            self.start_timeout = None  # started: no more checks
            return None
        waited = time.monotonic() - self.began
        if waited < self.start_timeout + START_GRACE:
            return None
        silent = [name for name in GRAPH.always if name in self.logs or COMPOSED in self.logs
                  if not any(lines.said_ready(name, text) for text in logs.values())] or list(self.logs)
        detail = "; ".join(f"{name}: {self.tail(name if name in self.logs else 'graph', 3)!r}"
                           for name in silent if name in self.logs or "graph" in self.logs)
        if self.external:
            return f"no plant answered within {waited:.0f} s (start_timeout {self.start_timeout:g} s): {self.external}"
        return (f"the run did not start within {waited:.0f} s (start_timeout {self.start_timeout:g} s): "
                f"not ready: {', '.join(silent)}; their last log lines: {detail}")

    def startup_seconds(self) -> float | None:
        """Seconds from the start of the first node's process to the plant's sample 0; None if it never came."""
        wall = self.started_wall()
        return wall - self.began_wall if wall is not None and self.began is not None else None

    def error_line(self, name: str) -> str:
        """The last ``error: ...`` line a node printed (its own one-line account of a failure), or ''."""
        return lines.last_error(self.tail(name, 20, width=1000))

    def progress(self) -> str:
        if self.external:  # the plant's progress lines are in its own log, not here
            return "running (the external plant's progress is in its own output)" \
                if self.started_wall() is not None else "waiting for the external plant"
        return lines.last_progress(self.tail(GRAPH.starter if GRAPH.starter in self.logs else COMPOSED, 5)) \
            or "starting"

    def started_wall(self) -> float | None:
        """The wall clock of the run's sample 0 (the starting node's, or the composed process's, start line; with an
        external plant, the recorder's on its first measurement), or None before it."""
        for name in (GRAPH.starter, COMPOSED, GRAPH.recorder):
            wall = lines.started_at(self.read_log(name)) if name in self.logs else None
            if wall is not None:
                return wall
        return None

    def watch(self, on_started=None) -> tuple[int, str]:
        """Wait for the run; return (exit code, message). ``on_started()`` is called once, when sample 0 has come
        (what the run's start-up should not compete with starts then: the parameter daemon)."""
        interrupted = {"flag": False}

        def on_signal(number, _frame):
            interrupted["flag"] = True

        previous = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
        shown, printed_at = "", time.monotonic()
        recorder = GRAPH.recorder
        terminal = sys.stderr.isatty()
        others_ended = None  # when every node but the recorder had exited
        recorder_failed = None  # when the recorder exited with an incomplete bag
        try:
            while True:
                if interrupted["flag"]:
                    self.stop_all()
                    return 130, "interrupted: every node stopped, the bag finalised (marked incomplete)"
                codes = self.exit_codes()
                # the loop's nodes first: when the plant stops, the recorder's failure is only a consequence
                failed = sorted((name for name, code in codes.items() if code not in (None, 0)),
                                key=cause_order().index)
                if failed == [recorder] and codes[recorder] == exits.FAILED and codes.get(GRAPH.starter, 0) is None:
                    # the recorder closes an incomplete bag when the plant stops the run: the plant's exit, a
                    # moment later, says why; name the plant, not its consequence
                    recorder_failed = recorder_failed or time.monotonic()
                    if time.monotonic() - recorder_failed < CAUSE_GRACE:
                        failed = []
                if failed:
                    name = failed[0]
                    self.stop_all()
                    said = self.error_line(name)
                    if self.external and self.started_wall() is None:  # they gave up waiting for the plant
                        waited = time.monotonic() - self.began
                        return 1, f"no plant answered within {waited:.0f} s: {self.external} ({name}: {said})"
                    if said:  # the node said what went wrong in one line; the detail stays in its log
                        return 1, (f"node '{name}' failed (exit {codes[name]}); stopped the others: {said} "
                                   f"(its log: {self.logs[name]})")
                    return 1, (f"node '{name}' failed (exit {codes[name]}); stopped the others. "
                               f"Last lines of {self.logs[name]}:\n{self.tail(name)}")
                if all(code == 0 for code in codes.values()):
                    return 0, "finished"
                hung = self.not_started()
                if hung:
                    self.stop_all()
                    return 1, hung
                if on_started is not None and self.started_wall() is not None:
                    on_started()
                    on_started = None
                if codes.get(recorder) == 0 and all(code is not None for name, code in codes.items()
                                                    if name in GRAPH.loop_nodes):
                    self.stop_all()  # the bag is closed and the loop is over; stragglers are told to stop
                    return 0, "finished"
                if recorder in codes and codes[recorder] is None and \
                        all(code is not None for name, code in codes.items() if name != recorder):
                    others_ended = others_ended or time.monotonic()
                    if time.monotonic() - others_ended > RECORDER_GRACE:
                        self.stop_all()
                        return 1, (f"the recorder did not close the bag within {RECORDER_GRACE:g} s of the end of the "
                                   f"run; stopped it (the bag is marked incomplete)")
                if not self.quiet:
                    text = self.progress()
                    if text != shown and terminal:  # a live line on a terminal
                        print(f"\r{text:<70}", end="", file=sys.stderr, flush=True)
                        shown = text
                    elif text != shown and time.monotonic() - printed_at >= LOG_PROGRESS_PERIOD:
                        print(text, file=sys.stderr, flush=True)  # a line every few seconds into a log or a pipe
                        shown, printed_at = text, time.monotonic()
                time.sleep(0.1)
        finally:
            if not self.quiet and terminal:
                print(file=sys.stderr)
            for number, handler in previous.items():
                signal.signal(number, handler)


