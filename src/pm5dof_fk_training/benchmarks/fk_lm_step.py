#!/usr/bin/env python3
"""One full-batch Levenberg-Marquardt step three ways, from the same weights at each damping mu: solved exactly
(J^T J formed over the whole training split and Cholesky-factored), solved by phase 3's preconditioned CG (CG <= 100,
8,000-sample preconditioner, as the shipped recipe), and the exact step with Transtrum and Sethna's geodesic
acceleration (``--geodesic-acceleration``). It shows whether CG's truncation limits phase 3 (if the CG step
bought much less than the exact one) and what the acceleration buys on the step's curve.

    python src/pm5dof_fk_training/benchmarks/fk_lm_step.py [--model FILE] [--mu 1e-5 1e-6 ...] [--threads 2]

Plain least squares on the model file's own training split (its recipe's samples and seed), no tail or output
weights; "loss bought" is the fall of the training loss in per cent (negative: the step raised it). Forming
J^T J over 80,000 samples takes one to two minutes here (a symmetric rank-k update, scipy's dsyrk, in float64).
"""
import argparse
import time
import warnings
from pathlib import Path

import numpy as np

from pm5dof_fk_training.training import Trainer, _preconditioned_cg
from pm5dof_plant import Mechanism


def normal_matrix(trainer, chunk=2000):
    """J^T J over the whole training split, in float64 (J formed a chunk of samples at a time)."""
    from scipy.linalg.blas import dsyrk

    size = sum(p.numel() for p in trainer.net.parameters())
    upper = np.zeros((size, size), order="F")
    for start in range(0, len(trainer.x), chunk):
        jacobian = trainer._jacobian(trainer.x[start:start + chunk]).numpy()
        upper = dsyrk(1.0, jacobian, beta=1.0, c=upper, trans=1, lower=0, overwrite_c=1)
    return np.triu(upper) + np.triu(upper, 1).T


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--model", type=Path, help="model file to start from (default: the shipped one)")
    parser.add_argument("--mu", type=float, nargs="+", default=[1e-5, 1e-6, 5e-7, 2e-7, 1e-7, 5e-8, 1e-8],
                        help="dampings to try (each relative to the diagonal of J^T J, as phase 3's)")
    parser.add_argument("--threads", type=int, default=2)
    args = parser.parse_args()
    warnings.filterwarnings("ignore", category=UserWarning)
    import torch
    from torch.nn.utils import parameters_to_vector

    from pm5dof_fk_training.linearisation import Linearisation, layer_shapes

    mechanism = Mechanism.from_config()
    trainer = Trainer.from_model_file(args.model, mechanism, args.threads)[0]
    theta = parameters_to_vector(trainer.net.parameters()).detach().clone()
    linear = Linearisation(theta, layer_shapes(trainer.net), trainer.x, trainer.y)
    gradient = linear.vjp(linear.residual)
    current = float(linear.residual @ linear.residual)
    started = time.monotonic()
    exact_matrix = torch.from_numpy(normal_matrix(trainer))
    formed = time.monotonic() - started
    exact_diagonal = torch.diagonal(exact_matrix).clone() + 1e-12
    index = torch.randperm(len(trainer.x), generator=torch.Generator().manual_seed(5))[:8000]
    approximate, diagonal = trainer.subset_normal_matrix(index)
    print(f"one LM step from {args.model or 'the shipped model'} "
          f"(training loss {current / linear.residual.numel():.4e}, {len(trainer.x)} samples, {theta.numel()} weights; "
          f"J^T J formed in {formed:.0f} s, {args.threads} threads)\n")
    print("| mu | exact step: loss bought | CG step: loss bought | CG iterations | CG relative residual "
          "| exact + acceleration: loss bought | 2 abs(a) / abs(v) |")
    print("|---:|---:|---:|---:|---:|---:|---:|")

    def bought(step):
        trial = linear.residual_at(theta + step)
        return 100 * (1 - float(trial @ trial) / current)

    for mu in args.mu:
        factor = torch.linalg.cholesky(exact_matrix + mu * torch.diag(exact_diagonal))
        exact = torch.cholesky_solve(-gradient.unsqueeze(1), factor).squeeze(1)
        curvature = linear.second_directional_derivative(theta, exact)
        acceleration = torch.cholesky_solve(-linear.vjp(curvature).unsqueeze(1), factor).squeeze(1)
        products = []

        def normal_product(v, products=products, mu=mu):
            products.append(1)
            return linear.normal_product(v) + mu * diagonal * v

        preconditioner = torch.linalg.cholesky(approximate + mu * torch.diag(diagonal))
        solved = _preconditioned_cg(normal_product, -gradient, preconditioner, 100, 1e-3)
        iterations = len(products)
        residual = float((normal_product(solved) + gradient).norm() / gradient.norm())
        ratio = 2 * float(acceleration.norm() / exact.norm())
        print(f"| {mu:.0e} | {bought(exact):+.2f} % | {bought(solved):+.2f} % | {iterations} | {residual:.1e} "
              f"| {bought(exact + acceleration / 2):+.2f} % | {ratio:.2f} |")


if __name__ == "__main__":
    main()
