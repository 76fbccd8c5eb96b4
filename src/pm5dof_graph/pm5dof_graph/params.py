"""The one configuration of the workbench: ROS 2 params files, the parameters they may hold, one loader.

Every parameter lives in a params file of ``config/`` in the form ROS 2 reads (``--params-file``)::

    /**:                       # every node
      ros__parameters:
        friction:
          coulomb: 30.0        # the parameter friction.coulomb
    /**/plant:                 # the node named plant, in any namespace
      ros__parameters:
        disturbance:
          seed: 1

The keys are the parameters' names as the nodes declare them (nested as ROS nests them: ``friction.coulomb``).
A parameter is a :class:`Param`: its name, type, range or allowed names, description and default (or none: then
a file must give it). The same declaration gives the node its rclpy ``ParameterDescriptor`` (rclpy then enforces
the type, the range and read-only) and checks a file before any node starts (``load_config``), so one rule says
what a value may be. Two readers, one merge (later files win; within a file a node's own section wins over
``/**``, as ROS does): ``load_config(files, tables)`` checks every key of every file against every node's
declarations and returns every node's values (a run's pre-flight, the plain loop and the studies read through it,
with the graph's tables: ``pm5dof_loop.graph.load_config``); ``load_values(params, files)`` reads and checks only
the parameters a library declares (``load_mechanism``, ``load_control``, ...), so loading the mechanism loads no
other part of the workbench.
"""
from __future__ import annotations

import difflib
import math
import os
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Sequence

from .text_files import read_yaml


def did_you_mean(name: str, known) -> str:
    """``"; did you mean 'x'?"`` with the known name nearest ``name``, or "" when none is near."""
    close = difflib.get_close_matches(str(name), sorted(known), n=1)
    return f"; did you mean '{close[0]}'?" if close else ""


class ConfigError(ValueError):
    """A params file or value is wrong; the message names the file, the node and the key."""


class _Required:
    def __repr__(self) -> str:
        return "REQUIRED"


REQUIRED = _Required()  # a Param without a default: a params file must give it
FLOATS, STRINGS = "floats", "strings"  # the list kinds


