"""The forward-kinematics network of section 5.1 and its data.

The paper's network is 5-30-30-20-20-20-5 with tanh hidden layers on normalised inputs and outputs; the
input is the five leg lengths, the output the pose q. Data: poses uniform in the Table 2 region, leg lengths
by the model's inverse kinematics (``make_dataset``).

Inference does not need torch: ``NumpyNetwork`` evaluates the same weights with numpy (a few microseconds),
so the FK node imports no torch (training, with torch, is the package pm5dof_fk_training).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

PAPER_HIDDEN = (30, 30, 20, 20, 20)


@dataclass
class Dataset:
    lengths: np.ndarray   # (n, 5) network inputs (m)
    poses: np.ndarray     # (n, 5) targets: x, y, z (m), alpha, beta (rad)


def training_box(mechanism, margin: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """The configured region (Table 2) widened by ``margin`` of its width on every side."""
    lower, upper = mechanism.limits.lower, mechanism.limits.upper
    return lower - margin * (upper - lower), upper + margin * (upper - lower)


def inside_region(mechanism, poses) -> np.ndarray:
    """Which poses (n, 5) lie in the configured region."""
    return np.all((poses >= mechanism.limits.lower) & (poses <= mechanism.limits.upper), axis=1)


def make_dataset(mechanism, count: int, seed: int, margin: float = 0.0) -> Dataset:
    """``count`` poses uniform in the configured region (Table 2), widened by ``margin`` of its width on every
    side (``training_box``), and their leg lengths, seeded."""
    rng = np.random.default_rng(seed)
    poses = rng.uniform(*training_box(mechanism, margin), size=(count, 5))
    lengths = np.array([mechanism.leg_lengths(q) for q in poses])
    return Dataset(lengths, poses)


def split(dataset: Dataset, seed: int, fractions=(0.8, 0.1, 0.1)) -> tuple[Dataset, Dataset, Dataset]:
    """Train / validation / test parts (80/10/10 as in the paper), by a seeded permutation."""
    order = np.random.default_rng(seed).permutation(len(dataset.poses))
    first = int(round(fractions[0] * len(order)))
    second = first + int(round(fractions[1] * len(order)))
    parts = (order[:first], order[first:second], order[second:])
    return tuple(Dataset(dataset.lengths[p], dataset.poses[p]) for p in parts)


def training_data(mechanism, samples: int, seed: int, margin: float = 0.0) -> tuple[Dataset, Dataset, Dataset]:
    """A training recipe's data: ``samples`` poses drawn with ``seed``, split 80/10/10 with ``seed + 1``."""
    return split(make_dataset(mechanism, samples, seed, margin), seed + 1)


def region_part(mechanism, dataset: Dataset) -> Dataset:
    """The samples whose poses lie in the configured region (all of them unless drawn with a margin)."""
    inside = inside_region(mechanism, dataset.poses)
    return Dataset(dataset.lengths[inside], dataset.poses[inside])


@dataclass
class Normalisation:
    """Affine maps: network input = (L - input_offset) / input_scale; q = output_offset + output * output_scale."""

    input_offset: np.ndarray
    input_scale: np.ndarray
    output_offset: np.ndarray
    output_scale: np.ndarray

    @classmethod
    def fit(cls, dataset: Dataset, lower: np.ndarray, upper: np.ndarray) -> "Normalisation":
        low, high = dataset.lengths.min(axis=0), dataset.lengths.max(axis=0)
        return cls((high + low) / 2, (high - low) / 2, (upper + lower) / 2, (upper - lower) / 2)

    def as_dict(self) -> dict:
        return {k: np.asarray(v).tolist() for k, v in self.__dict__.items()}


def within(lengths, q, bounds):
    """Legs (n, 5) or (5,) within ``input_low .. input_high`` and poses within ``pose_low .. pose_high``, for
    ``bounds`` = (input_low, input_high, pose_low, pose_high): a bool array (n,), or one bool for one sample."""
    input_low, input_high, pose_low, pose_high = bounds
    return (np.all(lengths >= input_low, axis=-1) & np.all(lengths <= input_high, axis=-1)
            & np.all(q >= pose_low, axis=-1) & np.all(q <= pose_high, axis=-1))


def network_cache_key(key: str, sources) -> str:
    """The compiled network's cache key: ``key`` (the weights, the bounds, the mirror flag) and the generator's
    ``sources`` (the modules that write its expression and the code generator: ``generator_sources``), so an
    edited generator never loads an old library."""
    from pm5dof_plant import codegen

    return codegen.generated_code_key(sources, key)[:24]


