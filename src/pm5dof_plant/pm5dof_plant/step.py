"""One sample of the plant around its physics: the plant node and the plain loop run this same step.

Sample k (t_k = k T):
- ``measured()``: what the legs' sensors report of the state at t_k (``hardware.LegSensors``; once per sample, in
  order, as they keep state of their own);
- ``truth()``: the exact state (q, qd, gamma) at t_k;
- ``accept(command)``: the guard's ruling on the command for sample k (not finite or above the force limit:
  refused, the last accepted one held);
- ``advance(force, rejected)``: the force that acts over the sample after the drives (``hardware.LegDrives``), the
  friction at t_k and the cutting disturbance N_k (eq. 35), the integration to t_k+1 with both held, and the
  end-stop check at t_k+1 (``Guard.state_problem``): an :class:`Advanced` with all of it.

So the node (``pm5dof_plant.node``: topics and timing around the step) and the plain loop
(``pm5dof_loop.simulation``) agree by construction, not by two copies kept alike.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .disturbance import CuttingDisturbance
from .hardware import LegDrives, LegSensors
from .plant import Guard, Plant


@dataclass
class Advanced:
    """What sample k's step did."""
    k: int                      # the sample integrated (t_k to t_k+1)
    force: np.ndarray           # the force that acted over it, after the drives
    friction: np.ndarray        # the limb friction at t_k
    disturbance: np.ndarray     # N_k
    rejected: bool              # the command was refused (the last accepted one held)
    problem: str | None         # an end stop or a state that is not finite at t_k+1: why the plant stops


def contract_problem(plant, measured, finite: bool = True) -> str | None:
    """What a plant gives that its contract (``physics``) does not allow, or None: ``measured`` (``measure()``'s
    L, Ldot, gamma, friction) and its ``q``, ``qd``, five numbers each (gamma one), and with ``finite`` numbers at
    all. Said naming the plant: a plug-in's fault, not the run's. (One concatenation when all is well: it runs
    every sample.)"""
    try:
        lengths, rates, gamma, friction = measured
        stacked = np.concatenate((plant.q, plant.qd, lengths, rates, friction))
        if stacked.shape == (25,) and np.ndim(gamma) == 0 and (
                not finite or (np.isfinite(stacked).all() and np.isfinite(gamma))):
            return None
    except (TypeError, ValueError):
        pass
    name = getattr(plant, "name", "") or type(plant).__name__
    try:
        lengths, rates, gamma, friction = measured
    except (TypeError, ValueError):
        return f"plant {name!r}: measure() must give (L, Ldot, gamma, friction), got {str(measured)[:80]}"
    for what, value in (("q", plant.q), ("qd", plant.qd), ("L", lengths), ("Ldot", rates), ("friction", friction)):
        if np.shape(value) != (5,):
            return f"plant {name!r}: its {what} must be five numbers, got shape {np.shape(value)}"
        if finite and not np.all(np.isfinite(np.asarray(value, dtype=float))):
            return f"plant {name!r}: its {what} at sample {plant.k} is not finite ({np.asarray(value).tolist()})"
    if np.ndim(gamma):
        return f"plant {name!r}: its gamma must be one number, got shape {np.shape(gamma)}"
    return f"plant {name!r}: its gamma at sample {plant.k} is not finite ({gamma!r})" if finite else None


class PlantStep:
    """The plant (``Plant``, or any plant of the plant door: ``physics``), its guard, its legs' sensors and drives
    (None: ideal) and its disturbance (None: none, zeros), stepped a sample at a time. What the plant gives is held
    to its contract (``contract_problem``): a plant that breaks it at the start is refused (ValueError), during the
    run it stops the run as an end stop does, naming the plant."""

    def __init__(self, plant: Plant, guard: Guard, sensors: LegSensors | None = None,
                 drives: LegDrives | None = None, disturbance: CuttingDisturbance | None = None):
        self.plant, self.guard = plant, guard
        self.sensors, self.drives, self.disturbance = sensors, drives, disturbance
        self.current = plant.measure()  # (L, Ldot, gamma, friction) at t_k
        problem = contract_problem(plant, self.current)
        if problem:
            raise ValueError(f"{problem} at its start")

    @classmethod
    def of(cls, machine, disturbance: bool = True) -> "PlantStep":
        """The step of an assembled machine (``assembly.SimulatedPlant``); ``disturbance=False``: none at all
        (the plain loop of a scenario without one, whose N_k are exact zeros)."""
        return cls(machine.plant, machine.guard, machine.sensors, machine.drives,
                   machine.disturbance if disturbance else None)

    @property
    def k(self) -> int:
        return self.plant.k

    def measured(self) -> tuple[np.ndarray, np.ndarray]:
        """(L, Ldot) as the sensors report them at t_k: call once per sample, in order."""
        lengths, rates = self.current[0], self.current[1]
        return (lengths, rates) if self.sensors is None else self.sensors.measure(lengths, rates)

    def truth(self) -> tuple[np.ndarray, np.ndarray, float]:
        """(q, qd, gamma) at t_k, exact."""
        return self.plant.q, self.plant.qd, self.current[2]

    def accept(self, command: np.ndarray) -> tuple[np.ndarray, bool]:
        """(the force to apply, whether ``command`` was refused)."""
        return self.guard.accept(command)

    def advance(self, force: np.ndarray, rejected: bool = False) -> Advanced:
        """Integrate sample k with ``force`` (an accepted command) through the drives and N_k held."""
        k = self.plant.k
        noise = self.disturbance.sample(k) if self.disturbance is not None else np.zeros(5)
        friction = self.current[3]
        acting = force if self.drives is None else self.drives.apply(force)  # once per sample, in order
        self.plant.step(acting, noise)
        self.current = self.plant.measure()
        problem = contract_problem(self.plant, self.current)
        if problem is None:
            problem = self.guard.state_problem(self.current[0])  # the end stops
        elif contract_problem(self.plant, self.current, finite=False) is None and not (
                np.isfinite(self.plant.q).all() and np.isfinite(self.plant.qd).all()):
            problem = self.guard.state_problem(self.current[0]) or problem  # a state that blew up: the guard says
        return Advanced(k, acting, friction, noise, rejected, problem)
