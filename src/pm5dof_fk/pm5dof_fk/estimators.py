"""Forward-kinematics estimators with one interface: plug-ins of the entry-point group ``pm5dof.estimators``
(``pm5dof_graph.plugins``; the three below are registered in ``src/pm5dof_fk/setup.py`` as a user's are), built
by the FK node and the plain loop from the node's values (``estimator_from_values``: ``build(context, params)``)
and by hand with ``make_estimator(method, mechanism, ...)``.

Each estimator answers one measured sample with values: ``answer(L) -> Solution`` (the pose, whether it is
trusted, the iterations, the method that answered: what a plug-in implements) and ``estimate(L, Ldot) ->
Estimate`` (the answer with its rate, as the FK node and the plain loop use it). For the research tools,
``solve(L) -> q`` (shape (5,)) and ``solve_batch(L) -> q`` (shape (n, 5)) give the poses alone (after ``solve``
the attributes ``iterations``, ``valid`` and ``source`` describe the last answer). ``velocity(q, Ldot)`` gives
``qd = W(q)^-1 Ldot``.

* ``newton``: Newton's method on L(q) = L, warm-started from the previous solution (section 5.1), stopping
  when the step is below ``tolerance`` (1e-5 m as in the paper by default).
* ``dnn`` (the default, the paper's eq. 33 loop): the trained network of section 5.1 (``model_file``), no
  iteration: by default evaluated on the legs and on their mirror image and averaged (``symmetry.MirrorAveraged``;
  ``mirror=False``: one evaluation, the paper's way). The network flags its answer when the legs lie outside the
  range it was trained on or the pose it gives lies outside the Table 2 region; such a sample is solved by
  Newton's method instead (``fallback``, on by default; ``source`` then says ``newton`` and ``fallbacks`` counts
  it), warm-started from the previous answer. With ``fallback=False`` the flagged answer is returned as it is,
  ``valid = False``.
* ``hybrid``: the network's answer refined by Newton's method to ``tolerance`` (1e-12 by default).
"""
from __future__ import annotations

import hashlib
from collections.abc import Mapping
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from pm5dof_graph import plugins
from pm5dof_graph.params import Param, load_values
from pm5dof_plant.model import ForwardKinematicsError, Mechanism

from .network import within


def method_names() -> tuple[str, ...]:
    """The estimators installed in this environment (the entry-point group ``pm5dof.estimators``), sorted."""
    return ESTIMATORS.names()


FK = (  # the FK node's parameters; their values: config/fk.yaml (method dnn: the paper's loop)
    Param("method", kind=str, validate=lambda name: ESTIMATORS.problem(name),
          description="forward-kinematics estimator: a registered one (scripts/run.sh --list-laws; the paper's "
                      "dnn, the baselines newton and hybrid) or package.module:Class"),
    Param("fallback", kind=bool, description="dnn: a sample the network flags as outside its region is solved by "
                                             "Newton's method instead (false: the flagged answer, marked invalid)"),
    Param("tolerance", minimum=1e-15, maximum=1e-2,
          description="newton and the dnn's fallback: stop when the step is below this (m, rad)"),
    Param("mirror", kind=bool, description="dnn, hybrid: average the network on the legs and on their mirror "
                                           "image (the mechanism's y-z symmetry); false: one evaluation, as the paper"),
    Param("model", kind=str, description="dnn, hybrid: path of the model file; empty: the shipped one"),
)


def load_fk_settings(files=None) -> dict:
    """The FK node's settings (``method``, ``fallback``, ``tolerance``, ``mirror``, ``model``) from the files."""
    return load_values(FK, files, node="fk")


SETTINGS = ("fallback", "tolerance", "mirror", "model")  # the FK node's values given to every estimator
HOME_POSE = np.array([0.0, 0.0, -0.65, 0.0, 0.0])


class Solution(NamedTuple):
    """One solve's answer, as an estimator returns it (``Estimator.answer``): the pose q (5,), whether it lies in
    the trusted region, the solver's iterations (0 for the network) and the method that answered (the dnn's
    fallback: ``newton``)."""

    q: np.ndarray
    valid: bool
    iterations: int
    source: str


@dataclass(frozen=True)
class EstimatorContext:
    """What the FK node gives the estimator it builds: the mechanism it inverts (the FK node's params files),
    the node's shared settings (``SETTINGS``: config/fk.yaml) and the scenario's initial pose (where the machine
    starts: a first guess)."""

    mechanism: Mechanism
    settings: Mapping
    initial_pose: np.ndarray

    @classmethod
    def around(cls, mechanism: Mechanism, settings: Mapping | None = None, initial_pose=None) -> "EstimatorContext":
        """A context for an estimator built by hand: the shipped settings (config/fk.yaml) where ``settings``
        gives none, the home pose as the first guess where none is given."""
        shipped = load_fk_settings() if settings is None or set(SETTINGS) - set(settings) else {}
        return cls(mechanism, {**{name: shipped[name] for name in SETTINGS if name in shipped}, **(settings or {})},
                   np.array(HOME_POSE if initial_pose is None else initial_pose, dtype=float))


