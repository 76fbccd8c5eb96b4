"""The control laws: what a law sees (``Sample``), what it is given (``LawContext``), what it is (``ControlLaw``),
where the laws come from (the plug-in group ``pm5dof.laws``), how a run switches between them (``LawSchedule``,
``ActiveLaw``), the controller's parameters and switch schedules. The paper's three laws (eqs. 32-34) are in
``paper_laws``, registered as plug-ins like any other (``src/pm5dof_control/setup.py``).

All run at the plant's sample rate with the force held over the sample.
"""
from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from pm5dof_graph import plugins
from pm5dof_graph.params import Param, load_values
from pm5dof_plant.friction import limb_friction
from pm5dof_plant.model import Mechanism
from pm5dof_plant.parameters import FrictionParameters


def law_names() -> tuple[str, ...]:
    """The laws installed in this environment (the entry-point group ``pm5dof.laws``), sorted."""
    return LAWS.names()


def parse_switches(text: str) -> tuple[tuple[float, str], ...]:
    """Scheduled switches ``"T:law,T:law"`` (T in s of simulated time, increasing) as ((T, law), ...).

    ``""`` is no switch. Raises ValueError saying which entry is wrong and how to write it."""
    switches = []
    for entry in (part.strip() for part in text.replace(" ", ",").split(",")):
        if not entry:
            continue
        time_text, colon, law = entry.partition(":")
        try:
            time = float(time_text)
        except ValueError:
            time = math.nan
        if not colon or not math.isfinite(time) or time < 0:
            raise ValueError(f"switch {entry!r}: write TIME:LAW with TIME in seconds >= 0, as 5:feedforward")
        problem = LAWS.problem(law)
        if problem:
            raise ValueError(f"switch {entry!r}: {problem}")
        if switches and time <= switches[-1][0]:
            raise ValueError(f"switch {entry!r}: the switches' times must increase ({switches[-1][0]:g} s before it)")
        switches.append((time, law))
    return tuple(switches)


def _switches_problem(text: str) -> str | None:
    try:
        parse_switches(text)
    except ValueError as exc:
        return str(exc)
    return None


class LawSchedule:
    """Which law computes sample k: the start law, then each scheduled switch from sample round(T / period) on.

    ``due(k)`` returns the law that takes over at or before sample k (once), else None; the controller node and
    the plain loop (``simulation.simulate``) both ask it, so a run with switches is as reproducible as one
    without."""

    def __init__(self, switches: Sequence[tuple[float, str]], sample_period: float):
        self.samples = [(int(round(time / sample_period)), law) for time, law in switches]
        for (first, _), (second, law) in zip(self.samples, self.samples[1:], strict=False):
            if second <= first:
                raise ValueError(f"switches to {law} and the one before land on the same sample {first}")
        self._next = 0

    def due(self, k: int) -> str | None:
        law = None
        while self._next < len(self.samples) and self.samples[self._next][0] <= k:
            law = self.samples[self._next][1]
            self._next += 1
        return law


CONTROL = (  # the controller node's parameters (config/control.yaml)
    Param("controller", kind=str, read_only=False, validate=lambda name: LAWS.problem(name),
          description="control law: a registered one (scripts/run.sh --list-laws; the paper's pd, feedforward, "
                      "computed_torque: eqs. 32-34) or package.module:Class; settable at runtime"),
    Param("kp", positive=True, read_only=False,
          description="the controller's position gain Kp, given to every law: joint (N/m) for pd and feedforward, "
                      "task (1/s^2) for computed torque; settable at runtime"),
    Param("kv", minimum=0.0, read_only=False,
          description="the controller's velocity gain Kv, given to every law: joint (N s/m), task (1/s); settable at "
                      "runtime"),
    Param("friction_compensation", kind=bool, description="give the laws the friction model, to add at the measured "
                                                          "Ldot (eqs. 33-34)"),
    Param("switches", kind=str, validate=_switches_problem,
          description="scheduled switches TIME:LAW,... in s of simulated time (scripts/run.sh --switch 5:feedforward)"
                      "; each lands on sample round(TIME / sample_period)"),
)


