"""The simulated machine of a run, assembled in one place from its node's values (``pm5dof_graph.params``):
the plant node and the plain loop (``pm5dof_loop.simulation``) both build it here, so they simulate the same
machine from the same parameters."""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .disturbance import CuttingDisturbance
from .hardware import ActuatorParameters, LegDrives, LegSensors, SensorParameters
from .model import Mechanism
from .parameters import DisturbanceParameters, FrictionParameters, IntegratorParameters
from .physics import Physics, PlantContext, build_physics
from .plant import Guard
from .scenario import Scenario


@dataclass
class SimulatedPlant:
    """The plant (its physics through the plant door, ``physics``: the state and how it is integrated), its cutting
    disturbance (eq. 35; amplitude zero when the scenario has none),
    the guard of its commands and end stops, its legs' sensors and drives (``hardware``: ideal unless the
    ``sensors.*`` and ``actuators.*`` parameters say otherwise), and what they were made from."""

    mechanism: Mechanism
    integrator: IntegratorParameters
    scenario: Scenario
    plant: Physics
    disturbance: CuttingDisturbance
    guard: Guard
    sensors: LegSensors
    drives: LegDrives

    @classmethod
    def from_values(cls, values: dict, mechanism: Mechanism | None = None,
                    substeps: int | None = None) -> "SimulatedPlant":
        """From the plant node's values (its ``plant`` names the physics; the paper's when they name none);
        ``mechanism`` replaces the one they describe, ``substeps`` the Lagrangian plant's RK4 steps per sample (a
        benchmark's)."""
        mechanism = mechanism or Mechanism.from_values(values)
        friction, disturbance = FrictionParameters.from_values(values), DisturbanceParameters.from_values(values)
        integrator = IntegratorParameters.from_values(values)
        if substeps is not None:
            integrator = replace(integrator, substeps=substeps)
        scenario = Scenario.from_values(values)
        amplitude = np.asarray(disturbance.amplitude if scenario.disturbance else np.zeros(5), dtype=float)
        context = PlantContext(mechanism, integrator, friction if scenario.friction else None,
                               np.asarray(scenario.initial_pose, dtype=float), amplitude)
        plant = build_physics(values, context)
        generator = CuttingDisturbance(amplitude, disturbance.seed)
        sensors = LegSensors(SensorParameters.from_values(values), integrator.sample_period)
        drives = LegDrives(ActuatorParameters.from_values(values), integrator.sample_period,
                           mechanism.holding_forces(scenario.initial_pose))
        return cls(mechanism, integrator, scenario, plant, generator, Guard(plant, integrator.force_limit), sensors,
                   drives)
