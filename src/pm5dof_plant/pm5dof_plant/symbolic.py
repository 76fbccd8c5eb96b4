"""The mechanism model as CasADi SX expressions (paper sections 2-3, conventions of docs/model.md).

Everything is a function of the generalized coordinates ``q = [x, y, z, alpha, beta]``, their rates
``qd`` and the parameter vector ``p`` (Table 1 in ``PARAMETER_ORDER``), so one generated library
serves every parameter set. The derivation follows Appendix C of the paper:

* inverse kinematics, eqs. 1-6, with the principal branch of eq. 4 for gamma (model.md erratum on eq. 5);
* kinetic energy T(q, qd), eqs. 16-20, potential energy V(q), eqs. 21-23 (with the model.md errata);
* ``M = d2T/dqd2`` (Algorithm A1), ``C(q, qd) qd = (dM/dq . qd) qd - dT/dq`` (the Christoffel form of
  Algorithm A2 contracted with qd), ``G = dV/dq``;
* the equation of motion eq. 31, ``M qdd + C qd + G + N = W^T (F - Ff)``.

Working directly in the five coordinates q gives the same M, C qd and G as the q_c / S route of eqs. 27-30,
because gamma(q) enters T and V through R(q) and the chain rule does what S does.
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from .parameters import PARAMETER_ORDER

N_COORDINATES = 5
PATH_BATCH = 1000  # samples per call of pm5dof_path_batch (the pre-flight check of a whole trajectory)


# The parameters the Lagrangian of eqs. 16-23 is linear in (the "standard" inertial parameters of identification):
# name: (what it is, its expression in Table 1's symbols). The limbs share theirs; the sleeve's mass alone acts
# nowhere (it turns about B_i, which lies in the base plane), only its first and second moments do.
STANDARD_DEFINITIONS = {
    "m1e1": ("the sleeve's first moment about B_i (kg m)", "m1 e1"),
    "J1": ("the sleeve's inertia about B_i, across the limb (kg m^2)", "Jc1 + m1 e1^2"),
    "m2": ("the screw's mass (kg)", "m2"),
    "m2e2": ("the screw's first moment about P_i (kg m)", "m2 e2"),
    "J2": ("the screw's inertia about P_i, across the limb (kg m^2)", "Jc2 + m2 e2^2"),
    "m3": ("the end-effector's mass (kg)", "m3"),
    "MZ3": ("the end-effector's first moment about o', along its axis (kg m)", "m3 e3 H"),
    "XX3": ("the end-effector's inertia about o', body x (kg m^2)", "Ixx + m3 (e3 H)^2"),
    "YY3": ("the end-effector's inertia about o', body y (kg m^2)", "Iyy + m3 (e3 H)^2"),
    "ZZ3": ("the end-effector's inertia about o', body z (kg m^2)", "Izz"),
}
STANDARD_PARAMETERS = tuple(STANDARD_DEFINITIONS)


def standard_parameters(par: dict) -> dict:
    """The standard inertial parameters (``STANDARD_DEFINITIONS``) of Table 1's values ``par`` (numbers or
    symbols)."""
    offset = par["e3"] * par["H"]
    return {"m1e1": par["m1"] * par["e1"], "J1": par["Jc1"] + par["m1"] * par["e1"] ** 2, "m2": par["m2"],
            "m2e2": par["m2"] * par["e2"], "J2": par["Jc2"] + par["m2"] * par["e2"] ** 2, "m3": par["m3"],
            "MZ3": par["m3"] * offset, "XX3": par["Ixx"] + par["m3"] * offset ** 2,
            "YY3": par["Iyy"] + par["m3"] * offset ** 2, "ZZ3": par["Izz"]}


def _params(p):
    return {name: p[i] for i, name in enumerate(PARAMETER_ORDER)}


def base_points(R1):
    """B_i in the base frame (eq. A1), as a list of 3-vectors."""
    angles = [2 * np.pi * j / 3 - np.pi / 6 for j in (1, 2, 3)] + [3 * np.pi / 4, np.pi / 4]
    return [ca.vertcat(R1 * np.cos(a), R1 * np.sin(a), 0) for a in angles]


def platform_points(R2, H):
    """P_i' in the moving frame (eq. A2, with the model.md erratum: b_k is an angle, not its sine)."""
    points = [ca.vertcat(R2 * np.cos(a), R2 * np.sin(a), 0) for a in (2 * np.pi * j / 3 - np.pi / 6 for j in (1, 2, 3))]
    for k in (4, 5):
        b = 2 * np.pi * (k - 2) / 3 - np.pi / 6
        points.append(ca.vertcat(R2 * np.cos(b), R2 * np.sin(b), H))
    return points


