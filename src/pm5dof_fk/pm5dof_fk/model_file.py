"""The shipped forward-kinematics model: weights, normalisation, data region, seed, recipe and accuracy in one
small JSON file (``src/pm5dof_fk/models/fk_dnn.json``), loaded without torch.

``load_model(path, mechanism)`` checks the file and says what is wrong: missing, not JSON, another format
version, weights of the wrong shapes or not finite, or trained on another region or mechanism than the
configured one (a mismatched model gives silently wrong estimates, so it is refused).
"""
from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np

from pm5dof_plant.parameters import PARAMETER_ORDER

from .network import Normalisation, NumpyNetwork

FORMAT = "pm5dof-fk-dnn/1"
DEFAULT_MODEL = Path(__file__).resolve().parent / "models" / "fk_dnn.json"


class ModelFileError(ValueError):
    """The model file is missing, damaged or does not fit this mechanism; the message says which."""


def _fingerprint(mechanism) -> dict:
    return {"parameters": mechanism.parameters.vector().tolist(),
            "region": [mechanism.limits.lower.tolist(), mechanism.limits.upper.tolist()]}


def content_checksum(body: dict) -> str:
    """sha256 of everything in the file but its checksums, canonically written: any changed value (a weight, the
    normalisation, the region) changes it, the file's layout does not."""
    content = {key: value for key, value in body.items() if key not in ("checksum", "content_checksum")}
    return hashlib.sha256(json.dumps(content, sort_keys=True).encode()).hexdigest()


def save_model(path, network: NumpyNetwork, mechanism, recipe: dict, accuracy: dict) -> None:
    weights = [w.tolist() for w in network.weights]
    biases = [b.tolist() for b in network.biases]
    body = {"format": FORMAT, "mechanism": _fingerprint(mechanism), "normalisation": network.norm.as_dict(),
            "weights": weights, "biases": biases, "recipe": recipe, "accuracy": accuracy}
    body["checksum"] = hashlib.sha256(json.dumps([weights, biases]).encode()).hexdigest()
    body["content_checksum"] = content_checksum(body)
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    Path(path).write_text(json.dumps(body, indent=1) + "\n")


def load_model(path=None, mechanism=None) -> tuple[NumpyNetwork, dict]:
    """(network, the file's metadata). ``mechanism`` given: refuse a model of another mechanism or region."""
    path = Path(path) if path is not None else DEFAULT_MODEL
    if not path.exists():
        raise ModelFileError(f"{path}: no forward-kinematics model here; train one with "
                             "`python -m pm5dof_fk_training.training --out <file>` or use the shipped one")
    from pm5dof_graph.text_files import read_text

    text = read_text(path, "a forward-kinematics model file (JSON)", ModelFileError)
    try:
        body = json.loads(text)
    except ValueError as exc:
        raise ModelFileError(f"{path}: not a readable model file ({str(exc).splitlines()[0]})") from None
    if not isinstance(body, dict) or body.get("format") != FORMAT:
        raise ModelFileError(f"{path}: format {body.get('format') if isinstance(body, dict) else None!r}, "
                             f"expected {FORMAT!r}")
    if "content_checksum" in body and content_checksum(body) != body["content_checksum"]:
        raise ModelFileError(f"{path}: the file's contents do not match its checksum (edited or damaged); use the "
                             f"shipped model or retrain")
    try:
        weights = [np.array(w, dtype=float) for w in body["weights"]]
        biases = [np.array(b, dtype=float) for b in body["biases"]]
        norm = Normalisation(**{k: np.array(v, dtype=float) for k, v in body["normalisation"].items()})
    except (KeyError, TypeError, ValueError) as exc:
        raise ModelFileError(f"{path}: damaged model file ({type(exc).__name__}: {exc})") from exc
    checksum = hashlib.sha256(json.dumps([body["weights"], body["biases"]]).encode()).hexdigest()
    if checksum != body.get("checksum"):
        raise ModelFileError(f"{path}: the weights do not match the file's checksum (edited or damaged)")
    width = 5
    for i, (w, b) in enumerate(zip(weights, biases, strict=True)):
        if w.ndim != 2 or w.shape[1] != width or b.shape != (w.shape[0],):
            raise ModelFileError(f"{path}: layer {i + 1} has weights {w.shape} and biases {b.shape}; "
                                 f"expected ({'n'}, {width}) and (n,)")
        width = w.shape[0]
        if not (np.all(np.isfinite(w)) and np.all(np.isfinite(b))):
            raise ModelFileError(f"{path}: layer {i + 1} has weights that are not finite")
    if width != 5:
        raise ModelFileError(f"{path}: the network has {width} outputs, expected 5")
    if mechanism is not None:
        expected = _fingerprint(mechanism)
        trained = body.get("mechanism", {})
        if not np.allclose(trained.get("region", []), expected["region"], rtol=0, atol=1e-12):
            raise ModelFileError(f"{path}: trained on the region {trained.get('region')}, but config limits are "
                                 f"{expected['region']}; retrain for this region")
        # the map from legs to pose (eqs. 1-7) depends on the geometry alone: H, R1, R2; masses, inertias and the
        # stroke do not change it, so a heavier tool keeps the network
        geometry = [PARAMETER_ORDER.index(name) for name in ("H", "R1", "R2")]
        recorded = np.asarray(trained.get("parameters", []), dtype=float)
        if len(recorded) != len(PARAMETER_ORDER) or not np.allclose(
                recorded[geometry], np.asarray(expected["parameters"])[geometry], rtol=1e-12, atol=0):
            raise ModelFileError(f"{path}: trained for another geometry (H, R1, R2) than the configured mechanism's; "
                                 "retrain")
    return NumpyNetwork(weights, biases, norm), body
