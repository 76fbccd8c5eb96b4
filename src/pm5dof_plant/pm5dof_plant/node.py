"""The plant node: the simulated mechanism and the clock of the graph.

Per sample k (t_k = k T): publish /pm5dof/leg_state (what the legs' sensors report: ``hardware.LegSensors``),
/clock and /pm5dof/truth (exact); take the command F_k stamped t_k from /pm5dof/command; publish
/pm5dof/plant_input (the force that acts over the sample after the drives, ``hardware.LegDrives``; friction at
t_k, N_k) and integrate to t_k+1 with it and N_k held (pm5dof_plant.plant.Plant).

mode ``lockstep``: waits for the command of sample k (sim time, as fast as the graph goes; no sample skipped).
mode ``realtime``: steps on the wall clock at 1/T with the newest command received. A sample whose own
command has not arrived by its tick (t_k + T of wall time) counts as missing, and the newest earlier command
is applied instead; a command that arrives after its tick counts as late. Both counts go to
/pm5dof/diagnostics (every 100 samples and at the end) and so into the bag.
"""
from __future__ import annotations

import sys
import time

import numpy as np

from pm5dof_graph import exits, handshake, lines, messages, status
from pm5dof_graph.node import GraphNode, ParameterError
from pm5dof_graph.scheduling import scheduling_text

from .assembly import SimulatedPlant
from .step import PlantStep


