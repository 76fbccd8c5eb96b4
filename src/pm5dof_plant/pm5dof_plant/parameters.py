"""The parameters of the mechanism and the plant: their declarations and typed, validated sets of them.

``config/mechanism.yaml`` holds Table 1 (``mechanism.*``) and the accepted region (``limits.*``);
``config/plant.yaml`` holds ``friction.*``, ``integrator.*`` and the plant's ``disturbance.*``. The values live
in those files only; the declarations here say what each may be (``pm5dof_graph.params.Param``): the nodes declare
them with rclpy descriptors made from them, and ``load_mechanism`` / ``load_plant`` read the same files through
the same checks.
"""
from __future__ import annotations

import math
import os
from dataclasses import asdict, dataclass, fields
from typing import Sequence

import numpy as np

from pm5dof_graph.params import FLOATS, ConfigError, Param, group, load_values

_MASS = Param("", positive=True, description="kg")
_INERTIA = Param("", positive=True, description="kg m^2")
_LENGTH = Param("", positive=True, description="m")
_PAIR = dict(kind=FLOATS, ordered_pair=True)

MECHANISM = group(
    "mechanism", l_total=_LENGTH, H=_LENGTH, R1=_LENGTH, R2=_LENGTH,
    e1=Param("", minimum=0.0, description="sleeve CoM behind B_i (m)"),
    e2=Param("", minimum=0.0, description="screw CoM from P_i (m)"),
    m1=_MASS, m2=_MASS, m3=_MASS,
    Jc1=Param("", minimum=0.0, description="kg m^2"), Jc2=Param("", minimum=0.0, description="kg m^2"),
    Ixx=_INERTIA, Iyy=_INERTIA, Izz=_INERTIA,
    e3=Param("", description="end-effector CoM offset, a fraction of H (docs/model.md)"),
    g=Param("", minimum=0.0, description="m/s^2"))
LIMITS = group(
    "limits", x=Param("", description="m", **_PAIR), y=Param("", description="m", **_PAIR),
    z=Param("", maximum=0.0, description="m", **_PAIR),
    alpha=Param("", minimum=-math.pi / 2, maximum=math.pi / 2, description="rad", **_PAIR),
    beta=Param("", minimum=-math.pi / 2, maximum=math.pi / 2, description="rad", **_PAIR),
    leg_length_min=Param("", minimum=0.0, description="m"),
    max_condition=Param("", minimum=1.0, description="limit on cond(W)"))
FRICTION = group(
    "friction", coulomb=Param("", minimum=0.0, description="Fc (N)"),
    viscous=Param("", minimum=0.0, description="Fv (N s/m)"),
    smoothing_velocity=Param("", positive=True, description="vs (m/s)"))
INTEGRATOR = group(  # the parts every node of a run shares
    "integrator", sample_period=Param("", positive=True, maximum=0.1, description="control sample (s)"),
    force_limit=Param("", positive=True, description="|F_i| the plant accepts (N)"))
PLANT_ONLY = group(
    "disturbance", amplitude=Param("", kind=FLOATS, length=5, minimum=0.0, description="N, N, N, N m, N m"),
    seed=Param("", kind=int, minimum=0, description="seed of the disturbance generator")) + group(
    "integrator", substeps=Param("", kind=int, minimum=1, maximum=1000, description="RK4 steps per sample"))
SHARED = MECHANISM + LIMITS + FRICTION + INTEGRATOR  # what every node of the loop declares


def _section(values: dict, prefix: str) -> dict:
    return {name[len(prefix) + 1:]: value for name, value in values.items() if name.startswith(prefix + ".")}


@dataclass(frozen=True)
class MechanismParameters:
    """Table 1 of the paper, plus e3 (end-effector CoM offset, model.md) and g."""

    l_total: float
    H: float
    R1: float
    R2: float
    e1: float
    e2: float
    m1: float
    m2: float
    m3: float
    Jc1: float
    Jc2: float
    Ixx: float
    Iyy: float
    Izz: float
    e3: float
    g: float

    @classmethod
    def from_values(cls, values: dict) -> "MechanismParameters":
        return cls(**_section(values, "mechanism"))

    def vector(self) -> np.ndarray:
        """The parameters in the order the generated model code takes them (``PARAMETER_ORDER``)."""
        return np.array([getattr(self, name) for name in PARAMETER_ORDER], dtype=float)


