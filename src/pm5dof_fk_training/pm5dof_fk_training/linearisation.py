"""The training network linearised at fixed weights: residuals and Jacobian products over a whole data set.

Full-batch Levenberg-Marquardt (``training.Trainer.full_batch_levenberg_marquardt``) solves each step by conjugate
gradients, which need only products with ``J`` (d residuals / d weights, never formed: 400,000 x 2,675 over the
training set). One forward pass keeps every linear layer's input ``a_l`` and every tanh's derivative
``s_l = 1 - tanh^2``; then

- ``J v``:   tangents forward, ``t_{l+1} = s_l * (t_l W_l^T + a_l V_l^T + v_bl)`` (the data do not move, t_0 = 0);
- ``J^T u``: the usual backward pass, ``dW_l = g_l^T a_l``, ``db_l = sum g_l``, ``g_{l-1} = (g_l W_l) * s_{l-1}``.

Each costs two matrix products a layer and no tanh, about half of what ``torch.func.jvp`` + ``vjp`` spend on the
same products (they recompute the forward pass each time;
``src/pm5dof_fk_training/benchmarks/fk_training_products.py``). The flat weight vector is ordered as
``torch.nn.utils.parameters_to_vector`` orders a ``Sequential`` of Linear/Tanh layers: each layer's weight
(row-major, out x in), then its bias.
"""
from __future__ import annotations

import numpy as np


def layer_shapes(net) -> list[tuple[int, int]]:
    """(out, in) of each linear layer of a Linear/Tanh ``Sequential``."""
    return [tuple(layer.weight.shape) for layer in net if hasattr(layer, "weight")]


def functional_model(net, x):
    """theta -> net(x) flattened, through ``torch.func.functional_call``: the autodiff reference (for
    ``torch.func.jvp`` / ``vjp``) that the hand-written passes are tested and timed against."""
    from torch.func import functional_call

    names = [n for n, _ in net.named_parameters()]
    sizes = [p.numel() for _, p in net.named_parameters()]
    shapes = [p.shape for _, p in net.named_parameters()]

    def model(theta):
        pieces = theta.split(sizes)
        weights = {n: c.view(s) for n, c, s in zip(names, pieces, shapes, strict=True)}
        return functional_call(net, weights, (x,)).reshape(-1)

    return model


def _split(theta, shapes):
    """The flat weight vector as [(W_0, b_0), (W_1, b_1), ...]."""
    sizes = [n for out, inp in shapes for n in (out * inp, out)]
    pieces = theta.split(sizes)
    return [(pieces[2 * i].view(out, inp), pieces[2 * i + 1]) for i, (out, inp) in enumerate(shapes)]


def outputs(theta, shapes, x):
    """The network's outputs at the flat weights ``theta`` (tanh after every layer but the last)."""
    import torch

    layers = _split(theta, shapes)
    h = x
    for i, (weight, bias) in enumerate(layers):
        h = torch.addmm(bias, h, weight.T)
        if i < len(layers) - 1:
            h = torch.tanh(h)
    return h


def tail_weights(errors, threshold: float, power: float, positions=None, neighbours: int = 0):
    """Per-residual weights that make least squares lean on the tails: 1 within ``threshold`` times the RMS of
    the residual's output coordinate, ``(|e| / (threshold rms))^power`` beyond (errors: n x 5; flattened like the
    residuals). ``threshold`` <= 0: all ones (plain least squares).

    With ``neighbours`` k > 1 and ``positions`` (n x d, the samples' poses, normalised) each squared error is
    replaced by the mean over the sample's k nearest samples (itself included; ``local_mean_squares``) before the
    weighting, so the weight is ``(local mean e^2 / (threshold rms)^2)^(power / 2)``: a smooth function of where
    the sample lies instead of a pin on the sample itself. The fresh poses with the largest errors lie where
    the training poses' local mean errors are large, not at training poses with large errors of their own."""
    import torch

    if threshold <= 0:
        return torch.ones(errors.numel(), dtype=errors.dtype)
    squares = errors.pow(2)
    mean_square = squares.mean(0)
    if neighbours > 1:
        if positions is None:
            raise ValueError("tail_weights: neighbours > 1 needs the samples' positions")
        squares = torch.as_tensor(local_mean_squares(squares.numpy(), np.asarray(positions), neighbours))
    return torch.clamp(squares / (threshold ** 2 * mean_square), min=1.0).pow(power / 2).reshape(-1)