class NumpyNetwork:
    """The trained MLP evaluated with numpy: ``__call__(L) -> q`` for one (5,) or a batch (n, 5) of inputs.

    ``checked()`` gives the same network as generated C (CasADi, cached by the weights' checksum) for
    single samples, with the trusted-region check in the same call: a few microseconds a call instead of
    numpy's per-operation overhead.
    """

    def __init__(self, weights: list[np.ndarray], biases: list[np.ndarray], normalisation: Normalisation):
        self.weights = [np.ascontiguousarray(w, dtype=float) for w in weights]
        self.biases = [np.ascontiguousarray(b, dtype=float) for b in biases]
        self.norm = normalisation
        self._in_offset, self._in_scale = np.asarray(normalisation.input_offset), np.asarray(normalisation.input_scale)
        self._out_offset = np.asarray(normalisation.output_offset)
        self._out_scale = np.asarray(normalisation.output_scale)

    def __call__(self, lengths) -> np.ndarray:
        x = (np.asarray(lengths, dtype=float) - self._in_offset) / self._in_scale
        last = len(self.weights) - 1
        for i, (w, b) in enumerate(zip(self.weights, self.biases, strict=True)):
            x = x @ w.T + b
            if i < last:
                x = np.tanh(x)
        return self._out_offset + x * self._out_scale


    @classmethod
    def generator_sources(cls) -> tuple[str, ...]:
        """The source files that write this network's generated C: each module of its class hierarchy that
        defines ``expression`` (``symmetry`` for the mirror-averaged network), and the code generator."""
        import sys

        from pm5dof_plant import codegen

        modules = [sys.modules[klass.__module__].__file__ for klass in cls.__mro__ if "expression" in vars(klass)]
        return (*modules, codegen.__file__)

    def expression(self, lengths):
        """The network as a CasADi expression of the symbolic leg lengths (5,)."""
        import casadi as ca

        x = (lengths - ca.DM(self._in_offset)) / ca.DM(self._in_scale)
        last = len(self.weights) - 1
        for i, (w, b) in enumerate(zip(self.weights, self.biases, strict=True)):
            x = ca.mtimes(ca.DM(w), x) + ca.DM(b)
            if i < last:
                x = ca.tanh(x)
        return ca.DM(self._out_offset) + x * ca.DM(self._out_scale)

    def casadi_function(self, bounds):
        """``L -> (q, inside)`` as a CasADi function: ``inside`` is 1 when every leg length and every coordinate
        of q lies within ``bounds`` = (input_low, input_high, pose_low, pose_high), else 0 (also for NaN, whose
        comparisons are all false); ``within`` is the same check in numpy."""
        import casadi as ca

        lengths = ca.SX.sym("L", 5)
        q = self.expression(lengths)
        input_low, input_high, pose_low, pose_high = (ca.DM(np.asarray(b, dtype=float)) for b in bounds)
        checks = ca.vertcat(lengths >= input_low, lengths <= input_high, q >= pose_low, q <= pose_high)
        inside = checks[0]
        for i in range(1, checks.numel()):
            inside = inside * checks[i]
        return ca.Function("pm5dof_fk_network_checked", [lengths], [q, inside], ["L"], ["q", "inside"])

    def checked(self, key: str, bounds, sources=None):
        """A callable ``f(L) -> (q, inside)`` for single samples (5,) in generated C (CasADi, cached under
        ``key``, which must name the weights and the bounds): one C call computes the network and the check
        that L and q lie within ``bounds`` = (input_low, input_high, pose_low, pose_high), in a few microseconds
        (the same check in numpy costs more than the network itself). Falls back to numpy where no compiler
        is found."""
        from pm5dof_plant import codegen

        def in_numpy(lengths):
            q = self(lengths)
            return q, bool(within(lengths, q, bounds))

        try:
            name = network_cache_key(key, sources or self.generator_sources())
            target = codegen.cache_dir() / f"pm5dof_fk_network_{name}.so"
            library, (signature,) = codegen.load_compiled(lambda: [self.casadi_function(bounds)], target)
            runner = codegen.CompiledFunction(library, signature)
        except (RuntimeError, OSError):
            return in_numpy
        buffer, output, inside = runner.inputs[0], runner.outputs[0], runner.outputs[1]

        def evaluate(lengths):
            buffer[:] = lengths
            runner.run()
            return output.copy(), bool(inside[0] == 1.0)

        return evaluate