PARAMETER_ORDER = tuple(f.name for f in fields(MechanismParameters))


@dataclass(frozen=True)
class Limits:
    """The region the tools accept: Table 2 box, leg stroke, conditioning of W."""

    x: tuple[float, float]
    y: tuple[float, float]
    z: tuple[float, float]
    alpha: tuple[float, float]
    beta: tuple[float, float]
    leg_length_min: float
    max_condition: float

    @classmethod
    def from_values(cls, values: dict) -> "Limits":
        section = _section(values, "limits")
        return cls(**{k: tuple(v) if isinstance(v, (list, tuple)) else v for k, v in section.items()})

    @property
    def lower(self) -> np.ndarray:
        return np.array([self.x[0], self.y[0], self.z[0], self.alpha[0], self.beta[0]])

    @property
    def upper(self) -> np.ndarray:
        return np.array([self.x[1], self.y[1], self.z[1], self.alpha[1], self.beta[1]])


@dataclass(frozen=True)
class FrictionParameters:
    """Limb friction Ff_i = coulomb tanh(Ldot_i / smoothing_velocity) + viscous Ldot_i (model.md)."""

    coulomb: float
    viscous: float
    smoothing_velocity: float

    @classmethod
    def from_values(cls, values: dict) -> "FrictionParameters":
        return cls(**_section(values, "friction"))

    def vector(self) -> np.ndarray:
        return np.array([self.coulomb, self.viscous, self.smoothing_velocity])


@dataclass(frozen=True)
class DisturbanceParameters:
    """Eq. 35: uniform task-space disturbance of the given amplitudes, drawn each sample."""

    amplitude: tuple[float, ...]
    seed: int

    @classmethod
    def from_values(cls, values: dict) -> "DisturbanceParameters":
        section = _section(values, "disturbance")
        return cls(tuple(section["amplitude"]), section["seed"])


@dataclass(frozen=True)
class IntegratorParameters:
    """The plant's sample period, RK4 substeps per sample (None where a node does not declare them: only the plant
    integrates), and the force it accepts."""

    sample_period: float
    substeps: int | None
    force_limit: float

    @classmethod
    def from_values(cls, values: dict) -> "IntegratorParameters":
        section = _section(values, "integrator")
        return cls(section["sample_period"], section.get("substeps"), section["force_limit"])

    @property
    def sample_period_ns(self) -> int:
        return sample_period_ns(self.sample_period)


def sample_period_ns(seconds: float) -> int:
    """The sample period in whole nanoseconds, the unit of every stamp (t_k = k times this): the one place it is
    rounded."""
    return int(round(seconds * 1e9))


def mechanism_from_values(values: dict, where: str = "") -> tuple[MechanismParameters, Limits]:
    parameters, limits = MechanismParameters.from_values(values), Limits.from_values(values)
    if limits.leg_length_min >= parameters.l_total:
        raise ConfigError(f"{where + ': ' if where else ''}limits.leg_length_min: must be below mechanism.l_total "
                          f"({parameters.l_total})")
    return parameters, limits


def load_mechanism(files: str | os.PathLike | Sequence[str | os.PathLike] | None = None):
    """Table 1 and the limits, as every node sees them in ``files`` (default ``config/*.yaml``'s defaults)."""
    files = [files] if isinstance(files, (str, os.PathLike)) else files
    values = load_values(MECHANISM + LIMITS, files)
    return mechanism_from_values(values, ", ".join(map(str, files or ["config"])))


def load_plant(files: str | os.PathLike | Sequence[str | os.PathLike] | None = None):
    """(friction, disturbance, integrator) as the plant node sees them in ``files`` (default: the defaults)."""
    files = [files] if isinstance(files, (str, os.PathLike)) else files
    values = load_values(FRICTION + INTEGRATOR + PLANT_ONLY, files, node="plant")
    return (FrictionParameters.from_values(values), DisturbanceParameters.from_values(values),
            IntegratorParameters.from_values(values))


def as_dict(parameters) -> dict:
    """Plain dict of a parameter set (for bag metadata and reports)."""
    return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(parameters).items()}
