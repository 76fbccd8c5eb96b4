"""Plug-ins: the control laws, forward-kinematics estimators and reference signals a run can name.

Each kind is a Python entry-point group, as pluginlib's plug-in descriptions are for ros2_control's controllers:
an installed distribution registers its classes in its ``pyproject.toml`` (or ``setup.py``)::

    [project.entry-points."pm5dof.laws"]
    pd_gravity = "pm5dof_example_laws.pd_gravity:GravityCompensatedPD"

The paper's own are registered the same way (``src/pm5dof_control/setup.py`` and the others), so a run finds
them exactly as it finds a user's. A class not installed is named in the form ``package.module:Class`` (as
uvicorn and pytest take an application), imported from the Python path with the current directory first.

Each kind is a ``Kind``, defined beside its base class: every class of it derives from the base, is built by
``build(context, params)`` (its node's context, its own parameter values), says its own name in the kind's one
attribute (``name`` for a law, ``method`` for an estimator, ``kind`` for a signal; it must agree with the name it
is registered under) and has its own parameters declared on its node under the kind's prefix. Everything wrong
with a plug-in is a ``PluginError`` in one line: an unknown name (with the registered ones and the nearest), a
module that fails to import (the module and its exception), two plug-ins with one name.
"""
from __future__ import annotations

import importlib
import os
import re
import sys
from dataclasses import dataclass
from functools import lru_cache

from .params import ConfigError, did_you_mean


class PluginError(ConfigError):
    """A plug-in cannot be found, imported or used; the message says which and why."""


@dataclass(frozen=True)
class Kind:
    """One kind of plug-in, the one contract its classes follow: its entry-point group, its ``base`` class (every
    plug-in of the kind derives from it and is built by ``base.build(context, params)``: the kind's context, the
    plug-in's own parameter values), the attribute its classes name themselves by, its noun, and where a plug-in's
    own parameters live on its node: ``prefix`` + (``<name>.`` when ``per_name``: several of the kind are declared
    side by side, as the controller's laws) + the parameter's name; with ``need_default`` each needs a default (a
    law can be switched to at any time, an estimator not chosen is declared too).

    Each kind is defined beside its base class (``pm5dof_control.laws.LAWS``, ``pm5dof_fk.estimators.ESTIMATORS``,
    ``pm5dof_trajectory.signals.SIGNALS``); the paper's plug-ins go through it exactly as a user's do."""

    group: str
    attribute: str
    noun: str
    base: type
    prefix: str
    per_name: bool
    need_default: bool

    def registered(self) -> dict[str, "Registration"]:
        return registered(self)

    def names(self) -> tuple[str, ...]:
        """The registered names of the kind, sorted."""
        return tuple(registered(self))

    def load(self, name: str) -> type:
        """The class of the plug-in ``name`` (registered, or ``package.module:Class``), a subclass of ``base``;
        PluginError saying what is wrong and what to do."""
        cls = load(self, name)
        if not (isinstance(cls, type) and issubclass(cls, self.base)):
            raise PluginError(f"{self.noun} {name!r}: {cls!r} is not a subclass of "
                              f"{self.base.__module__}.{self.base.__qualname__}")
        return cls

    def name_of(self, name: str) -> str:
        """The name a plug-in goes by in messages, logs and bags (``package.module:Class`` -> the class's)."""
        return getattr(self.load(name), self.attribute) if is_reference(name) else name

    def problem(self, name) -> str | None:
        """None if ``name`` loads as a plug-in of the kind, else why not (a ``Param``'s ``validate``)."""
        if not isinstance(name, str):
            return f"{name!r} is not a name"
        try:
            self.load(name)
        except PluginError as exc:
            return str(exc)
        return None

    def section(self, cls) -> str:
        """Where a plug-in's own parameters live on its node: ``laws.<name>.``, ``signal.``."""
        return f"{self.prefix}{getattr(cls, self.attribute)}." if self.per_name else self.prefix

    def what(self, cls) -> str:
        return f"{self.noun} {getattr(cls, self.attribute)!r}"

    def own_parameters(self, cls) -> tuple:
        """A plug-in's ``parameters`` as its node declares them (``section(cls)`` + name)."""
        return declared_as(self.section(cls), getattr(cls, "parameters", ()), self.need_default, self.what(cls))

    def node_parameters(self, named) -> tuple:
        """The parameters a node declares for the plug-ins of the kind: every registered one's (a per-name kind)
        and those of each ``package.module:Class`` among ``named`` (the names its values give); a registered one
        that fails to load is left out unless named (then its PluginError is raised). A kind of one plug-in per
        node (a signal) declares the one named only."""
        if not self.per_name:
            return self.own_parameters(self.load(named[0]))
        return node_parameters(self, named, lambda name: self.own_parameters(self.load(name)))

    def own_values(self, cls, values) -> dict:
        """A plug-in's own parameter values from its node's ``values`` (its parameters under its section, named
        without it), each checked by its rule, a default where none is given."""
        section = self.section(cls)
        given = {param.name: values[section + param.name] for param in getattr(cls, "parameters", ())
                 if section + param.name in values}
        return own_values(cls, given, self.what(cls))

    def build(self, name: str, context, values):
        """The plug-in ``name`` as its node runs it: ``cls.build(context, its own values from the node's)``."""
        cls = self.load(name)
        return cls.build(context, self.own_values(cls, values))


