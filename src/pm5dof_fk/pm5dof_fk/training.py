"""Train the forward-kinematics network (section 5.1) with torch on CPU, resumable.

    python -m pm5dof_fk.training --out MODEL.json [--adam-minutes 5] [--lm-minutes 30] [--resume | --init-from FILE]
                                 [--samples 100000] [--seed 1] [--hidden 30 30 20 20 20] [--threads 2]

Recipe (recorded in the model file): 100,000 poses uniform in the Table 2 region, leg lengths by inverse
kinematics, 80/10/10 train/validation/test; inputs and outputs scaled to [-1, 1]; float64. Phase 1, Adam with
a decaying learning rate on mini-batches. Phase 2, Levenberg-Marquardt (as MATLAB's trainlm): Gauss-Newton
steps ``(J^T J + mu I) d = -J^T r`` on a random subset of the training set (redrawn every few steps, so the
dense 2,675 x 2,675 system stays cheap), ``mu`` shrunk on success and grown on failure. A checkpoint is
written after every phase step group; ``--resume`` continues from it.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from .network import PAPER_HIDDEN, Normalisation, make_dataset, numpy_from_torch, split, torch_network


def _torch():
    import torch

    torch.set_default_dtype(torch.float64)
    return torch


def accuracy(network, dataset, mechanism) -> dict:
    """Table 3's figures: max |error| and MSE per coordinate, and of ||IK(q^) - L||."""
    estimate = network(dataset.lengths)
    error = estimate - dataset.poses
    residual = np.array([np.linalg.norm(mechanism.leg_lengths(q) - l) for q, l in zip(estimate, dataset.lengths)])
    names = ("x", "y", "z", "alpha", "beta")
    result = {name: {"max": float(np.max(np.abs(error[:, i]))), "mse": float(np.mean(error[:, i] ** 2))}
              for i, name in enumerate(names)}
    result["L"] = {"max": float(residual.max()), "mse": float(np.mean(residual ** 2))}
    return result