def estimator_class(method: str) -> type["Estimator"]:
    """The class of the estimator ``method``: registered, or ``package.module:Class``."""
    return ESTIMATORS.load(method)


def estimator_parameters(values: Mapping) -> tuple[Param, ...]:
    """The parameters the FK node declares for its estimators, given its other values (``method``): those of
    every registered estimator, and of a ``package.module:Class`` it names; a registered one that fails to
    import is left out unless ``method`` names it."""
    return ESTIMATORS.node_parameters([values.get("method")])


def estimator_from_values(values: dict, mechanism: Mechanism | None = None) -> "Estimator":
    """The estimator of the FK node's values (``method``, the shared settings, its own ``estimators.<method>.*``,
    the mechanism it inverts, which ``mechanism`` replaces, the scenario's initial pose): the FK node and the
    plain loop both build theirs here."""
    from pm5dof_plant.scenario import Scenario

    mechanism = mechanism or Mechanism.from_values(values)
    context = EstimatorContext(mechanism, {name: values[name] for name in SETTINGS},
                               Scenario.from_values(values).initial_pose)
    return ESTIMATORS.build(values["method"], context, values)


@dataclass(frozen=True)
class Estimate:
    """One sample's forward kinematics, as the FK node publishes it on ``estimate``.

    q, qd: the pose and its rate qd = W(q)^-1 Ldot; gamma: the dependent angle at q; source: the method that
    answered (the dnn's fallback says ``newton``); valid: the answer lies in the trusted region; iterations: the
    solver's (0 for the network); error: None, or why no solution was found (then q is the last answer held,
    qd and gamma NaN, valid False)."""

    q: np.ndarray
    qd: np.ndarray
    gamma: float
    source: str
    valid: bool
    iterations: int
    error: str | None = None


def box(lower, upper) -> list[tuple[float, float]]:
    """Bounds as (low, high) pairs for ``inside_box``."""
    return list(zip(np.asarray(lower, dtype=float).tolist(), np.asarray(upper, dtype=float).tolist(), strict=True))


def inside_box(q, bounds) -> bool:
    """One answer (5,) within ``bounds`` (``box``), NaN outside: five comparisons in plain Python, ~1 us
    against ~8 us for numpy's calls on one sample (``network.within`` is for batches)."""
    return all(low <= value <= high for value, (low, high) in zip(q.tolist(), bounds, strict=True))


class Estimator:
    """A forward-kinematics estimator: the pose q (5,) of measured legs L (5,).

    A plug-in (the entry-point group ``pm5dof.estimators``, or ``package.module:Class``; its kind is
    ``ESTIMATORS``) says its ``method`` (the name it is registered under), its own ``parameters`` (``Param``s,
    each with a default, declared on the FK node as ``estimators.<method>.<param>``) and implements
    ``answer(lengths) -> Solution`` (the pose, whether it is trusted, the iterations, the method that answered:
    its result as a value); ``build(context, params)`` makes one for the FK node, by default
    ``cls(context, params)``: the base's constructor takes the ``EstimatorContext`` and its own values
    (``self.params``). ``estimate`` adds the rate and the bookkeeping the FK node publishes. For the research tools
    ``solve(lengths) -> q`` is the answer's pose, and ``valid``, ``iterations`` and ``source`` then describe it.
    """

    method = ""
    parameters: tuple[Param, ...] = ()
    description = ""
    max_iterations = 0  # what estimate() reports for a failed solve; the iterative estimators set their own

    @classmethod
    def build(cls, context: EstimatorContext, params: Mapping) -> "Estimator":
        """The estimator the FK node runs, from its context and own parameter values."""
        return cls(context, params)

    def __init__(self, context: EstimatorContext, params: Mapping | None = None):
        self.context = context
        self.mechanism = context.mechanism
        self.params = plugins.own_values(type(self), params, f"estimator {self.method!r}")
        self.iterations = 0
        self.valid = True
        self.source = self.method  # which method gave the last answer (the dnn's fallback: "newton")
        self.fallbacks = 0         # samples answered by the fallback so far
        self.last = HOME_POSE.copy()  # the last answer estimate() gave, held when a solve fails

    def answer(self, lengths) -> Solution:
        """The pose of measured legs ``lengths`` (5,), as a value; ForwardKinematicsError when there is none."""
        raise NotImplementedError

    def solve(self, lengths) -> np.ndarray:
        """The answer's pose (the research tools' form); ``valid``, ``iterations`` and ``source`` describe it."""
        return self._described(self.answer(lengths)).q

    def _described(self, solution: Solution) -> Solution:
        """``solution``, its trust, iterations and method kept as the attributes that describe the last answer."""
        self.valid, self.iterations, self.source = solution.valid, solution.iterations, solution.source
        return solution

    def solve_batch(self, lengths) -> np.ndarray:
        lengths = np.atleast_2d(np.asarray(lengths, dtype=float))
        return np.array([self.solve(row) for row in lengths])

    def velocity(self, q, length_rates) -> np.ndarray:
        """qd = W(q)^-1 Ldot."""
        return self.mechanism.estimate_outputs(q, length_rates)[1]

    def estimate(self, lengths, length_rates) -> Estimate:
        """One measured sample, as the FK node publishes it.

        ``error`` is None, or the message of the ForwardKinematicsError that ``answer`` raised (no solution near
        the start: legs the mechanism cannot reach, or NaN): then ``q`` is the last answer held, ``qd`` and
        ``gamma`` are NaN, ``valid`` is False and ``iterations`` the most allowed, so that a run goes on with
        the sample marked invalid rather than stopping the node."""
        try:
            solution = self.answer(lengths)
            gamma, qd = self.mechanism.estimate_outputs(solution.q, length_rates)
        except ForwardKinematicsError as exc:
            self.valid, self.iterations = False, self.max_iterations
            return Estimate(self.last.copy(), np.full(5, np.nan), float("nan"), self.source, False,
                            int(self.max_iterations), str(exc))
        self.last = np.array(self._described(solution).q, dtype=float)
        return Estimate(solution.q, qd, gamma, solution.source, bool(solution.valid), int(solution.iterations))


