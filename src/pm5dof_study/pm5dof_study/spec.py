"""A study: a grid (or a list) of runs, each point one run, read from a YAML spec and checked before any run.

    study:                        # how every point runs
      name: monte_carlo           # default: the spec file's name
      duration: 5.0               # simulated seconds per point
      settle: 1.0                 # the settled error from this time on (s; default 1 s, at most duration / 2)
      layout: plain               # plain (the closed loop without ROS) | graph (the recorded node graph)
      identify: {validate: case1} # each point's run identified (pm5dof_study.identification; plain layout)
    grid:                         # every combination of these axes; a single value fixes the axis (a list of
                                  # such mappings: the union of their grids)
      controller: [pd, feedforward, computed_torque]
      case: [case1, case2]        # a scenario of config/scenarios/
      seed: {from: 1, count: 50}  # the disturbance's seed (integers from..from+count-1)
      frequency: [1.0, 2.0]       # the signal's omega / (2 pi) in Hz; or omega: [...] in rad/s
      kp: [20000.0]               # the controller's gains (config/control.yaml's meaning)
      kv: [400.0]
      mismatch: [none, heavy_tool]
      hardware: [ideal, machine]  # the legs' sensors and drives (pm5dof_plant.hardware), by name
      fk: [dnn]                   # the forward-kinematics estimator
      plant: [lagrangian, mujoco] # the plant's physics (scripts/run.sh --plant)
      laws.pid.ki: [1.0e5, 2.0e5] # a law's own parameter (the controller's laws.<law>.<param>), for the laws
                                  # the study's controllers name
    points:                       # and/or single points, each a mapping of the same axes
      - {controller: pd, case: case1}
    defaults: {case: case2}       # values of the axes that the grid and the points leave out
    mismatches:                   # what each mismatch name of the grid means: which node's parameters change
      heavy_tool: {plant: {mechanism.m3: {scale: 1.2}}}       # the real tool 20 % heavier than modelled
      com_shift: {plant: {mechanism.e3: {add: 0.0667}}}       # its CoM 2 cm higher (e3 is a fraction of H)
      friction_unmodelled: {controller: {friction_compensation: false}}
    hardware:                     # what each hardware name of the grid means: the plant's sensors.* and actuators.*
      machine: {sensors.resolution: 1.0e-6, sensors.delay: 1, actuators.bandwidth: 200.0}

A law's parameter is an axis by its name on the controller (``laws.<law>.<param>``, as a params file or
``scripts/run.sh -p`` gives it), checked by the law's own rule; every point's controller must declare it (a
registered law declares every registered law's parameters; a ``package.module:Class`` law only its own, when it
is the point's controller).

A mismatch gives a node (``plant``: the real machine differs from the model; ``controller``: the controller's
model differs from the machine; ``fk``) parameter values as ``{scale: x}``, ``{add: x}`` of the value that node
has, or a value. It becomes a params file for that node alone (``/**/<node>``), which the graph's nodes and the
plain loop (``pm5dof_loop.simulation``) read alike. ``none`` is always defined: no change. A hardware name
is the same for the plant's ``sensors.*`` and ``actuators.*`` alone (values, ``{scale: x}`` or ``{add: x}``);
``ideal`` (the paper's exact sensors and drives) is always defined.

Every key, value and range is checked by ``load_study`` before anything runs; a problem raises SpecError naming
the spec's key (``grid.seed``, ``mismatches.heavy_tool.plant.mechanism.m3``).
"""
from __future__ import annotations

import hashlib
import itertools
import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from pm5dof_graph.params import DURATION, ConfigError, Param, did_you_mean, named
from pm5dof_loop.graph import CONTROLLER, ESTIMATOR, GRAPH, PLANT, TRAJECTORY, load_config
from pm5dof_plant.scenario import DEFAULT_SCENARIO

