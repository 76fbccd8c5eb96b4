"""Phase 3's tail weights in a file of their own, so that a weighted training run can be continued from a model
file on another machine or in another session (the checkpoint, which holds them too, is scratch).

The weights belong to one training set: one per residual of the training split (samples x 5, row-major), so the
file records which set (samples, seed, margin and a fingerprint of the scaled inputs and outputs) and loading
refuses weights of another. Most weights are 1 (residuals that were never in the tails), so the file keeps the others
only: their indices and values (float32; weights are factors of a least-squares objective, their 8th digit does
not matter).
"""
from __future__ import annotations

import zipfile
import zlib
from pathlib import Path

import numpy as np

FORMAT = "pm5dof-fk-tails/1"


class TailFileError(ValueError):
    """The tail-weights file is missing, damaged or belongs to another training set; the message says which."""


def tails_path(model_path) -> Path:
    """Where the training command writes the tail weights beside its model file: ``m.json`` -> ``m.tails.npz``."""
    return Path(model_path).with_suffix(".tails.npz")


def dataset_fingerprint(x, y) -> np.ndarray:
    """The training split as the trainer sees it (scaled inputs and outputs), in a few numbers compared with a
    tolerance (not a hash: the inverse kinematics may differ in the last bit between machines): its first 16 rows
    and its column sums and sums of squares."""
    both = np.hstack([np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)])
    return np.concatenate([both[:16].reshape(-1), both.sum(axis=0), (both ** 2).sum(axis=0)])


def save_tail_weights(path, weights, trainer) -> int:
    """Write ``weights`` (one per training residual) with the identity of ``trainer``'s training set; returns how
    many differ from 1 (the ones stored)."""
    values = np.asarray(weights, dtype=np.float64).reshape(-1)
    indices = np.flatnonzero(values != 1.0).astype(np.uint32)
    np.savez_compressed(path, format=FORMAT, count=values.size, indices=indices,
                        values=values[indices].astype(np.float32), samples=trainer.samples, seed=trainer.seed,
                        margin=trainer.margin,
                        fingerprint=dataset_fingerprint(trainer.x.numpy(), trainer.y.numpy()))
    return indices.size


def load_tail_weights(path, trainer) -> np.ndarray:
    """The weights of ``path`` as a float64 vector, after checking that they belong to ``trainer``'s training set."""
    path = Path(path)
    if not path.exists():
        raise TailFileError(f"{path}: no tail-weights file here (the training command writes one beside its model "
                            "file, NAME.tails.npz, after a weighted phase-3 run)")
    try:
        with np.load(path, allow_pickle=False) as body:
            fields = {key: body[key] for key in body.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, zlib.error) as exc:
        raise TailFileError(f"{path}: not a readable tail-weights file ({exc})") from exc
    if str(fields.get("format")) != FORMAT:
        raise TailFileError(f"{path}: format {fields.get('format')!r}, expected {FORMAT!r}")
    missing = {"count", "indices", "values", "samples", "seed", "margin", "fingerprint"} - fields.keys()
    if missing:
        raise TailFileError(f"{path}: damaged tail-weights file (no {', '.join(sorted(missing))})")
    expected_count = trainer.x.shape[0] * 5
    recorded = (int(fields["samples"]), int(fields["seed"]), float(fields["margin"]))
    if recorded != (trainer.samples, trainer.seed, trainer.margin) or int(fields["count"]) != expected_count:
        raise TailFileError(f"{path}: weights of the training set of samples, seed, margin = {recorded}, "
                            f"{int(fields['count'])} residuals; this run's is "
                            f"{(trainer.samples, trainer.seed, trainer.margin)}, "
                            f"{expected_count}: pass the same --samples, --seed and --margin")
    fingerprint = dataset_fingerprint(trainer.x.numpy(), trainer.y.numpy())
    if fields["fingerprint"].shape != fingerprint.shape or not np.allclose(fields["fingerprint"], fingerprint,
                                                                           rtol=1e-9, atol=1e-9):
        raise TailFileError(f"{path}: the training set differs from the one these weights were computed on (same "
                            "samples and seed, but other data or normalisation: another mechanism, region or model "
                            "file); start the weights afresh with --tail-threshold instead")
    indices, values = fields["indices"].astype(np.int64), fields["values"].astype(np.float64)
    if indices.size != values.size or (indices.size and (indices.min() < 0 or indices.max() >= expected_count)) \
            or not np.all(np.isfinite(values) & (values > 0)):
        raise TailFileError(f"{path}: damaged tail-weights file (indices out of range or weights not positive)")
    weights = np.ones(expected_count)
    weights[indices] = values
    return weights