def local_mean_squares(squares, positions, neighbours: int, at=None, workers: int = -1):
    """Each row of ``squares`` (n x m) averaged over the ``neighbours`` nearest rows of ``positions`` (n x d,
    Euclidean; the row itself included), by a k-d tree (scipy). With ``at`` (k x d): the means over the
    ``neighbours`` rows of ``positions`` nearest each of those points instead (k x m)."""
    from scipy.spatial import cKDTree

    squares, positions = np.asarray(squares), np.asarray(positions)
    if len(squares) != len(positions):
        raise ValueError(f"local_mean_squares: {len(squares)} rows of squares for {len(positions)} positions")
    if not 1 <= neighbours <= len(positions):
        raise ValueError(f"local_mean_squares: neighbours must be in [1, {len(positions)}], got {neighbours}")
    points = positions if at is None else np.asarray(at)
    _, index = cKDTree(positions).query(points, k=neighbours, workers=workers)
    return squares[index.reshape(len(points), neighbours)].mean(axis=1)


class Linearisation:
    """Residuals ``r = sqrt(w) (net(x) - y)`` (flattened row-major, n x 5 -> 5n; w the per-residual weights, all
    ones by default) and products with their Jacobian at the flat weights ``theta``."""

    def __init__(self, theta, shapes, x, y, weights=None):
        import torch

        self.shapes, self.x, self.y = shapes, x, y
        self.root_weights = None if weights is None else weights.sqrt()
        self.layers = [(w.detach(), b.detach()) for w, b in _split(theta.detach(), shapes)]
        self.inputs, self.derivatives = [], []
        h = x
        with torch.no_grad():
            for i, (weight, bias) in enumerate(self.layers):
                self.inputs.append(h)
                h = torch.addmm(bias, h, weight.T)
                if i < len(self.layers) - 1:
                    h = torch.tanh(h)
                    self.derivatives.append(1 - h * h)
            self.residual = self._weigh((h - y).reshape(-1))

    def _weigh(self, values):
        return values if self.root_weights is None else values * self.root_weights

    def residual_at(self, theta):
        """The (weighted) residuals at other weights, for the trial of a step."""
        return self._weigh((outputs(theta, self.shapes, self.x) - self.y).reshape(-1))

    def jvp(self, v):
        """``J v`` for a flat weight direction v (length 5n)."""
        import torch

        tangent = None
        for i, (direction, bias_direction) in enumerate(_split(v, self.shapes)):
            weight = self.layers[i][0]
            step = torch.addmm(bias_direction, self.inputs[i], direction.T)
            if tangent is not None:
                step.addmm_(tangent, weight.T)
            tangent = step * self.derivatives[i] if i < len(self.layers) - 1 else step
        return self._weigh(tangent.reshape(-1))

    def vjp(self, u):
        """``J^T u`` for u of length 5n (the gradient of ``|r|^2 / 2`` for u = r)."""
        import torch

        back = self._weigh(u).reshape(-1, self.shapes[-1][0])
        pieces = [None] * (2 * len(self.layers))
        for i in reversed(range(len(self.layers))):
            pieces[2 * i] = (back.T @ self.inputs[i]).reshape(-1)
            pieces[2 * i + 1] = back.sum(0)
            if i > 0:
                back = (back @ self.layers[i][0]) * self.derivatives[i - 1]
        return torch.cat(pieces)

    def normal_product(self, v):
        """``J^T J v``."""
        return self.vjp(self.jvp(v))

    def second_directional_derivative(self, theta, v, h: float = 0.1):
        """The (weighted) residuals' second derivative along v at ``theta``, ``r_vv = d^2/dt^2 r(theta + t v)``
        at t = 0, by a finite difference of the first: ``(2 / h) ((r(theta + h v) - r(theta)) / h - J v)``
        (one forward pass; Transtrum and Sethna's geodesic acceleration, h = 0.1 as they take it: v is a
        Levenberg-Marquardt step, so h v is a small move whose error is O(h) of the third derivative's)."""
        return (2.0 / h) * ((self.residual_at(theta + h * v) - self.residual) / h - self.jvp(v))
