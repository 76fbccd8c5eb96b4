"""A run's configuration as one typed value: its params files, every node's values checked once against the graph's
table, and each component built from them by the factory its node uses.

``RunConfig.load(files)`` reads the files once (``pm5dof_loop.graph.load_config``: every key of every file checked);
the launcher's pre-flight, the plain loop and the studies take their parts from the one value instead of each
re-reading the files and re-assembling them: the mechanism a node models (``mechanism(node)``: each node's own, so a
model mismatch in one node's section acts on that node alone), the signal, the controller's settings and laws, the
estimator, the simulated machine, the sample period.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any, Mapping, Sequence

from pm5dof_control.laws import ControlSettings, Laws, laws_from_values
from pm5dof_fk.estimators import Estimator, estimator_from_values
from pm5dof_plant.assembly import SimulatedPlant
from pm5dof_plant.model import Mechanism
from pm5dof_plant.parameters import IntegratorParameters
from pm5dof_plant.scenario import Scenario, run_files
from pm5dof_trajectory.signals import Signal, signal_from_values

from .graph import CONTROLLER, ESTIMATOR, PLANT, TRAJECTORY, load_config


@dataclass(frozen=True)
class RunConfig:
    """One run's configuration: ``files`` in the order they apply and ``values``, every node's checked values."""

    files: tuple
    values: Mapping[str, Mapping[str, Any]]
    _mechanisms: dict = field(default_factory=dict, compare=False, repr=False)

    @classmethod
    def load(cls, files: Sequence[str | os.PathLike], namespace: str = "/pm5dof") -> "RunConfig":
        """The configuration of ``files`` (params files or ``Sections``), every key checked (ConfigError)."""
        return cls(tuple(files), load_config(files, namespace))

    @classmethod
    def of_scenario(cls, scenario: str, params_files: Sequence[str | os.PathLike] = (), choices=None,
                    namespace: str = "/pm5dof") -> "RunConfig":
        """A run of ``scenario``: the files a run of the graph reads (``run_files``, then ``params_files``), then
        a run's ``choices`` (``pm5dof_loop.choices.RunChoices``: the launcher's options) as their sections."""
        # the choices last, and seen by run_files: a choice may name the signal
        return cls.load(run_files(scenario, [*params_files, *([choices.sections()] if choices is not None else [])]),
                        namespace)

    def node(self, name: str) -> Mapping[str, Any]:
        """Node ``name``'s values."""
        return self.values[name]

    # ------------------------------------------------------------------ what every part reads
    @cached_property
    def integrator(self) -> IntegratorParameters:
        return IntegratorParameters.from_values(self.values[PLANT])

    @property
    def sample_period(self) -> float:
        return self.integrator.sample_period

    @property
    def duration(self) -> float:
        return self.values[PLANT]["duration"]

    @property
    def samples(self) -> int:
        return int(round(self.duration / self.sample_period))

    @cached_property
    def scenario(self) -> Scenario:
        return Scenario.from_values(self.values[PLANT])

    def mechanism(self, node: str) -> Mechanism:
        """The mechanism node ``node`` models (built once per node)."""
        if node not in self._mechanisms:
            self._mechanisms[node] = Mechanism.from_values(self.values[node])
        return self._mechanisms[node]

    # ------------------------------------------------------------------ the parts, as their nodes build them
    @cached_property
    def signal(self) -> Signal:
        return signal_from_values(self.values[TRAJECTORY])

    @cached_property
    def control(self) -> ControlSettings:
        return ControlSettings.from_values(self.values[CONTROLLER])

    def laws(self, mechanism: Mechanism | None = None) -> Laws:
        """The controller's laws, on its own mechanism or ``mechanism``."""
        return laws_from_values(self.values[CONTROLLER], mechanism or self.mechanism(CONTROLLER))

    def estimator(self, mechanism: Mechanism | None = None) -> Estimator:
        """A new estimator of the FK node's values (an estimator has state: one per use)."""
        return estimator_from_values(self.values[ESTIMATOR], mechanism or self.mechanism(ESTIMATOR))

    def machine(self, mechanism: Mechanism | None = None, substeps: int | None = None) -> SimulatedPlant:
        """A new simulated machine of the plant's values."""
        return SimulatedPlant.from_values(self.values[PLANT], mechanism, substeps)
