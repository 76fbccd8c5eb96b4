"""Typed, validated parameter sets of the mechanism and the plant, read from ``config/*.yaml``.

``config/mechanism.yaml`` holds Table 1 (section ``mechanism``) and the accepted region (``limits``);
``config/plant.yaml`` holds ``friction``, ``disturbance`` and ``integrator``. The defaults live in those
files only; these classes say what must be there and check it.
"""
from __future__ import annotations

import math
import os
from dataclasses import asdict, dataclass, fields

import numpy as np

from pm5dof_graph.params import ConfigError, Field, config_path, read_params_file, validate_section

_MASS = Field(float, positive=True, description="kg")
_INERTIA = Field(float, positive=True, description="kg m^2")
_LENGTH = Field(float, positive=True, description="m")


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

    SCHEMA = {
        "l_total": _LENGTH, "H": _LENGTH, "R1": _LENGTH, "R2": _LENGTH,
        "e1": Field(float, minimum=0.0, description="m"), "e2": Field(float, minimum=0.0, description="m"),
        "m1": _MASS, "m2": _MASS, "m3": _MASS,
        "Jc1": Field(float, minimum=0.0, description="kg m^2"), "Jc2": Field(float, minimum=0.0, description="kg m^2"),
        "Ixx": _INERTIA, "Iyy": _INERTIA, "Izz": _INERTIA,
        "e3": Field(float, description="dimensionless fraction of H"),
        "g": Field(float, minimum=0.0, description="m/s^2"),
    }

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

    SCHEMA = {
        "x": Field(list, ordered_pair=True, description="m"),
        "y": Field(list, ordered_pair=True, description="m"),
        "z": Field(list, ordered_pair=True, maximum=0.0, description="m"),
        "alpha": Field(list, ordered_pair=True, minimum=-math.pi / 2, maximum=math.pi / 2, description="rad"),
        "beta": Field(list, ordered_pair=True, minimum=-math.pi / 2, maximum=math.pi / 2, description="rad"),
        "leg_length_min": Field(float, minimum=0.0, description="m"),
        "max_condition": Field(float, minimum=1.0, description="limit on cond(W)"),
    }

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

    SCHEMA = {
        "coulomb": Field(float, minimum=0.0, description="N"),
        "viscous": Field(float, minimum=0.0, description="N s/m"),
        "smoothing_velocity": Field(float, positive=True, description="m/s"),
    }

    def vector(self) -> np.ndarray:
        return np.array([self.coulomb, self.viscous, self.smoothing_velocity])


@dataclass(frozen=True)
class DisturbanceParameters:
    """Eq. 35: uniform task-space disturbance of the given amplitudes, drawn each sample."""

    amplitude: tuple[float, ...]
    seed: int

    SCHEMA = {
        "amplitude": Field(list, length=5, minimum=0.0, description="N for x, y, z; N m for alpha, beta"),
        "seed": Field(int, minimum=0, description="seed of the disturbance generator"),
    }


@dataclass(frozen=True)
class IntegratorParameters:
    """The plant's sample period, RK4 substeps per sample, and the force it accepts."""

    sample_period: float
    substeps: int
    force_limit: float

    SCHEMA = {
        "sample_period": Field(float, positive=True, maximum=0.1, description="s"),
        "substeps": Field(int, minimum=1, maximum=1000, description="RK4 steps per sample"),
        "force_limit": Field(float, positive=True, description="N"),
    }


def _load(cls, path, section):
    values = validate_section(read_params_file(path), section, cls.SCHEMA, path)
    values = {k: tuple(v) if isinstance(v, list) else v for k, v in values.items()}
    return cls(**values)


def _default(path, name):
    return os.fspath(path) if path is not None else os.fspath(config_path(name))


def load_mechanism(path: str | os.PathLike | None = None) -> tuple[MechanismParameters, Limits]:
    """Table 1 and the limits from ``path`` (default ``config/mechanism.yaml``)."""
    path = _default(path, "mechanism.yaml")
    params = _load(MechanismParameters, path, "mechanism")
    limits = _load(Limits, path, "limits")
    if limits.leg_length_min >= params.l_total:
        raise ConfigError(f"{path}: limits.leg_length_min: must be below mechanism.l_total ({params.l_total})")
    return params, limits


def load_plant(path: str | os.PathLike | None = None):
    """(friction, disturbance, integrator) from ``path`` (default ``config/plant.yaml``)."""
    path = _default(path, "plant.yaml")
    return (_load(FrictionParameters, path, "friction"), _load(DisturbanceParameters, path, "disturbance"),
            _load(IntegratorParameters, path, "integrator"))


def as_dict(parameters) -> dict:
    """Plain dict of a parameter set (for bag metadata and reports)."""
    return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(parameters).items()}
