"""Experiments of the paper as named scenarios (``config/scenarios.yaml``)."""
from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from pm5dof_graph.params import ConfigError, Field, config_path, read_params_file, validate_section

SCENARIO_SCHEMA = {
    "signal": Field(str, description="a signal of config/trajectories.yaml"),
    "friction": Field(bool),
    "disturbance": Field(bool),
    "initial_pose": Field(list, length=5, description="m, m, m, rad, rad"),
}


@dataclass(frozen=True)
class Scenario:
    name: str
    signal: str
    friction: bool
    disturbance: bool
    initial_pose: np.ndarray


def load_scenarios(path: str | os.PathLike | None = None) -> dict[str, Scenario]:
    path = os.fspath(path) if path is not None else os.fspath(config_path("scenarios.yaml"))
    section = read_params_file(path).get("scenarios")
    if not isinstance(section, dict) or not section:
        raise ConfigError(f"{path}: missing section 'scenarios' (a mapping of scenario names)")
    scenarios = {}
    for name in section:
        values = validate_section(section, name, SCENARIO_SCHEMA, f"{path}: scenarios")
        scenarios[name] = Scenario(name, values["signal"], values["friction"], values["disturbance"],
                                   np.array(values["initial_pose"]))
    return scenarios


def load_scenario(name: str, path: str | os.PathLike | None = None) -> Scenario:
    scenarios = load_scenarios(path)
    if name not in scenarios:
        raise ConfigError(f"unknown scenario {name!r}; the scenarios are: {', '.join(scenarios)}")
    return scenarios[name]
