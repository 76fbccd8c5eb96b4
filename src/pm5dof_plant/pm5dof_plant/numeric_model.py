"""A test oracle, not part of the simulator: an independent, plain-numpy evaluation of the model by finite
differences. Nothing of the workbench's runtime imports it (tests/system/test_structure.py checks that).

It shares nothing with the CasADi model but the parameters: the energies are the paper's formulas
(eqs. 16-23, with the model.md errata) written out directly, and every derivative is a central finite
difference. It is slow and accurate to about 1e-8 relative; it exists to check the fast model (tests)
and as the baseline the benchmark prints next to it.
"""
from __future__ import annotations

import numpy as np

from .parameters import MechanismParameters

_ANGLES = np.array([2 * np.pi * j / 3 - np.pi / 6 for j in (1, 2, 3)])


class NumericModel:
    def __init__(self, parameters: MechanismParameters, step: float = 1e-6):
        self.par = parameters
        self.step = step
        r1, r2, h = parameters.R1, parameters.R2, parameters.H
        base_angles = np.concatenate([_ANGLES, [3 * np.pi / 4, np.pi / 4]])
        self.base = np.stack([r1 * np.cos(base_angles), r1 * np.sin(base_angles), np.zeros(5)], axis=1)
        b = np.array([2 * np.pi * (k - 2) / 3 - np.pi / 6 for k in (4, 5)])
        platform = [[r2 * np.cos(a), r2 * np.sin(a), 0.0] for a in _ANGLES]
        platform += [[r2 * np.cos(a), r2 * np.sin(a), h] for a in b]
        self.platform = np.array(platform)

    # ---------------------------------------------------------------- kinematics
    def gamma(self, q):
        x, y, z, _, beta = q
        return np.arctan((x * np.cos(beta) + (y - self.par.R1) * np.sin(beta)) / z)

    def rotation(self, q):
        alpha, beta, gamma = q[3], q[4], self.gamma(q)
        ca_, sa, cb, sb, cg, sg = np.cos(alpha), np.sin(alpha), np.cos(beta), np.sin(beta), np.cos(gamma), np.sin(gamma)
        rz = np.array([[cb, -sb, 0], [sb, cb, 0], [0, 0, 1]])
        ry = np.array([[cg, 0, sg], [0, 1, 0], [-sg, 0, cg]])
        rx = np.array([[1, 0, 0], [0, ca_, -sa], [0, sa, ca_]])
        return rz @ ry @ rx

    def tips(self, q):
        return q[:3] + self.platform @ self.rotation(q).T

    def leg_lengths(self, q):
        return np.linalg.norm(self.tips(q) - self.base, axis=1)

    def _gradient(self, f, q, step=None):
        """Central differences of f (scalar or array valued) in each coordinate; last axis is the coordinate."""
        step = self.step if step is None else step
        columns = []
        for j in range(5):
            e = np.zeros(5)
            e[j] = step
            columns.append((np.asarray(f(q + e)) - np.asarray(f(q - e))) / (2 * step))
        return np.stack(columns, axis=-1)

    def jacobian(self, q):
        return self._gradient(self.leg_lengths, np.asarray(q, float))

    # ---------------------------------------------------------------- energies (eqs. 16-23)
    def kinetic_energy(self, q, qd):
        q, qd = np.asarray(q, float), np.asarray(qd, float)
        par = self.par
        R = self.rotation(q)
        r_dot = self._gradient(self.rotation, q, 1e-5) @ qd          # dR/dt = sum_j dR/dq_j qd_j
        skew = R.T @ r_dot
        omega_body = np.array([skew[2, 1], skew[0, 2], skew[1, 0]])
        omega = R @ omega_body
        energy = 0.0
        for b, p_local in zip(self.base, self.platform, strict=True):
            arm = R @ p_local
            leg = q[:3] + arm - b
            length = np.linalg.norm(leg)
            unit = leg / length
            v_tip = qd[:3] + np.cross(omega, arm)
            length_rate = unit @ v_tip
            swing = np.cross(unit, v_tip) / length
            energy += 0.5 * (par.Jc1 + par.m1 * par.e1 ** 2) * swing @ swing                    # eq. 16
            energy += (0.5 * par.m2 * length_rate ** 2                                         # eq. 17
                       + 0.5 * (par.Jc2 + par.m2 * (length - par.e2) ** 2) * swing @ swing)
        com_arm = par.e3 * R @ np.array([0.0, 0.0, par.H])
        v_com = qd[:3] + np.cross(omega, com_arm)
        inertia = np.diag([par.Ixx, par.Iyy, par.Izz])
        energy += 0.5 * par.m3 * v_com @ v_com + 0.5 * omega_body @ inertia @ omega_body  # eq. 18
        return energy

    def potential_energy(self, q):
        q = np.asarray(q, float)
        par = self.par
        R = self.rotation(q)
        energy = 0.0
        for b, p_local in zip(self.base, self.platform, strict=True):
            leg = q[:3] + R @ p_local - b
            length = np.linalg.norm(leg)
            unit = leg / length
            energy += par.g * (par.m1 * (b[2] - par.e1 * unit[2]) + par.m2 * (b[2] + (length - par.e2) * unit[2]))
        energy += par.g * par.m3 * (q[2] + par.e3 * (R @ np.array([0.0, 0.0, par.H]))[2])
        return energy

    # ---------------------------------------------------------------- dynamics
    def mass_matrix(self, q):
        """T is quadratic in qd, so M_ij = T(e_i + e_j) - T(e_i) - T(e_j) exactly (polarization)."""
        eye = np.eye(5)
        single = [self.kinetic_energy(q, eye[i]) for i in range(5)]
        mass = np.zeros((5, 5))
        for i in range(5):
            mass[i, i] = 2 * single[i]
            for j in range(i + 1, 5):
                mass[i, j] = mass[j, i] = self.kinetic_energy(q, eye[i] + eye[j]) - single[i] - single[j]
        return mass

    def coriolis(self, q, qd):
        """C qd = (d(M qd)/dq) qd - dT/dq, both by central differences."""
        q, qd = np.asarray(q, float), np.asarray(qd, float)
        step = 1e-4
        momentum_rate = (self.mass_matrix(q + step * qd) @ qd - self.mass_matrix(q - step * qd) @ qd) / (2 * step)
        kinetic_gradient = self._gradient(lambda x: self.kinetic_energy(x, qd), q, step)
        return momentum_rate - kinetic_gradient

    def gravity(self, q):
        return self._gradient(self.potential_energy, np.asarray(q, float), 1e-5)

    def forward_dynamics(self, q, qd, F, N=None, Ff=None):
        N = np.zeros(5) if N is None else np.asarray(N, float)
        Ff = np.zeros(5) if Ff is None else np.asarray(Ff, float)
        rhs = self.jacobian(q).T @ (np.asarray(F, float) - Ff) - self.coriolis(q, qd) - self.gravity(q) - N
        return np.linalg.solve(self.mass_matrix(q), rhs)
