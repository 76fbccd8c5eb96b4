"""The section 5.1 architecture as a torch module (float64) for training, and back to the numpy network."""
from __future__ import annotations

from pm5dof_fk.network import PAPER_HIDDEN, Normalisation, NumpyNetwork


def torch_network(hidden=PAPER_HIDDEN):
    """The same architecture as a torch module (float64), for training."""
    import torch

    layers, width = [], 5
    for size in hidden:
        layers += [torch.nn.Linear(width, size), torch.nn.Tanh()]
        width = size
    layers.append(torch.nn.Linear(width, 5))
    return torch.nn.Sequential(*layers).double()


def numpy_from_torch(module, normalisation: Normalisation) -> NumpyNetwork:
    linear = [layer for layer in module if hasattr(layer, "weight")]
    return NumpyNetwork([layer.weight.detach().cpu().numpy().copy() for layer in linear],
                        [layer.bias.detach().cpu().numpy().copy() for layer in linear], normalisation)
