"""Experiments of the paper as named scenarios: one params file each, ``config/scenarios/<name>.yaml``.

A scenario's parameters (``scenario.*``: its name, the signal it plays, whether friction and disturbance act, the
initial pose) are declared here. ``run_files(name, extra)`` is the list of params files a run of it reads, in
order: the defaults (``config/mechanism.yaml``, ``plant.yaml``, ``control.yaml``), the scenario's file, its
signal's (``config/signals/<signal>.yaml``), then ``extra`` (a user's ``--params-file``s, later wins). The
launcher hands the nodes exactly these files; the plain loop (``pm5dof_loop.simulation``) reads them too.
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from pm5dof_graph.params import (
    FLOATS,
    ConfigError,
    Param,
    Sections,
    config_dir,
    default_files,
    group,
    load_values,
    named,
)

DEFAULT_SCENARIO = "case2"  # section 5.3 with friction and the cutting disturbance: a run's and a study's default

SCENARIO = group(
    "scenario", name=Param("", kind=str, description="the scenario's name (its file's)"),
    signal=Param("", kind=str, description="the leading signal it plays: config/signals/<signal>.yaml, or a "
                                           "signal's params file of your own, by its path (ending in .yaml)"),
    friction=Param("", kind=bool, description="limb friction acts (and the laws compensate it)"),
    disturbance=Param("", kind=bool, description="the cutting disturbance of eq. 35 acts"),
    initial_pose=Param("", kind=FLOATS, length=5, description="where the plant starts, at rest (m, m, m, rad, rad)"),
    duration=Param("", default=0.0, minimum=0.0, maximum=3600.0,
                   description="the simulated seconds a run of it lasts when the run does not say (scripts/run.sh "
                               "--duration); 0: the run's default"))


@dataclass(frozen=True)
class Scenario:
    name: str
    signal: str
    friction: bool
    disturbance: bool
    initial_pose: np.ndarray
    duration: float = 0.0

    @classmethod
    def from_values(cls, values: dict) -> "Scenario":
        return cls(values["scenario.name"], values["scenario.signal"], values["scenario.friction"],
                   values["scenario.disturbance"], np.array(values["scenario.initial_pose"], dtype=float),
                   values.get("scenario.duration", 0.0))


def scenario_names() -> list[str]:
    return sorted(path.stem for path in (config_dir() / "scenarios").glob("*.yaml"))


def scenario_file(name: str) -> Path:
    path = config_dir() / "scenarios" / f"{name}.yaml"
    if not path.is_file():
        raise ConfigError(f"unknown scenario {name!r}; the scenarios are: {', '.join(scenario_names())} "
                          f"(config/scenarios/<name>.yaml)")
    return path


TOOL_PATH_SUFFIXES = (".csv", ".yaml", ".yml")
PART_PROGRAM_SUFFIXES = (".ngc", ".nc", ".gcode", ".tap")  # pm5dof_trajectory.part_program's


def signal_files(name: str) -> list[Path]:
    """The params files of signal ``name``, in the order they apply:

    - a name of ``config/signals/`` (``pocket``): its file;
    - a tool path itself, a CSV or a YAML file of ``waypoints:`` (``../paths/hexagon.csv``): a params file made for
      it (``signal.kind: tool_path``, its absolute path, named by the file's stem; in the cache folder), its
      timing the kind's defaults or the run's (``--feed``);
    - a signal's params file of a user's own (``my_path.yaml``): that file, and when its ``signal.path`` is
      relative and names a file next to it, a params file that names that file absolutely (a path is looked for
      beside the file that names it first).

    - a part program (G-code: ``part.ngc``, ``.nc``, ``.gcode``, ``.tap``): a params file made for it
      (``signal.kind: part_program``), its feed planned.

    A path is relative to the current directory."""
    if name.lower().endswith(PART_PROGRAM_SUFFIXES):
        path = Path(name).expanduser().resolve()
        if not path.is_file():
            raise ConfigError(f"signal {name!r}: no such file ({path})")
        return [_made_signal_file(path, {"name": path.stem, "kind": "part_program", "path": str(path)})]
    if name.endswith(TOOL_PATH_SUFFIXES):
        path = Path(name).expanduser().resolve()
        if path.is_dir():
            raise ConfigError(f"signal {name!r}: {path} is a directory, not a tool path or a signal's params file")
        if not path.is_file():
            raise ConfigError(f"signal {name!r}: no such file ({path})")
        document = _yaml_document(path) if path.suffix.lower() != ".csv" else None
        if path.suffix.lower() == ".csv" or (isinstance(document, dict) and "waypoints" in document):
            return [_made_signal_file(path, {"name": path.stem, "kind": "tool_path", "path": str(path)})]
        relative = _relative_tool_path(document)
        beside = path.parent / relative if relative else None
        if beside is not None and beside.is_file():
            return [path, _made_signal_file(beside, {"path": str(beside.resolve())})]
        return [path]
    return [signal_file(name)]


def _yaml_document(path: Path):
    from pm5dof_graph.text_files import read_yaml

    return read_yaml(path, "a tool path or a signal's params file", ConfigError)


def _relative_tool_path(document) -> str | None:
    """The ``signal.path`` a signal's params file gives, if relative (any section)."""
    if not isinstance(document, dict):
        return None
    for section in document.values():
        values = section.get("ros__parameters") if isinstance(section, dict) else None
        signal = values.get("signal") if isinstance(values, dict) else None
        path = signal.get("path") if isinstance(signal, dict) else None
        if isinstance(path, str) and path and not Path(path).expanduser().is_absolute():
            return path
    return None


def _made_signal_file(source: Path, values: dict) -> Path:
    """A params file giving ``signal.*`` ``values`` for every node, in the cache folder, named after ``source``
    (the same file each time for the same values)."""
    import hashlib

    import yaml

    from .codegen import cache_dir

    text = yaml.safe_dump({"/**": {"ros__parameters": {"signal": values}}}, sort_keys=False)
    folder = cache_dir() / "signals"
    folder.mkdir(parents=True, exist_ok=True)
    made = folder / f"{source.stem}-{hashlib.sha256(text.encode()).hexdigest()[:12]}.yaml"
    content = f"# made by pm5dof for {source}\n" + text
    if not made.is_file() or made.read_text() != content:
        made.write_text(content)
    return made


def signal_file(name: str) -> Path:
    """The params file of signal ``name`` of ``config/signals/``, or a user's own params file given by its path
    (``my_path.yaml``, relative to the current directory): ``signal_files`` says all a name may be."""
    if name.endswith((".yaml", ".yml")):
        path = Path(name).expanduser().resolve()
        if not path.is_file():
            raise ConfigError(f"signal {name!r}: no such params file ({path})")
        return path
    path = config_dir() / "signals" / f"{name}.yaml"
    if not path.is_file():
        names = sorted(p.stem for p in (config_dir() / "signals").glob("*.yaml"))
        raise ConfigError(f"unknown signal {name!r}; the signals are: {', '.join(names)} (config/signals/<name>.yaml)")
    return path


def run_files(name: str, extra: Sequence[str | os.PathLike] = ()) -> list[Path]:
    """The params files of a run of scenario ``name``, in the order they apply (see the module's docstring). The
    signal is the one the scenario names after ``extra`` is applied (a user's file may name another)."""
    first = [*default_files(), scenario_file(name)]
    signal = load_values([named(SCENARIO, "scenario.signal")], [*first, *extra])["scenario.signal"]
    if not isinstance(signal, str):
        raise ConfigError(f"{scenario_file(name)}: scenario.signal must name a signal of config/signals/")
    return [*first, *signal_files(signal), *(item if isinstance(item, Sections) else Path(item) for item in extra)]


def scenario_duration(name: str) -> float:
    """``scenario.duration`` of ``config/scenarios/<name>.yaml`` (0.0: it says none; ConfigError: no such
    scenario)."""
    return load_values([named(SCENARIO, "scenario.duration")], [scenario_file(name)])["scenario.duration"]


def load_scenario(name: str, extra: Sequence[str | os.PathLike] = ()) -> Scenario:
    return Scenario.from_values(load_values(SCENARIO, run_files(name, extra)))


def load_scenarios() -> dict[str, Scenario]:
    return {name: load_scenario(name) for name in scenario_names()}
