"""Train the forward-kinematics network (section 5.1) with torch on CPU, resumable.

    python -m pm5dof_fk_training.training --out MODEL.json [--adam-minutes 5] [--lm-minutes 30] [--full-lm-minutes 0]
                                 [--tail-threshold 0] [--resume | --init-from FILE]
                                 [--samples 100000] [--seed 1] [--hidden 30 30 20 20 20] [--threads 2]

Recipe (recorded in the model file): 100,000 poses uniform in the Table 2 region, leg lengths by inverse
kinematics, 80/10/10 train/validation/test; inputs and outputs scaled to [-1, 1]; float64. Phase 1, Adam with
a decaying learning rate on mini-batches. Phase 2, Levenberg-Marquardt (as MATLAB's trainlm): Gauss-Newton
steps ``(J^T J + mu I) d = -J^T r`` on a random subset of the training set (redrawn every few steps, so the
dense 2,675 x 2,675 system stays cheap), ``mu`` shrunk on success and grown on failure. Phase 3, the same
Levenberg-Marquardt step on the whole training set, solved by conjugate gradients preconditioned with the subset
matrix (``full_batch_levenberg_marquardt``): phase 2 stalls at the loss where a step that helps its subset hurts
the rest, phase 3 does not; ``--tail-threshold`` makes phase 3 weighted least squares that leans on the largest
residuals (they sit at the region's corners). A checkpoint is written every 30 s; ``--resume`` continues from
it, ``--init-from`` starts from a model file's weights (its recipe is kept under ``initialised_from``).
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

from pm5dof_fk.network import PAPER_HIDDEN, Dataset, Normalisation, region_part, training_data
from pm5dof_fk.table3 import accuracy

from .torch_network import numpy_from_torch, torch_network


def _torch():
    import torch

    torch.set_default_dtype(torch.float64)
    return torch


class Trainer:
    def __init__(self, mechanism, samples=100_000, seed=1, hidden=PAPER_HIDDEN, threads=2, margin=0.0):
        self.torch = torch = _torch()
        torch.set_num_threads(threads)
        torch.manual_seed(seed)
        self.mechanism = mechanism
        self.seed, self.hidden, self.samples, self.margin = seed, tuple(hidden), samples, float(margin)
        self.train, self.validation, self.test = training_data(mechanism, samples, seed, margin)
        # scaled on the region's samples, so that a margin does not change what the network's inputs mean
        self.net = torch_network(self.hidden)
        self.set_normalisation(Normalisation.fit(region_part(mechanism, self.train), mechanism.limits.lower,
                                                 mechanism.limits.upper))
        self.history: list[dict] = []
        self.adam_seconds = 0.0
        self.lm_seconds = 0.0
        self.full_lm_seconds = 0.0
        self.mu = 1e-3
        self.full_mu = 1e-6
        self.initialised_from = None  # the recipe of the model file training started from, if any
        self.calls: list[dict] = []  # each training command's options and where its history starts (the recipe)
        self.tail_weights = None  # the last weighted phase-3 call's per-residual weights (for --tail-accumulate)

    @classmethod
    def from_model_file(cls, path, mechanism, threads=2):
        """A trainer on a model file's own data (its recipe's samples, seed, hidden layers and margin) started
        from its weights; returns (trainer, network, info) as ``load_model`` gives them (path None: the shipped
        model)."""
        from pm5dof_fk.model_file import load_model

        network, info = load_model(path, mechanism)
        recipe = info["recipe"]
        trainer = cls(mechanism, recipe["samples"], recipe["seed"], recipe["hidden"], threads,
                      recipe.get("margin", 0.0))
        trainer.initialise_from(network)
        return trainer, network, info

    def set_normalisation(self, norm: Normalisation) -> None:
        self.norm = norm
        self.x, self.y = self.scaled(self.train)

    def scaled(self, dataset: Dataset):
        """A data set as the network sees it under this trainer's normalisation: (inputs, outputs) tensors."""
        norm = self.norm
        return (self.torch.tensor((dataset.lengths - np.asarray(norm.input_offset)) / np.asarray(norm.input_scale)),
                self.torch.tensor((dataset.poses - np.asarray(norm.output_offset)) / np.asarray(norm.output_scale)))

    def region_test(self) -> Dataset:
        """The test split's poses inside the configured region (all of them without a margin)."""
        return region_part(self.mechanism, self.test)

    # ------------------------------------------------------------------ checkpoints
    def state(self) -> dict:
        return {"net": self.net.state_dict(), "history": self.history, "adam_seconds": self.adam_seconds,
                "lm_seconds": self.lm_seconds, "mu": self.mu, "full_lm_seconds": self.full_lm_seconds,
                "full_mu": self.full_mu, "initialised_from": self.initialised_from, "seed": self.seed,
                "hidden": self.hidden,
                "samples": self.samples, "margin": self.margin, "normalisation": self.norm.as_dict(),
                "tail_weights": self.tail_weights, "calls": self.calls}

    def load(self, state: dict) -> None:
        if (tuple(state["hidden"]) != self.hidden or state["seed"] != self.seed or state["samples"] != self.samples
                or state.get("margin", 0.0) != self.margin):
            raise ValueError("the checkpoint was trained with other settings (hidden, seed, samples, margin); "
                             "start without --resume or pass the same settings")
        self.net.load_state_dict(state["net"])
        if "normalisation" in state:
            self.set_normalisation(Normalisation(**{k: np.asarray(v) for k, v in state["normalisation"].items()}))
        self.history, self.adam_seconds, self.lm_seconds, self.mu = (state["history"], state["adam_seconds"],
                                                                     state["lm_seconds"], state["mu"])
        self.full_lm_seconds = state.get("full_lm_seconds", 0.0)
        self.full_mu = state.get("full_mu", 1e-6)
        self.initialised_from = state.get("initialised_from")
        self.tail_weights = state.get("tail_weights")
        self.calls = state.get("calls", [])

    def initialise_from(self, network, widen: bool = False, widen_noise: float = 1e-4) -> None:
        """Start from the weights of a model file's network (same architecture), e.g. the shipped one.

        ``widen``: this trainer's hidden layers may be wider than the file's (as many, none narrower), widened
        as Net2Net's WiderNet does (Chen, Goodfellow & Shlens 2016): each new unit copies a unit of its layer
        (drawn with the trainer's seed) and the copies share that unit's outgoing weights, so the network
        computes the file's function. Each group of copies gets incoming weights perturbed by zero-sum noise of
        ``widen_noise`` times the row's RMS, which breaks their symmetry and, the outgoing weights being equal,
        changes the function only to second order. (New units with zero outgoing weights instead have zero
        Jacobian columns for their incoming weights: Levenberg-Marquardt's diagonal scaling is singular there.)"""
        torch = self.torch
        linear = [layer for layer in self.net if hasattr(layer, "weight")]
        shapes = [tuple(layer.weight.shape) for layer in linear]
        given = [w.shape for w in network.weights]
        fits = (len(shapes) == len(given)
                and all(new[0] >= old[0] and new[1] >= old[1] for new, old in zip(shapes, given, strict=True))
                and shapes[-1][0] == given[-1][0] and shapes[0][1] == given[0][1])
        if shapes != given and not (widen and fits):
            advice = ("" if widen else "; to train a wider network from these weights pass widen (--widen)")
            raise ValueError(f"the model's layers {given} do not match {shapes}"
                             + (" (widening needs as many layers, none narrower)" if widen else advice))
        weights = [np.array(w, dtype=float) for w in network.weights]
        biases = [np.array(b, dtype=float) for b in network.biases]
        rng = np.random.default_rng(self.seed)
        for i in range(len(weights) - 1):  # hidden layer i: rows of weights[i], columns of weights[i + 1]
            old, width = weights[i].shape[0], shapes[i][0]
            source = np.concatenate([np.arange(old), rng.integers(0, old, width - old)])
            incoming, bias = weights[i][source], biases[i][source]
            copies = np.bincount(source, minlength=old)
            for unit in np.flatnonzero(copies > 1):
                group = np.flatnonzero(source == unit)
                noise = rng.normal(0.0, 1.0, (len(group), incoming.shape[1]))
                noise -= noise.mean(axis=0)  # zero-sum: the group's first-order change cancels
                incoming[group] += widen_noise * np.sqrt(np.mean(incoming[unit] ** 2)) * noise
            weights[i], biases[i] = incoming, bias
            weights[i + 1] = weights[i + 1][:, source] / copies[source]
        with torch.no_grad():
            for layer, weight, bias in zip(linear, weights, biases, strict=True):
                layer.weight.copy_(torch.tensor(weight))
                layer.bias.copy_(torch.tensor(bias))
        self.set_normalisation(network.norm)  # the weights mean what they meant in their file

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

    # ------------------------------------------------------------------ phase 3: full-batch LM by preconditioned CG
    def subset_normal_matrix(self, index, weights=None):
        """Phase 3's preconditioner: ``J_s^T J_s`` over the samples ``index``, scaled to the whole training set
        (times N / n), with its diagonal (+1e-12, the damping's D); ``weights`` per residual (flattened n x 5)."""
        jacobian = self._jacobian(self.x[index])
        if weights is not None:
            jacobian *= weights.view(-1, 5)[index].reshape(-1, 1).sqrt()
        approximate = (jacobian.T @ jacobian) * (len(self.x) / len(index))
        return approximate, self.torch.diagonal(approximate).clone() + 1e-12

    def full_batch_levenberg_marquardt(self, seconds: float, progress=None, preconditioner_subset=4000,
                                       refresh=10, cg_iterations=25, cg_tolerance=1e-3, tail_threshold=0.0,
                                       tail_power=2.0, cg_precision="float64", max_steps=None,
                                       accumulate_tails=False, keep_tails=False, output_weights=None,
                                       tail_exponent=1.0, geodesic_acceleration=False,
                                       acceleration_limit=0.75, tail_neighbours=0) -> None:
        """Levenberg-Marquardt on the whole training set, each step solved by preconditioned CG, until the
        phase's total ``seconds`` (or ``max_steps`` steps of this call, accepted or not) are spent.

        The step solves ``(J^T J + mu D) d = -J^T r`` over all 80,000 samples without forming J: conjugate
        gradients need only products ``J^T (J v)`` (``linearisation.Linearisation``, ~0.1 s each). The
        preconditioner is the subset matrix of phase 2 scaled to the full set, ``(N/n) J_s^T J_s + mu D``, with
        D its diagonal, Cholesky-factored, refreshed every ``refresh`` steps. ``mu`` follows the gain ratio
        (Nielsen): shrunk by up to 3 when the linear model predicted the reduction well, doubled (then 4x,
        8x...) on a rejected step. Unlike phase 2 every accepted step lowers the full training loss, so there
        is no subset-overfitting floor.

        ``tail_threshold`` > 0 minimises a weighted sum instead: residuals beyond ``tail_threshold`` times their
        output's RMS weigh ``(|e| / (tail_threshold rms))^tail_power`` (``linearisation.tail_weights``, set from
        the errors at the start of the call), which trades some MSE for smaller largest errors (those sit at the
        region's corners, where plain least squares hardly looks). The history records the plain MSE either way.
        ``accumulate_tails`` multiplies these weights into the previous weighted call's (kept in the
        checkpoint), as Lawson's iteration for the smallest largest error does: a point that was in the tails
        keeps its weight when the fit has pulled it in, so the tails do not grow back. ``keep_tails`` goes on
        with the previous weighted call's weights unchanged (the same objective; ``tail_threshold`` unused);
        with ``tail_exponent`` e != 1 it goes on with them raised to the power e instead (0 < e < 1 softens them,
        towards plain least squares: a lower MSE for larger largest errors); the stored weights stay as they were.

        ``output_weights`` (five positive factors, x y z alpha beta) multiply every residual of an output
        coordinate, on top of the tail weights if any: they move the fit's effort between the outputs, e.g.
        towards those furthest from their target. They are not part of the stored tail weights (a later call
        with ``keep_tails`` or ``accumulate_tails`` starts from the tail weights alone).

        ``tail_neighbours`` k > 1 sets the fresh weights (``tail_threshold`` > 0) from each sample's squared errors
        averaged over its k nearest training poses (``linearisation.tail_weights``): the weight follows the region
        where the errors are large rather than the training poses that happen to lie there.

        ``cg_precision="float32"`` takes CG's ``J^T J v`` products in single precision (about half the time of
        the float64 ones, ``src/pm5dof_fk_training/benchmarks/fk_training_products.py``); the residuals, the
        gradient, the step's trial and its acceptance stay float64, so every accepted step still lowers the float64
        loss. The products only steer CG: they agree with float64 ones to ~1e-7 relative, far inside CG's tolerance.

        ``geodesic_acceleration`` adds Transtrum and Sethna's second-order correction to each step (Transtrum &
        Sethna 2012, "Improvements to the Levenberg-Marquardt algorithm for nonlinear least-squares
        minimization"): with v the LM step, the residuals' second derivative along it ``r_vv`` (one more forward
        pass, ``Linearisation.second_directional_derivative``) gives the acceleration ``a`` from the same damped
        system, ``(J^T J + mu D) a = -J^T r_vv`` (a second CG solve), and the step taken is ``v + a / 2``: it
        follows the curve of the valley instead of its tangent, so smaller ``mu`` (longer steps) are accepted. A
        step whose ``2 |a| / |v|`` exceeds ``acceleration_limit`` (their alpha, 0.75) is rejected like one that
        raises the loss (the expansion is not to be trusted there). Each step costs about twice the products.
        """
        torch = self.torch
        from torch.nn.utils import parameters_to_vector, vector_to_parameters

        from .linearisation import Linearisation, layer_shapes

        output_weights = self._check_full_lm_arguments(cg_precision, accumulate_tails, keep_tails, tail_threshold,
                                                       output_weights, tail_exponent, acceleration_limit,
                                                       tail_neighbours)
        generator = torch.Generator().manual_seed(self.seed + 7 + len(self.history))
        shapes = layer_shapes(self.net)
        theta = parameters_to_vector(self.net.parameters()).detach().clone()
        start = time.monotonic()
        step = 0
        weights, weighted = self._full_lm_weights(theta, shapes, tail_threshold, tail_power, tail_neighbours,
                                                  accumulate_tails, keep_tails, tail_exponent)
        phase = _full_lm_phase(keep_tails, tail_exponent, accumulate_tails, weighted, tail_neighbours,
                               geodesic_acceleration, output_weights is not None)
        if output_weights is not None:  # on top of the tail weights, not stored with them; a stage of its own
            weights = (torch.ones_like(self.y) if weights is None else weights.view_as(self.y)) * output_weights
            weights = weights.reshape(-1)
            weighted = True
        low = getattr(torch, cg_precision)
        if low != self.x.dtype:  # the data and the weights once, in the products' precision
            x_low, y_low = self.x.to(low), self.y.to(low)
            weights_low = None if weights is None else weights.to(low)
        taken = 0
        while self.full_lm_seconds < seconds and (max_steps is None or taken < max_steps):
            taken += 1
            if step % refresh == 0:
                vector_to_parameters(theta, self.net.parameters())
                index = torch.randperm(len(self.x), generator=generator)[:preconditioner_subset]
                approximate, diagonal = self.subset_normal_matrix(index, weights if weighted else None)
            linear = Linearisation(theta, shapes, self.x, self.y, weights)
            gradient = linear.vjp(linear.residual)
            current = float(linear.residual @ linear.residual)
            products = linear if low == theta.dtype else Linearisation(theta.to(low), shapes, x_low, y_low,
                                                                        weights_low)

            def normal_product(v, products=products, diagonal=diagonal):
                return products.normal_product(v.to(low)).to(v.dtype) + self.full_mu * diagonal * v

            improved = False
            growth = 2.0
            for _ in range(8):
                factor = torch.linalg.cholesky(approximate + self.full_mu * torch.diag(diagonal))
                delta = _preconditioned_cg(normal_product, -gradient, factor, cg_iterations, cg_tolerance)
                if geodesic_acceleration:
                    with torch.no_grad():
                        curvature = linear.second_directional_derivative(theta, delta)
                    acceleration = _preconditioned_cg(normal_product, -linear.vjp(curvature), factor, cg_iterations,
                                                      cg_tolerance)
                    if 2 * float(acceleration.norm()) > acceleration_limit * float(delta.norm()):
                        self.full_mu = min(self.full_mu * growth, 1e10)  # rejected: too curved to trust
                        growth *= 2
                        continue
                    delta = delta + acceleration / 2
                with torch.no_grad():
                    trial = linear.residual_at(theta + delta)
                    change = linear.jvp(delta)
                trial_sum = float(trial @ trial)
                actual = current - trial_sum
                predicted = -2 * float(gradient @ delta) - float(change @ change)  # of |r|^2 by the linear model
                if actual > 0:
                    theta = theta + delta
                    current = trial_sum
                    # Nielsen's update: shrink mu by up to 3 when the linear model predicted the reduction well
                    ratio = actual / predicted if predicted > 0 else 0.0
                    self.full_mu = max(self.full_mu * max(1 / 3, 1 - (2 * ratio - 1) ** 3), 1e-10)
                    improved = True
                    break
                self.full_mu = min(self.full_mu * growth, 1e10)
                growth *= 2
            step += 1
            if not improved:
                step = refresh * (step // refresh + 1)  # stuck: refresh the preconditioner
            vector_to_parameters(theta, self.net.parameters())
            self.full_lm_seconds += time.monotonic() - start
            start = time.monotonic()
            # the training loss at the new weights: the accepted trial's residual is exactly that (unweighted)
            loss = float(((trial if improved else linear.residual) ** 2 / weights).sum()) if weighted else current
            self.history.append({"phase": phase, "seconds": self.full_lm_seconds,
                                 "loss": loss / linear.residual.numel(), "mu": self.full_mu})
            if progress:
                progress(self.history[-1])

    def _check_full_lm_arguments(self, cg_precision, accumulate_tails, keep_tails, tail_threshold, output_weights,
                                 tail_exponent, acceleration_limit, tail_neighbours):
        """Phase 3's arguments checked before anything changes (ValueError saying which and why); the output
        weights as a tensor."""
        torch = self.torch
        if cg_precision not in ("float64", "float32"):
            raise ValueError(f"cg_precision must be 'float64' or 'float32', got {cg_precision!r}")
        if accumulate_tails and keep_tails:
            raise ValueError("accumulate_tails and keep_tails exclude each other: multiply new weights in, or keep "
                             "the earlier ones as they are")
        if accumulate_tails and (tail_threshold <= 0 or self.tail_weights is None):
            raise ValueError("accumulate_tails needs tail_threshold > 0 and the weights of an earlier weighted call "
                             "(none in this trainer or its checkpoint): run one weighted call without it first")
        if output_weights is not None:
            output_weights = torch.as_tensor(output_weights, dtype=self.y.dtype)
            if output_weights.shape != (self.y.shape[1],) or not bool(torch.all(torch.isfinite(output_weights)
                                                                                    & (output_weights > 0))):
                raise ValueError(f"output_weights must be {self.y.shape[1]} positive finite factors (x, y, z, "
                                 f"alpha, beta), got {output_weights.tolist()}")
        if not (math.isfinite(tail_exponent) and tail_exponent > 0):
            raise ValueError(f"tail_exponent must be a positive number, got {tail_exponent} (for plain least "
                             "squares run without tail weights)")
        if not (math.isfinite(acceleration_limit) and acceleration_limit > 0):
            raise ValueError(f"acceleration_limit must be a positive number, got {acceleration_limit}")
        if tail_neighbours and (tail_neighbours < 2 or tail_threshold <= 0 or keep_tails):
            raise ValueError(f"tail_neighbours must be 0 or at least 2 and goes with fresh weights "
                             f"(tail_threshold > 0, keep_tails off), got {tail_neighbours}")
        if tail_exponent != 1.0 and not keep_tails:
            raise ValueError("tail_exponent applies to kept weights: pass keep_tails=True with it")
        if keep_tails and self.tail_weights is None:
            raise ValueError("keep_tails needs the weights of an earlier weighted call (none in this trainer or its "
                             "checkpoint): run one weighted call (tail_threshold > 0) first")
        return output_weights

    def _full_lm_weights(self, theta, shapes, tail_threshold, tail_power, tail_neighbours, accumulate_tails,
                         keep_tails, tail_exponent):
        """Phase 3's tail weights for the whole call (None: plain least squares) and whether the objective is
        weighted; fresh ones are stored in ``self.tail_weights`` (the checkpoint keeps them)."""
        torch = self.torch
        from .linearisation import outputs, tail_weights

        # one weighted objective for the whole call: renewing the weights as the errors move makes the fit chase
        # its own tails
        weighted = tail_threshold > 0 or keep_tails
        if keep_tails:
            # softened for this call only, like output_weights: a resumed run with the same options then goes
            # on with the same objective instead of softening twice
            weights = self.tail_weights if tail_exponent == 1.0 else self.tail_weights ** tail_exponent
        elif weighted:
            with torch.no_grad():
                weights = tail_weights(outputs(theta, shapes, self.x) - self.y, tail_threshold, tail_power,
                                       self.y, tail_neighbours)
            if accumulate_tails:
                weights = weights * self.tail_weights
            self.tail_weights = weights
        else:
            weights = None
        return weights, weighted

    def numpy_network(self):
        return numpy_from_torch(self.net, self.norm)


def _full_lm_phase(keep_tails, tail_exponent, accumulate_tails, weighted, tail_neighbours, geodesic_acceleration,
                   output_weighted) -> str:
    """The name of a phase-3 call's stage in the history: its objective and its options."""
    phase = ("full_lm_tails_softened" if keep_tails and tail_exponent != 1.0
             else "full_lm_tails_kept" if keep_tails else "full_lm_tails_accumulated" if accumulate_tails
             else "full_lm_tails" if weighted else "full_lm")
    if tail_neighbours:
        phase += "_smoothed"
    if geodesic_acceleration:
        phase += "_accelerated"
    if output_weighted:
        phase += "_outputs_weighted"
    return phase


def _stages(history, starts=()) -> list[dict]:
    """What each phase bought: its seconds, its steps and the training loss at its end (the recipe's record).
    A stage ends where the phase changes or where a training command started (``starts``, history indices), so
    two commands of the same phase with other options stay two stages."""
    stages: list[dict] = []
    starts = set(starts)
    for index, entry in enumerate(history):
        if not stages or stages[-1]["phase"] != entry["phase"] or index in starts:
            stages.append({"phase": entry["phase"], "seconds": 0.0, "steps": 0, "loss": entry["loss"]})
        stages[-1]["seconds"], stages[-1]["loss"] = entry["seconds"], entry["loss"]
        stages[-1]["steps"] += 1
    return stages


def _preconditioned_cg(product, rhs, cholesky_factor, iterations, tolerance):
    """Solve ``A d = rhs`` (A symmetric positive definite, given by ``product``) by CG preconditioned with the
    Cholesky factor of an approximation of A; stops at ``tolerance`` relative residual."""
    import torch

    def precondition(v):
        return torch.cholesky_solve(v.unsqueeze(1), cholesky_factor).squeeze(1)

    solution = torch.zeros_like(rhs)
    residual = rhs.clone()
    z = precondition(residual)
    direction = z.clone()
    rz = residual @ z
    initial = float(residual.norm())
    for _ in range(iterations):
        product_direction = product(direction)
        step = rz / (direction @ product_direction)
        solution += step * direction
        residual -= step * product_direction
        if float(residual.norm()) <= tolerance * initial:
            break
        z = precondition(residual)
        rz_next = residual @ z
        direction = z + (rz_next / rz) * direction
        rz = rz_next
    return solution


def parse_args(argv):
    """The command's options, each checked (``parser.error`` says what is wrong with one)."""
    parser = argparse.ArgumentParser(prog="python -m pm5dof_fk_training.training", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", type=Path, required=True, help="the model file to write")
    parser.add_argument("--adam-minutes", type=float, default=5.0)
    parser.add_argument("--lm-minutes", type=float, default=30.0,
                        help="phase 2: Levenberg-Marquardt on 4000-sample subsets")
    parser.add_argument("--full-lm-minutes", type=float, default=0.0,
                        help="phase 3: Levenberg-Marquardt on the whole training set (preconditioned CG)")
    parser.add_argument("--cg-iterations", type=int, default=25, help="phase 3: CG iterations per step at most")
    parser.add_argument("--preconditioner-subset", type=int, default=4000,
                        help="phase 3: samples of the preconditioner matrix")
    parser.add_argument("--refresh", type=int, default=10, help="phase 3: steps between preconditioner rebuilds")
    parser.add_argument("--tail-threshold", type=float, default=0.0,
                        help="phase 3: weigh residuals beyond this many RMS of their output by "
                             "(|e| / (threshold rms))^power, for smaller largest errors; 0: plain least squares")
    parser.add_argument("--tail-power", type=float, default=2.0, help="phase 3: the power of --tail-threshold")
    parser.add_argument("--tail-neighbours", type=int, default=0, metavar="K",
                        help="phase 3: with --tail-threshold, weigh each sample by its squared errors averaged over "
                             "its K nearest training poses (a smooth weight over the region; 0: its own errors)")
    parser.add_argument("--tail-accumulate", action="store_true",
                        help="phase 3: multiply the new tail weights into the previous weighted call's (kept in "
                             "the checkpoint; Lawson's iteration), so that pulled-in tails keep their weight")
    parser.add_argument("--tail-keep", action="store_true",
                        help="phase 3: go on with the previous weighted call's weights as they are (from the "
                             "checkpoint; the same objective, no new weights)")
    parser.add_argument("--tail-exponent", type=float, default=1.0,
                        help="phase 3, with --tail-keep: raise the kept weights to this power first (0 < E < 1 "
                             "softens them towards plain least squares: lower MSE, larger largest errors)")
    parser.add_argument("--cg-precision", choices=("float64", "float32"), default="float64",
                        help="phase 3: precision of CG's J^T J v products (float32: about twice as fast; the "
                             "step's trial and acceptance stay float64)")
    parser.add_argument("--geodesic-acceleration", action="store_true",
                        help="phase 3: add Transtrum and Sethna's geodesic acceleration to each step (a second CG "
                             "solve a step; longer steps along curved valleys are accepted)")
    parser.add_argument("--output-weights", type=float, nargs=5, metavar=("X", "Y", "Z", "ALPHA", "BETA"),
                        help="phase 3: factors on each output's residuals (on top of the tail weights), to move "
                             "the fit's effort towards the outputs furthest from their target; default: all 1")
    parser.add_argument("--full-lm-steps", type=int,
                        help="phase 3: stop after this many steps even if minutes remain (a rerun then repeats "
                             "the same arithmetic)")
    parser.add_argument("--samples", type=int, default=100_000)
    parser.add_argument("--margin", type=float, default=0.0,
                        help="draw the training poses from the region widened by this fraction of its width on "
                             "every side (the fit's largest errors sit at the edges of what it was trained on)")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--hidden", type=int, nargs="+", default=list(PAPER_HIDDEN))
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--resume", action="store_true", help="continue from OUT.checkpoint")
    parser.add_argument("--status-every", type=float, default=60.0, metavar="SECONDS",
                        help="without a terminal (the progress bar off, e.g. under nohup): a status line on stderr "
                             "this often")
    parser.add_argument("--widen", action="store_true",
                        help="with --init-from: --hidden may be wider than the file's layers (as many); each new "
                             "unit copies one of its layer (Net2Net), so training starts from the file's function")
    parser.add_argument("--init-from", type=Path,
                        help="start from the weights of this model file (e.g. the shipped one) instead of at random")
    parser.add_argument("--tail-weights-from", type=Path, metavar="NPZ",
                        help="phase 3: the tail weights of an earlier weighted run (the NAME.tails.npz the command "
                             "writes beside its model file), for --tail-keep / --tail-accumulate after --init-from")
    args = parser.parse_args(argv)
    if not 0.0 <= args.margin <= 0.5:
        parser.error(f"--margin must be in [0, 0.5], got {args.margin}")
    if args.tail_keep and args.tail_accumulate:
        parser.error("--tail-keep and --tail-accumulate exclude each other")
    if args.tail_exponent != 1.0 and not args.tail_keep:
        parser.error("--tail-exponent applies to the kept weights: pass --tail-keep with it")
    if not (math.isfinite(args.tail_exponent) and args.tail_exponent > 0):
        parser.error(f"--tail-exponent must be a positive number, got {args.tail_exponent} (for plain least "
                     "squares leave out --tail-keep)")
    if args.widen and not args.init_from:
        parser.error("--widen goes with --init-from (the file whose network is widened to --hidden)")
    if args.tail_weights_from and args.resume:
        parser.error("--tail-weights-from: with --resume the checkpoint's own tail weights are used; pass one of them")
    if args.tail_weights_from and not (args.tail_keep or args.tail_accumulate):
        parser.error("--tail-weights-from: the weights are used by --tail-keep or --tail-accumulate only; without "
                     "one of them the run would set its weights afresh and ignore the file")
    if args.tail_neighbours and (args.tail_neighbours < 2 or args.tail_threshold <= 0 or args.tail_keep):
        parser.error(f"--tail-neighbours must be 0 or at least 2 and needs --tail-threshold > 0 (fresh weights, not "
                     f"--tail-keep), got {args.tail_neighbours}")
    if args.tail_accumulate and args.tail_threshold <= 0:
        parser.error("--tail-accumulate needs --tail-threshold > 0 (the weights it multiplies)")
    if args.output_weights is not None and not all(math.isfinite(w) and w > 0 for w in args.output_weights):
        parser.error(f"--output-weights must be five positive factors, got {args.output_weights}")
    if not args.status_every >= 0:
        parser.error(f"--status-every must be >= 0 seconds, got {args.status_every}")
    if args.full_lm_steps is not None and args.full_lm_steps < 1:
        parser.error(f"--full-lm-steps must be a positive number of steps, got {args.full_lm_steps}")
    if args.tail_threshold < 0 or args.tail_power <= 0:
        parser.error(f"--tail-threshold must be >= 0 (0: plain least squares) and --tail-power > 0, got "
                     f"{args.tail_threshold} and {args.tail_power}")
    return args


def start_trainer(args, torch):
    """The trainer the options ask for: resumed from the checkpoint, started from a model file's weights or at
    random, with the tail weights of an earlier run; (trainer, None), or (None, the error line) when an option's
    file cannot serve."""
    from pm5dof_plant import Mechanism

    trainer = Trainer(Mechanism.from_config(), args.samples, args.seed, args.hidden, args.threads, args.margin)
    checkpoint = args.out.with_suffix(".checkpoint")
    if args.resume:
        if not checkpoint.exists():
            return None, f"error: --resume: no checkpoint at {checkpoint}"
        trainer.load(torch.load(checkpoint, weights_only=False))
    elif args.init_from:
        from pm5dof_fk.model_file import load_model

        initial, initial_info = load_model(args.init_from, trainer.mechanism)
        try:
            trainer.initialise_from(initial, widen=args.widen)
        except ValueError as exc:
            return None, f"error: --init-from {args.init_from}: {exc}"
        trainer.initialised_from = {"file": args.init_from.name, "recipe": initial_info.get("recipe"),
                                    "widened": [w.shape[0] for w in initial.weights[:-1]] != list(args.hidden)}
    if args.tail_weights_from:
        from .tail_file import TailFileError, load_tail_weights

        try:
            trainer.tail_weights = torch.tensor(load_tail_weights(args.tail_weights_from, trainer))
        except TailFileError as exc:
            return None, f"error: --tail-weights-from: {exc}"
    if (args.tail_accumulate or args.tail_keep) and trainer.tail_weights is None:
        option = "--tail-accumulate" if args.tail_accumulate else "--tail-keep"
        return None, (f"error: {option}: no tail weights in the checkpoint; they come from an earlier weighted run "
                      "(--tail-threshold, without --tail-accumulate) of this checkpoint: pass --resume, or "
                      "--tail-weights-from the NAME.tails.npz of that run")
    return trainer, None


def train(trainer, args, torch) -> None:
    """The three phases for the minutes the options give, with a progress bar (or status lines without a
    terminal) and the checkpoint saved every 30 s."""
    from tqdm import tqdm

    checkpoint = args.out.with_suffix(".checkpoint")
    args.out.parent.mkdir(parents=True, exist_ok=True)  # the checkpoint goes there from the first minute
    # this command in the recipe: its options and where its part of the history starts
    trainer.calls.append({"history_start": len(trainer.history),
                          "options": {key: (str(value) if isinstance(value, Path) else value)
                                      for key, value in sorted(vars(args).items())
                                      if key not in ("out", "threads", "status_every")}})
    total = 60 * (args.adam_minutes + args.lm_minutes + args.full_lm_minutes)
    bar = tqdm(total=round(total), unit="s", desc="training", file=sys.stderr, mininterval=5, disable=None)
    last_save = [time.monotonic()]
    last_status = [-math.inf]

    def progress(entry):
        spent = trainer.adam_seconds + trainer.lm_seconds + trainer.full_lm_seconds
        bar.n = round(spent)
        bar.set_postfix(phase=entry["phase"], loss=f"{entry['loss']:.3e}")
        bar.refresh()
        if bar.disable and time.monotonic() - last_status[0] >= args.status_every:  # no terminal: plain lines
            mu = f", mu {entry['mu']:.2e}" if "mu" in entry else ""
            print(f"training: {spent:.0f} of {total:.0f} s, {entry['phase']}, loss {entry['loss']:.4e}{mu}",
                  file=sys.stderr, flush=True)
            last_status[0] = time.monotonic()
        if time.monotonic() - last_save[0] > 30:
            torch.save(trainer.state(), checkpoint)
            last_save[0] = time.monotonic()

    trainer.adam(60 * args.adam_minutes, progress)
    trainer.levenberg_marquardt(60 * args.lm_minutes, progress)
    trainer.full_batch_levenberg_marquardt(60 * args.full_lm_minutes, progress, args.preconditioner_subset,
                                           args.refresh, args.cg_iterations, tail_threshold=args.tail_threshold,
                                           tail_power=args.tail_power, cg_precision=args.cg_precision,
                                           max_steps=args.full_lm_steps, accumulate_tails=args.tail_accumulate,
                                           keep_tails=args.tail_keep, output_weights=args.output_weights,
                                           tail_exponent=args.tail_exponent,
                                           geodesic_acceleration=args.geodesic_acceleration,
                                           tail_neighbours=args.tail_neighbours)
    bar.close()


def write_results(trainer, args, torch) -> None:
    """The checkpoint, the model file with its recipe and test-set accuracy, and the tail weights if any."""
    from pm5dof_fk.model_file import save_model

    checkpoint = args.out.with_suffix(".checkpoint")
    torch.save(trainer.state(), checkpoint)
    network = trainer.numpy_network()
    # each command's phase-3 options are in "calls" (files written by earlier versions also carry a "full_lm" entry:
    # the last command's options alone, which misdescribed files continued with other options)
    recipe = {"samples": args.samples, "split": [0.8, 0.1, 0.1], "seed": args.seed, "margin": args.margin,
              "hidden": list(args.hidden),
              "activation": "tanh", "dtype": "float64", "adam_seconds": trainer.adam_seconds,
              "lm_seconds": trainer.lm_seconds, "lm_subset": 4000, "full_lm_seconds": trainer.full_lm_seconds,
              "final_loss": trainer.loss(),
              "stages": _stages(trainer.history, [c["history_start"] for c in trainer.calls]),
              "calls": trainer.calls}
    if trainer.initialised_from:
        recipe["initialised_from"] = trainer.initialised_from
    test = accuracy(network, trainer.region_test(), trainer.mechanism)
    save_model(args.out, network, trainer.mechanism, recipe, {"test": test})
    if trainer.tail_weights is not None:
        from .tail_file import save_tail_weights, tails_path

        stored = save_tail_weights(tails_path(args.out), trainer.tail_weights.numpy(), trainer)
        print(f"wrote {tails_path(args.out)} (tail weights, {stored} of {trainer.tail_weights.numel()} not 1; "
              "continue with --init-from and --tail-weights-from)")
    print(f"wrote {args.out}; test-set max errors: " + ", ".join(f"{k} {v['max']:.2e}" for k, v in test.items()))


def main(argv=None) -> int:
    """Train the network of section 5.1 (``python -m pm5dof_fk_training.training --out FILE``)."""
    args = parse_args(argv)
    torch = _torch()
    trainer, problem = start_trainer(args, torch)
    if trainer is None:
        print(problem, file=sys.stderr)
        return 2
    train(trainer, args, torch)
    write_results(trainer, args, torch)
    return 0


if __name__ == "__main__":
    sys.exit(main())
