"""The regressor of the leg forces: ``F = Y(q, qd, qdd) pi`` (eq. 31 solved for F, friction included).

The dynamics of eqs. 16-31 are linear in the standard inertial parameters (``pm5dof_plant.symbolic.
STANDARD_DEFINITIONS``: first and second moments of the sleeve, the screw and the end-effector); the regressor is
the Jacobian, taken symbolically, of the plant's own ``M qdd + C qd + G`` with respect to them (the same
expressions the plant integrates, written in those parameters), mapped to the legs by ``W^-T``. The limb friction
of docs/model.md, ``Ff_i = Fc_i tanh(Ldot_i / vs) + Fv_i Ldot_i``, is linear in each leg's ``Fc_i``, ``Fv_i`` with
the smoothing velocity ``vs`` held at its configured value. So for each sample

    F = W^-T dM/dpi_I (...) pi_I + diag(tanh(Ldot / vs)) Fc + diag(Ldot) Fv,

``PARAMETERS`` the order of pi: the ten inertial ones, then ``Fc1 .. Fc5``, ``Fv1 .. Fv5``. Evaluated in batches
of ``BATCH`` samples by generated C, compiled once into the cache as the model's library is
(``pm5dof_plant.codegen``; CasADi's virtual machine where there is no compiler: same numbers, slower).
"""
from __future__ import annotations

import logging
from functools import lru_cache
from pathlib import Path

import casadi as ca
import numpy as np

from pm5dof_plant import codegen, parameters, symbolic
from pm5dof_plant.codegen import CompiledFunction, VirtualMachineFunction, generated_code_key
from pm5dof_plant.model import Mechanism
from pm5dof_plant.parameters import FrictionParameters, as_dict
from pm5dof_plant.symbolic import STANDARD_DEFINITIONS, STANDARD_PARAMETERS, Expressions, standard_parameters

LEGS = 5
INERTIAL = STANDARD_PARAMETERS
FRICTION = tuple(f"Fc{leg}" for leg in range(1, LEGS + 1)) + tuple(f"Fv{leg}" for leg in range(1, LEGS + 1))
PARAMETERS = INERTIAL + FRICTION
DEFINITIONS = {**STANDARD_DEFINITIONS,
               **{f"Fc{leg}": (f"leg {leg}'s Coulomb friction (N)", "friction.coulomb") for leg in range(1, 6)},
               **{f"Fv{leg}": (f"leg {leg}'s viscous friction (N s/m)", "friction.viscous") for leg in range(1, 6)}}
BATCH = 100
_log = logging.getLogger("pm5dof_ident.regressor")


def _generalized_regressor() -> ca.Function:
    """(q, qd, qdd, p) -> (d(M qdd + C qd + G)/d pi_I (5, 10), W (5, 5)), mapped over BATCH samples."""
    standard = ca.SX.sym("pi", len(INERTIAL))
    e = Expressions(standard=standard)
    qdd = ca.SX.sym("qdd", 5)
    generalized = e.mass_matrix @ qdd + e.coriolis + e.gravity
    function = ca.Function("pm5dof_regressor", [e.q, e.qd, qdd, e.p],
                           [ca.densify(ca.jacobian(generalized, standard)), ca.densify(e.jacobian)])
    return function.map("pm5dof_regressor_batch", "serial", BATCH, [3], [])


def library_path() -> Path:
    """The compiled regressor in the cache, named by its generator's source (the model's and this module's)."""
    key = generated_code_key((symbolic.__file__, parameters.__file__, __file__, codegen.__file__))[:16]
    return codegen.cache_dir() / f"pm5dof_regressor_{key}.so"


def build_library(force: bool = False) -> Path:
    """Generate and compile the regressor's library if it is not in the cache (the set-up script does)."""
    return codegen.compile_functions(lambda: [_generalized_regressor()], library_path(), force)


@lru_cache(maxsize=1)
def _shared():
    """The loaded library and its signature, or the CasADi function where it cannot be compiled."""
    try:
        library, signatures = codegen.load_compiled(lambda: [_generalized_regressor()], library_path())
        return library, signatures[0]
    except (RuntimeError, OSError) as exc:
        _log.warning("the regressor runs in CasADi's virtual machine (slower): %s", exc)
        return None, _generalized_regressor()


def _batch_function():
    library, entry = _shared()
    return VirtualMachineFunction(entry) if library is None else CompiledFunction(library, entry)


def standard_values(mechanism: Mechanism, friction: FrictionParameters) -> np.ndarray:
    """pi of a mechanism's Table 1 values and a shared friction model, in ``PARAMETERS`` order."""
    inertial = standard_parameters(as_dict(mechanism.parameters))
    return np.array([float(inertial[name]) for name in INERTIAL] + [friction.coulomb] * LEGS
                    + [friction.viscous] * LEGS)


class Regressor:
    """``Y(q, qd, qdd)`` of a mechanism's geometry (R1, R2, H and g; its masses and inertias are what Y
    multiplies) and a friction smoothing velocity."""

    def __init__(self, mechanism: Mechanism, smoothing_velocity: float):
        if not smoothing_velocity > 0:
            raise ValueError(f"the friction's smoothing velocity must be > 0 (m/s), got {smoothing_velocity}")
        self.mechanism = mechanism
        self.smoothing_velocity = float(smoothing_velocity)
        self._p = mechanism.parameters.vector()
        self._function = _batch_function()  # buffers of its own

    def leg_forces(self, poses, rates, accelerations) -> np.ndarray:
        """Y of each sample, shape (n, 5, len(PARAMETERS)): F[k] = Y[k] @ pi."""
        poses, rates, accelerations = (np.atleast_2d(np.asarray(a, dtype=float)) for a in
                                       (poses, rates, accelerations))
        count = len(poses)
        if not (rates.shape == accelerations.shape == poses.shape and poses.shape[1:] == (5,)):
            raise ValueError(f"poses, rates and accelerations must be (n, 5) alike, got {poses.shape}, "
                             f"{rates.shape}, {accelerations.shape}")
        result = np.zeros((count, LEGS, len(PARAMETERS)))
        function = self._function
        for start in range(0, count, BATCH):
            stop = min(start + BATCH, count)
            chunk = []
            for source in (poses, rates, accelerations):
                block = np.repeat(source[start:start + 1], BATCH, axis=0)  # padding: a valid state, dropped
                block[:stop - start] = source[start:stop]
                chunk.append(block.T)
            generalized, jacobian = function(*chunk, self._p)
            generalized = np.array(generalized).reshape(5, BATCH, len(INERTIAL)).transpose(1, 0, 2)[:stop - start]
            jacobian = np.array(jacobian).reshape(5, BATCH, 5).transpose(1, 0, 2)[:stop - start]
            # F = W^-T (M qdd + C qd + G): solve W^T Y_F = Y_generalized per sample
            result[start:stop, :, :len(INERTIAL)] = np.linalg.solve(jacobian.transpose(0, 2, 1), generalized)
            leg_rates = np.einsum("kij,kj->ki", jacobian, rates[start:stop])
            legs = np.arange(LEGS)
            result[start:stop, legs, len(INERTIAL) + legs] = np.tanh(leg_rates / self.smoothing_velocity)
            result[start:stop, legs, len(INERTIAL) + LEGS + legs] = leg_rates
        return result
