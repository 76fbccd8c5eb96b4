"""The forward-kinematics tests' fixtures: the mechanism and two small trained networks (computed once a session)."""
import pytest

from pm5dof_fk.model_file import save_model
from pm5dof_fk.table3 import accuracy
from pm5dof_fk_training.training import Trainer
from pm5dof_plant import Mechanism


@pytest.fixture(scope="session")
def mechanism():
    return Mechanism.from_config()


@pytest.fixture(scope="session")
def tiny(mechanism, tmp_path_factory):
    """A small network trained for a few seconds: enough to test the pipeline, not the accuracy."""
    trainer = Trainer(mechanism, samples=3000, seed=5, hidden=(12, 12), threads=1)
    start = trainer.loss()
    trainer.adam(4.0)
    after_adam = trainer.loss()
    trainer.levenberg_marquardt(4.0, subset=600)
    after_lm = trainer.loss()
    trainer.full_batch_levenberg_marquardt(3.0, preconditioner_subset=600)
    after_full = trainer.loss()
    path = tmp_path_factory.mktemp("model") / "tiny.json"
    network = trainer.numpy_network()
    save_model(path, network, mechanism, {"hidden": [12, 12]}, {"test": accuracy(network, trainer.test, mechanism)})
    return trainer, path, (start, after_adam, after_lm, after_full)


@pytest.fixture(scope="session")
def warm(mechanism):
    """A reproducible start for comparing phase-3 variants: 200 float64 steps from the seeded weights, bounded by
    steps, not seconds like the ``tiny`` fixture, whose state varies with the machine's load (it made such
    comparisons flaky)."""
    trainer = Trainer(mechanism, samples=3000, seed=5, hidden=(12, 12), threads=1)
    trainer.full_batch_levenberg_marquardt(600.0, preconditioner_subset=600, max_steps=200)
    return trainer
