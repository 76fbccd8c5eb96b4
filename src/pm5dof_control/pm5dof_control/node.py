"""The controller node: reference + measured legs (+ FK estimate) of sample k -> /pm5dof/command for sample k.

Parameter ``controller`` (any law of the plug-in group ``pm5dof.laws``: the paper's pd, feedforward,
computed_torque, a user's, or ``package.module:Class``) can be set at start (``-p controller:=pd``), on a schedule
(``switches``: ``"5:feedforward"`` switches at the sample of t = 5 s, exactly, so a run with switches is as
reproducible as one without) and at runtime through the parameter service (scripts/pm5dof-param); the new law is
activated at and computes the next sample's command (``laws.ActiveLaw``), an unknown name is refused with the
registered ones and the running law stays. The gains ``kp`` and ``kv`` and a law's own parameters declared
``read_only=False`` are changeable at runtime the same way (``pm5dof-param set controller kp 15000.0``, the live
view): each set value is checked by its rule before it is set and acts from the next command computed, and the
node's log says from which sample. A law that raises stops the run naming it and the sample (its
traceback in this node's log); one that returns no five finite numbers sends a command the plant refuses,
counted, with a warning here.
"""
from __future__ import annotations

import sys
import traceback

import numpy as np
from rclpy.parameter import Parameter

from pm5dof_graph import exits, handshake, lines, messages, status
from pm5dof_graph.node import GraphNode, declare_parameters
from pm5dof_plant.parameters import sample_period_ns

from .laws import ActiveLaw, ControlSettings, LawError, LawSchedule, law_class, laws_from_values, own_parameters
from .step import ControllerStep


class ControllerNode(GraphNode):
    def __init__(self, graph, name: str = "controller"):
        super().__init__(graph, name)
        p = self.params
        control = ControlSettings.from_values(p)
        self.laws = laws_from_values(p)
        self.law = ActiveLaw(self.laws, control.controller)
        self.period = p["integrator.sample_period"]
        self.warned = set()  # laws whose wrong output has been reported
        self.step = ControllerStep(self.law, LawSchedule(control.switches, self.period), self.period)  # the loop's
        self.period_ns = sample_period_ns(p["integrator.sample_period"])
        self.references, self.legs, self.estimates = {}, {}, {}
        self.commands = self.publisher("command")
        for topic, store in (("reference", self.references), ("leg_state", self.legs), ("estimate", self.estimates)):
            # realtime: the loop's streams keep their newest sample only (the reference is computed ahead)
            self.reader(topic, self.receiver(topic, store), newest=topic != "reference" and p["mode"] == "realtime")
        self.reader("diagnostics", self.on_diagnostics)
        self.gate = handshake.StartGate(self, p, timeout=p["start_timeout"])
        self.next_sample = 0
        self.declaring = False
        self.realtime = p["mode"] == "realtime"
        self.pruned = 0

    def on_parameters_set(self, parameters) -> None:
        """Values validated by the on-set callback (GraphNode: the descriptors' types and ranges, the allowed
        names) and set, applied here, after it (as ros2/demos separate them), from the next command computed: a
        new law (a ``package.module:Class`` named first now gets its own parameters declared first, here, outside
        the on-set callback), the gains and the laws' own live parameters (``Laws.apply``)."""
        if self.declaring:
            return  # a law's own parameters being declared (below): their values are its start values
        changed = {parameter.name: parameter.value for parameter in parameters}
        if "controller" in changed:
            more = [param for param in own_parameters(law_class(changed["controller"]))
                    if param.name not in self.declared]
            if more:
                self.declared.update({param.name: param for param in more})
                self.declaring = True
                try:
                    declared = declare_parameters(self, more)
                finally:
                    self.declaring = False
                self.params.update(declared)
                self.laws.declare(declared)
            law = self.law.select(changed["controller"])
            self.get_logger().info(f"controller switched to {law.name} from sample {self.next_sample}")
        live = {name: value for name, value in changed.items() if name != "controller"}
        for name in self.laws.apply(live):
            self.params[name] = live[name]
            self.get_logger().info(f"{name} = {live[name]!r} from sample {self.next_sample}")

    def apply_schedule(self, k: int) -> None:
        """A scheduled switch due at sample k sets the parameter, as a live switch does (the same log line)."""
        law = self.step.due(k)
        if law is not None and law != self.law.name:
            self.set_parameters([Parameter("controller", value=law)])

    def receiver(self, name, store):
        def receive(data: bytes) -> None:
            message = self.decode(name, data)
            if message["sample"] < self.next_sample:
                return  # an estimate for a sample already answered (the law did not need it)
            store[message["sample"]] = message
            self.try_compute()

        return receive

    def try_compute(self) -> None:
        if self.realtime and self.legs:
            # answer the newest measured sample; older ones are dropped (their deadline has passed)
            newest = max(self.legs)
            for stale in [s for s in self.legs if s < newest]:
                del self.legs[stale]
            self.next_sample = max(self.next_sample, newest)
        k = self.next_sample
        while k in self.legs and k in self.references:
            self.apply_schedule(k)
            if self.law.needs_estimate and k not in self.estimates:
                break
            reference, legs = self.references.pop(k), self.legs.pop(k)
            estimate = self.estimates.pop(k, None)
            if not (np.all(np.isfinite(legs["length"])) and np.all(np.isfinite(legs["velocity"]))):
                self.plant_broken(k, legs)
                return
            started = self.probe.start()
            try:
                force, problem = self.step.compute(k, (reference["q"], reference["qd"], reference["qdd"]),
                                                   legs["length"], legs["velocity"],
                                                   None if estimate is None else (estimate["q"], estimate["qd"]))
            except LawError as exc:
                self.fail(exc)
                return
            self.probe.stop("compute", "law", k, started)
            if problem and self.law.name not in self.warned:
                self.warned.add(self.law.name)
                self.get_logger().warning(f"law {self.law.name!r} at sample {k}: {problem}; the plant refuses such a "
                                          f"command (counted in its summary) and holds the last one")
            self.send(self.commands, "command", messages.command(k, self.period_ns, force, self.law.name))
            k += 1
            self.next_sample = k
        if self.realtime and self.next_sample - self.pruned > 100:
            for stale in range(self.pruned, self.next_sample):  # skipped samples' references and estimates
                self.references.pop(stale, None)
                self.estimates.pop(stale, None)
            self.pruned = self.next_sample

    def fail(self, exc: LawError) -> None:
        """A law raised: its traceback to this node's log, the reason as the error line, the run ends (exit 3)."""
        traceback.print_exception(exc.__cause__ or exc, file=sys.stderr)
        print(lines.error(f"{exc} (its traceback: logs/{self.get_name()}.log)"), file=sys.stderr, flush=True)
        self.exit_code, self.done = exits.FAILED, True
        self.legs.clear()

    def plant_broken(self, k: int, legs: dict) -> None:
        """The plant reported legs that are not numbers (an external plant's fault; this workbench's guards its
        own): no command can answer them. One line naming the sample and the values; the run ends (exit 3)."""
        print(lines.error(f"leg_state of sample {k} from the plant is not finite (lengths {legs['length'].tolist()}, "
                          f"rates {legs['velocity'].tolist()}): no command answers it; is the plant broken?"),
              file=sys.stderr, flush=True)
        self.exit_code, self.done = exits.FAILED, True
        self.legs.clear()

    def on_diagnostics(self, data: bytes) -> None:
        if status.ended(self.decode("diagnostics", data)["status"]):
            self.done = True

    def poll(self) -> None:
        self.gate.poll()
