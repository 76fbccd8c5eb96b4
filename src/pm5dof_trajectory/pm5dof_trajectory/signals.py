"""The reference signals: what a signal is (``Signal``), where the kinds come from (the plug-in group
``pm5dof.signals``), and the paper's leading signals (sections 4, 5.1, 5.3): sinusoids per coordinate with exact
derivatives (``SinusoidalSignal``, kind ``sinusoid``). A tool path from a file is the kind ``tool_path``
(``tool_path.py``). Both are registered in ``src/pm5dof_trajectory/setup.py`` as a user's kind is.

A run's signal is the trajectory node's ``signal.kind`` (default ``sinusoid``) with the kind's own parameters,
``signal.<param>``: the four signals of the paper are the params files of ``config/signals/``.
"""
from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Sequence

import numpy as np

from pm5dof_graph import plugins
from pm5dof_graph.params import FLOATS, Param, config_dir, load_values, named

SIGNAL = (  # the trajectory node's signal parameters of every kind; a kind's own are signal.<param>
    Param("signal.name", kind=str, description="the signal's name (its file's)"),
    Param("signal.kind", kind=str, default="sinusoid", validate=lambda name: SIGNALS.problem(name),
          description="the kind of signal: a registered one (scripts/run.sh --list-laws; sinusoid: the paper's, "
                      "tool_path: a path from a file) or package.module:Class"),
)
PREFIX = "signal."


@dataclass(frozen=True)
class SignalContext:
    """What the trajectory node gives the signal it builds: its name, where the machine starts (the scenario's
    initial pose, at rest; None when no scenario is read) and the node's values, for a signal planned on the
    machine's model (``mechanism()``, ``force_limit()``)."""

    name: str
    initial_pose: np.ndarray | None = None
    values: Mapping | None = field(default=None, compare=False, repr=False)

    def mechanism(self):
        """The mechanism the trajectory node models (its values'; config/'s when the values have none)."""
        from pm5dof_plant.model import Mechanism

        if self.values is not None and "mechanism.l_total" in self.values:
            return Mechanism.from_values(self.values)
        return Mechanism.from_config()

    def force_limit(self) -> float:
        """``integrator.force_limit`` of the values (config/plant.yaml's when they have none)."""
        if self.values is not None and "integrator.force_limit" in self.values:
            return self.values["integrator.force_limit"]
        from pm5dof_plant.parameters import INTEGRATOR

        return load_values(INTEGRATOR, [config_dir() / "plant.yaml"], node="trajectory")["integrator.force_limit"]