@dataclass(frozen=True)
class ControlSettings:
    controller: str
    kp: float
    kv: float
    friction_compensation: bool
    switches: tuple[tuple[float, str], ...] = ()

    @classmethod
    def from_values(cls, values: dict) -> "ControlSettings":
        return cls(values["controller"], values["kp"], values["kv"], values["friction_compensation"],
                   parse_switches(values["switches"]))

    @property
    def laws(self) -> tuple[str, ...]:
        """The laws the run uses in order, as named: the start law, then each scheduled one."""
        return (self.controller, *(law for _, law in self.switches))

    @property
    def law_names(self) -> tuple[str, ...]:
        """``laws`` by the names the laws go by (a ``package.module:Class`` by its class's ``name``)."""
        return tuple(LAWS.name_of(law) for law in self.laws)


def load_control(files: Sequence[str | os.PathLike] | None = None) -> ControlSettings:
    """The controller's settings as its node sees them in ``files`` (default: the defaults of config/)."""
    return ControlSettings.from_values(load_values(CONTROL, files, node="controller"))


@dataclass
class Sample:
    """What a law sees at sample k (t = k T): the reference, the measured legs and, for a law that
    ``needs_estimate``, the forward-kinematics estimate (None otherwise)."""

    q_d: np.ndarray
    qd_d: np.ndarray
    qdd_d: np.ndarray
    lengths: np.ndarray
    length_rates: np.ndarray
    q_hat: np.ndarray | None = None
    qd_hat: np.ndarray | None = None
    t: float = 0.0
    k: int = 0


@dataclass(frozen=True)
class LawContext:
    """What the controller gives every law it builds: its model of the mechanism (the controller's params files:
    a model mismatch acts here), its gains ``kp``, ``kv`` (config/control.yaml; settable live), the friction model
    when the scenario has friction and the controller compensates it (else None) and the sample period."""

    mechanism: Mechanism
    kp: float
    kv: float
    friction: FrictionParameters | None = None
    sample_period: float = 0.001


class LawError(RuntimeError):
    """A law failed while the run was going: the message names the law and the sample."""


class ControlLaw:
    """A control law: one command F (N on each of the five legs) per sample.

    A law is a plug-in (the entry-point group ``pm5dof.laws``, or ``package.module:Class``); the class says:

    - ``name``: the name it is registered under, in commands, logs and bags;
    - ``needs_estimate``: whether it reads the FK estimate (``Sample.q_hat``, ``qd_hat``); the controller then
      waits for it each sample;
    - ``parameters``: its own ``Param``s, declared on the controller as ``laws.<name>.<param>`` (a params file's
      ``laws: {smc: {lambda: 5.0}}``), each with a default (a law can be switched to at any time); their values
      are ``self.params[<param>]``; one declared ``read_only=False`` may be changed while the run goes
      (``pm5dof-param set``, the live view), as the controller's gains ``kp`` and ``kv`` may;
    - ``build(context, params)``: the law the controller runs, by default ``cls(context, params)``;
    - ``on_parameters(changed)``: live values (the gains by ``kp``, ``kv``, its own by their names), validated by
      their rules before they were set, for the next sample it computes; by default stored where ``compute``
      reads them (``self.kp``, ``self.kv``, ``self.params``);
    - ``compute(sample) -> F``; ``on_activate(sample)`` before the first sample it computes after a start or a
      switch to it, ``on_deactivate()`` when the controller switches away: a law with state (an integrator, an
      observer) resets it there, so a run with it is as reproducible as one without.
    """

    name = ""
    needs_estimate = False
    parameters: tuple[Param, ...] = ()
    description = ""

    @classmethod
    def build(cls, context: LawContext, params: Mapping) -> "ControlLaw":
        """The law the controller runs, from its context and own parameter values."""
        return cls(context, params)

    def __init__(self, context: LawContext, params: Mapping | None = None):
        self.context = context
        self.mechanism = context.mechanism
        self.kp, self.kv, self.friction = float(context.kp), float(context.kv), context.friction
        self.params = plugins.own_values(type(self), params, f"law {self.name!r}")

    def on_parameters(self, changed: Mapping) -> None:
        """Live values for the next sample computed: ``kp``, ``kv`` and the law's own (by their own names)."""
        if "kp" in changed:
            self.kp = float(changed["kp"])
        if "kv" in changed:
            self.kv = float(changed["kv"])
        self.params.update({name: value for name, value in changed.items() if name in self.params})

    def friction_compensation(self, length_rates) -> np.ndarray:
        return np.zeros(5) if self.friction is None else limb_friction(length_rates, self.friction)

    def on_activate(self, sample: Sample) -> None:
        """Called before the first sample this law computes after a start or a switch to it."""

    def on_deactivate(self) -> None:
        """Called when the controller switches to another law."""

    def compute(self, sample: Sample) -> np.ndarray:
        raise NotImplementedError


