"""Loading and validating the ROS 2 params files in ``config/``.

Every parameter of the workbench lives in one ``config/*.yaml`` file in the ROS 2 params-file form::

    /**:
      ros__parameters:
        section:
          key: value

The nodes get the same files through ``--params-file``; the libraries read them here. A section is
validated against a schema of :class:`Field` entries: a missing key, an unknown key, a wrong type or a
value out of range raises :class:`ConfigError` naming the file and the dotted key.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

import yaml


class ConfigError(ValueError):
    """A config file or value is wrong; the message names the file and the key."""


@dataclass(frozen=True)
class Field:
    """One expected key of a config section.

    kind: ``float``, ``int``, ``str``, ``bool`` or ``list`` (a list of floats).
    minimum / maximum: inclusive bounds; ``positive`` demands > 0.
    length: the exact length of a list; ``choices``: the allowed values of a str.
    ``ordered_pair`` demands a list [low, high] with low < high.
    """

    kind: type = float
    positive: bool = False
    minimum: float | None = None
    maximum: float | None = None
    length: int | None = None
    choices: tuple[str, ...] | None = None
    ordered_pair: bool = False
    description: str = ""

    def check(self, value: Any, where: str) -> Any:
        """Return ``value`` converted to the field's kind, or raise ConfigError naming ``where``."""
        if self.kind is float:
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ConfigError(f"{where}: expected a number, got {value!r}")
            value = float(value)
            self._check_number(value, where)
            return value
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
            return value
        if self.kind is list:
            if not isinstance(value, (list, tuple)):
                raise ConfigError(f"{where}: expected a list of numbers, got {value!r}")
            items = []
            for i, item in enumerate(value):
                if isinstance(item, bool) or not isinstance(item, (int, float)):
                    raise ConfigError(f"{where}[{i}]: expected a number, got {item!r}")
                item = float(item)
                self._check_number(item, f"{where}[{i}]")
                items.append(item)
            length = 2 if self.ordered_pair else self.length
            if length is not None and len(items) != length:
                raise ConfigError(f"{where}: expected {length} numbers, got {len(items)}")
            if self.ordered_pair and not items[0] < items[1]:
                raise ConfigError(f"{where}: expected [low, high] with low < high, got {items}")
            return items
        raise TypeError(f"unsupported field kind {self.kind}")  # a schema bug, not a user error

    def _check_number(self, value: float, where: str) -> None:
        if not math.isfinite(value):
            raise ConfigError(f"{where}: must be finite, got {value}")
        if self.positive and not value > 0:
            raise ConfigError(f"{where}: must be > 0, got {value}")
        if self.minimum is not None and value < self.minimum:
            raise ConfigError(f"{where}: must be >= {self.minimum}, got {value}")
        if self.maximum is not None and value > self.maximum:
            raise ConfigError(f"{where}: must be <= {self.maximum}, got {value}")


Schema = Mapping[str, Field]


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
    raise ConfigError(
        "cannot find the pm5dof config folder: set PM5DOF_CONFIG_DIR to the repository's config/ folder"
    )


def config_path(name: str) -> Path:
    """Path of ``config/<name>`` (``name`` like ``"mechanism.yaml"``)."""
    return config_dir() / name


def read_params_file(path: str | os.PathLike, node: str = "/**") -> dict[str, Any]:
    """The ``ros__parameters`` mapping of ``node`` (default the ``/**`` wildcard) in a params file."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read the config file ({exc.strerror})") from exc
    try:
        document = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: not valid YAML: {exc}") from exc
    if not isinstance(document, dict) or node not in document:
        raise ConfigError(f"{path}: expected a ROS 2 params file with a top-level '{node}:' entry")
    section = document[node]
    if not isinstance(section, dict) or not isinstance(section.get("ros__parameters"), dict):
        raise ConfigError(f"{path}: '{node}' must hold a 'ros__parameters:' mapping")
    return section["ros__parameters"]


def validate_section(params: Mapping[str, Any], section: str, schema: Schema, path: str | os.PathLike,
                     optional: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Check ``params[section]`` against ``schema``; return the converted values.

    Keys in ``optional`` may be missing and then take the given default; every other schema key is
    required, and a key not in the schema is refused (a typo must not be silently ignored).
    """
    optional = optional or {}
    if section not in params:
        raise ConfigError(f"{path}: missing section '{section}'")
    values = params[section]
    if not isinstance(values, dict):
        raise ConfigError(f"{path}: '{section}' must be a mapping of keys to values")
    unknown = sorted(set(values) - set(schema))
    if unknown:
        raise ConfigError(
            f"{path}: unknown key '{section}.{unknown[0]}' (known keys: {', '.join(schema)})"
        )
    result = {}
    for key, field in schema.items():
        where = f"{path}: {section}.{key}"
        if key not in values:
            if key in optional:
                result[key] = optional[key]
                continue
            raise ConfigError(f"{where}: missing key" + (f" ({field.description})" if field.description else ""))
        result[key] = field.check(values[key], where)
    return result
