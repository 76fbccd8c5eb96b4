"""The plant integrator: advance the mechanism by one control sample with the command held.

Over each sample [t_k, t_k + T) the actuator force F_k and the disturbance N_k are held, while the
limb friction follows the state inside every stage (docs/model.md). The sample is split into
``substeps`` classical RK4 steps of eq. 31, each one call of generated C code.
"""
from __future__ import annotations

import numpy as np

from . import compiled
from .model import Mechanism
from .parameters import FrictionParameters, IntegratorParameters
from .physics import Physics, PlantContext

NO_FRICTION = FrictionParameters(coulomb=0.0, viscous=0.0, smoothing_velocity=1.0)


class Plant(Physics):
    """The paper's Lagrangian plant (eqs. 24-31, compiled): state (q, qd) at sample k of one simulated mechanism,
    integrated by ``substeps`` RK4 steps a sample. Registered as the plant ``lagrangian`` (``physics``)."""

    name = "lagrangian"

    @classmethod
    def build(cls, context: PlantContext, params) -> "Plant":
        return cls(context.mechanism, context.integrator, context.friction, context.initial_pose)

    def __init__(self, mechanism: Mechanism, integrator: IntegratorParameters, friction: FrictionParameters | None,
                 q0, qd0=None, substeps: int | None = None):
        self.mechanism = mechanism
        self.friction = friction or NO_FRICTION
        self.sample_period = integrator.sample_period
        substeps = substeps if substeps is not None else integrator.substeps
        if substeps is None:
            raise ValueError("the integrator's substeps are not given (integrator.substeps: the plant's parameter)")
        self.substeps = int(substeps)
        if self.substeps < 1:
            raise ValueError(f"substeps must be >= 1, got {self.substeps}")
        self.q = np.array(q0, dtype=float)
        self.qd = np.zeros(5) if qd0 is None else np.array(qd0, dtype=float)
        if self.q.shape != (5,) or self.qd.shape != (5,):
            raise ValueError("q0 and qd0 must have shape (5,)")
        self.k = 0
        workspace = compiled.functions()  # buffers of this plant's own
        self._step = workspace["rk4_step"]
        self._outputs = workspace["plant_outputs"]
        self._p = mechanism.parameters.vector()
        self._fp = self.friction.vector()
        self._h = np.array([self.sample_period / self.substeps])
        self._fast = isinstance(self._step, compiled.CompiledFunction)

    def measure(self) -> tuple[np.ndarray, np.ndarray, float, np.ndarray]:
        """(L, Ldot, gamma, friction) at the current state, in one generated-C call."""
        lengths, rates, gamma, friction = self._outputs(self.q, self.qd, self._p, self._fp)
        return lengths, rates, float(gamma[0]), friction

    def step(self, force, disturbance=None) -> None:
        """Advance from t_k to t_k+1 with ``force`` (leg forces, N) and ``disturbance`` (N) held."""
        force = np.asarray(force, dtype=float)
        disturbance = np.zeros(5) if disturbance is None else np.asarray(disturbance, dtype=float)
        if self._fast:
            inputs, outputs = self._step.inputs, self._step.outputs
            inputs[0][:] = self.q
            inputs[1][:] = self.qd
            inputs[2][:] = force
            inputs[3][:] = disturbance
            inputs[4][:] = self._p
            inputs[5][:] = self._fp
            inputs[6][:] = self._h
            for _ in range(self.substeps):
                self._step.run()
                inputs[0][:] = outputs[0]
                inputs[1][:] = outputs[1]
            self.q = outputs[0].copy()
            self.qd = outputs[1].copy()
        else:
            q, qd = self.q, self.qd
            for _ in range(self.substeps):
                q, qd = self._step(q, qd, force, disturbance, self._p, self._fp, self._h)
            self.q, self.qd = q, qd
        self.k += 1


class PlantStopped(RuntimeError):
    """The run ends: the plant's state left what the mechanism allows (``Guard.state_problem``)."""


class Guard:
    """The plant's rules on its commands and its state, the plant node's and the plain loop's alike: a command
    that is not finite or above ``force_limit`` is refused and the last accepted one held (the holding forces at
    the current pose before any was accepted); a state that is not finite or a leg out of its stroke ends the run."""

    def __init__(self, plant: Plant, force_limit: float):
        self.plant = plant
        self.force_limit = force_limit
        self.last_command: np.ndarray | None = None
        self.rejected = 0
        limits, parameters = plant.mechanism.limits, plant.mechanism.parameters
        self.l_total, self.leg_min = parameters.l_total, limits.leg_length_min

    def safe_force(self) -> np.ndarray:
        """What the plant holds instead of a refused command: the last accepted one, else the holding forces."""
        return self.last_command if self.last_command is not None else self.plant.mechanism.holding_forces(self.plant.q)

    def accept(self, force: np.ndarray) -> tuple[np.ndarray, bool]:
        """(the force to apply, whether ``force`` was refused)."""
        if np.all(np.isfinite(force)) and np.max(np.abs(force)) <= self.force_limit:
            self.last_command = force
            return force, False
        self.rejected += 1
        return self.safe_force(), True

    def state_problem(self, lengths: np.ndarray) -> str | None:
        """None while the state is finite and every leg (``lengths``, at the state) within its stroke, else why
        the run must stop."""
        if not (np.all(np.isfinite(self.plant.q)) and np.all(np.isfinite(self.plant.qd))):
            return f"integration blew up before t = {self.plant.time:.3f} s (state not finite)"
        if np.all(lengths <= self.l_total) and np.all(lengths >= self.leg_min):
            return None
        return f"end stop at t = {self.plant.time:.3f} s: {self.plant.mechanism.stroke_violation(lengths)}"