# the kind of plug-in a law is: its base class, the attribute it names itself by, where its own parameters go on
# the controller (laws.<name>.<param>, each with a default: a law can be switched to at any time)
LAWS = plugins.Kind("pm5dof.laws", "name", "control law", base=ControlLaw, prefix="laws.", per_name=True,
                    need_default=True)


def law_class(name: str) -> type[ControlLaw]:
    """The class of the law ``name``: registered, or ``package.module:Class`` (``pm5dof_graph.plugins``)."""
    return LAWS.load(name)


def own_parameters(law: type[ControlLaw]) -> tuple[Param, ...]:
    """A law's parameters as the controller declares them (``laws.<name>.<param>``); each needs a default."""
    return LAWS.own_parameters(law)


def _named_laws(values: Mapping) -> list:
    named = [values.get("controller")]
    switches = values.get("switches")
    if isinstance(switches, str):
        try:
            named += [law for _, law in parse_switches(switches)]
        except ValueError:
            pass  # the switches' own check says what is wrong with them
    return named


def law_parameters(values: Mapping) -> tuple[Param, ...]:
    """The parameters the controller declares for its laws, given its other values (``controller``,
    ``switches``): those of every registered law, and of a ``package.module:Class`` the values name. A
    registered law that fails to import is left out unless the values name it (then its error is raised)."""
    return LAWS.node_parameters(_named_laws(values))


def make_law(name: str, mechanism: Mechanism, kp: float, kv: float, friction: FrictionParameters | None,
             sample_period: float = 0.001, params: Mapping | None = None) -> ControlLaw:
    """The law ``name`` built by hand (research tools, tests): the controller builds its own in ``Laws``."""
    cls = law_class(name)
    context = LawContext(mechanism, kp, kv, friction, sample_period)
    return cls.build(context, plugins.own_values(cls, params, LAWS.what(cls)))


GAINS = ("kp", "kv")  # the controller's gains, given to every law and settable at runtime


