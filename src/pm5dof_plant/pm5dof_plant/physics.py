"""The plant door: the physics of the simulated machine is a plug-in, found as the laws, estimators and signals
are (``pm5dof_graph.plugins``: the entry-point group ``pm5dof.plants``, or ``package.module:Class``).

The contract, in one place (``docs/architecture.md``, "The plant door", says the same for the topics):

- A plant is built as ``cls.build(context, params)``: ``context`` a :class:`PlantContext` (the mechanism of the
  plant node's values, its integrator settings, the limb friction, or None when the scenario has none, the
  initial pose, the cutting disturbance's amplitude), ``params`` its own parameters (declared on the plant node
  under ``physics.``). It starts at rest at the initial pose.
- It holds the state of one machine: ``q`` and ``qd`` (the task pose [x, y, z, alpha, beta] and its rates at the
  current sample), ``k`` (the samples integrated so far), ``sample_period``, ``time`` (k T) and ``mechanism``.
- ``measure()`` gives (L, Ldot, gamma, friction) at the current state: the legs' lengths and rates, gamma of eq. 5
  and the limb friction acting at that state (N, per leg).
- ``step(force, disturbance)`` integrates one sample, from t_k to t_k+1, with the legs' forces ``force`` (N) and
  the cutting disturbance ``disturbance`` (N_k of eq. 35, in the equation of motion as the paper's) held, the limb
  friction a force of the state (docs/model.md); then ``k`` is one more.

Everything around the physics is the plant node's and the same for every plant (``step.PlantStep``): the command
guard, the legs' sensors and drives (``hardware``), the disturbance's samples, the end stops, the diagnostics,
the clock, the truth topic (``q``, ``qd`` and gamma of the plant's own state). So a plug-in is only the physics.

A plant outside the workbench (``--plant external``: a machine's driver) keeps the same contract on the topics
instead, in the run's namespace and ROS domain: it reads ``command`` (LegForce, sample k stamped t_k) and
publishes, per sample k stamped t_k = k T, ``leg_state`` (the legs as measured), ``truth`` (its pose: a
simulator's own state; a machine with no truth publishes its best estimate there, with ``source`` naming what
it is, and every error the analysis reports is then against that), ``plant_input`` (the force applied), ``joint_states``
(the legs as ros2_control's joint state broadcaster has them), ``clock``, and ``diagnostics`` (latched: a report at
least every 100 samples, the last one with the status that ends the run and the samples run). In lockstep it
publishes sample k's leg_state, waits for command k, applies it over [t_k, t_k+1) and publishes k's plant_input
and joint_states and k+1's leg_state; in realtime it steps on the wall clock at 1/T with the newest command.
The paper's Lagrangian plant (``Plant`` of ``pm5dof_plant.plant``, registered as ``lagrangian``) comes through this
door as any other.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

import numpy as np

from pm5dof_graph import plugins
from pm5dof_graph.params import Param

from .model import Mechanism
from .parameters import FrictionParameters, IntegratorParameters

PREFIX = "physics."  # where a plant's own parameters live on the plant node
DEFAULT_PLANT = "lagrangian"


@dataclass(frozen=True)
class PlantContext:
    """What a plant is built from: the plant node's machine."""

    mechanism: Mechanism
    integrator: IntegratorParameters
    friction: FrictionParameters | None   # None: the scenario has no limb friction
    initial_pose: np.ndarray
    disturbance_amplitude: np.ndarray     # eq. 35's bounds (zeros: the scenario has none)


class Physics:
    """The base of every plant (the module's docstring is its contract)."""

    name = ""  # the name it is registered under
    parameters: tuple[Param, ...] = ()  # its own, declared on the plant node as physics.<name>

    @classmethod
    def build(cls, context: PlantContext, params: Mapping):
        return cls(context, params)

    q: np.ndarray
    qd: np.ndarray
    k: int
    sample_period: float
    mechanism: Mechanism

    @property
    def time(self) -> float:
        return self.k * self.sample_period

    def measure(self) -> tuple[np.ndarray, np.ndarray, float, np.ndarray]:
        raise NotImplementedError

    def step(self, force, disturbance=None) -> None:
        raise NotImplementedError


PLANTS = plugins.Kind("pm5dof.plants", "name", "plant", base=Physics, prefix=PREFIX, per_name=False,
                      need_default=False)
PLANT = Param("plant", kind=str, validate=lambda name: PLANTS.problem(name),
              description="the plant's physics: a registered one (scripts/run.sh --list-laws; lagrangian: the "
                          "paper's model, mujoco: the same mechanism in MuJoCo) or package.module:Class")


def plant_name(values: Mapping) -> str:
    """The plant the plant node's values name (the paper's when they name none)."""
    name = values.get("plant")
    return name if isinstance(name, str) and name else DEFAULT_PLANT


def plant_parameters(values: Mapping) -> tuple[Param, ...]:
    """The parameters of the plant the plant node's ``plant`` names (``physics.<param>``)."""
    return PLANTS.node_parameters([plant_name(values)])


def build_physics(values: Mapping, context: PlantContext) -> Physics:
    """The plant the plant node's values name, built through the door (the node and the plain loop alike)."""
    return PLANTS.build(plant_name(values), context, values)