class PlantNode(GraphNode):
    def __init__(self, graph, name: str = "plant"):
        super().__init__(graph, name)
        p = self.params
        machine = SimulatedPlant.from_values(p)
        integrator = machine.integrator
        self.scenario, self.mechanism, self.plant = machine.scenario, machine.mechanism, machine.plant
        self.guard = machine.guard  # refused commands, end stops
        self.step = PlantStep.of(machine)  # the sample's physics and what acts around it, as the plain loop's
        self.mode = p["mode"]
        self.samples = int(round(p["duration"] / integrator.sample_period))
        self.period_ns = integrator.sample_period_ns
        self.command_timeout = p["command_timeout"]
        self.max_missed_share, self.deadline_window, self.max_lag = (
            p["max_missed_share"], p["deadline_window"], p["max_lag"])
        self.progress_every = max(1, int(round(p["progress_period"] / integrator.sample_period))) \
            if p["progress_period"] > 0 else 0

        self.pub = {name: self.publisher(name) for name in self.row.publishes}
        self.reader("command", self.on_command)
        partial = [other for other in p["wait_for"].split(",") if other]
        unknown = [other for other in partial if other not in graph.names]
        if unknown:
            raise ParameterError(f"{name}: parameter 'wait_for' names {', '.join(unknown)}, not nodes of the graph "
                                 f"({', '.join(graph.names)})")
        self.gate = handshake.StartGate(self, p, wait_for=partial, timeout=p["start_timeout"])
        self.linger = 0.5  # seconds to keep serving after the end, so the latched diagnostics get out
        self.started = False
        self.waiting_since = 0.0
        self.latest = None                # realtime: (sample, force) of the newest command received
        self.counts = dict(late=0, missing=0)  # realtime; the refused commands: self.guard.rejected
        self.status, self.reason = status.STARTING, ""
        self.measured = None  # (L, Ldot) of the current sample as reported: its joint_states goes out after its step
        self.wall_start = 0.0

    # ------------------------------------------------------------------ publishing one sample
    def publish_measurement(self) -> None:
        """/pm5dof/leg_state of the current sample: the critical path, published first."""
        k = self.plant.k
        lengths, rates = self.step.measured()  # once per sample, in order
        self.measured = (lengths, rates)  # sample k's, for its joint_states after the step
        self.send(self.pub["leg_state"], "leg_state", messages.leg_state(k, self.period_ns, lengths, rates))
        self.waiting_since = time.monotonic()

    def publish_state(self) -> None:
        """/clock and /pm5dof/truth of the current sample."""
        k = self.plant.k
        self.send(self.pub["clock"], "clock", messages.clock(k, self.period_ns), sample=k)
        self.send(self.pub["truth"], "truth", messages.truth(k, self.period_ns, *self.step.truth()))

    def publish_diagnostics(self) -> None:
        self.send(self.pub["diagnostics"], "diagnostics", messages.diagnostics(
            self.plant.k, self.period_ns, self.mode, self.counts["late"], self.counts["missing"], self.guard.rejected,
            self.status, self.reason))

    # ------------------------------------------------------------------ one step
    def accept(self, force: np.ndarray) -> tuple[np.ndarray, bool]:
        applied, rejected = self.step.accept(force)
        if rejected:
            if self.guard.rejected == 1 or self.guard.rejected % 1000 == 0:
                self.get_logger().warning(f"sample {self.plant.k}: refused command {force} (not finite or above "
                                          f"the force limit {self.guard.force_limit:g} N); holding {applied}")
        return applied, rejected

    def advance(self, force: np.ndarray, rejected: bool) -> None:
        """Integrate sample k with ``force`` held, publish sample k+1's measurement and k's plant input."""
        k = self.plant.k
        measured = self.measured
        started = self.probe.start()
        done = self.step.advance(force, rejected)
        problem = done.problem
        self.probe.stop("compute", "physics", k, started)
        last = self.plant.k >= self.samples
        if not last and not problem:
            self.publish_measurement()
        applied = messages.plant_input(k, self.period_ns, done.force, done.friction, done.disturbance, rejected)
        self.send(self.pub["plant_input"], "plant_input", applied)
        self.send(self.pub["joint_states"], "joint_states",
                  messages.joint_states(k, self.period_ns, *measured, done.force), sample=k)
        if problem:
            self.finish(status.STOPPED, problem, exits.FAILED)
            return
        if last:
            self.finish(status.FINISHED, "", exits.DONE)
            return
        self.publish_state()
        if self.progress_every and self.plant.k % self.progress_every == 0:
            wall = time.monotonic() - self.wall_start
            print(lines.progress(self.plant.time, self.samples * self.period_ns / 1e9, self.plant.time / wall),
                  flush=True)
        if self.plant.k % messages.DIAGNOSTICS_EVERY == 0:
            self.publish_diagnostics()  # progress for the trajectory node and the recorder, 10 Hz of sim time

    def finish(self, state: int, reason: str, code: int) -> None:
        self.status, self.reason = state, reason
        self.exit_code = code
        self.publish_diagnostics()
        wall = time.monotonic() - self.wall_start
        print(f"plant: {status.describe(state, reason)} after {self.plant.k} samples, wall {wall:.3f} s, "
              f"real-time factor {self.plant.time / max(wall, 1e-9):.2f}; late {self.counts['late']}, "
              f"missing {self.counts['missing']}, refused {self.guard.rejected}", flush=True)
        if code:
            print(lines.error(status.describe(state, reason)), file=sys.stderr, flush=True)
        self.done = True

    # ------------------------------------------------------------------ callbacks
    def on_command(self, data: bytes) -> None:
        if not self.started or self.done:
            return
        message = self.decode("command", data)
        k = message["sample"]
        if self.mode == "lockstep":
            if k == self.plant.k:  # else a duplicate or stale command
                self.advance(*self.accept(message["force"]))
            return
        # realtime: the newest command is the one the next tick applies; one for a sample whose tick has
        # passed is late (still the newest, so it is used at the next tick if nothing newer comes)
        if k < self.plant.k:
            self.counts["late"] += 1
        if self.latest is None or k >= self.latest[0]:
            self.latest = (k, message["force"])

    def start(self) -> None:
        print(f"plant: {self.mode}, scheduling {scheduling_text()}", flush=True)
        print(lines.started(self.get_name()), flush=True)  # the supervisor reads it: the run has started
        self.started = True
        self.status = status.RUNNING
        self.publish_diagnostics()
        self.wall_start = time.monotonic()
        self.next_tick = self.wall_start + self.period_ns / 1e9
        self.publish_measurement()
        self.publish_state()
        if self.mode == "realtime":
            self.create_timer(self.period_ns / 1e9 / 4, self.on_tick)

    def realtime_problem(self, lag: float) -> str | None:
        """None while the realtime loop holds: it keeps up with the wall clock (``max_lag``) and misses at most
        ``max_missed_share`` of its deadlines (once ``deadline_window`` samples have run); else why it stops."""
        if lag > self.max_lag:
            return (f"realtime: cannot hold the wall clock, {lag * 1e3:.0f} ms behind at t = {self.plant.time:.3f} s "
                    f"(max_lag = {self.max_lag:g} s); this machine does not run the loop at 1 kHz: run lockstep")
        ran, missed = self.plant.k, self.counts["missing"]
        if ran >= self.deadline_window and missed > self.max_missed_share * ran:
            # --composed (the loop in one process) is faster; a plant that shares its process is composed already
            advice = "run lockstep" if getattr(self, "companions", 0) else "run lockstep, or --composed"
            return (f"realtime: {missed} of {ran} deadlines missed ({missed / ran:.1%}, more than max_missed_share "
                    f"= {self.max_missed_share:.1%}) at t = {self.plant.time:.3f} s; the loop is too slow for "
                    f"realtime here: {advice}")
        return None

    def on_tick(self) -> None:
        """realtime: integrate every sample whose period of wall time has passed, with what has arrived; stop
        the run when the loop does not hold (``realtime_problem``)."""
        while not self.done and time.monotonic() >= self.next_tick:
            problem = self.realtime_problem(time.monotonic() - self.next_tick)
            if problem:
                self.finish(status.STOPPED, problem, exits.FAILED)
                return
            self.next_tick += self.period_ns / 1e9
            if self.latest is None or self.latest[0] != self.plant.k:
                self.counts["missing"] += 1  # no command for this sample by its deadline
            if self.latest is None:
                force, rejected = self.guard.safe_force(), False
            else:
                force, rejected = self.accept(self.latest[1])
            self.advance(force, rejected)

    def poll(self) -> None:
        if self.done:
            return
        if not self.started:
            if self.gate.poll():
                if not hasattr(self, "gate_opened"):
                    self.gate_opened = time.monotonic()  # let the last matches settle before sample 0
                if time.monotonic() - self.gate_opened >= 0.1:
                    self.start()
            return
        if self.mode == "lockstep" and time.monotonic() - self.waiting_since > self.command_timeout:
            self.finish(status.STOPPED, f"timeout: no {self.resolved('command')} for sample "
                        f"{self.plant.k} (t = {self.plant.time:.3f} s) within command_timeout = "
                        f"{self.command_timeout:g} s", exits.FAILED)

    def on_interrupt(self) -> None:
        self.status, self.reason = status.INTERRUPTED, f"at sample {self.plant.k}"
        self.publish_diagnostics()
        self.done = True  # no sample after the one the report names (commands still come while the graph lingers)