class Laws(Mapping):
    """The laws a controller can run, built when first asked for (by name, or as ``package.module:Class``), each
    from the controller's values: its context and its own parameters ``laws.<name>.*``. ``apply`` hands live
    values to the laws they are for."""

    def __init__(self, context: LawContext, values: Mapping):
        self.context, self.values = context, dict(values)
        self.built: dict[str, ControlLaw] = {}

    def __getitem__(self, name: str) -> ControlLaw:
        key = LAWS.name_of(name)
        if key not in self.built:
            self.built[key] = LAWS.build(name, self.context, self.values)
        return self.built[key]

    def declare(self, values: Mapping) -> None:
        """Values of parameters declared after the start (a law named first as ``package.module:Class``)."""
        self.values.update(values)

    def apply(self, changed: Mapping) -> list[str]:
        """Live values of the controller's parameters (``kp``, ``kv``, ``laws.<name>.<param>``), already
        validated: each to every built law it is for (the gains to every law, and to the context the laws built
        later get), and to the values a law built later is built from. Returns the names applied."""
        import dataclasses

        gains = {name: float(value) for name, value in changed.items() if name in GAINS}
        if gains:
            self.context = dataclasses.replace(self.context, **gains)
            for law in self.built.values():
                law.on_parameters(gains)
        for name, value in changed.items():
            if not name.startswith("laws."):
                continue
            law_name, _, own = name[len("laws."):].partition(".")
            if law_name in self.built and own:
                self.built[law_name].on_parameters({own: value})
        applied = [name for name in changed if name in GAINS or name.startswith("laws.")]
        self.values.update({name: changed[name] for name in applied})
        return applied

    def __iter__(self):
        return iter(law_names())

    def __len__(self) -> int:
        return len(law_names())


def laws_from_values(values: dict, mechanism: Mechanism | None = None) -> Laws:
    """The controller's laws, built from its node's values: its model of the mechanism (``mechanism`` replaces
    it), its gains and, when the scenario has friction and the node compensates it, its friction model. The
    controller node and the plain loop both assemble their laws here."""
    from pm5dof_plant.parameters import IntegratorParameters
    from pm5dof_plant.scenario import Scenario

    control, scenario = ControlSettings.from_values(values), Scenario.from_values(values)
    model = mechanism or Mechanism.from_values(values)
    friction = FrictionParameters.from_values(values)
    compensated = friction if (scenario.friction and control.friction_compensation) else None
    period = IntegratorParameters.from_values(values).sample_period
    return Laws(LawContext(model, control.kp, control.kv, compensated, period), values)


def command_problem(force) -> tuple[np.ndarray, str | None]:
    """A law's output as the five forces to send: (force, None), or (five NaN, what was wrong) when it is not
    five numbers: the plant's guard then refuses the command, counted, and holds the last one."""
    try:
        array = np.asarray(force, dtype=float)
    except (TypeError, ValueError):
        return np.full(5, np.nan), f"returned {type(force).__name__}, not five numbers"
    if array.shape != (5,):
        return np.full(5, np.nan), f"returned an array of shape {array.shape}, not (5,)"
    if not np.all(np.isfinite(array)):
        return array, "returned a force that is not finite"
    return array, None


class ActiveLaw:
    """Which law computes each sample, and its activation: the one place the controller node and the plain loop
    switch laws. ``select(name)`` chooses the law for the next sample computed (a live or scheduled switch);
    ``compute(sample)`` calls the old law's ``on_deactivate`` and the new one's ``on_activate`` at the first
    sample after a change (and at the first sample of the run), then its ``compute``; a law that raises becomes a
    ``LawError`` naming it and the sample."""

    def __init__(self, laws: Laws, start: str):
        self.laws = laws
        self.law = laws[start]
        self.active: ControlLaw | None = None

    def select(self, name: str) -> ControlLaw:
        self.law = self.laws[name]
        return self.law

    @property
    def name(self) -> str:
        return self.law.name

    @property
    def needs_estimate(self) -> bool:
        return self.law.needs_estimate

    def compute(self, sample: Sample) -> tuple[np.ndarray, str | None]:
        """(the five forces to send, None) or (five NaN, what the law returned wrong, as ``command_problem``)."""
        law = self.law
        try:
            if law is not self.active:
                if self.active is not None:
                    self.active.on_deactivate()
                law.on_activate(sample)
                self.active = law
            output = law.compute(sample)
        except Exception as exc:
            raise LawError(f"law {law.name!r} raised at sample {sample.k} (t = {sample.t:.3f} s): "
                           f"{type(exc).__name__}: {exc}") from exc
        return command_problem(output)