@dataclass(frozen=True)
class Param:
    """One parameter: how it is named, what it may be, what it means.

    kind: ``float``, ``int``, ``bool``, ``str``, ``FLOATS`` (a list of numbers) or ``STRINGS``.
    minimum / maximum: inclusive bounds; ``positive`` demands > 0; ``length`` the exact length of a list;
    ``choices`` the allowed values of a str; ``ordered_pair`` a list [low, high] with low < high; ``validate`` a
    function of the value returning None or what is wrong with it (a rule the others cannot say, as a schedule's
    syntax), applied to the files and to every runtime set.
    """

    name: str
    kind: Any = float
    default: Any = REQUIRED
    description: str = ""
    minimum: float | None = None
    maximum: float | None = None
    positive: bool = False
    length: int | None = None
    choices: tuple | None = None
    ordered_pair: bool = False
    read_only: bool = True
    validate: Any = None

    # ------------------------------------------------------------------ checks
    def check(self, value: Any, where: str = "") -> Any:
        """``value`` converted to the parameter's kind, or ConfigError naming ``where`` and the parameter."""
        where = f"{where}: {self.name}" if where else self.name
        if self.kind is float:
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ConfigError(f"{where}: expected a number, got {value!r}")
            if isinstance(value, int):  # as ROS reads a params file: 30 is an integer, not a double
                raise ConfigError(f"{where}: expected a floating-point number, got the integer {value} "
                                  f"(write {value}.0: ROS reads {value} as an integer)")
            self._check_number(value, where)
            return float(value)
        if self.kind is int:
            if isinstance(value, bool) or not isinstance(value, int):
                raise ConfigError(f"{where}: expected an integer, got {value!r}")
            self._check_number(value, where)
            return value
        if self.kind is bool:
            if not isinstance(value, bool):
                raise ConfigError(f"{where}: expected true or false, got {value!r}")
            return value
        if self.kind is str:
            if not isinstance(value, str):
                raise ConfigError(f"{where}: expected a string, got {value!r}")
            if self.choices is not None and value not in self.choices:
                raise ConfigError(f"{where}: {value!r} is not one of {', '.join(self.choices)}")
            problem = self.validate(value) if self.validate is not None else None
            if problem:
                raise ConfigError(f"{where}: {problem}")
            return value
        if self.kind == STRINGS:
            if not isinstance(value, (list, tuple)) or not all(isinstance(v, str) for v in value):
                raise ConfigError(f"{where}: expected a list of strings, got {value!r}")
            return list(value)
        if self.kind == FLOATS:
            if not isinstance(value, (list, tuple)):
                raise ConfigError(f"{where}: expected a list of numbers, got {value!r}")
            items = []
            for i, item in enumerate(value):
                if isinstance(item, bool) or not isinstance(item, (int, float)):
                    raise ConfigError(f"{where}[{i}]: expected a number, got {item!r}")
                if isinstance(item, int):
                    raise ConfigError(f"{where}[{i}]: expected a floating-point number, got the integer {item} "
                                      f"(write {item}.0: ROS reads a list with integers as an integer list)")
                self._check_number(item, f"{where}[{i}]")
                items.append(item)
            length = 2 if self.ordered_pair else self.length
            if length is not None and len(items) != length:
                raise ConfigError(f"{where}: expected {length} numbers, got {len(items)}")
            if self.ordered_pair and not items[0] < items[1]:
                raise ConfigError(f"{where}: expected [low, high] with low < high, got {items}")
            return items
        raise TypeError(f"{self.name}: unsupported kind {self.kind}")  # a declaration bug, not a user error

    def _check_number(self, value: float, where: str) -> None:
        if not math.isfinite(value):
            raise ConfigError(f"{where}: must be finite, got {value}")
        if self.positive and not value > 0:
            raise ConfigError(f"{where}: must be > 0, got {value}")
        if self.minimum is not None and value < self.minimum:
            raise ConfigError(f"{where}: must be >= {self.minimum}, got {value}")
        if self.maximum is not None and value > self.maximum:
            raise ConfigError(f"{where}: must be <= {self.maximum}, got {value}")

    def check_choice(self, value) -> str | None:
        """The one check rclpy's descriptors cannot make: None if ``value`` is an allowed name, else the reason."""
        if self.choices and value not in self.choices:
            return f"parameter '{self.name}' = {value!r} is not one of {', '.join(map(str, self.choices))}"
        problem = self.validate(value) if self.validate is not None else None
        return f"parameter '{self.name}' = {value!r}: {problem}" if problem else None

    def allowed(self) -> str:
        """What values are allowed, in words (the descriptor's additional constraints)."""
        if self.choices:
            return "one of " + ", ".join(map(str, self.choices))
        parts = []
        if self.positive:
            parts.append("> 0")
        if self.minimum is not None:
            parts.append(f">= {self.minimum}")
        if self.maximum is not None:
            parts.append(f"<= {self.maximum}")
        if self.ordered_pair:
            parts.append("[low, high] with low < high")
        elif self.length is not None:
            parts.append(f"{self.length} numbers")
        return ", ".join(parts)

    # ------------------------------------------------------------------ rclpy
    def descriptor(self):
        """The rclpy ParameterDescriptor: type, range (numbers), read-only, description."""
        from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor

        descriptor = ParameterDescriptor(name=self.name, type=self.parameter_type(), description=self.description,
                                         additional_constraints=self.allowed(), read_only=self.read_only)
        low = self.minimum if self.minimum is not None else (5e-324 if self.positive else None)
        if self.kind is int and (low is not None or self.maximum is not None):
            descriptor.integer_range = [IntegerRange(
                from_value=int(math.ceil(low)) if low is not None else -2**62,
                to_value=int(self.maximum) if self.maximum is not None else 2**62, step=0)]
        elif self.kind is float and (low is not None or self.maximum is not None):
            descriptor.floating_point_range = [FloatingPointRange(
                from_value=float(low) if low is not None else -1.7e308,
                to_value=float(self.maximum) if self.maximum is not None else 1.7e308, step=0.0)]
        return descriptor

    def parameter_type(self) -> int:
        from rcl_interfaces.msg import ParameterType

        return {float: ParameterType.PARAMETER_DOUBLE, int: ParameterType.PARAMETER_INTEGER,
                bool: ParameterType.PARAMETER_BOOL, str: ParameterType.PARAMETER_STRING,
                FLOATS: ParameterType.PARAMETER_DOUBLE_ARRAY,
                STRINGS: ParameterType.PARAMETER_STRING_ARRAY}[self.kind]