_REFERENCE = re.compile(r"^[A-Za-z_][\w.]*:[A-Za-z_]\w*$")


@dataclass(frozen=True)
class Registration:
    """A plug-in as installed: its name, its class as ``module:Class`` and the distribution that registers it."""

    name: str
    reference: str
    distribution: str


def is_reference(text: str) -> bool:
    """Whether ``text`` names a class as ``package.module:Class`` rather than by a registered name."""
    return bool(_REFERENCE.match(text))


@lru_cache(maxsize=None)
def registered(kind: Kind) -> dict[str, Registration]:
    """The plug-ins of ``kind`` installed in this Python environment, by name (sorted). Two distributions that
    register one name with different classes are an error naming both (the same distribution found twice on
    the path, as a colcon workspace and an editable install can list it, is one)."""
    from importlib.metadata import entry_points

    found: dict[str, Registration] = {}
    for entry in entry_points(group=kind.group):
        distribution = entry.dist.name if entry.dist is not None else "?"
        here = Registration(entry.name, entry.value.replace(" ", ""), distribution)
        there = found.get(entry.name)
        if there is not None and there.reference != here.reference:
            raise PluginError(f"two {kind.noun}s are registered as {entry.name!r}: {there.reference} (from "
                              f"{there.distribution}) and {here.reference} (from {here.distribution}); uninstall "
                              f"one or rename its entry point in the group {kind.group}")
        found[entry.name] = here
    return dict(sorted(found.items()))


def _import(reference: str, what: str):
    module_name, _, attribute = reference.partition(":")
    here = os.getcwd()
    if here not in sys.path:  # a module beside the user, as uvicorn's --app-dir
        sys.path.insert(0, here)
    try:
        module = importlib.import_module(module_name)
    except Exception as exc:  # a plug-in's own bug as much as a missing module: one line, never a traceback
        raise PluginError(f"{what}: module {module_name!r} failed to import: {type(exc).__name__}: {exc}") from exc
    try:
        return getattr(module, attribute)
    except AttributeError:
        raise PluginError(f"{what}: module {module_name!r} has no {attribute!r}") from None