class NewtonEstimator(Estimator):
    """Newton's method, warm-started from the previous solution (or ``initial_guess``)."""

    method = "newton"

    @classmethod
    def build(cls, context: EstimatorContext, params: Mapping) -> "NewtonEstimator":
        return cls(context.mechanism, tolerance=context.settings["tolerance"], initial_guess=context.initial_pose,
                   context=context)

    def __init__(self, mechanism: Mechanism, tolerance: float = 1e-5, max_iterations: int = 50,
                 initial_guess=None, context: EstimatorContext | None = None):
        super().__init__(context or EstimatorContext(mechanism, {"tolerance": tolerance}, initial_guess))
        if not tolerance > 0:
            raise ValueError(f"tolerance must be > 0, got {tolerance}")
        self.tolerance = float(tolerance)
        self.max_iterations = int(max_iterations)
        self.guess = np.array(HOME_POSE if initial_guess is None else initial_guess, dtype=float)
        self.last = self.guess.copy()
        self._pose_bounds = box(mechanism.limits.lower, mechanism.limits.upper)

    def answer(self, lengths, start=None) -> Solution:
        """Newton's method from ``start`` (default: the previous answer, or ``initial_guess`` at first)."""
        lengths = np.asarray(lengths, dtype=float)
        if start is not None:
            self.guess = np.array(start, dtype=float)
        try:
            q, iterations = self.mechanism.forward_kinematics(lengths, self.guess, self.tolerance,
                                                              self.max_iterations)
        except ForwardKinematicsError:
            # a lost warm start (a jump in L): try once more from the home pose before giving up
            if not np.all(np.isfinite(lengths)):
                raise
            q, iterations = self.mechanism.forward_kinematics(lengths, HOME_POSE, self.tolerance,
                                                              self.max_iterations)
        self.guess = q
        return Solution(q.copy(), inside_box(q, self._pose_bounds), iterations, self.method)

    def solve_batch(self, lengths) -> np.ndarray:
        """Each row solved from the previous row's answer (a trajectory), as solve() would."""
        return super().solve_batch(lengths)


