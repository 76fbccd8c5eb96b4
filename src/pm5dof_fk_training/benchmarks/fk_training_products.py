#!/usr/bin/env python3
"""The Jacobian products of full-batch Levenberg-Marquardt (training phase 3), two ways side by side.

One product ``J^T J v`` over the 80,000 training samples at the shipped network's weights, by
``torch.func`` (jvp + vjp on the flat weight vector, as phase 3 first did) and by
``pm5dof_fk_training.linearisation.Linearisation`` (hand-written tangent and backward passes over a kept forward pass),
and by the same in float32 (``--cg-precision float32``); the answers are compared with torch.func's and all
are timed in the same run, alternating.
    python src/pm5dof_fk_training/benchmarks/fk_training_products.py [--repeat 20] [--threads 2]
"""
import argparse
import time

import torch
from torch.func import jvp, vjp
from torch.nn.utils import parameters_to_vector

from pm5dof_fk import load_model
from pm5dof_fk_training.linearisation import Linearisation, functional_model, layer_shapes
from pm5dof_fk_training.training import Trainer
from pm5dof_plant import Mechanism


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeat", type=int, default=20)
    parser.add_argument("--threads", type=int, default=2)
    args = parser.parse_args()
    mechanism = Mechanism.from_config()
    trainer = Trainer(mechanism, threads=args.threads)
    trainer.initialise_from(load_model(None, mechanism)[0])
    net, x, y = trainer.net, trainer.x, trainer.y
    model = functional_model(net, x)
    theta = parameters_to_vector(net.parameters()).detach().clone()
    _, vjp_fn = vjp(model, theta)
    linear = Linearisation(theta, layer_shapes(net), x, y)
    single = Linearisation(theta.float(), layer_shapes(net), x.float(), y.float())
    v = torch.randn(theta.numel(), generator=torch.Generator().manual_seed(1))
    ways = {"torch.func jvp + vjp": lambda: vjp_fn(jvp(model, (theta,), (v,))[1])[0],
            "Linearisation": lambda: linear.normal_product(v),
            "Linearisation, float32": lambda: single.normal_product(v.float()).double()}
    answers = {name: way() for name, way in ways.items()}  # also warms up
    seconds = {name: 0.0 for name in ways}
    for _ in range(args.repeat):
        for name, way in ways.items():
            start = time.perf_counter()
            way()
            seconds[name] += time.perf_counter() - start
    reference = answers["torch.func jvp + vjp"]
    print(f"J^T J v over {len(x)} samples, {theta.numel()} weights, {args.threads} threads, mean of {args.repeat}\n")
    print("| products by | ms per product |")
    print("|---|---:|")
    for name in ways:
        print(f"| {name} | {1e3 * seconds[name] / args.repeat:.1f} |")
    print()
    for name in list(ways)[1:]:
        print(f"ratio torch.func / {name}: {seconds['torch.func jvp + vjp'] / seconds[name]:.2f}; largest difference "
              f"{float((answers[name] - reference).abs().max()):.1e} "
              f"(largest entry {float(reference.abs().max()):.1e})")
    print(f"ratio Linearisation / Linearisation, float32: "
          f"{seconds['Linearisation'] / seconds['Linearisation, float32']:.2f}")


if __name__ == "__main__":
    main()