def gamma_expr(q, par):
    """Eq. 4 solved on its principal branch: gamma = atan((x cos b + (y - R1) sin b) / z)."""
    x, y, z, beta = q[0], q[1], q[2], q[4]
    return ca.atan((x * ca.cos(beta) + (y - par["R1"]) * ca.sin(beta)) / z)


def rotation_expr(alpha, beta, gamma):
    """Eq. 1: R = Rz(beta) Ry(gamma) Rx(alpha)."""
    ca_, sa = ca.cos(alpha), ca.sin(alpha)
    cb, sb = ca.cos(beta), ca.sin(beta)
    cg, sg = ca.cos(gamma), ca.sin(gamma)
    rz = ca.vertcat(ca.horzcat(cb, -sb, 0), ca.horzcat(sb, cb, 0), ca.horzcat(0, 0, 1))
    ry = ca.vertcat(ca.horzcat(cg, 0, sg), ca.horzcat(0, 1, 0), ca.horzcat(-sg, 0, cg))
    rx = ca.vertcat(ca.horzcat(1, 0, 0), ca.horzcat(0, ca_, -sa), ca.horzcat(0, sa, ca_))
    return rz @ ry @ rx


def _vee(skew):
    return ca.vertcat(skew[2, 1], skew[0, 2], skew[1, 0])