def named(params: Iterable[Param], name: str) -> Param:
    """The parameter called ``name`` among ``params`` (a group, a node's table)."""
    return next(param for param in params if param.name == name)


def group(prefix: str, **params: Param) -> tuple[Param, ...]:
    """Params named ``prefix.key`` from keyword declarations (the ``name`` given to each is the key)."""
    return tuple(Param(**{**param.__dict__, "name": f"{prefix}.{key}" if prefix else key})
                 for key, param in params.items())


# ----------------------------------------------------------------------------- shared by several nodes
# Declared once here, with the one default of each (the launcher's options and the plain loop take theirs too)
DURATION = Param("duration", default=10.0, minimum=0.001, maximum=3600.0, description="simulated seconds")
START_TIMEOUT = Param("start_timeout", default=30.0, minimum=0.1, maximum=600.0,
                      description="seconds to wait for the graph at start")
WITH_SCENE = Param("with_scene", kind=bool, default=True,
                   description="the run has the scene node (scripts/run.sh --no-scene: it has not)")
MODES = ("lockstep", "realtime")


def mode_param(description: str) -> Param:
    return Param("mode", kind=str, default="lockstep", choices=MODES, description=description)


# ----------------------------------------------------------------------------- files
def config_dir() -> Path:
    """The folder of the config files.

    ``$PM5DOF_CONFIG_DIR`` if set; else ``config/`` of the source tree this module was built from
    (a symlink install or a checkout); else ``share/pm5dof_graph/config`` of the installed package.
    """
    env = os.environ.get("PM5DOF_CONFIG_DIR")
    if env:
        return Path(env)
    here = Path(__file__).resolve()
    for parent in here.parents:
        candidate = parent / "config" / "mechanism.yaml"
        if candidate.is_file() and (parent / "src" / "pm5dof_graph").is_dir():
            return parent / "config"
    try:
        from ament_index_python.packages import get_package_share_directory

        share = Path(get_package_share_directory("pm5dof_graph")) / "config"
        if share.is_dir():
            return share
    except Exception:  # not installed through ament, or no ament index: fall through to the error
        pass
    raise ConfigError("cannot find the pm5dof config folder: set PM5DOF_CONFIG_DIR to the repository's config/ folder")


def config_path(name: str) -> Path:
    """Path of ``config/<name>`` (``name`` like ``"mechanism.yaml"`` or ``"scenarios/case1.yaml"``)."""
    return config_dir() / name


# the defaults every run starts from
DEFAULT_FILES = ("mechanism.yaml", "plant.yaml", "control.yaml", "fk.yaml", "view.yaml")


def default_files() -> list[Path]:
    return [config_path(name) for name in DEFAULT_FILES]


class Sections(dict):
    """Params-file sections held in memory (``{"/**/plant": {"ros__parameters": {...}}}``), named ``name`` in
    messages: a run's own options (``pm5dof_loop.choices.RunChoices.sections``) go through the loader as a file
    does."""

    def __init__(self, sections: Mapping, name: str = "the run's options"):
        super().__init__(sections)
        self.name = name

    def __str__(self) -> str:
        return self.name