AXES = ("controller", "case", "omega", "frequency", "seed", "kp", "kv", "mismatch", "hardware", "fk", "plant")
LAW_AXIS = "laws."  # an axis of a law's own parameter: laws.<law>.<param>, the controller's name of it
STUDY_KEYS = {"name", "description", "duration", "settle", "layout", "identify"}
STUDY_DURATION = 5.0  # s a point runs unless the spec says (shorter than a run's default: a study has many)
TOP_KEYS = {"study", "defaults", "grid", "points", "mismatches", "hardware"}
LAYOUTS = ("plain", "graph")
MISMATCH_NODES = GRAPH.loop_nodes  # a mismatch changes the loop's parameters: the plant's, the controller's, the fk's
NO_MISMATCH = "none"
IDEAL = "ideal"  # the hardware of the paper: exact sensors, ideal drives
HARDWARE_PREFIXES = ("sensors.", "actuators.")


class SpecError(ValueError):
    """A study spec that cannot run: what is wrong, under which key."""


@dataclass(frozen=True)
class Point:
    """One run of a study: the choices that differ from the configuration's defaults (None: config/'s)."""

    controller: str | None = None
    case: str = DEFAULT_SCENARIO
    omega: float | None = None
    seed: int | None = None
    kp: float | None = None
    kv: float | None = None
    mismatch: str = NO_MISMATCH
    fk: str | None = None
    hardware: str = IDEAL
    plant: str | None = None  # the plant's physics (None: config/'s)
    law_parameters: tuple[tuple[str, Any], ...] = ()  # (laws.<law>.<param>, value), sorted by name

    def as_dict(self) -> dict[str, Any]:
        """The point's axes, its law parameters' among them (only those it sets: a point's id is what it was
        before law parameters were axes)."""
        return {**{axis: getattr(self, axis) for axis in POINT_AXES}, **dict(self.law_parameters)}

    def axis(self, name: str):
        """The value of axis ``name`` (a law parameter's: None where the point leaves it to config/)."""
        if name.startswith(LAW_AXIS):
            return dict(self.law_parameters).get(name)
        return getattr(self, name)


POINT_AXES = ("controller", "case", "omega", "seed", "kp", "kv", "mismatch", "fk", "hardware", "plant")


@dataclass
class Study:
    name: str
    path: Path | None
    duration: float
    settle: float
    layout: str
    points: list[Point]
    mismatches: dict[str, dict[str, dict[str, Any]]]  # name -> node -> parameter -> change
    description: str = ""
    hardware: dict[str, dict[str, dict[str, Any]]] = field(default_factory=lambda: {IDEAL: {}})  # as mismatches
    settle_given: bool = True  # False: the spec gives no settle, so settle is min(1 s, duration / 2)
    varying: tuple[str, ...] = field(default=())       # the axes that take more than one value
    law_axes: tuple[str, ...] = field(default=())      # the law parameters any point sets (laws.<law>.<param>)
    used: dict[str, dict] = field(default_factory=dict)  # point id -> the axes' values its run uses (load_study)
    identify: dict | None = None  # study.identify: each point's run identified (pm5dof_study.identification)

    def point_id(self, point: Point) -> str:
        """A folder name: the varying axes' values, readable, and a hash of everything the point's run depends
        on (so the same id is always the same run, and a changed spec never reuses another run's result)."""
        words = []
        for axis in self.varying:
            value = point.axis(axis)
            if value is None:  # config/'s value
                continue
            if axis.startswith(LAW_AXIS):
                axis = axis.rsplit(".", 1)[1]  # the parameter's own name: a folder name stays short
            words.append(f"{axis}{value:g}" if isinstance(value, float) else
                         f"{axis}{value}" if axis == "seed" else str(value))
        definition = self.definition(point)
        digest = hashlib.sha256(json.dumps(definition, sort_keys=True).encode()).hexdigest()[:8]
        return "_".join([*words, digest]).replace("/", "-")

    def definition(self, point: Point) -> dict[str, Any]:
        """What a point's run depends on: its choices, the mismatch's and the hardware's meaning, the duration (the
        ideal hardware left out: a point's id is what it was before the axis existed)."""
        definition = {**point.as_dict(), "mismatch_changes": self.mismatches[point.mismatch],
                      "duration": self.duration}
        if point.hardware == IDEAL:
            definition.pop("hardware")
        else:
            definition["hardware_changes"] = self.hardware[point.hardware]
        if point.plant is None:  # config/'s plant: the id it had before the axis existed
            definition.pop("plant")
        if self.identify is not None:
            definition["identify"] = self.identify
        return definition


