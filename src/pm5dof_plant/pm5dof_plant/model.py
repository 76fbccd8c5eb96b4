"""The SPR-4SPU mechanism: kinematics and Lagrangian dynamics (paper eqs. 1-31, docs/model.md).

``Mechanism(parameters, limits)`` is built from explicit parameters; ``Mechanism.from_config()`` reads them
from the params files of ``config/`` (``mechanism.yaml``), ``Mechanism.from_config(files)`` from others.
Arrays are numpy, shape (5,) or (5, 5), SI units, ``q = [x, y, z, alpha, beta]``.
The expressions are in :mod:`pm5dof_plant.symbolic`; they run as compiled C (:mod:`.compiled`).
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from pm5dof_graph.topics import COORDINATES  # the messages' convention, re-exported here

from . import compiled, symbolic
from .parameters import Limits, MechanismParameters, load_mechanism, mechanism_from_values

_ZERO5 = np.zeros(5)


class WorkspaceError(ValueError):
    """A pose or leg length outside what the mechanism or the configured region allows."""


class ForwardKinematicsError(RuntimeError):
    """Newton's method did not converge for the given leg lengths."""


def _vector(value, name: str) -> np.ndarray:
    array = np.asarray(value, dtype=float)
    if array.shape != (5,):
        raise ValueError(f"{name} must have shape (5,), got {array.shape}")
    return array