@lru_cache(maxsize=None)
def load(kind: Kind, name: str):
    """The class of the ``kind`` plug-in named ``name`` (registered, or ``package.module:Class``), imported when
    first asked for. Raises PluginError saying what is wrong and what to do."""
    noun, attribute = kind.noun, kind.attribute
    if not isinstance(name, str) or not name:
        raise PluginError(f"a {noun} needs a name; the registered ones are: {', '.join(kind.names())}")
    if is_reference(name):
        cls = _import(name, f"{noun} {name}")
        own = getattr(cls, attribute, None)
        if not isinstance(own, str) or not own:
            raise PluginError(f"{noun} {name}: the class has no {attribute!r} (a plug-in names itself in it)")
        there = registered(kind).get(own)
        if there is not None and there.reference != name:
            raise PluginError(f"{noun} {name} names itself {own!r}, which is registered to {there.reference} (from "
                              f"{there.distribution}): two {noun}s with one name; rename one")
        return cls
    plugins = registered(kind)
    if name not in plugins:
        raise PluginError(f"unknown {noun} {name!r}; the registered ones are: {', '.join(plugins) or 'none'}"
                          f"{did_you_mean(name, plugins)} (or name a class as package.module:Class)")
    registration = plugins[name]
    cls = _import(registration.reference, f"{noun} {name!r} ({registration.reference}, from "
                                          f"{registration.distribution})")
    own = getattr(cls, attribute, None)
    if own != name:
        raise PluginError(f"{noun} {name!r}: {registration.reference} (from {registration.distribution}) names "
                          f"itself {own!r} in {attribute!r}; the entry point and the class must agree")
    return cls


def summary(cls) -> str:
    """A plug-in's one-line description: its ``description``, else the first line of its docstring."""
    text = getattr(cls, "description", "") or (cls.__doc__ or "").strip()
    return text.splitlines()[0] if text else ""


def own_values(cls, given, what: str) -> dict:
    """A plug-in's own parameter values (its ``parameters``, names without their section) from ``given``, each
    checked by its rule, a default where ``given`` has none; a name it does not declare is a PluginError."""
    from .params import REQUIRED

    given = dict(given or {})
    declared = {param.name: param for param in getattr(cls, "parameters", ())}
    unknown = sorted(set(given) - set(declared))
    if unknown:
        raise PluginError(f"{what} has no parameter {', '.join(map(repr, unknown))}; its parameters: "
                          f"{', '.join(declared) or 'none'}{did_you_mean(unknown[0], declared)}")
    values = {}
    for name, param in declared.items():
        if name not in given and param.default is REQUIRED:
            raise PluginError(f"{what}: parameter {name!r} needs a value ({param.description})")
        values[name] = param.check(given.get(name, param.default), what)
    return values


def declared_as(prefix: str, params, need_default: bool, what: str) -> tuple:
    """A plug-in's ``params`` as its node declares them, named ``prefix + name``; with ``need_default`` each must
    have a default (a law can be switched to at any time)."""
    from .params import REQUIRED, Param

    declared = []
    for param in params:
        if need_default and param.default is REQUIRED:
            raise PluginError(f"{what}: parameter {param.name!r} has no default (each parameter of a plug-in that "
                              f"the run may not use needs one)")
        declared.append(Param(**{**param.__dict__, "name": prefix + param.name}))
    return tuple(declared)


def node_parameters(kind: Kind, named, declare) -> tuple:
    """The parameters a node declares for its plug-ins of ``kind``: ``declare(name)`` of every registered one
    and of each ``package.module:Class`` among ``named`` (the names the node's values give). A registered one
    that fails to load is left out unless it is named (then its PluginError is raised)."""
    named = [name for name in named if isinstance(name, str) and name]
    declared: list = []
    for name in dict.fromkeys([*kind.names(), *(name for name in named if is_reference(name))]):
        try:
            declared.extend(declare(name))
        except PluginError:
            if name in named:
                raise
    return tuple(declared)


def strip(values, prefix: str) -> dict:
    """The entries of a node's ``values`` under ``prefix``, named without it (a plug-in's own values)."""
    return {key[len(prefix):]: value for key, value in values.items() if key.startswith(prefix)}