def read_params_file(path: str | os.PathLike | Sections) -> dict[str, dict[str, Any]]:
    """A params file as ``{section: {dotted name: value}}`` (section ``/**``, ``/**/plant`` or ``/ns/plant``).

    Parsed once while the file is unchanged (a run's check, its pre-flight and the libraries' loaders read the
    same files many times); each call gets dictionaries of its own. ``Sections`` are read as a file's text."""
    if isinstance(path, Sections):
        return _sections(dict(path), str(path))
    path = Path(path)
    try:
        stat = path.stat()
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read the params file ({exc.strerror})") from exc
    sections = _parsed(str(path), stat.st_mtime_ns, stat.st_size)
    return {section: {name: list(value) if isinstance(value, list) else value for name, value in entries.items()}
            for section, entries in sections.items()}


@lru_cache(maxsize=64)
def _parsed(name: str, _mtime_ns: int, _size: int) -> dict[str, dict[str, Any]]:
    path = Path(name)
    return _sections(read_yaml(path, "a params file", ConfigError), str(path))


def _sections(document, path: str) -> dict[str, dict[str, Any]]:
    if not isinstance(document, dict) or not document:
        raise ConfigError(f"{path}: expected a ROS 2 params file: '/**:' or '<node>:' entries holding "
                          "'ros__parameters:'")
    sections = {}
    for section, body in document.items():
        if not isinstance(body, dict) or not isinstance(body.get("ros__parameters"), dict) or len(body) != 1:
            raise ConfigError(f"{path}: '{section}' must hold exactly one 'ros__parameters:' mapping")
        sections[str(section)] = dict(_flatten(body["ros__parameters"]))
    return sections


def _flatten(mapping: Mapping, prefix: str = ""):
    for key, value in mapping.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            yield from _flatten(value, name + ".")
        else:
            yield name, value


def section_applies(section: str, node: str, namespace: str = "/pm5dof") -> bool:
    """Whether a params-file section applies to ``node`` in ``namespace``, as rcl matches it: ``/**`` every node,
    ``/**/plant`` (or ``plant``, ``/**plant``) the node named plant anywhere, ``/ns/plant`` exactly."""
    if section == "/**":
        return True
    full = f"{namespace.rstrip('/')}/{node}"
    if section.startswith("/**/"):
        return section[4:] == node
    if not section.startswith("/"):
        return section == node or "/" + section == full
    return section == full


def merge(files: Iterable[str | os.PathLike]) -> dict[str, dict[str, tuple[Any, str]]]:
    """The files merged as rcl merges them: one entry per section in the order sections first appear, a later
    file's value replacing an earlier one within the same section; each value with the file it came from."""
    merged: dict[str, dict[str, tuple[Any, str]]] = {}
    for path in files:
        for section, entries in read_params_file(path).items():
            merged.setdefault(section, {}).update({name: (value, str(path)) for name, value in entries.items()})
    return merged


def _view(merged: dict, node: str, namespace: str) -> dict[str, tuple[Any, str]]:
    """What ``node`` gets: the sections that apply to it, applied in the merged order (as rclpy does)."""
    values: dict[str, tuple[Any, str]] = {}
    for section, entries in merged.items():
        if section_applies(section, node, namespace):
            values.update(entries)
    return values


