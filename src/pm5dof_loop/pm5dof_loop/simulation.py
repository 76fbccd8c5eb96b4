"""The closed loop without ROS: trajectory -> plant -> FK -> controller -> plant, one sample at a time.

The same sequence the node graph runs in lockstep mode (sample k: measure, estimate, command F_k from
the sample at t_k, integrate to t_k+1 with F_k and N_k held), in one Python loop: the reference for the
graph, the tests and the benchmarks.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from pm5dof_control.laws import ActiveLaw, ControlLaw, LawSchedule
from pm5dof_control.step import ControllerStep
from pm5dof_graph.params import DURATION
from pm5dof_plant import CuttingDisturbance, Mechanism, Plant
from pm5dof_plant.hardware import LegDrives, LegSensors
from pm5dof_plant.parameters import sample_period_ns
from pm5dof_plant.plant import Guard, PlantStopped
from pm5dof_plant.scenario import scenario_duration
from pm5dof_plant.step import PlantStep
from pm5dof_trajectory.signals import Signal

from .choices import RunChoices
from .run import RunConfig


@dataclass
class SimulationResult:
    time: np.ndarray          # (n,) sample times t_k
    reference: np.ndarray     # (n, 5) q_d(t_k)
    truth: np.ndarray         # (n, 5) q(t_k)
    truth_rate: np.ndarray    # (n, 5) qd(t_k)
    estimate: np.ndarray      # (n, 5) q^(t_k) (nan when the law needs none)
    force: np.ndarray         # (n, 5) F_k applied over [t_k, t_k+1)
    disturbance: np.ndarray   # (n, 5) N_k
    rejected: int = 0         # commands the plant refused (not finite or above the force limit), the last held

    @property
    def position_error(self) -> np.ndarray:
        return self.truth - self.reference


def simulate(plant: Plant, signal: Signal, law: ControlLaw, duration: float,
             disturbance: CuttingDisturbance | None = None, estimator=None,
             switches: Sequence[tuple[float, ControlLaw]] = (), force_limit: float = math.inf,
             recorder=None, sensors: LegSensors | None = None, drives: LegDrives | None = None) -> SimulationResult:
    """Run ``duration`` seconds (``round(duration / T)`` samples) of the closed loop from the plant's state.

    ``switches``: (time, law) pairs, each law computing from sample round(time / T) on (``laws.LawSchedule``, as
    the controller node), activated as there (``laws.ActiveLaw``: ``on_activate`` at the first sample and at each
    switch, ``on_deactivate`` when switched away; a law that raises stops the loop with a ``LawError`` naming it
    and the sample; one that returns no five finite numbers is refused by the guard, counted). With an
    ``estimator`` every sample is estimated, as the FK node does, whichever law
    runs (so a Newton estimator's warm start is the graph's). The plant node's rules hold (``Guard``): a command
    above ``force_limit`` or not finite is refused and the last accepted one held; an end stop or a state that is
    not finite raises PlantStopped with the reason. A ``recorder`` (``pm5dof_bag.loop_bag.LoopRecorder``) gets
    every sample's messages, as the graph's nodes would publish them, and is closed at the end or the stop.
    ``sensors`` and ``drives`` (``pm5dof_plant.hardware``, as the plant node has them; None: ideal) give what the
    estimator and the law see of the legs and the force that acts; the guard's end stops act on the true legs."""
    count = int(round(duration / plant.sample_period))
    by_name = {law.name: law, **{switched.name: switched for _, switched in switches}}
    schedule = LawSchedule([(time, switched.name) for time, switched in switches], plant.sample_period)
    control = ControllerStep(ActiveLaw(by_name, law.name), schedule, plant.sample_period)  # the controller's step
    arrays = {name: np.full((count, 5), np.nan) for name in
              ("reference", "truth", "truth_rate", "estimate", "force", "disturbance")}
    times = np.empty(count)
    guard = Guard(plant, force_limit)
    step = PlantStep(plant, guard, sensors, drives, disturbance)  # the plant node's step
    period_ns = sample_period_ns(plant.sample_period)
    lengths, rates = step.measured()
    for i in range(count):
        t = plant.time
        q_d, qd_d, qdd_d = signal.evaluate(t)
        due = control.due(i)
        if due is not None:
            control.active.select(due)
        estimate = None
        if estimator is not None:  # as the FK node: a failed solve holds the last estimate, marked invalid
            estimate = estimator.estimate(lengths, rates)
            arrays["estimate"][i] = estimate.q
        try:
            command, _ = control.compute(plant.k, (q_d, qd_d, qdd_d), lengths, rates,
                                         None if estimate is None else (estimate.q, estimate.qd))
        except Exception:
            if recorder is not None:
                recorder.close(plant.k, period_ns, "a law raised")
            raise
        law = control.law
        force, rejected = step.accept(command)
        q, qd, gamma = step.truth()
        done = step.advance(force, rejected)
        if recorder is not None:
            recorder.sample(done.k, period_ns, (q_d, qd_d, qdd_d), lengths, rates, (q, qd, gamma), estimate,
                            dict(force=command, controller=law.name),
                            dict(force=done.force, friction=done.friction, disturbance=done.disturbance,
                                 rejected=rejected))
        times[i] = t
        arrays["reference"][i] = q_d
        arrays["truth"][i] = q
        arrays["truth_rate"][i] = qd
        arrays["force"][i] = done.force
        arrays["disturbance"][i] = done.disturbance
        if done.problem:
            if recorder is not None:
                recorder.close(plant.k, period_ns, done.problem)
            raise PlantStopped(done.problem)
        if i + 1 < count:
            lengths, rates = step.measured()
    if recorder is not None:
        recorder.close(plant.k, period_ns)
    return SimulationResult(time=times, **arrays, rejected=guard.rejected)


