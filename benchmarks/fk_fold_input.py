#!/usr/bin/env python3
"""A trial of a sixth network input that carries the fold (``pm5dof_fk.fold``): sqrt of a degree-6 polynomial
in the normalised leg lengths fitted by least squares to det(W)^2 (60,000 poses of seed 11), which vanishes
linearly at the fold, so its square root has the branch point's shape. Not part of the library: a negative
result, kept so that its figures can be measured again.

    python benchmarks/fk_fold_input.py --arm plain --minutes 30 & python benchmarks/fk_fold_input.py --arm feature --minutes 30

Each arm (one thread; run the two side by side) starts from the 400,000-pose plain fit
(``results/fk/fk_dnn_400k_plain_continued.json``) and goes on with phase 3's plain least squares (CG <= 100,
an 8,000-sample preconditioner refreshed every 20 steps, float32 products, ``--output-weights 3.2 3.1 2.2 1.9
2.5``): ``plain`` as it is, ``feature`` with the sixth input's weights starting at zero (the same function at
the start). Every 5 minutes it prints the training MSE and the one pass's max and MSE on 20,000 fresh poses
(seed 2023) as ratios to Table 3's. ``--from-scratch`` trains both arms from random weights instead (Adam 5
minutes, phase 2 for 20, then phase 3).
"""
import argparse
import itertools
import time

import numpy as np

from pm5dof_fk.model_file import load_model
from pm5dof_fk.network import make_dataset
from pm5dof_fk.training import Trainer
from pm5dof_plant import Mechanism

PAPER_MAX = np.array([3.04e-6, 3.50e-6, 4.82e-6, 1.32e-5, 2.62e-5])
PAPER_MSE = np.array([3.84e-13, 3.32e-13, 7.05e-13, 5.06e-12, 8.41e-12])
START = "results/fk/fk_dnn_400k_plain_continued.json"


def monomials(x, degree):
    columns = [np.ones(len(x))]
    for k in range(1, degree + 1):
        for combination in itertools.combinations_with_replacement(range(x.shape[1]), k):
            columns.append(np.prod(x[:, combination], axis=1))
    return np.stack(columns, axis=1)


def fold_feature(mechanism, degree=6):
    """L (n, 5) -> the feature (n,), scaled to [-1, 1] over the fitting poses."""
    fit = make_dataset(mechanism, 60000, 11)
    low, high = fit.lengths.min(axis=0), fit.lengths.max(axis=0)
    scaled = lambda lengths: (lengths - (low + high) / 2) / ((high - low) / 2)  # noqa: E731
    squares = np.array([np.linalg.det(mechanism.jacobian(q)) ** 2 for q in fit.poses])
    coefficients = np.linalg.lstsq(monomials(scaled(fit.lengths), degree), squares, rcond=None)[0]
    raw = lambda lengths: np.sqrt(np.maximum(monomials(scaled(lengths), degree) @ coefficients, 1e-8))  # noqa: E731
    values = raw(fit.lengths)
    return lambda lengths: (raw(lengths) - (values.min() + values.max()) / 2) / ((values.max() - values.min()) / 2)


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--arm", choices=("plain", "feature"), required=True)
    parser.add_argument("--minutes", type=float, default=30.0)
    parser.add_argument("--from-scratch", action="store_true")
    args = parser.parse_args()
    mechanism = Mechanism()
    feature = fold_feature(mechanism) if args.arm == "feature" else None

    class FeatureTrainer(Trainer):
        def scaled(self, dataset):
            x, y = super().scaled(dataset)
            extra = self.torch.tensor(feature(dataset.lengths)).unsqueeze(1)
            return self.torch.cat([x, extra], dim=1), y

    samples = 100_000 if args.from_scratch else 400_000
    trainer = (FeatureTrainer if feature else Trainer)(mechanism, samples, 1, threads=1)
    torch = trainer.torch
    if not args.from_scratch:
        trainer.initialise_from(load_model(START, mechanism)[0])
    if feature:
        first = trainer.net[0]
        torch.manual_seed(1)
        wider = torch.nn.Linear(6, first.out_features).double()
        if not args.from_scratch:
            with torch.no_grad():
                wider.weight.zero_()
                wider.weight[:, :5] = first.weight
                wider.bias.copy_(first.bias)
        trainer.net[0] = wider
    fresh_x, fresh_y = trainer.scaled(make_dataset(mechanism, 20000, 2023))
    scale = np.asarray(trainer.norm.output_scale)

    def report(tag):
        with torch.no_grad():
            errors = (trainer.net(fresh_x) - fresh_y).numpy() * scale
        print(f"{args.arm} {tag} {time.strftime('%H:%M:%S')} training MSE {trainer.loss():.5e}, fresh one pass max / "
              f"paper {np.round(np.abs(errors).max(axis=0) / PAPER_MAX, 2)}, MSE / paper "
              f"{np.round((errors ** 2).mean(axis=0) / PAPER_MSE, 3)}", flush=True)

    report("start")
    if args.from_scratch:
        trainer.adam(300)
        trainer.levenberg_marquardt(1200, subset=4000)
        report("after Adam and phase 2")
    for k in range(1, int(args.minutes // 5) + 1):
        trainer.full_batch_levenberg_marquardt(300 * k, preconditioner_subset=8000, refresh=20, cg_iterations=100,
                                               cg_precision="float32",
                                               output_weights=None if args.from_scratch else [3.2, 3.1, 2.2, 1.9, 2.5])
        report(f"phase 3, {5 * k} min")


if __name__ == "__main__":
    main()
