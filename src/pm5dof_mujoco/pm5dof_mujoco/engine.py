"""The mechanism in MuJoCo: set a pose, apply leg forces held over a control sample, read the legs back.

``MujocoPlant`` has the stepping interface of ``pm5dof_plant.Plant`` (``step(force)``, ``time``, ``k``,
``sample_period``), so the same control loop drives either model. Its measurements come from the engine's own
state (slide coordinates and velocities, the free body's pose), not from the Lagrangian model.
"""
from __future__ import annotations

import math

import numpy as np

from pm5dof_plant import Mechanism

from .mjcf import EngineSettings, base_points, build_mjcf, platform_points


def _mujoco():
    try:
        import mujoco
    except ImportError as error:  # pragma: no cover - the set-up installs it
        raise ImportError("mujoco is not installed: run scripts/setup.sh (it installs requirements.txt)") from error
    return mujoco


def _frame(z_axis, x_hint=None) -> np.ndarray:
    """A rotation matrix whose third column is ``z_axis`` and whose first is ``x_hint`` made normal to it
    (the minimal rotation from the base z axis when no hint is given)."""
    z = z_axis / np.linalg.norm(z_axis)
    if x_hint is None:
        axis = np.cross([0.0, 0.0, 1.0], z)
        sine, cosine = np.linalg.norm(axis), z[2]
        if sine < 1e-12:
            return np.eye(3) if cosine > 0 else np.diag([1.0, -1.0, -1.0])
        k = axis / sine
        skew = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
        return np.eye(3) + sine * skew + (1 - cosine) * skew @ skew
    x = x_hint - (x_hint @ z) * z
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


def euler_from_rotation(rotation) -> tuple[float, float, float]:
    """(alpha, beta, gamma) of R = Rz(beta) Ry(gamma) Rx(alpha) (eq. 1)."""
    alpha = math.atan2(rotation[2, 1], rotation[2, 2])
    beta = math.atan2(rotation[1, 0], rotation[0, 0])
    gamma = math.asin(-max(-1.0, min(1.0, rotation[2, 0])))
    return alpha, beta, gamma


