"""The mechanism in MuJoCo as a plant of the loop (``--plant mujoco``): the plant door's contract
(``pm5dof_plant.physics``) on the engine of ``engine.MujocoPlant``.

Over each sample the leg forces F_k and the disturbance N_k are held, as the paper's plant holds them, and the
rest is the engine's: its multibody model with loop-closure constraints (``mjcf``), its RK4 at ``physics.timestep``
(a whole number of engine steps a sample). At the start of every engine step the plant adds, in MuJoCo's
generalized forces (``qfrc_applied``):

- the limb friction of docs/model.md, ``-Ff_i(Ldot_i)`` on each leg's slide joint, at the engine's own leg rates;
- the cutting disturbance of eq. 35 as the equation of motion has it (``M qdd + C qd + G + N = W^T (F - Ff)``):
  the world force ``-N[:3]`` at the end-effector's origin o' (the free joint's origin, so MuJoCo's generalized
  force is that force on the joint's linear dofs), whose position is q's x, y, z: its generalized force in q is
  exactly ``-N``. A disturbance with moments about alpha or beta (the paper's has none)
  is refused when the plant is built: their generalized force depends on gamma(q) and is not mapped here.

What it reports comes from the engine's state, not from the Lagrangian model: the legs from the slide joints,
q from the free body (alpha, beta from its rotation, eq. 1), qd from its velocities (the Euler rates solved from
the angular velocity), gamma from its rotation.
"""
from __future__ import annotations

import math

import numpy as np

from pm5dof_graph.params import Param
from pm5dof_plant.friction import limb_friction
from pm5dof_plant.physics import Physics, PlantContext

from .engine import MujocoPlant, euler_from_rotation
from .mjcf import EngineSettings

DEFAULTS = EngineSettings()


def euler_rates(rotation: np.ndarray, alpha: float, beta: float, gamma: float, omega_world: np.ndarray):
    """(alpha_dot, beta_dot) of R = Rz(beta) Ry(gamma) Rx(alpha) turning at ``omega_world``:
    omega = alpha_dot Rz(beta) Ry(gamma) e_x + gamma_dot Rz(beta) e_y + beta_dot e_z, solved for the three rates."""
    cb, sb, cg, sg = math.cos(beta), math.sin(beta), math.cos(gamma), math.sin(gamma)
    about_x = np.array([cb * cg, sb * cg, -sg])  # Rz(beta) Ry(gamma) e_x
    about_y = np.array([-sb, cb, 0.0])            # Rz(beta) e_y
    about_z = np.array([0.0, 0.0, 1.0])
    rates = np.linalg.solve(np.column_stack([about_x, about_z, about_y]), omega_world)
    return rates[0], rates[1]


class MujocoPhysics(Physics):
    """The mechanism of the plant node's values in MuJoCo, with the paper's friction and disturbance applied."""

    name = "mujoco"
    parameters = (
        Param("timestep", default=DEFAULTS.timestep, positive=True, maximum=1e-3,
              description="the engine's RK4 step (s); a whole number of them makes a sample"),
        Param("iterations", kind=int, default=DEFAULTS.iterations, minimum=1, maximum=10000,
              description="the constraint solver's iterations per step"),
    )

    def __init__(self, context: PlantContext, params):
        amplitude = np.asarray(context.disturbance_amplitude, dtype=float)
        if np.any(amplitude[3:] != 0):
            raise ValueError(f"plant 'mujoco': the cutting disturbance's moments (amplitude {amplitude[3:].tolist()} "
                             f"about alpha, beta) are not applied by the MuJoCo plant; give them 0 (the paper's "
                             f"eq. 35 has none) or use --plant lagrangian")
        settings = EngineSettings(timestep=float(params["timestep"]), iterations=int(params["iterations"]))
        self.mechanism = context.mechanism
        self.friction = context.friction
        self.engine = MujocoPlant(context.mechanism, context.initial_pose, context.integrator.sample_period, settings)
        self.sample_period = self.engine.sample_period
        self._mj = self.engine._mj
        self._legs = self.engine._leg_dof
        self._free = self.engine._free_dof

    # ------------------------------------------------------------------ state
    @property
    def k(self) -> int:
        return self.engine.k

    @property
    def q(self) -> np.ndarray:
        return self.engine.q

    @property
    def qd(self) -> np.ndarray:
        """x, y, z rates of o' and the Euler rates, from the free body's velocity (linear: world frame; angular:
        the body's own, as MuJoCo's free joint has them)."""
        data = self.engine.data
        rotation = self.engine.rotation
        alpha, beta, gamma = euler_from_rotation(rotation)
        linear = data.qvel[self._free:self._free + 3]
        omega_world = rotation @ data.qvel[self._free + 3:self._free + 6]
        alpha_dot, beta_dot = euler_rates(rotation, alpha, beta, gamma, omega_world)
        return np.array([*linear, alpha_dot, beta_dot])

    def measure(self) -> tuple[np.ndarray, np.ndarray, float, np.ndarray]:
        lengths, rates = self.engine.measure()
        friction = limb_friction(rates, self.friction) if self.friction is not None else np.zeros(5)
        return lengths, rates, self.engine.gamma, friction

    # ------------------------------------------------------------------ dynamics
    def step(self, force, disturbance=None) -> None:
        mujoco, model, data = self._mj, self.engine.model, self.engine.data
        force = np.asarray(force, dtype=float)
        pushed = None if disturbance is None else -np.asarray(disturbance, dtype=float)[:3]
        data.ctrl[:] = force
        for _ in range(self.engine.steps_per_sample):
            data.qfrc_applied[:] = 0.0
            if self.friction is not None:
                data.qfrc_applied[self._legs] -= limb_friction(data.qvel[self._legs], self.friction)
            if pushed is not None:
                # a world force at o', the free joint's own origin: its generalized force is the force itself on the
                # joint's three linear dofs (world frame), none on its angular ones, whatever the state
                data.qfrc_applied[self._free:self._free + 3] += pushed
            mujoco.mj_step(model, data)
        data.qfrc_applied[:] = 0.0
        self.engine.k += 1
