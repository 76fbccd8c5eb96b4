#!/usr/bin/env python3
"""Two trials at the fold (``pm5dof_fk_training.fold``), each against plain least squares side by side. Not part of the
library: negative results, kept so that their figures can be measured again.

* ``feature``: a sixth network input that carries the fold: sqrt of a degree-6 polynomial in the normalised
  leg lengths fitted by least squares to det(W)^2 (60,000 poses of seed 11), which vanishes linearly at the
  fold, so its square root has the branch point's shape; its weights start at zero (the same function).
* ``oversample``: ``--extra`` more training poses near the fold: the poses with the smallest |det W| among
  ``--candidates`` uniform ones of seed 99 (30,000 of 1,500,000: those below its 2 % quantile), appended to the
  training split, so that the corner where the fresh poses' errors are largest is as densely sampled as the
  errors there need, with new poses rather than weights on the old ones.

    python src/pm5dof_fk_training/benchmarks/fk_fold_trials.py --arm plain --minutes 30 &
    python src/pm5dof_fk_training/benchmarks/fk_fold_trials.py --arm feature --minutes 30

Each arm (one thread; run two side by side) starts from the 400,000-pose plain fit
(``results/fk/fk_dnn_400k_plain_continued.json``) and goes on with phase 3's plain least squares (CG <= 100,
an 8,000-sample preconditioner refreshed every 20 steps, float32 products, ``--output-weights 3.2 3.1 2.2 1.9
2.5``). Every 5 minutes it prints the training MSE over the 320,000 uniform training poses (without the extra
ones) and the one pass's max and MSE on 20,000 fresh poses (seed 2023) as ratios to Table 3's, and with
``--out FILE`` writes the network to a model file (for ``benchmarks/fk_accuracy.py --model FILE --sets 10``).
``--from-scratch`` trains the plain and feature arms from random weights instead (Adam 5 minutes, phase 2
for 20, then phase 3).
"""
import argparse
import itertools
import time

import numpy as np

from pm5dof_fk.model_file import load_model, save_model
from pm5dof_fk.network import Dataset, make_dataset
from pm5dof_fk.table3 import TABLE3_MAX, TABLE3_MSE, accuracy
from pm5dof_fk_training.training import Trainer
from pm5dof_plant import Mechanism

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


def near_fold(mechanism, train, extra, candidates):
    """The training split with ``extra`` poses appended: those with the smallest |det W| of ``candidates``
    uniform poses of seed 99."""
    poses = np.random.default_rng(99).uniform(mechanism.limits.lower, mechanism.limits.upper, size=(candidates, 5))
    determinant = np.abs([np.linalg.det(mechanism.jacobian(q)) for q in poses])
    chosen = np.argsort(determinant)[:extra]
    print(f"{extra} extra poses near the fold, |det W| <= {determinant[chosen].max():.4f} (quantile "
          f"{extra / candidates:.3f} of {candidates})", flush=True)
    lengths = np.array([mechanism.leg_lengths(q) for q in poses[chosen]])
    return Dataset(np.vstack([train.lengths, lengths]), np.vstack([train.poses, poses[chosen]]))


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--arm", choices=("plain", "feature", "oversample"), required=True)
    parser.add_argument("--minutes", type=float, default=30.0)
    parser.add_argument("--from-scratch", action="store_true")
    parser.add_argument("--extra", type=int, default=30_000, help="oversample: poses added near the fold")
    parser.add_argument("--candidates", type=int, default=1_500_000, help="oversample: uniform poses to pick from")
    parser.add_argument("--out", help="write the network to this model file every 5 minutes")
    args = parser.parse_args()
    if args.arm == "oversample" and (args.from_scratch or not 0 < args.extra <= args.candidates):
        parser.error("oversample starts from the plain fit and needs 0 < --extra <= --candidates")
    if args.out and args.arm == "feature":
        parser.error("--out writes a model file of the paper's five inputs; the feature arm's network has six")
    mechanism = Mechanism.from_config()
    feature = fold_feature(mechanism) if args.arm == "feature" else None

    class FeatureTrainer(Trainer):
        def scaled(self, dataset):
            x, y = super().scaled(dataset)
            extra = self.torch.tensor(feature(dataset.lengths)).unsqueeze(1)
            return self.torch.cat([x, extra], dim=1), y

    samples = 100_000 if args.from_scratch else 400_000
    trainer = (FeatureTrainer if feature else Trainer)(mechanism, samples, 1, threads=1)
    torch = trainer.torch
    start_network, start_info = load_model(START, mechanism)
    if not args.from_scratch:
        trainer.initialise_from(start_network)
    uniform = len(trainer.train.poses)
    if args.arm == "oversample":
        trainer.train = near_fold(mechanism, trainer.train, args.extra, args.candidates)
        trainer.set_normalisation(trainer.norm)  # the same scaling; the extra poses into the training tensors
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
            training = float(((trainer.net(trainer.x[:uniform]) - trainer.y[:uniform]) ** 2).mean())
        print(f"{args.arm} {tag} {time.strftime('%H:%M:%S')} training MSE {training:.5e}, fresh one pass max / "
              f"paper {np.round(np.abs(errors).max(axis=0) / TABLE3_MAX, 2)}, MSE / paper "
              f"{np.round((errors ** 2).mean(axis=0) / TABLE3_MSE, 3)}", flush=True)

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
        if args.out:
            network = trainer.numpy_network()
            recipe = dict({"samples": samples, "seed": 1, "hidden": list(trainer.hidden), "margin": 0.0}
                          if args.from_scratch else start_info["recipe"],
                          trial=f"benchmarks/fk_fold_trials.py --arm {args.arm}, {5 * k} min of phase 3")
            test = accuracy(network, trainer.region_test(), mechanism)
            save_model(args.out, network, mechanism, recipe, {"test": test})


if __name__ == "__main__":
    main()