def simulate_scenario(scenario_name: str, controller: str | None = None, duration: float | None = None,
                      omega: float | None = None, fk_method: str | None = None, seed: int | None = None,
                      substeps: int | None = None, mechanism: Mechanism | None = None,
                      params_files: Sequence[str | os.PathLike] = (),
                      switches: Sequence[tuple[float, str]] | None = None, recorder=None,
                      plant: str | None = None) -> SimulationResult:
    """A scenario of config/scenarios/ under one controller: the same params files a run of the graph reads
    (``pm5dof_plant.scenario.run_files``, then ``params_files``), then the arguments as scripts/run.sh's options
    are (``choices.RunChoices``), read once into a ``RunConfig``; each part is assembled from its own node's values
    by the factory that node uses (``SimulatedPlant``, ``laws_from_values``, ``estimator_from_values``,
    ``signal_from_values``).

    So a params file for one node alone (``/**/controller``: a model mismatch) acts on that part only, as in the
    graph. ``mechanism`` replaces all three parts' mechanism; ``substeps`` the plant's RK4 steps per sample;
    ``plant`` the plant's physics (``--plant``: lagrangian, mujoco or a plug-in's); ``duration`` None: the
    scenario's ``scenario.duration``, else 10 s, as a run without ``--duration``."""
    if duration is None:  # as scripts/run.sh without --duration: the scenario's, else the default
        duration = scenario_duration(scenario_name) or DURATION.default
    choices = RunChoices(controller=controller, fk=fk_method, seed=seed, omega=omega, duration=duration, plant=plant,
                         switches=None if switches is None else tuple(f"{time!r}:{law}" for time, law in switches))
    config = RunConfig.of_scenario(scenario_name, params_files, choices)
    machine = config.machine(mechanism, substeps)
    laws = config.laws(mechanism)
    law = laws[config.control.controller]
    switched = [(time, laws[name]) for time, name in config.control.switches]
    disturbance = machine.disturbance if machine.scenario.disturbance else None
    estimator = None
    # the FK node estimates every sample whatever the law: a recorded loop does too, so its bag has the graph's
    # estimate messages (the laws that use none compute the same either way)
    if recorder is not None or law.needs_estimate or any(other.needs_estimate for _, other in switched):
        estimator = config.estimator(mechanism)
    return simulate(machine.plant, config.signal, law, config.duration, disturbance, estimator, switched,
                    machine.integrator.force_limit, recorder, machine.sensors, machine.drives)