class Expressions:
    """All model quantities as SX expressions of the symbols ``q``, ``qd``, ``p``.

    Kinetic energy (eqs. 16-20). With ``v_Pi = Tdot + w x (R P_i')`` the velocity of the platform
    joint P_i and ``|v_Pi|^2 = Ldot_i^2 + L_i^2 |w_i|^2`` (eqs. 10-12), each limb's
    ``T1 + T2 = 1/2 I_i |w_i|^2 + 1/2 m2 Ldot_i^2`` with ``I_i = Jc1 + m1 e1^2 + Jc2 + m2 (L_i - e2)^2`` is
    ``1/2 (I_i / L_i^2) |v_Pi|^2 + 1/2 (m2 - I_i / L_i^2) Ldot_i^2``. So T is a sum of terms
    ``1/2 mu(q) |J_f(q) qd|^2`` over velocities of positions f(q) (P_i, L_i, and o' and p' for the
    end-effector), plus the rotation ``1/2 w_b^T I w_b`` with ``w_b = E_b(q) qd``. Every mu and I is linear in
    the standard inertial parameters (``STANDARD_DEFINITIONS``), and so are M, C qd and G.

    * ``M = d2T/dqd2 = sum mu J_f^T J_f + E_b^T Ic E_b`` (Algorithm A1, exactly, since T is quadratic in qd).
    * ``C qd = d/dt(dT/dqd) - dT/dq`` at ``qdd = 0`` (the Christoffel form of Algorithm A2 contracted
      with qd). For a term ``1/2 mu |J_f qd|^2`` this is ``mu J_f^T a_f + (dmu/dq . qd) J_f^T v_f -
      1/2 |v_f|^2 dmu/dq`` with the bias acceleration ``a_f = Jdot_f qd`` (a directional derivative);
      for the rotation it is ``E_b^T (Ic Edot_b qd + w_b x Ic w_b)`` (Euler's equations).
    * ``G = dV/dq`` (eqs. 21-23).

    The full Christoffel matrix ``C(q, qd) = 1/2 (Mdot + A - A^T)``, ``A = d(M qd)/dq``, is built too,
    for the skew-symmetry check; it is not on any fast path.
    """

    def __init__(self, standard=None):
        """``standard``: an SX vector of the inertial parameters (``STANDARD_PARAMETERS``) the dynamics are then
        written in (the identification's regressor); by default they are Table 1's, from ``p``."""
        self.q = q = ca.SX.sym("q", N_COORDINATES)
        self.qd = qd = ca.SX.sym("qd", N_COORDINATES)
        self.p = p = ca.SX.sym("p", len(PARAMETER_ORDER))
        par = _params(p)
        position = q[0:3]
        n = N_COORDINATES

        self.gamma = gamma_expr(q, par)
        self.rotation = R = rotation_expr(q[3], q[4], self.gamma)
        # Body angular velocity w_b = vee(R^T Rdot) = E_b qd, column j = vee(R^T dR/dq_j) (eq. 9 erratum)
        body_rate = ca.horzcat(*[_vee(R.T @ ca.reshape(ca.jacobian(ca.vec(R), q[j]), 3, 3)) for j in range(n)])

        # the parameters the Lagrangian is linear in (Table 1's values, or the symbols of ``standard``)
        inertial = standard_parameters(par) if standard is None else {
            name: standard[i] for i, name in enumerate(STANDARD_PARAMETERS)}
        # (mu, position expression) pairs of the kinetic energy; see the class docstring
        terms = []
        legs, potential, bases, tips = [], 0, [], []
        for b, p_local in zip(base_points(par["R1"]), platform_points(par["R2"], par["H"]), strict=True):
            tip = position + R @ p_local                # eq. 6: P_i = R P_i' + T
            leg = tip - b                               # eq. 8: l_i u_i = P_i - B_i
            length = ca.norm_2(leg)
            unit = leg / length
            # Jc1 + m1 e1^2 + Jc2 + m2 (L - e2)^2, expanded in L
            swing_inertia = (inertial["J1"] + inertial["J2"] - 2 * inertial["m2e2"] * length
                             + inertial["m2"] * length ** 2)
            terms.append((swing_inertia / length ** 2, tip))
            terms.append((inertial["m2"] - swing_inertia / length ** 2, length))
            # eqs. 21-22 (erratum): g (m1 z_Ci1 + m2 z_Ci2), C_i1 = B_i - e1 u_i, C_i2 = B_i + (L - e2) u_i; the
            # B_i lie in the base plane (eq. A1), so it is g (m2 L u_z - (m1 e1 + m2 e2) u_z)
            potential += par["g"] * (inertial["m2"] * leg[2] - (inertial["m1e1"] + inertial["m2e2"]) * unit[2])
            legs.append(length)
            bases.append(b)
            tips.append(tip)
        # The end-effector, CoM C = T + e3 R [0, 0, H] (eq. 21, C_3): 1/2 m3 |Tdot|^2 + MZ3 Tdot . d(R e_z)/dt
        # + 1/2 w_b^T diag(XX3, YY3, ZZ3) w_b with MZ3 = m3 e3 H and the inertias about o'; the middle term as
        # 1/2 (MZ3 / H) (|v_top|^2 - |Tdot|^2 - H^2 |d(R e_z)/dt|^2) with top = T + R [0, 0, H], so that every
        # term is linear in the parameters, and |d(R e_z)/dt|^2 = w_bx^2 + w_by^2
        top = position + R @ ca.vertcat(0, 0, par["H"])
        moment_per_height = inertial["MZ3"] / par["H"]
        terms.append((inertial["m3"] - moment_per_height, position))
        terms.append((moment_per_height, top))
        potential += par["g"] * (inertial["m3"] * position[2] + inertial["MZ3"] * R[2, 2])

        mass_matrix = ca.SX.zeros(n, n)
        coriolis = ca.SX.zeros(n, 1)
        for mu, f in terms:
            f_jacobian = ca.jacobian(f, q)
            v = f_jacobian @ qd
            bias = ca.jtimes(v, q, qd)                  # a_f = Jdot_f qd
            mu_gradient = ca.gradient(mu, q)
            mass_matrix += mu * (f_jacobian.T @ f_jacobian)
            coriolis += (mu * (f_jacobian.T @ bias) + ca.dot(mu_gradient, qd) * (f_jacobian.T @ v)
                         - 0.5 * ca.dot(v, v) * mu_gradient)
        inertia = ca.diag(ca.vertcat(inertial["XX3"] - inertial["MZ3"] * par["H"],
                                     inertial["YY3"] - inertial["MZ3"] * par["H"], inertial["ZZ3"]))
        omega_body = body_rate @ qd
        mass_matrix += body_rate.T @ inertia @ body_rate                      # eq. 18, rotation
        coriolis += body_rate.T @ (inertia @ ca.jtimes(omega_body, q, qd) + ca.cross(omega_body, inertia @ omega_body))

        self.leg_lengths = ca.vertcat(*legs)
        self.base_points = ca.horzcat(*bases).T                               # B_i, rows (eq. A1)
        self.platform_points = ca.horzcat(*tips).T                            # P_i = R P_i' + T, rows (eq. 6)
        self.platform_top = top                                               # p', H above o' on the platform axis
        self.jacobian = ca.jacobian(self.leg_lengths, q)                      # W = dL/dq, eqs. 13-14
        self.mass_matrix = mass_matrix                                        # d2T/dqd2, Algorithm A1
        self.coriolis = coriolis                                              # C(q, qd) qd
        self.kinetic_energy = 0.5 * qd.T @ mass_matrix @ qd                   # eq. 20
        self.potential_energy = potential                                     # eq. 23
        self.gravity = ca.gradient(potential, q)                              # G = dV/dq

    def coriolis_matrix(self):
        """Christoffel matrix (Algorithm A2): C = 1/2 (Mdot + A - A^T) with A = d(M qd)/dq."""
        n = N_COORDINATES
        momentum_jacobian = ca.jacobian(self.mass_matrix @ self.qd, self.q)
        mass_rate = ca.reshape(ca.jacobian(ca.vec(self.mass_matrix), self.q) @ self.qd, n, n)
        return 0.5 * (mass_rate + momentum_jacobian - momentum_jacobian.T)

    def forward_dynamics(self, force, disturbance, friction):
        """Eq. 31 solved for qdd."""
        rhs = self.jacobian.T @ (force - friction) - self.coriolis - self.gravity - disturbance
        return ca.solve(self.mass_matrix, rhs)

    def inverse_dynamics(self, qdd, disturbance):
        """The F of eq. 31 with Ff = 0 that gives the acceleration qdd: W^T F = M qdd + C qd + G + N."""
        generalized = self.mass_matrix @ qdd + self.coriolis + self.gravity + disturbance
        return ca.solve(self.jacobian.T, generalized)