class Mechanism:
    """Kinematics, dynamics and range checks of the mechanism with one parameter set."""

    def __init__(self, parameters: MechanismParameters, limits: Limits):
        """The mechanism of ``parameters`` (Table 1) and ``limits`` (the accepted region); ``from_config`` reads
        them from params files."""
        self.parameters = parameters
        self.limits = limits
        self._p = parameters.vector()
        self._f = compiled.functions()

    @classmethod
    def from_config(cls, files=None) -> "Mechanism":
        """The mechanism as params files give it (default: config/'s, ``mechanism.yaml``), read through the one
        loader (``pm5dof_graph.params.load_config``)."""
        return cls(*load_mechanism(files))

    @classmethod
    def from_values(cls, values: dict, where: str = "") -> "Mechanism":
        """The mechanism a node's values describe (``mechanism.*`` and ``limits.*``, checked together:
        ``parameters.mechanism_from_values``), as the other parts are built from theirs."""
        return cls(*mechanism_from_values(values, where))

    # ----------------------------------------------------------------- kinematics (eqs. 1-14)
    def _kinematics(self, q):
        return self._f["kinematics"](_vector(q, "q"), self._p)

    def gamma(self, q) -> float:
        """The dependent angle of eq. 4 (principal branch, model.md)."""
        return float(self._kinematics(q)[0][0])

    def rotation(self, q) -> np.ndarray:
        """R = Rz(beta) Ry(gamma) Rx(alpha), eq. 1."""
        return self._kinematics(q)[1]

    def leg_lengths(self, q) -> np.ndarray:
        """Inverse kinematics L_i = |R P_i' + T - B_i|, eq. 6."""
        return self._kinematics(q)[2]

    def jacobian(self, q) -> np.ndarray:
        """W = dL/dq (eqs. 13-14): Ldot = W qd."""
        return self._kinematics(q)[3]

    def attachment_points(self, q) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Where each leg i joins the base and the platform at pose q: (B (5, 3), P (5, 3), p' (3,), R (3, 3)),
        from the same expressions as ``leg_lengths`` (eqs. A1, A2, 6: L_i = |P_i - B_i|), in the base frame;
        p' is the platform's top, H above o' on its axis (where P4 and P5 sit); R as eq. 1. Leg 1 is the SPR limb
        (its revolute joint's plane holds B1, eq. 4), legs 2-5 the SPU legs."""
        base, platform, top, rotation = self._f["attachment_points"](_vector(q, "q"), self._p)
        return (np.array(base).reshape(5, 3), np.array(platform).reshape(5, 3), np.array(top).reshape(3),
                np.array(rotation).reshape(3, 3))

    def leg_state(self, q, qd) -> tuple[np.ndarray, np.ndarray]:
        """(L, Ldot) of a task-space state."""
        lengths, rates = self._f["leg_state"](_vector(q, "q"), _vector(qd, "qd"), self._p)
        return lengths, rates

    def estimate_outputs(self, q, length_rates) -> tuple[float, np.ndarray]:
        """(gamma(q), qd = W(q)^-1 Ldot) in one call, for a forward-kinematics estimate."""
        gamma, rates = self._f["fk_outputs"](_vector(q, "q"), _vector(length_rates, "length_rates"), self._p)
        return float(gamma[0]), rates

    def path_terms(self, poses, rates, accelerations) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Leg lengths (n, 5), W (n, 5, 5) and the frictionless inverse dynamics F (n, 5) along a sampled path,
        in generated-C batches of ``symbolic.PATH_BATCH`` samples (a 60 s trajectory in 61 calls)."""
        from .symbolic import PATH_BATCH

        poses, rates, accelerations = (np.atleast_2d(np.asarray(a, dtype=float)) for a in (poses, rates, accelerations))
        count = len(poses)
        lengths, jacobians, forces = np.empty((count, 5)), np.empty((count, 5, 5)), np.empty((count, 5))
        batch = self._f["path_batch"]
        for start in range(0, count, PATH_BATCH):
            stop = min(start + PATH_BATCH, count)
            chunk = [np.zeros((5, PATH_BATCH)) for _ in range(3)]
            for target, source in zip(chunk, (poses, rates, accelerations), strict=True):
                target[:, :stop - start] = source[start:stop].T
                target[:, stop - start:] = source[start:start + 1].T  # padding: a valid pose, results dropped
            legs, jacobian, force = batch(*chunk, self._p)
            lengths[start:stop] = legs.reshape(5, PATH_BATCH).T[:stop - start]
            jacobians[start:stop] = jacobian.reshape(5, PATH_BATCH, 5).transpose(1, 0, 2)[:stop - start]
            forces[start:stop] = force.reshape(5, PATH_BATCH).T[:stop - start]
        return lengths, jacobians, forces

    def condition_number(self, q) -> float:
        return float(np.linalg.cond(self.jacobian(q)))

    # ----------------------------------------------------------------- dynamics (eqs. 16-31)
    def dynamics_terms(self, q, qd) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(W, M, C(q, qd) qd, G) in one evaluation, for the controllers."""
        return tuple(self._f["dynamics_terms"](_vector(q, "q"), _vector(qd, "qd"), self._p))

    def mass_matrix(self, q) -> np.ndarray:
        """M(q) = d2T/dqd2 (eq. 29, Algorithm A1)."""
        return self.dynamics_terms(q, _ZERO5)[1]

    def coriolis(self, q, qd) -> np.ndarray:
        """The vector C(q, qd) qd (eq. 29, Algorithm A2)."""
        return self.dynamics_terms(q, qd)[2]

    def coriolis_matrix(self, q, qd) -> np.ndarray:
        """The Christoffel matrix C(q, qd) itself (for checks; evaluated by CasADi, not compiled)."""
        if not hasattr(self, "_coriolis_matrix"):
            e = symbolic.Expressions()
            self._coriolis_matrix = ca.Function("coriolis_matrix", [e.q, e.qd, e.p], [e.coriolis_matrix()])
        return np.array(self._coriolis_matrix(_vector(q, "q"), _vector(qd, "qd"), self._p))

    def gravity(self, q) -> np.ndarray:
        """G(q) = dV/dq (eq. 29)."""
        return self.dynamics_terms(q, _ZERO5)[3]

    def kinetic_energy(self, q, qd) -> float:
        """T, eq. 20."""
        return float(self._f["energy"](_vector(q, "q"), _vector(qd, "qd"), self._p)[0][0])

    def potential_energy(self, q) -> float:
        """V, eq. 23 (zero on the base plane z = 0)."""
        return float(self._f["energy"](_vector(q, "q"), _ZERO5, self._p)[1][0])

    def forward_dynamics(self, q, qd, F, N=None, Ff=None) -> np.ndarray:
        """qdd from eq. 31: M qdd + C qd + G + N = W^T (F - Ff). N, Ff default to zero."""
        N = _ZERO5 if N is None else _vector(N, "N")
        Ff = _ZERO5 if Ff is None else _vector(Ff, "Ff")
        return self._f["forward_dynamics"](_vector(q, "q"), _vector(qd, "qd"), _vector(F, "F"), N, Ff, self._p)[0]

    def inverse_dynamics(self, q, qd, qdd, N=None) -> np.ndarray:
        """The leg forces F that give acceleration qdd without friction: W^T F = M qdd + C qd + G + N."""
        N = _ZERO5 if N is None else _vector(N, "N")
        return self._f["inverse_dynamics"](_vector(q, "q"), _vector(qd, "qd"), _vector(qdd, "qdd"), N, self._p)[0]

    def holding_forces(self, q) -> np.ndarray:
        """Leg forces that hold the mechanism at rest at q: W^T F = G."""
        return self.inverse_dynamics(q, _ZERO5, _ZERO5)

    # ----------------------------------------------------------------- range checks
    def region_violation(self, q) -> str | None:
        """None if q is inside the configured Table 2 region, else which coordinate is out and by how much."""
        q = _vector(q, "q")
        for name, value, low, high in zip(COORDINATES, q, self.limits.lower, self.limits.upper, strict=True):
            if not np.isfinite(value):
                return f"{name} = {value} is not finite"
            if value < low or value > high:
                return f"{name} = {value:.6g} is outside [{low:.6g}, {high:.6g}] (config limits.{name})"
        return None

    def stroke_violation(self, lengths) -> str | None:
        """None if every leg length is within [leg_length_min, l_total], else the first offending leg."""
        for i, length in enumerate(np.asarray(lengths, dtype=float)):
            if not np.isfinite(length):
                return f"leg {i + 1} length {length} is not finite"
            if length > self.parameters.l_total:
                return (f"leg {i + 1} length {length:.6g} m exceeds the screw length "
                        f"l_total = {self.parameters.l_total} m")
            if length < self.limits.leg_length_min:
                return (f"leg {i + 1} length {length:.6g} m is below "
                        f"limits.leg_length_min = {self.limits.leg_length_min} m")
        return None

    def conditioning_violation(self, q) -> str | None:
        """None if cond(W) is below limits.max_condition, else the value."""
        condition = self.condition_number(q)
        if not condition <= self.limits.max_condition:
            return (f"cond(W) = {condition:.4g} exceeds limits.max_condition = {self.limits.max_condition:.4g} "
                    "(near a singularity)")
        return None

    def check_pose(self, q, region: bool = True) -> None:
        """Raise WorkspaceError if q is outside the region (optional), the stroke or the conditioning limit."""
        problems = [self.region_violation(q) if region else None]
        if problems[0] is None:
            lengths = self.leg_lengths(q)
            problems = [self.stroke_violation(lengths), self.conditioning_violation(q)]
        problems = [p for p in problems if p]
        if problems:
            raise WorkspaceError(f"pose {np.array2string(np.asarray(q), precision=5)}: " + "; ".join(problems))

    # ----------------------------------------------------------------- forward kinematics
    def forward_kinematics(self, lengths, q0, tolerance: float = 1e-12, max_iterations: int = 50):
        """Newton's method on L(q) = lengths from q0: q <- q - W(q)^-1 (L(q) - lengths).

        Stops when the step's largest component is below ``tolerance``; returns (q, iterations), alpha and beta
        in (-pi, pi] (L is 2 pi periodic in both).
        Raises ForwardKinematicsError when it does not converge within ``max_iterations``.
        """
        target = _vector(lengths, "lengths")
        q = _vector(q0, "q0").copy()
        newton_step = self._f["fk_newton_step"]  # one generated-C call per iteration
        for iteration in range(1, max_iterations + 1):
            q, step = newton_step(q, target, self._p)
            if not (step[0] <= tolerance or step[0] > tolerance):  # nan: a singular W or a diverged iterate
                break
            if step[0] <= tolerance:
                # L(q) is 2 pi periodic in alpha and beta: report the representative in (-pi, pi]
                q[3:] = np.pi - np.mod(np.pi - q[3:], 2 * np.pi)
                return q, iteration
        raise ForwardKinematicsError(
            f"Newton's method did not converge in {max_iterations} iterations from q0 = {np.asarray(q0)} "
            f"for leg lengths {target}")