class DnnEstimator(Estimator):
    """The forward-kinematics network (section 5.1), evaluated with numpy."""

    method = "dnn"

    @classmethod
    def build(cls, context: EstimatorContext, params: Mapping) -> "DnnEstimator":
        settings = context.settings
        fallback = (NewtonEstimator(context.mechanism, tolerance=settings["tolerance"],
                                    initial_guess=context.initial_pose) if settings["fallback"] else None)
        return cls(context.mechanism, settings["model"] or None, mirror=settings["mirror"], fallback=fallback,
                   context=context)

    def __init__(self, mechanism: Mechanism, model_path=None, margin: float = 1e-9, mirror: bool = True,
                 fallback: Estimator | None = None, context: EstimatorContext | None = None):
        super().__init__(context or EstimatorContext(mechanism, {"model": model_path, "mirror": mirror}, None))
        self.fallback = fallback  # answers the samples the network flags (a NewtonEstimator), or None
        self.previous = None      # the last answer solve() gave: the fallback's warm start
        from .model_file import load_model
        from .symmetry import MirrorAveraged, check_mirror

        self.network, self.model_info = load_model(model_path, mechanism)
        self.mirror = bool(mirror)
        if self.mirror:  # the network on L and on its mirror image, averaged (symmetry.py)
            check_mirror(mechanism)
            self.network = MirrorAveraged(self.network)
        norm = self.network.norm
        self._input_low = np.asarray(norm.input_offset) - np.asarray(norm.input_scale) - margin
        self._input_high = np.asarray(norm.input_offset) + np.asarray(norm.input_scale) + margin
        self._lower, self._upper = mechanism.limits.lower - margin, mechanism.limits.upper + margin
        self._bounds = (self._input_low, self._input_high, self._lower, self._upper)
        # generated C for single samples, the region check in the same call; cached by weights and bounds
        key = hashlib.sha256((self.model_info["checksum"] + repr(np.concatenate(self._bounds).tolist())
                              + ("mirror" if self.mirror else "")).encode()).hexdigest()
        self.evaluate = self.network.checked(key, self._bounds)

    def inside(self, lengths, q):
        """Legs inside their training range and the answer inside the region: a bool for one sample, an array
        of them for a batch (n, 5)."""
        return within(lengths, q, self._bounds)

    def answer(self, lengths) -> Solution:
        """The network's answer; a flagged one replaced by the fallback's, warm-started from the previous answer."""
        lengths = np.asarray(lengths, dtype=float)
        q, valid = self.evaluate(lengths)
        solution = Solution(q, valid, 0, self.method)
        if not valid and self.fallback is not None:
            solution = self.fallback.answer(lengths, start=self.previous)  # from the network's last answer
            self.fallbacks += 1
        self.previous = np.array(solution.q, dtype=float)
        return solution

    def solve_batch(self, lengths) -> np.ndarray:
        lengths = np.atleast_2d(np.asarray(lengths, dtype=float))
        q = self.network(lengths)
        inside = self.inside(lengths, q)
        self.valid_batch = inside
        self.valid = bool(np.all(inside))
        return q


class HybridEstimator(DnnEstimator):
    """The network's answer as the start of Newton's method (section 5.1's two methods combined)."""

    method = "hybrid"

    @classmethod
    def build(cls, context: EstimatorContext, params: Mapping) -> "HybridEstimator":
        return cls(context.mechanism, context.settings["model"] or None, mirror=context.settings["mirror"],
                   context=context)

    def __init__(self, mechanism: Mechanism, model_path=None, tolerance: float = 1e-12, max_iterations: int = 10,
                 mirror: bool = True, context: EstimatorContext | None = None):
        super().__init__(mechanism, model_path, mirror=mirror, fallback=None, context=context)
        self.tolerance, self.max_iterations = float(tolerance), int(max_iterations)
        self._pose_bounds = box(self._lower, self._upper)

    def answer(self, lengths) -> Solution:
        """Valid when the legs lie in the network's training range and both the network's start and Newton's
        answer in the region (the legs and the start checked by the generated call, the answer here)."""
        lengths = np.asarray(lengths, dtype=float)
        start, trusted = self.evaluate(lengths)
        q, iterations = self.mechanism.forward_kinematics(lengths, start, self.tolerance, self.max_iterations)
        return Solution(q, trusted and inside_box(q, self._pose_bounds), iterations, self.method)

    def solve_batch(self, lengths) -> np.ndarray:
        return Estimator.solve_batch(self, lengths)


def make_estimator(method: str, mechanism: Mechanism | None = None, initial_guess=None, **options) -> Estimator:
    """An estimator by hand (research tools, benchmarks, tests), by name (``method_names()``) or
    ``package.module:Class``, built as the FK node builds it (``ESTIMATORS.build``): the FK node's settings
    (``SETTINGS``: the shipped config/fk.yaml's, those among ``options`` replacing them; ``model_path`` is the
    ``model`` setting), ``initial_guess`` as the initial pose, and the other ``options`` as the estimator's own
    parameters; the FK node builds its own with ``estimator_from_values``."""
    mechanism = mechanism or Mechanism.from_config()
    settings = {name: options.pop(name) for name in SETTINGS if name in options}
    if "model_path" in options:
        model = options.pop("model_path")
        settings["model"] = "" if model is None else str(model)
    context = EstimatorContext.around(mechanism, settings, initial_guess)
    cls = estimator_class(method)
    return cls.build(context, plugins.own_values(cls, options, f"estimator {cls.method!r}"))


# the kind of plug-in an estimator is: its base class, the attribute it names itself by, where its own parameters
# go on the FK node (estimators.<method>.<param>, each with a default: every registered one is declared)
ESTIMATORS = plugins.Kind("pm5dof.estimators", "method", "forward-kinematics estimator", base=Estimator,
                          prefix="estimators.", per_name=True, need_default=True)