class Signal:
    """A reference signal: the pose q_d(t) (m, m, m, rad, rad) and its first two derivatives.

    A plug-in (the entry-point group ``pm5dof.signals``, or ``package.module:Class``) says its ``kind`` (the name
    it is registered under), has a ``name`` (the signal's, ``signal.name``) and says its own ``parameters``
    (``Param``s, declared on the trajectory node as ``signal.<param>``, required where they have no default).
    ``build(context, params)`` makes one (by default ``cls(context, params)``); it implements
    ``evaluate(t) -> (q_d, qd_d, qdd_d)``. ``evaluate_many`` (a batch, for the pre-flight check), ``title()`` and
    ``locate(t)`` (the words an error names it by) have defaults.
    """

    kind = ""
    parameters: tuple[Param, ...] = ()
    description = ""
    too_fast = "slow the signal down"  # what to do when the mechanism cannot follow it within the force limit

    @classmethod
    def build(cls, context: SignalContext, params: Mapping) -> "Signal":
        """The signal the trajectory node runs, from its context and own parameter values."""
        return cls(context, params)

    def __init__(self, context: SignalContext, params: Mapping | None = None):
        self.context, self.name = context, context.name
        self.params = plugins.own_values(type(self), params, f"signal kind {self.kind!r}")

    def evaluate(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        raise NotImplementedError

    def evaluate_many(self, times) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q_d, qd_d, qdd_d) at each time, shape (n, 5)."""
        rows = [self.evaluate(float(t)) for t in np.asarray(times, dtype=float)]
        return tuple(np.array([row[i] for row in rows]).reshape(len(rows), 5) for i in range(3))

    def title(self) -> str:
        """How errors name it: ``signal 'NAME' (kind)``."""
        return f"signal {self.name!r} ({self.kind})"

    def locate(self, t: float) -> str:
        """Where on the signal time ``t`` lies, for an error (a tool path's waypoints), or ""."""
        return ""

    def report(self) -> list[str]:
        """What the pre-flight check says of the signal besides its samples (a planned feed's cycle time), or []."""
        return []


@dataclass(frozen=True)
class SinusoidalSignal(Signal):
    """q_i(t) = offset_i + amplitude_i sin(omega t + phase_i)."""

    name: str
    offset: np.ndarray
    amplitude: np.ndarray
    phase: np.ndarray
    omega: float

    kind = "sinusoid"
    too_fast = "lower omega"
    description = "the paper's leading signal: offset + amplitude sin(omega t + phase) per coordinate"
    parameters = (
        Param("offset", kind=FLOATS, length=5, description="m, m, m, rad, rad"),
        Param("amplitude", kind=FLOATS, length=5, minimum=0.0, description="m, m, m, rad, rad"),
        Param("phase", kind=FLOATS, length=5, description="rad"),
        Param("omega", minimum=0.0, description="angular frequency (rad/s)"),
    )

    @classmethod
    def build(cls, context: SignalContext, params: Mapping) -> "SinusoidalSignal":
        def vector(name):
            return np.array(params[name], dtype=float)

        return cls(context.name, vector("offset"), vector("amplitude"), vector("phase"), float(params["omega"]))

    def with_omega(self, omega: float) -> "SinusoidalSignal":
        if not np.isfinite(omega) or omega < 0:
            raise ValueError(f"omega must be a finite number >= 0, got {omega}")
        return replace(self, omega=float(omega))

    def title(self) -> str:
        return f"signal {self.name!r} (omega = {self.omega:g} rad/s)"

    def evaluate(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q_d, qd_d, qdd_d) at time t."""
        angle = self.omega * t + self.phase
        s, c = np.sin(angle), np.cos(angle)
        q = self.offset + self.amplitude * s
        qd = self.amplitude * self.omega * c
        qdd = -self.amplitude * self.omega ** 2 * s
        return q, qd, qdd

    def evaluate_many(self, times) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q_d, qd_d, qdd_d) at each time, shape (n, 5)."""
        times = np.asarray(times, dtype=float)[:, None]
        angle = self.omega * times + self.phase
        s, c = np.sin(angle), np.cos(angle)
        return (self.offset + self.amplitude * s, self.amplitude * self.omega * c,
                -self.amplitude * self.omega ** 2 * s)


# the kind of plug-in a signal is: its base class, the attribute it names itself by, where its own parameters go
# on the trajectory node (signal.<param>: one kind per run, so its required parameters stay required)
SIGNALS = plugins.Kind("pm5dof.signals", "kind", "signal kind", base=Signal, prefix=PREFIX, per_name=False,
                       need_default=False)
DEFAULT_KIND = named(SIGNAL, "signal.kind").default


def signal_class(kind: str) -> type[Signal]:
    """The class of the signal kind ``kind``: registered, or ``package.module:Class``."""
    return SIGNALS.load(kind)


def signal_parameters(values: Mapping) -> tuple[Param, ...]:
    """The parameters of the signal kind the trajectory node's ``signal.kind`` names (``signal.<param>``)."""
    kind = values.get("signal.kind")
    return SIGNALS.node_parameters([kind if isinstance(kind, str) else DEFAULT_KIND])


def signal_from_values(values: Mapping) -> Signal:
    """The signal of the trajectory node's values (``signal.kind`` and the kind's ``signal.*``; the scenario's
    initial pose where the values have it): the trajectory node, the launcher's pre-flight check and the plain
    loop all build theirs here."""
    initial = values.get("scenario.initial_pose")
    context = SignalContext(values["signal.name"], None if initial is None else np.array(initial, dtype=float),
                            values)
    return SIGNALS.build(values.get("signal.kind", DEFAULT_KIND), context, values)


def load_signal(name: str, omega: float | None = None, files: Sequence[str | os.PathLike] = ()) -> Signal:
    """The signal of ``config/signals/<name>.yaml`` (then ``files``, later wins); ``omega`` replaces a sinusoid's
    own. Read without a scenario: a tool path starts at its first waypoint."""
    from pm5dof_plant.scenario import signal_file

    files = [signal_file(name), *files]
    kind = load_values(SIGNAL, files, node="trajectory")["signal.kind"]
    params = SIGNAL + SIGNALS.own_parameters(signal_class(kind))
    signal = signal_from_values(load_values(params, files, node="trajectory"))
    if omega is not None:
        if not isinstance(signal, SinusoidalSignal):
            raise ValueError(f"signal {name!r} is a {signal.kind}: omega applies to a sinusoid")
        signal = signal.with_omega(omega)
    return signal


def load_signals() -> dict[str, Signal]:
    """Every signal of ``config/signals/``, by name."""
    return {path.stem: load_signal(path.stem) for path in sorted((config_dir() / "signals").glob("*.yaml"))}