class Trainer:
    def __init__(self, mechanism, samples=100_000, seed=1, hidden=PAPER_HIDDEN, threads=2):
        self.torch = torch = _torch()
        torch.set_num_threads(threads)
        torch.manual_seed(seed)
        self.mechanism = mechanism
        self.seed, self.hidden, self.samples = seed, tuple(hidden), samples
        data = make_dataset(mechanism, samples, seed)
        self.train, self.validation, self.test = split(data, seed + 1)
        self.norm = Normalisation.fit(self.train, mechanism.limits.lower, mechanism.limits.upper)
        self.net = torch_network(self.hidden)
        self.x = torch.tensor((self.train.lengths - self.norm.input_offset) / self.norm.input_scale)
        self.y = torch.tensor((self.train.poses - self.norm.output_offset) / self.norm.output_scale)
        self.history: list[dict] = []
        self.adam_seconds = 0.0
        self.lm_seconds = 0.0
        self.mu = 1e-3

    # ------------------------------------------------------------------ checkpoints
    def state(self) -> dict:
        return {"net": self.net.state_dict(), "history": self.history, "adam_seconds": self.adam_seconds,
                "lm_seconds": self.lm_seconds, "mu": self.mu, "seed": self.seed, "hidden": self.hidden,
                "samples": self.samples}

    def load(self, state: dict) -> None:
        if tuple(state["hidden"]) != self.hidden or state["seed"] != self.seed or state["samples"] != self.samples:
            raise ValueError("the checkpoint was trained with other settings (hidden, seed, samples); "
                             "start without --resume or pass the same settings")
        self.net.load_state_dict(state["net"])
        self.history, self.adam_seconds, self.lm_seconds, self.mu = (state["history"], state["adam_seconds"],
                                                                     state["lm_seconds"], state["mu"])

    def initialise_from(self, network) -> None:
        """Start from the weights of a model file's network (same architecture), e.g. the shipped one."""
        torch = self.torch
        linear = [layer for layer in self.net if hasattr(layer, "weight")]
        shapes = [tuple(layer.weight.shape) for layer in linear]
        if shapes != [w.shape for w in network.weights]:
            raise ValueError(f"the model's layers {[w.shape for w in network.weights]} do not match {shapes}")
        with torch.no_grad():
            for layer, weight, bias in zip(linear, network.weights, network.biases):
                layer.weight.copy_(torch.tensor(weight))
                layer.bias.copy_(torch.tensor(bias))

    def loss(self) -> float:
        with self.torch.no_grad():
            return float(((self.net(self.x) - self.y) ** 2).mean())

    # ------------------------------------------------------------------ phase 1: Adam
    def adam(self, seconds: float, progress=None, batch=256, lr_start=3e-3, lr_end=3e-5) -> None:
        torch = self.torch
        optimiser = torch.optim.Adam(self.net.parameters(), lr=lr_start)
        start = time.monotonic()
        count = len(self.x)
        while self.adam_seconds < seconds:
            fraction = self.adam_seconds / seconds
            for group in optimiser.param_groups:
                group["lr"] = lr_start * (lr_end / lr_start) ** fraction
            order = torch.randperm(count)
            for i in range(0, count, batch):
                index = order[i:i + batch]
                loss = ((self.net(self.x[index]) - self.y[index]) ** 2).mean()
                optimiser.zero_grad()
                loss.backward()
                optimiser.step()
            self.adam_seconds += time.monotonic() - start
            start = time.monotonic()
            self.history.append({"phase": "adam", "seconds": self.adam_seconds, "loss": self.loss()})
            if progress:
                progress(self.history[-1])

    # ------------------------------------------------------------------ phase 2: Levenberg-Marquardt
    def _jacobian(self, x):
        torch = self.torch
        from torch.func import functional_call, jacrev, vmap

        names = [n for n, _ in self.net.named_parameters()]
        params = {n: p.detach() for n, p in self.net.named_parameters()}

        def single(p, sample):
            return functional_call(self.net, p, (sample.unsqueeze(0),)).squeeze(0)

        blocks = vmap(jacrev(single), in_dims=(None, 0))(params, x)  # dict name -> (n, 5, *shape)
        return torch.cat([blocks[n].reshape(len(x), 5, -1) for n in names], dim=2).reshape(len(x) * 5, -1)

    def _normal_equations(self, x, y):
        """(J^T J, J^T r, |r|^2) of the residuals r = net(x) - y at the current weights."""
        jacobian = self._jacobian(x)
        with self.torch.no_grad():
            residual = (self.net(x) - y).reshape(-1)
        return jacobian.T @ jacobian, jacobian.T @ residual, float(residual @ residual)

    def levenberg_marquardt(self, seconds: float, progress=None, subset=4000, redraw=5) -> None:
        torch = self.torch
        from torch.nn.utils import parameters_to_vector, vector_to_parameters

        generator = torch.Generator().manual_seed(self.seed + len(self.history))
        start = time.monotonic()
        step = 0
        while self.lm_seconds < seconds:
            if step % redraw == 0:
                index = torch.randperm(len(self.x), generator=generator)[:subset]
                x, y = self.x[index], self.y[index]
                normal, gradient, current = self._normal_equations(x, y)
            theta = parameters_to_vector(self.net.parameters()).detach()
            diagonal = torch.diagonal(normal)
            improved = False
            for _ in range(8):
                damped = normal + self.mu * torch.diag(diagonal + 1e-12)
                delta = torch.linalg.solve(damped, -gradient)
                vector_to_parameters(theta + delta, self.net.parameters())
                with torch.no_grad():
                    trial = (self.net(x) - y).reshape(-1)
                if float(trial @ trial) < current:
                    self.mu = max(self.mu / 10, 1e-12)
                    improved = True
                    break
                self.mu = min(self.mu * 10, 1e10)
            if not improved:
                vector_to_parameters(theta, self.net.parameters())
            step += 1
            if improved:
                # the linearisation changed: rebuild the normal equations on the same subset
                normal, gradient, current = self._normal_equations(x, y)
            self.lm_seconds += time.monotonic() - start
            start = time.monotonic()
            self.history.append({"phase": "lm", "seconds": self.lm_seconds, "loss": self.loss(), "mu": self.mu})
            if progress:
                progress(self.history[-1])

    def numpy_network(self):
        return numpy_from_torch(self.net, self.norm)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m pm5dof_fk.training", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, required=True, help="the model file to write")
    parser.add_argument("--adam-minutes", type=float, default=5.0)
    parser.add_argument("--lm-minutes", type=float, default=30.0)
    parser.add_argument("--samples", type=int, default=100_000)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--hidden", type=int, nargs="+", default=list(PAPER_HIDDEN))
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--resume", action="store_true", help="continue from OUT.checkpoint")
    parser.add_argument("--init-from", type=Path,
                        help="start from the weights of this model file (e.g. the shipped one) instead of at random")
    args = parser.parse_args(argv)
    from tqdm import tqdm

    from pm5dof_plant import Mechanism

    from .model_file import save_model

    torch = _torch()
    trainer = Trainer(Mechanism(), args.samples, args.seed, args.hidden, args.threads)
    checkpoint = args.out.with_suffix(".checkpoint")
    if args.resume:
        if not checkpoint.exists():
            print(f"error: --resume: no checkpoint at {checkpoint}", file=sys.stderr)
            return 2
        trainer.load(torch.load(checkpoint, weights_only=False))
    elif args.init_from:
        from .model_file import load_model

        trainer.initialise_from(load_model(args.init_from, trainer.mechanism)[0])
    total = 60 * (args.adam_minutes + args.lm_minutes)
    bar = tqdm(total=round(total), unit="s", desc="training", file=sys.stderr, mininterval=5, disable=None)
    last_save = [time.monotonic()]

    def progress(entry):
        bar.n = round(trainer.adam_seconds + trainer.lm_seconds)
        bar.set_postfix(phase=entry["phase"], loss=f"{entry['loss']:.3e}")
        bar.refresh()
        if time.monotonic() - last_save[0] > 30:
            torch.save(trainer.state(), checkpoint)
            last_save[0] = time.monotonic()

    trainer.adam(60 * args.adam_minutes, progress)
    trainer.levenberg_marquardt(60 * args.lm_minutes, progress)
    bar.close()
    torch.save(trainer.state(), checkpoint)
    network = trainer.numpy_network()
    recipe = {"samples": args.samples, "split": [0.8, 0.1, 0.1], "seed": args.seed, "hidden": list(args.hidden),
              "activation": "tanh", "dtype": "float64", "adam_seconds": trainer.adam_seconds,
              "lm_seconds": trainer.lm_seconds, "lm_subset": 4000, "final_loss": trainer.loss()}
    test = accuracy(network, trainer.test, trainer.mechanism)
    save_model(args.out, network, trainer.mechanism, recipe, {"test": test})
    print(f"wrote {args.out}; test-set max errors: " + ", ".join(f"{k} {v['max']:.2e}" for k, v in test.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