def load_config(files: Sequence[str | os.PathLike | Sections],
                tables: Mapping[str, Sequence[Param]] | Callable[[Callable[[str, Sequence[Param]], dict]], Mapping],
                namespace: str = "/pm5dof", require: Mapping[str, Iterable[str]] | None = None
                ) -> dict[str, dict[str, Any]]:
    """A run's loader: every node's checked values from ``files`` (params files, or ``Sections``), as rclpy hands
    them to each node (later files win; a node's own section over ``/**``).

    Every key of every file is checked against the parameters the graph's nodes declare (``tables``: node ->
    Params; a run's are ``pm5dof_loop.graph.GRAPH``'s): an unknown key, a value of the wrong type or out of
    range, a section that matches no node raises ConfigError naming the file, the node and the key. A required
    parameter (no default) that no file gives is an error too; with ``require`` (node -> names) only those names
    must be there, and the others without a value are left out. ``tables`` may be a function, ``tables(given)``:
    the tables once the files' values have chosen the plug-ins (``Graph.parameter_tables``), given
    ``given(node, params)``, those values as the files set them."""
    if callable(tables):
        merged = merge(files)

        def given(node: str, params: Sequence[Param]) -> dict[str, Any]:
            """The node's values that choose its plug-ins; a wrong one is left to the checks below (which say
            what is wrong in the files' order) and its default taken here."""
            view, values = _view(merged, node, namespace), {}
            for param in params:
                values[param.name] = param.default
                if param.name in view:
                    try:
                        values[param.name] = param.check(view[param.name][0])
                    except ConfigError:
                        pass
            return values

        tables = tables(given)
    return check_files(files, tables, namespace, require)


def check_files(files: Sequence[str | os.PathLike | Sections], tables: Mapping[str, Sequence[Param]],
                namespace: str = "/pm5dof", require: Mapping[str, Iterable[str]] | None = None
                ) -> dict[str, dict[str, Any]]:
    """``load_config`` against the given ``tables`` (see there)."""
    by_node = {node: {param.name: param for param in params} for node, params in tables.items()}
    anywhere = {name for params in by_node.values() for name in params}
    for path in files:
        for section, entries in read_params_file(path).items():
            nodes = [node for node in by_node if section_applies(section, node, namespace)]
            if not nodes:
                raise ConfigError(f"{path}: section '{section}' matches no node of the graph "
                                  f"(nodes: {', '.join(by_node)}; use '/**' or '/**/<node>')")
            known = anywhere if section == "/**" else {name for node in nodes for name in by_node[node]}
            for name, value in entries.items():
                if name not in known:
                    hint = did_you_mean(name, known)
                    raise ConfigError(f"{path}: {section}: unknown parameter '{name}'{hint}")
                for node in nodes:
                    if name in by_node[node]:
                        by_node[node][name].check(value, f"{path}: node '{node}'")
    merged = merge(files)
    effective = {}
    for node, params in by_node.items():
        view = _view(merged, node, namespace)
        required = None if require is None else set(require.get(node, ()))
        values = {}
        for name, param in params.items():
            if name in view:
                value, path = view[name]
                values[name] = param.check(value, f"{path}: node '{node}'")
            elif param.default is REQUIRED and required is not None and name not in required:
                continue
            elif param.default is REQUIRED:
                raise ConfigError(f"node '{node}': no params file gives '{name}'"
                                  + (f" ({param.description})" if param.description else "")
                                  + f"; the files were: {', '.join(map(str, files))}")
            else:
                values[name] = param.default
        effective[node] = values
    return effective


def load_values(params: Sequence[Param], files: Sequence[str | os.PathLike | Sections] | None = None,
                node: str = "plant", namespace: str = "/pm5dof") -> dict[str, Any]:
    """A library's loader: the values of ``params`` as ``node`` sees them in ``files`` (default:
    ``default_files()``), each checked by its own rule, or its default; a required one that no file gives is a
    ConfigError. Only ``params`` are read and checked: the other keys are other parts' (a run's check of every key,
    before any node starts, is ``load_config`` with the graph's tables). ``load_mechanism``, ``load_control``, ...
    are this."""
    files = list(files) if files is not None else default_files()
    view = _view(merge(files), node, namespace)
    values = {}
    for param in params:
        if param.name in view:
            value, path = view[param.name]
            values[param.name] = param.check(value, f"{path}: node '{node}'")
        elif param.default is REQUIRED:
            raise ConfigError(f"node '{node}': no params file gives '{param.name}'"
                              + (f" ({param.description})" if param.description else "")
                              + f"; the files were: {', '.join(map(str, files))}")
        else:
            values[param.name] = param.default
    return values
