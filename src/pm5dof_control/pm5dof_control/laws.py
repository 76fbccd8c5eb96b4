"""The control laws: what a law sees (``Sample``), what it is (``ControlLaw``), which laws there are (``LAWS``),
the controller's parameters and switch schedules. The paper's three laws (eqs. 32-34) are in ``paper_laws``.

All run at the plant's sample rate with the force held over the sample.
"""
from __future__ import annotations

import importlib
import math
import os
from dataclasses import dataclass
from functools import lru_cache
from typing import Sequence

import numpy as np

from pm5dof_graph.params import Param, load_values
from pm5dof_plant.friction import limb_friction
from pm5dof_plant.model import Mechanism
from pm5dof_plant.parameters import FrictionParameters

# The laws the controller knows: a row each, its name and its class as module:Class (the paper's three in
# paper_laws.py). A new law is a row here and the file of its class.
LAWS = {
    "pd": "pm5dof_control.paper_laws:JointPD",                         # eq. 32
    "feedforward": "pm5dof_control.paper_laws:DynamicFeedforward",     # eq. 34
    "computed_torque": "pm5dof_control.paper_laws:ComputedTorque",     # eq. 33
}
CONTROLLERS = tuple(LAWS)


def parse_switches(text: str) -> tuple[tuple[float, str], ...]:
    """Scheduled switches ``"T:law,T:law"`` (T in s of simulated time, increasing) as ((T, law), ...).

    ``""`` is no switch. Raises ValueError saying which entry is wrong and how to write it."""
    switches = []
    for entry in (part.strip() for part in text.replace(" ", ",").split(",")):
        if not entry:
            continue
        time_text, colon, law = entry.partition(":")
        try:
            time = float(time_text)
        except ValueError:
            time = math.nan
        if not colon or not math.isfinite(time) or time < 0:
            raise ValueError(f"switch {entry!r}: write TIME:LAW with TIME in seconds >= 0, as 5:feedforward")
        if law not in CONTROLLERS:
            raise ValueError(f"switch {entry!r}: {law!r} is not one of {', '.join(CONTROLLERS)}")
        if switches and time <= switches[-1][0]:
            raise ValueError(f"switch {entry!r}: the switches' times must increase ({switches[-1][0]:g} s before it)")
        switches.append((time, law))
    return tuple(switches)


def _switches_problem(text: str) -> str | None:
    try:
        parse_switches(text)
    except ValueError as exc:
        return str(exc)
    return None


class LawSchedule:
    """Which law computes sample k: the start law, then each scheduled switch from sample round(T / period) on.

    ``due(k)`` returns the law that takes over at or before sample k (once), else None; the controller node and
    the plain loop (``simulation.simulate``) both ask it, so a run with switches is as reproducible as one
    without."""

    def __init__(self, switches: Sequence[tuple[float, str]], sample_period: float):
        self.samples = [(int(round(time / sample_period)), law) for time, law in switches]
        for (first, _), (second, law) in zip(self.samples, self.samples[1:], strict=False):
            if second <= first:
                raise ValueError(f"switches to {law} and the one before land on the same sample {first}")
        self._next = 0

    def due(self, k: int) -> str | None:
        law = None
        while self._next < len(self.samples) and self.samples[self._next][0] <= k:
            law = self.samples[self._next][1]
            self._next += 1
        return law


CONTROL = (  # the controller node's parameters (config/control.yaml)
    Param("controller", kind=str, choices=CONTROLLERS, read_only=False,
          description="control law (eqs. 32-34); settable at runtime"),
    Param("kp", positive=True, description="position gain Kp: joint (N/m) for pd and feedforward, task (1/s^2) "
                                           "for computed torque"),
    Param("kv", minimum=0.0, description="velocity gain Kv: joint (N s/m), task (1/s)"),
    Param("friction_compensation", kind=bool, description="add the friction model at the measured Ldot (eqs. 33-34)"),
    Param("switches", kind=str, validate=_switches_problem,
          description="scheduled switches TIME:LAW,... in s of simulated time (scripts/run.sh --switch 5:feedforward)"
                      "; each lands on sample round(TIME / sample_period)"),
)


@dataclass(frozen=True)
class ControlSettings:
    controller: str
    kp: float
    kv: float
    friction_compensation: bool
    switches: tuple[tuple[float, str], ...] = ()

    @classmethod
    def from_values(cls, values: dict) -> "ControlSettings":
        return cls(values["controller"], values["kp"], values["kv"], values["friction_compensation"],
                   parse_switches(values["switches"]))

    @property
    def laws(self) -> tuple[str, ...]:
        """The laws the run uses in order: the start law, then each scheduled one."""
        return (self.controller, *(law for _, law in self.switches))


def load_control(files: Sequence[str | os.PathLike] | None = None) -> ControlSettings:
    """The controller's settings as its node sees them in ``files`` (default: the defaults of config/)."""
    return ControlSettings.from_values(load_values(CONTROL, files, node="controller"))


@dataclass
class Sample:
    """What a controller sees at t_k: the reference, the measured legs and (for eq. 33) the FK estimate."""

    q_d: np.ndarray
    qd_d: np.ndarray
    qdd_d: np.ndarray
    lengths: np.ndarray
    length_rates: np.ndarray
    q_hat: np.ndarray | None = None
    qd_hat: np.ndarray | None = None


class ControlLaw:
    name = ""
    needs_estimate = False

    def __init__(self, mechanism: Mechanism, kp: float, kv: float, friction: FrictionParameters | None):
        self.mechanism = mechanism
        self.kp = float(kp)
        self.kv = float(kv)
        self.friction = friction

    def friction_compensation(self, length_rates) -> np.ndarray:
        return np.zeros(5) if self.friction is None else limb_friction(length_rates, self.friction)

    def compute(self, sample: Sample) -> np.ndarray:
        raise NotImplementedError


@lru_cache(maxsize=None)
def law_class(name: str) -> type[ControlLaw]:
    """The class of the law named ``name`` in ``LAWS`` (imported when first asked for)."""
    if name not in LAWS:
        raise ValueError(f"unknown controller {name!r}; choose one of {', '.join(CONTROLLERS)}")
    module, _, attribute = LAWS[name].partition(":")
    law = getattr(importlib.import_module(module), attribute)
    if law.name != name:
        raise ValueError(f"LAWS names {LAWS[name]} {name!r}, but its class says {law.name!r}")
    return law


def make_law(name: str, mechanism: Mechanism, kp: float, kv: float, friction: FrictionParameters | None) -> ControlLaw:
    return law_class(name)(mechanism, kp, kv, friction)


def laws_from_values(values: dict, mechanism: Mechanism | None = None) -> dict[str, ControlLaw]:
    """Every law, built from the controller node's values: its model of the mechanism (``mechanism`` replaces
    it), its gains and, when the scenario has friction and the node compensates it, its friction model. The
    controller node and the plain loop both assemble their laws here."""
    from pm5dof_plant.parameters import mechanism_from_values
    from pm5dof_plant.scenario import Scenario

    control, scenario = ControlSettings.from_values(values), Scenario.from_values(values)
    model = mechanism or Mechanism(*mechanism_from_values(values))
    friction = FrictionParameters.from_values(values)
    compensated = friction if (scenario.friction and control.friction_compensation) else None
    return {name: make_law(name, model, control.kp, control.kv, compensated) for name in CONTROLLERS}