def friction_expr(length_rate, friction_params):
    """Limb friction (model.md): Ff_i = Fc tanh(Ldot_i / vs) + Fv Ldot_i; params [Fc, Fv, vs]."""
    coulomb, viscous, smoothing = friction_params[0], friction_params[1], friction_params[2]
    return coulomb * ca.tanh(length_rate / smoothing) + viscous * length_rate


def build_functions() -> list[ca.Function]:
    """The CasADi functions that the generated library exports (names are the C symbols)."""
    e = Expressions()
    q, qd, p = e.q, e.qd, e.p
    n = N_COORDINATES
    force, disturbance, friction = ca.SX.sym("F", n), ca.SX.sym("N", n), ca.SX.sym("Ff", n)
    qdd = ca.SX.sym("qdd", n)
    fparams = ca.SX.sym("fp", 3)
    h = ca.SX.sym("h")

    qdd_expr = e.forward_dynamics(force, disturbance, friction)
    length_rate = e.jacobian @ qd
    friction_now = friction_expr(length_rate, fparams)
    # Plant right-hand side: friction follows the state inside every stage; F and N are held (model.md).
    qdd_plant = e.forward_dynamics(force, disturbance, friction_now)
    rhs = ca.Function("pm5dof_rhs", [q, qd, force, disturbance, p, fparams], [qdd_plant])

    # One classical RK4 step of length h, built on the rhs function (expanded into one SX graph).
    k1v = rhs(q, qd, force, disturbance, p, fparams)
    k1q = qd
    k2q = qd + 0.5 * h * k1v
    k2v = rhs(q + 0.5 * h * k1q, k2q, force, disturbance, p, fparams)
    k3q = qd + 0.5 * h * k2v
    k3v = rhs(q + 0.5 * h * k2q, k3q, force, disturbance, p, fparams)
    k4q = qd + h * k3v
    k4v = rhs(q + h * k3q, k4q, force, disturbance, p, fparams)
    q_next = q + h / 6 * (k1q + 2 * k2q + 2 * k3q + k4q)
    qd_next = qd + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)

    # Newton's method on L(q) = L_target, one step: q <- q - W(q)^-1 (L(q) - L_target) (FK baseline, section 5.1)
    target = ca.SX.sym("L", n)
    newton_step = ca.solve(e.jacobian, e.leg_lengths - target)
    rates = ca.SX.sym("Ldot", n)

    # A trajectory's check in batches (pm5dof_trajectory.validation): legs, W and the frictionless inverse
    # dynamics of PATH_BATCH samples per call, p shared (not repeated)
    path_terms = ca.Function("pm5dof_path_terms", [q, qd, qdd, p],
                             [e.leg_lengths, e.jacobian, e.inverse_dynamics(qdd, ca.SX.zeros(n))],
                             ["q", "qd", "qdd", "p"], ["leg_lengths", "jacobian", "F"])
    path_batch = path_terms.map("pm5dof_path_batch", "serial", PATH_BATCH, [3], [])

    return [
        path_batch,
        ca.Function("pm5dof_fk_newton_step", [q, target, p], [q - newton_step, ca.mmax(ca.fabs(newton_step))],
                    ["q", "L", "p"], ["q_next", "step"]),
        ca.Function("pm5dof_fk_outputs", [q, rates, p], [e.gamma, ca.solve(e.jacobian, rates)],
                    ["q", "Ldot", "p"], ["gamma", "qd"]),
        ca.Function("pm5dof_plant_outputs", [q, qd, p, fparams], [e.leg_lengths, length_rate, e.gamma, friction_now],
                    ["q", "qd", "p", "fp"], ["leg_lengths", "leg_rates", "gamma", "friction"]),
        ca.Function("pm5dof_kinematics", [q, p], [e.gamma, e.rotation, e.leg_lengths, e.jacobian],
                    ["q", "p"], ["gamma", "rotation", "leg_lengths", "jacobian"]),
        ca.Function("pm5dof_attachment_points", [q, p], [e.base_points, e.platform_points, e.platform_top, e.rotation],
                    ["q", "p"], ["base_points", "platform_points", "platform_top", "rotation"]),
        ca.Function("pm5dof_leg_state", [q, qd, p], [e.leg_lengths, length_rate],
                    ["q", "qd", "p"], ["leg_lengths", "leg_rates"]),
        ca.Function("pm5dof_dynamics_terms", [q, qd, p], [e.jacobian, e.mass_matrix, e.coriolis, e.gravity],
                    ["q", "qd", "p"], ["jacobian", "mass_matrix", "coriolis", "gravity"]),
        ca.Function("pm5dof_energy", [q, qd, p], [e.kinetic_energy, e.potential_energy],
                    ["q", "qd", "p"], ["T", "V"]),
        ca.Function("pm5dof_forward_dynamics", [q, qd, force, disturbance, friction, p], [qdd_expr],
                    ["q", "qd", "F", "N", "Ff", "p"], ["qdd"]),
        ca.Function("pm5dof_inverse_dynamics", [q, qd, qdd, disturbance, p], [e.inverse_dynamics(qdd, disturbance)],
                    ["q", "qd", "qdd", "N", "p"], ["F"]),
        ca.Function("pm5dof_rk4_step", [q, qd, force, disturbance, p, fparams, h], [q_next, qd_next],
                    ["q", "qd", "F", "N", "p", "fp", "h"], ["q_next", "qd_next"]).expand(),
    ]