# ----------------------------------------------------------------------------- checks of single values
def _plugin(kind, value, where: str) -> str:
    """A plug-in's name (registered, or package.module:Class), or SpecError with what the registry says."""
    problem = kind.problem(value)
    if problem:
        raise SpecError(f"{where}: {problem}")
    return value


def _gain(name: str) -> Param:
    from pm5dof_control.laws import CONTROL

    return named(CONTROL, name)


def _number(value, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise SpecError(f"{where}: expected a finite number, got {value!r}")
    return float(value)


def check_value(axis: str, value, where: str, laws: dict[str, Param] | None = None):
    """``value`` of ``axis`` converted and checked, or SpecError naming ``where``; ``laws``: the law parameters
    the study's controllers declare (``law_table``), for a ``laws.<law>.<param>`` axis."""
    if axis.startswith(LAW_AXIS):
        param = (laws or {}).get(axis)
        if param is None:
            known = sorted(laws or {})
            raise SpecError(f"{where}: no law the study's controllers name has a parameter "
                            f"'{axis.removeprefix(LAW_AXIS)}'{did_you_mean(axis, known)} (their parameters: "
                            f"{', '.join(known) or 'none'})")
        if param.kind is float and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        return _checked(param, value, where)
    if axis == "controller":
        from pm5dof_control.laws import LAWS

        return _plugin(LAWS, value, where)
    if axis == "case":
        from pm5dof_plant.scenario import scenario_names

        if value not in scenario_names():
            raise SpecError(f"{where}: {value!r} is not a scenario of config/scenarios/; the scenarios are "
                            f"{', '.join(scenario_names())}")
        return value
    if axis == "fk":
        from pm5dof_fk.estimators import ESTIMATORS

        return _plugin(ESTIMATORS, value, where)
    if axis == "plant":
        from pm5dof_plant.physics import PLANTS

        return _plugin(PLANTS, value, where)
    if axis in ("omega", "frequency"):
        number = _number(value, where)
        if number < 0:
            raise SpecError(f"{where}: must be >= 0, got {value!r}")
        return number
    if axis == "seed":
        if isinstance(value, bool) or not isinstance(value, int) or value < 0:
            raise SpecError(f"{where}: a seed is an integer >= 0, got {value!r}")
        return value
    if axis in ("kp", "kv"):
        return _checked(_gain(axis), _number(value, where), where)
    if axis == "hardware":
        if not isinstance(value, str):
            raise SpecError(f"{where}: a hardware is named by a string, got {value!r}")
        return value
    if axis == "mismatch":
        if not isinstance(value, str):
            raise SpecError(f"{where}: a mismatch is named by a string, got {value!r}")
        return value
    raise SpecError(f"{where}: unknown axis")


def _checked(param: Param, value, where: str):
    """``param.check(value)``, its error as a SpecError naming the spec's key ``where``."""
    try:
        return param.check(value)
    except ConfigError as exc:
        text = str(exc)
        raise SpecError(f"{where}: {text.removeprefix(param.name + ': ')}") from None


def _unknown(keys, known, where: str) -> None:
    for key in keys:
        if key not in known:
            hint = did_you_mean(key, known)
            raise SpecError(f"{where}{key}: unknown key{hint} (known: {', '.join(sorted(known))})")


def _axis_values(axis: str, raw, where: str, laws: dict[str, Param]) -> list:
    """The values of one grid axis: a list, a single value, or (seeds) ``{from: a, count: n}``."""
    if isinstance(raw, dict):
        if axis != "seed":
            raise SpecError(f"{where}: a mapping is only for seeds ({{from: 1, count: 50}}); give a list")
        _unknown(raw, {"from", "count"}, f"{where}.")
        start, count = raw.get("from", 1), raw.get("count")
        if isinstance(count, bool) or not isinstance(count, int) or count < 0:
            raise SpecError(f"{where}.count: expected an integer >= 0, got {count!r}")
        check_value("seed", start, f"{where}.from")
        raw = list(range(start, start + count))
    values = raw if isinstance(raw, list) else [raw]
    checked = [check_value(axis, value, f"{where}[{i}]" if isinstance(raw, list) else where, laws)
               for i, value in enumerate(values)]
    if not checked:
        raise SpecError(f"{where}: no values: the grid is empty")
    if len(set(map(repr, checked))) != len(checked):
        raise SpecError(f"{where}: a value is listed twice: {values}")
    return checked


# ----------------------------------------------------------------------------- mismatches
def check_mismatches(raw, where: str = "mismatches", node_in_keys: bool = True) -> dict[str, dict[str, dict[str, Any]]]:
    """The spec's mismatches, their nodes and parameter names checked (the values are checked per scenario,
    ``mismatch_sections``); ``node_in_keys=False``: the messages name a parameter without its node (a
    hardware's, which are the plant's)."""
    if raw is None:
        raw = {}
    if not isinstance(raw, dict):
        raise SpecError(f"{where}: expected a mapping of names to changes, got {raw!r}")
    tables = GRAPH.parameter_tables()
    mismatches: dict[str, dict[str, dict[str, Any]]] = {NO_MISMATCH: {}}
    for name, nodes in raw.items():
        here = f"{where}.{name}"
        if name == NO_MISMATCH:
            if nodes:
                raise SpecError(f"{here}: 'none' is the matched run and cannot change anything")
            continue
        if not isinstance(nodes, dict) or not nodes:
            raise SpecError(f"{here}: expected a mapping of nodes ({', '.join(MISMATCH_NODES)}) to changes")
        _unknown(nodes, set(MISMATCH_NODES), f"{here}.")
        mismatches[name] = {}
        for node, changes in nodes.items():
            if not isinstance(changes, dict) or not changes:
                raise SpecError(f"{here}.{node}: expected a mapping of parameters to changes")
            declared = {param.name: param for param in tables[node]}
            for parameter, change in changes.items():
                key = f"{here}.{node}.{parameter}" if node_in_keys else f"{here}.{parameter}"
                if parameter not in declared:
                    hint = did_you_mean(parameter, declared)
                    raise SpecError(f"{key}: the {node} node has no parameter '{parameter}'{hint}")
                if isinstance(change, dict):
                    _unknown(change, {"scale", "add"}, f"{key}.")
                    if len(change) != 1:
                        raise SpecError(f"{key}: give one of scale or add, got {change}")
                    (operation, amount), = change.items()
                    _number(amount, f"{key}.{operation}")
                    if declared[parameter].kind is not float:
                        raise SpecError(f"{key}: scale and add are for numbers; '{parameter}' is "
                                        f"{getattr(declared[parameter].kind, '__name__', declared[parameter].kind)}")
            mismatches[name][node] = dict(changes)
    return mismatches


def check_hardware(raw, where: str = "hardware") -> dict[str, dict[str, dict[str, Any]]]:
    """The spec's hardware: each name's changes of the plant's ``sensors.*`` and ``actuators.*``, checked as a
    mismatch's are (``{IDEAL: {}}`` always there)."""
    if raw is None:
        raw = {}
    if not isinstance(raw, dict):
        raise SpecError(f"{where}: expected a mapping of names to the plant's sensors.* and actuators.* values")
    hardware: dict[str, dict[str, dict[str, Any]]] = {IDEAL: {}}
    for name, changes in raw.items():
        here = f"{where}.{name}"
        if name == IDEAL:
            if changes:
                raise SpecError(f"{here}: 'ideal' is the paper's sensors and drives and cannot change anything")
            continue
        if not isinstance(changes, dict) or not changes:
            raise SpecError(f"{here}: expected a mapping of sensors.* and actuators.* parameters to values")
        outside = [key for key in changes if not str(key).startswith(HARDWARE_PREFIXES)]
        if outside:
            raise SpecError(f"{here}.{outside[0]}: a hardware changes the plant's sensors.* and actuators.* only "
                            f"(a model mismatch goes under mismatches)")
        hardware[name] = check_mismatches({name: {PLANT: changes}}, where, node_in_keys=False)[name]
    return hardware


def mismatch_sections(changes: dict[str, dict[str, Any]], files, where: str, node_in_keys: bool = True) -> dict:
    """The params-file sections of a mismatch: for each node, its parameters' new values, computed from the
    values that node has in ``files`` and checked by the parameters' own rules (SpecError naming ``where``, and
    the node unless ``node_in_keys`` is False)."""
    tables = GRAPH.parameter_tables()
    sections = {}
    every = load_config(files) if changes else {}  # each node's checked values, with the defaults: read once
    for node, node_changes in changes.items():
        declared = {param.name: param for param in tables[node]}
        seen = every[node]
        values = {}
        for parameter, change in node_changes.items():
            key = f"{where}.{node}.{parameter}" if node_in_keys else f"{where}.{parameter}"
            if isinstance(change, dict):
                (operation, amount), = change.items()
                if parameter not in seen:
                    raise SpecError(f"{key}: no params file gives {node} a value of '{parameter}' to {operation}")
                value = seen[parameter] * amount if operation == "scale" else seen[parameter] + amount
            else:
                value = change
            if declared[parameter].kind is float and isinstance(value, int) and not isinstance(value, bool):
                value = float(value)
            values[parameter] = _checked(declared[parameter], value, key)
        sections[f"/**/{node}"] = {"ros__parameters": _nest(values)}
    return sections


def _nest(flat: dict[str, Any]) -> dict:
    nested: dict = {}
    for name, value in flat.items():
        *parents, last = name.split(".")
        target = nested
        for parent in parents:
            target = target.setdefault(parent, {})
        target[last] = value
    return nested


# ----------------------------------------------------------------------------- the spec
def _point_from(values: dict, where: str) -> Point:
    values = dict(values)
    law_parameters = tuple(sorted((name, values.pop(name)) for name in list(values) if name.startswith(LAW_AXIS)))
    if law_parameters:
        values["law_parameters"] = law_parameters
    if "frequency" in values:
        if "omega" in values:
            raise SpecError(f"{where}: give omega or frequency, not both")
        values["omega"] = 2 * math.pi * values.pop("frequency")
    return Point(**values)


def _axes_mapping(raw, where: str) -> dict:
    if raw is None:
        return {}
    if not isinstance(raw, dict):
        raise SpecError(f"{where}: expected a mapping of axes ({', '.join(AXES)}) to values")
    _unknown([key for key in raw if not str(key).startswith(LAW_AXIS)], {*AXES, f"{LAW_AXIS}<law>.<param>"},
             f"{where}.")
    if "omega" in raw and "frequency" in raw:
        raise SpecError(f"{where}: give omega or frequency, not both")
    return raw


def law_table(raw: dict) -> dict[str, Param]:
    """The law parameters (``laws.<law>.<param>`` -> Param) the controller declares for any controller the spec
    names (in its defaults, grids and points) or config/'s: the axes a study may give of them. A controller that
    is no law is left to its own check (``check_value``)."""
    from pm5dof_control.laws import law_parameters
    from pm5dof_graph.plugins import PluginError

    grids = raw.get("grid") if isinstance(raw.get("grid"), list) else [raw.get("grid")]
    named = {None}
    for mapping in [raw.get("defaults"), *grids, *(raw.get("points") or [])]:
        value = mapping.get("controller") if isinstance(mapping, dict) else None
        named.update(value if isinstance(value, list) else [value])
    table: dict[str, Param] = {}
    for controller in named:
        if controller is not None and not isinstance(controller, str):
            continue
        try:
            table.update((param.name, param) for param in law_parameters({"controller": controller}))
        except PluginError:
            continue
    return table


def _declared_by_its_controller(point: Point, where: str) -> None:
    """Each law parameter a point sets is one its controller declares (SpecError naming ``where`` if not)."""
    from pm5dof_control.laws import law_parameters

    if not point.law_parameters:
        return
    declared = {param.name for param in law_parameters({"controller": point.controller})}
    for name, _ in point.law_parameters:
        if name not in declared:
            controller = repr(point.controller) if point.controller else "config/'s"
            raise SpecError(f"{where}.{name}: the point's controller {controller} does not "
                            f"declare it (a package.module:Class law's parameters go with that law: give them in "
                            f"a grid or point whose controller is that law)")


def load_study(path: str | os.PathLike | None = None, text: str | None = None, layout: str | None = None) -> Study:
    """The study of a spec file (or its ``text``), every point checked; ``layout`` replaces the spec's. A
    SpecError names the file (when read from one) and the key."""
    try:
        return _load_study(path, text, layout)
    except SpecError as exc:
        message = str(exc)
        if path is None or message.startswith(str(path)):
            raise
        raise SpecError(f"{path}: {message}") from None


def _load_study(path, text, layout) -> Study:
    from pm5dof_graph.text_files import read_yaml

    source = Path(path) if path is not None else None
    raw = read_yaml(source or "spec", "a study spec", SpecError, text)
    if not isinstance(raw, dict):
        raise SpecError(f"expected a mapping with {', '.join(sorted(TOP_KEYS))}"
                        + ("" if raw is None else f", got {type(raw).__name__} {str(raw)[:40]!r}"))
    _unknown(raw, TOP_KEYS, "")
    settings = raw.get("study") or {}
    if not isinstance(settings, dict):
        raise SpecError("study: expected a mapping")
    _unknown(settings, STUDY_KEYS, "study.")
    duration = _checked(DURATION, _number(settings.get("duration", STUDY_DURATION), "study.duration"),
                        "study.duration")
    settle = _number(settings.get("settle", min(1.0, duration / 2)), "study.settle")
    if not 0 <= settle < duration:
        raise SpecError(f"study.settle: must be in [0, duration) = [0, {duration:g}) s, got {settle:g}")
    layout = layout or settings.get("layout", "plain")
    if layout not in LAYOUTS:
        raise SpecError(f"study.layout: {layout!r} is not one of {', '.join(LAYOUTS)}")
    from .identification import check_identify

    identify = check_identify(settings.get("identify"), layout, SpecError)
    mismatches = check_mismatches(raw.get("mismatches"))
    hardware = check_hardware(raw.get("hardware"))
    laws = law_table(raw)

    defaults = {axis: check_value(axis, value, f"defaults.{axis}", laws)
                for axis, value in _axes_mapping(raw.get("defaults"), "defaults").items()}
    raw_grids = raw.get("grid")
    many = isinstance(raw_grids, list)  # a list of grids: their union
    grids = [(f"grid[{i}]" if many else "grid", _axes_mapping(mapping, f"grid[{i}]" if many else "grid"))
             for i, mapping in enumerate(raw_grids if many else [raw_grids])]
    listed = raw.get("points")
    if listed is not None and not isinstance(listed, list):
        raise SpecError("points: expected a list of mappings")
    if not any(grid for _, grid in grids) and not listed:
        raise SpecError("grid: the study has no points: give grid axes or a list of points")
    points: list[Point] = []
    sources: list[tuple[str, set]] = []  # where each point came from and the axes given there, for the messages
    for where, grid in grids:
        if not grid:
            if many:
                raise SpecError(f"{where}: an empty grid")
            continue
        axes = {axis: _axis_values(axis, values, f"{where}.{axis}", laws) for axis, values in grid.items()}
        names = list(axes)
        base = {axis: value for axis, value in defaults.items()
                if axis not in names and not ({axis, *names} >= {"omega", "frequency"})}
        for combination in itertools.product(*(axes[name] for name in names)):
            points.append(_point_from({**base, **dict(zip(names, combination, strict=True))}, where))
            sources.append((where, set(grid)))
    for i, entry in enumerate(listed or []):
        where = f"points[{i}]"
        entry = _axes_mapping(entry, where) if isinstance(entry, dict) else None
        if not entry:
            raise SpecError(f"{where}: expected a mapping of axes ({', '.join(AXES)}) to values")
        checked = {axis: check_value(axis, value, f"{where}.{axis}", laws) for axis, value in entry.items()}
        base = {axis: value for axis, value in defaults.items()
                if axis not in checked and not ({axis, *checked} >= {"omega", "frequency"})}
        points.append(_point_from({**base, **checked}, where))
        sources.append((where, set(checked)))
    for point, (origin, given) in zip(points, sources, strict=True):
        _declared_by_its_controller(point, origin)
        if point.mismatch not in mismatches:
            where = f"{origin if 'mismatch' in given else 'defaults'}.mismatch"
            raise SpecError(f"{where}: {point.mismatch!r} is not defined under mismatches "
                            f"(defined: {', '.join(mismatches)})")
        if point.hardware not in hardware:
            where = f"{origin if 'hardware' in given else 'defaults'}.hardware"
            raise SpecError(f"{where}: {point.hardware!r} is not defined under hardware "
                            f"(defined: {', '.join(hardware)})")
    keys = [json.dumps(point.as_dict(), sort_keys=True) for point in points]
    if len(set(keys)) != len(keys):
        twice = next(key for key in keys if keys.count(key) > 1)
        raise SpecError(f"points: the same point twice: {twice}")
    law_axes = tuple(sorted({name for point in points for name, _ in point.law_parameters}))
    varying = tuple(axis for axis in (*POINT_AXES, *law_axes) if len({repr(point.axis(axis)) for point in points}) > 1)
    name = settings.get("name") or (source.stem if source else "study")
    study = Study(name=str(name), path=source, duration=duration, settle=settle, layout=layout, points=points,
                  mismatches=mismatches, description=str(settings.get("description", "")), varying=varying,
                  settle_given="settle" in settings, hardware=hardware, law_axes=law_axes, identify=identify)
    for point in points:  # every mismatch's values in every scenario it meets, before any run
        study.used[study.point_id(point)] = point_files(study, point)[1]
    return study


def point_sections(study: Study, point: Point, files) -> dict:
    """The params-file sections of a point's choices: what scripts/run.sh's options would write, and the
    mismatch's nodes."""
    from pm5dof_loop.choices import RunChoices

    choices = RunChoices(controller=point.controller, kp=point.kp, kv=point.kv, seed=point.seed, omega=point.omega,
                         fk=point.fk, plant=point.plant)
    sections = {section: {"ros__parameters": dict(body["ros__parameters"])}
                for section, body in choices.sections().items()}
    if point.law_parameters:
        laws = sections.setdefault(f"/**/{CONTROLLER}", {"ros__parameters": {}})["ros__parameters"]
        _merge(laws, _nest(dict(point.law_parameters)))
    mismatch = mismatch_sections(study.mismatches[point.mismatch], files, f"mismatches.{point.mismatch}")
    machine = mismatch_sections(study.hardware[point.hardware], files, f"hardware.{point.hardware}",
                                node_in_keys=False)
    for section, values in [*mismatch.items(), *machine.items()]:
        merged = sections.setdefault(section, {"ros__parameters": {}})["ros__parameters"]
        _merge(merged, values["ros__parameters"])
    return sections


def _merge(target: dict, extra: dict) -> None:
    for key, value in extra.items():
        if isinstance(value, dict) and isinstance(target.get(key), dict):
            _merge(target[key], value)
        else:
            target[key] = value


def point_files(study: Study, point: Point) -> tuple[dict, dict, dict]:
    """The point's params-file sections, checked against the nodes' declared parameters as a run's files are;
    the axes' values its run will use (``None`` of a point resolved to config/'s value); and each node's
    effective parameters (``load_config``)."""
    import tempfile

    from pm5dof_plant.scenario import run_files

    files = run_files(point.case)
    sections = point_sections(study, point, files)
    with tempfile.TemporaryDirectory() as folder:
        extra = Path(folder) / "point.yaml"
        extra.write_text(yaml.safe_dump(sections, sort_keys=False))
        try:
            effective = load_config([*files, extra])
        except ConfigError as exc:
            raise SpecError(f"point {point.as_dict()}: {str(exc).replace(str(extra), 'its params')}") from None
    control = effective[CONTROLLER]
    used = {"controller": control["controller"], "case": point.case,
            "omega": effective[TRAJECTORY].get("signal.omega"), "seed": effective[PLANT]["disturbance.seed"],
            "kp": control["kp"], "kv": control["kv"], "mismatch": point.mismatch, "fk": effective[ESTIMATOR]["method"],
            "hardware": point.hardware, "plant": effective[PLANT]["plant"],
            **{name: control.get(name) for name in study.law_axes}}
    return sections, used, effective