class MujocoPlant:
    """One MuJoCo simulation of the mechanism, started at rest at pose ``q0``."""

    def __init__(self, mechanism: Mechanism, q0, sample_period: float = 1e-3,
                 settings: EngineSettings | None = None):
        mujoco = self._mj = _mujoco()
        self.mechanism = mechanism
        settings = settings or EngineSettings()
        self.settings = settings
        self.xml = build_mjcf(mechanism.parameters, settings)
        self.model = mujoco.MjModel.from_xml_string(self.xml)
        self.data = mujoco.MjData(self.model)
        steps = sample_period / settings.timestep
        if abs(steps - round(steps)) > 1e-9 or round(steps) < 1:
            raise ValueError(f"the sample period {sample_period} s is not a whole number of engine steps of "
                             f"{settings.timestep} s")
        self.steps_per_sample = int(round(steps))
        self.sample_period = sample_period
        model = self.model
        self._leg_qpos = np.array([model.jnt_qposadr[model.joint(f"leg{i}").id] for i in range(1, 6)])
        self._leg_dof = np.array([model.jnt_dofadr[model.joint(f"leg{i}").id] for i in range(1, 6)])
        self._ball_qpos = [model.jnt_qposadr[model.joint(f"ball{i}").id] for i in range(1, 6)]
        self._free_qpos = model.jnt_qposadr[model.joint("platform").id]
        self._free_dof = model.jnt_dofadr[model.joint("platform").id]
        self._base = base_points(mechanism.parameters)
        self._platform = platform_points(mechanism.parameters)
        self._connects = [(f"tip{i}", f"p{i}") for i in range(1, 6)] + [("tip_axis1", "p1_axis")]
        self._site_names = sorted({name for pair in self._connects for name in pair})
        self.k = 0
        self.set_pose(q0)

    # ------------------------------------------------------------------ state
    def set_pose(self, q) -> None:
        """Assemble the mechanism at rest at task pose q (the limbs from the inverse kinematics)."""
        mujoco, data = self._mj, self.data
        q = np.asarray(q, dtype=float)
        rotation = self.mechanism.rotation(q)
        position = q[:3]
        data.qpos[:] = 0.0
        data.qvel[:] = 0.0
        data.ctrl[:] = 0.0
        quat = np.empty(4)
        for i in range(5):
            tip = rotation @ self._platform[i] + position
            axis = tip - self._base[i]
            frame = _frame(axis, rotation[:, 0] if i == 0 else None)  # limb 1's revolute axis: the platform's x
            mujoco.mju_mat2Quat(quat, frame.reshape(-1))
            data.qpos[self._ball_qpos[i]:self._ball_qpos[i] + 4] = quat
            data.qpos[self._leg_qpos[i]] = np.linalg.norm(axis)
        mujoco.mju_mat2Quat(quat, rotation.reshape(-1))
        data.qpos[self._free_qpos:self._free_qpos + 3] = position
        data.qpos[self._free_qpos + 3:self._free_qpos + 7] = quat
        data.time = 0.0
        self.k = 0
        mujoco.mj_forward(self.model, data)

    @property
    def time(self) -> float:
        return self.k * self.sample_period

    @property
    def rotation(self) -> np.ndarray:
        """The end-effector's R, from the free joint's quaternion in qpos (the state after the last step)."""
        matrix = np.empty(9)
        self._mj.mju_quat2Mat(matrix, self.data.qpos[self._free_qpos + 3:self._free_qpos + 7])
        return matrix.reshape(3, 3)

    @property
    def q(self) -> np.ndarray:
        """The task pose [x, y, z, alpha, beta] read from the free body."""
        alpha, beta, _ = euler_from_rotation(self.rotation)
        position = self.data.qpos[self._free_qpos:self._free_qpos + 3]
        return np.array([*position, alpha, beta])

    @property
    def gamma(self) -> float:
        return euler_from_rotation(self.rotation)[2]

    def measure(self) -> tuple[np.ndarray, np.ndarray]:
        """(L, Ldot): the slide coordinates and velocities."""
        return self.data.qpos[self._leg_qpos].copy(), self.data.qvel[self._leg_dof].copy()

    def _site_positions(self) -> dict:
        """World positions of the connect sites at the current qpos. (After mj_step MuJoCo's derived positions
        belong to its last RK4 stage, not to the new state: recompute the kinematics, which changes no state.)"""
        self._mj.mj_kinematics(self.model, self.data)
        return {name: self.data.site_xpos[self.model.site(name).id].copy() for name in self._site_names}

    def constraint_violation(self) -> float:
        """Largest distance (m) between the two sites of a loop-closing connect constraint."""
        sites = self._site_positions()
        return max(float(np.linalg.norm(sites[a] - sites[b])) for a, b in self._connects)

    def revolute_violation(self) -> float:
        """|u_1 . x'|: how far limb 1 is from normal to the revolute axis (0 on the plane constraint, eq. 4)."""
        tip = self._site_positions()["tip1"]
        direction = (tip - self._base[0]) / np.linalg.norm(tip - self._base[0])
        return abs(float(direction @ self.rotation[:, 0]))

    def equality_rows(self, equality: int) -> np.ndarray:
        """The constraint rows (indices into efc_*) of equality ``equality`` (0-4: the limbs' tips, 5: the
        second point of limb 1's revolute axis)."""
        data = self.data
        return np.flatnonzero(self._equality_mask() & (data.efc_id[:data.nefc] == equality))

    def _equality_mask(self) -> np.ndarray:
        """Which of the current constraint rows belong to equality constraints."""
        return self.data.efc_type[:self.data.nefc] == self._mj.mjtConstraint.mjCNSTR_EQUALITY

    # ------------------------------------------------------------------ dynamics
    def step(self, force, disturbance=None) -> None:
        """Advance one control sample with the leg forces held (``disturbance`` is not modelled here)."""
        if disturbance is not None and np.any(disturbance):
            raise ValueError("the MuJoCo model takes no cutting disturbance; validate with it off")
        self.data.ctrl[:] = force
        for _ in range(self.steps_per_sample):
            self._mj.mj_step(self.model, self.data)
        self.k += 1

    def holding_forces(self, q) -> tuple[np.ndarray, float]:
        """Leg forces that hold the mechanism at rest at q, from MuJoCo's own statics, and the residual.

        At rest the bias force is gravity; statics needs ``qfrc_bias = A^T F + J_eq^T lambda`` with A the slide
        rows (the actuators) and J_eq the connect constraints' Jacobian; solved by least squares over (F,
        lambda). The residual (N) says whether the equilibrium exists exactly.
        """
        self.set_pose(q)
        mujoco, model, data = self._mj, self.model, self.data
        nv = model.nv
        jacobian = np.zeros((data.nefc, nv))
        if mujoco.mj_isSparse(model):
            mujoco.mju_sparse2dense(jacobian, data.efc_J, data.efc_J_rownnz, data.efc_J_rowadr, data.efc_J_colind)
        else:
            jacobian[:] = data.efc_J[:data.nefc * nv].reshape(data.nefc, nv)
        rows = self._equality_mask()
        actuation = np.zeros((5, nv))
        actuation[np.arange(5), self._leg_dof] = 1.0
        system = np.vstack([actuation, jacobian[rows]]).T
        solution, *_ = np.linalg.lstsq(system, data.qfrc_bias.copy(), rcond=None)
        residual = float(np.max(np.abs(system @ solution - data.qfrc_bias)))
        return solution[:5], residual
