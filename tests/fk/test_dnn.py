"""The network estimators (dnn, hybrid): the numpy and generated evaluations, the region flag and the Newton
fallback, the mirror average, the model file."""
import json
from pathlib import Path

import numpy as np
import pytest

from pm5dof_fk import ModelFileError, load_model, make_estimator
from pm5dof_fk.model_file import save_model
from pm5dof_fk.network import make_dataset, region_part, training_data
from pm5dof_fk.table3 import accuracy
from pm5dof_plant import Mechanism


def test_numpy_inference_equals_the_torch_network(tiny):
    import torch

    trainer, path, _ = tiny
    network, info = load_model(path)
    lengths = trainer.validation.lengths[:50]
    with torch.no_grad():
        scaled = torch.tensor((lengths - trainer.norm.input_offset) / trainer.norm.input_scale)
        expected = trainer.norm.output_offset + trainer.net(scaled).numpy() * trainer.norm.output_scale
    assert np.allclose(network(lengths), expected, rtol=0, atol=1e-13)
    assert np.allclose(network(lengths[3]), expected[3], rtol=0, atol=1e-13)
    assert info["recipe"]["hidden"] == [12, 12]


def test_the_dnn_falls_back_to_newton_outside_its_region_and_back(mechanism):
    """The default estimator along a motion that leaves the Table 2 region in x (limit 0.15 m) and comes back:
    inside, the network answers (source dnn, within 1e-4 of the pose); outside, every sample is flagged and
    Newton's method answers it exactly (source newton, counted in ``fallbacks``); back inside, the network again.
    Poses within 2 mm of the boundary are left out of the check (there the network's own answer decides the flag).
    Without the fallback the flagged answers come back as they are, marked invalid."""
    x = np.concatenate([np.linspace(0.10, 0.20, 101), np.linspace(0.20, 0.10, 101)])
    poses = np.column_stack([x, 0.02 * np.ones_like(x), -0.65 * np.ones_like(x), 0.05 * np.ones_like(x),
                             -0.03 * np.ones_like(x)])
    dnn = make_estimator("dnn", mechanism)
    answers, sources, flags = [], [], []
    for pose in poses:
        answers.append(dnn.solve(mechanism.leg_lengths(pose)))
        sources.append(dnn.source)
        flags.append(dnn.valid)
    answers, sources = np.array(answers), np.array(sources)
    clear_out, clear_in = x > 0.152, x < 0.148
    assert clear_out.sum() > 60 and clear_in.sum() > 90
    assert set(sources[clear_out]) == {"newton"} and set(sources[clear_in]) == {"dnn"}
    assert dnn.fallbacks == int(np.sum(sources == "newton")) >= clear_out.sum()
    assert np.max(np.abs(answers[clear_out] - poses[clear_out])) < 1e-8       # Newton's answers: exact
    assert not any(np.array(flags)[clear_out])                                 # outside the region: still invalid
    assert np.max(np.abs(answers[clear_in] - poses[clear_in])) < 1e-4         # the network's
    assert sources[-1] == "dnn" and dnn.valid                                  # and back
    alone = make_estimator("dnn", mechanism, fallback=False)
    far = alone.solve(mechanism.leg_lengths(poses[100]))
    assert not alone.valid and alone.source == "dnn" and alone.fallbacks == 0
    assert np.max(np.abs(far - poses[100])) > 1e-6  # the network's own guess, not Newton's exact answer


@pytest.mark.slow
def test_out_of_region_inputs_are_flagged(tiny, mechanism):
    _, path, _ = tiny
    dnn = make_estimator("dnn", mechanism, model_path=path, fallback=False)
    inside = mechanism.leg_lengths([0.0, 0.0, -0.65, 0.0, 0.0])
    dnn.solve(inside)
    assert dnn.valid
    dnn.solve(inside + 0.3)  # legs far longer than anything in the training data
    assert not dnn.valid
    batch = np.vstack([inside, inside + 0.3])
    dnn.solve_batch(batch)
    assert dnn.valid_batch.tolist() == [True, False] and not dnn.valid


@pytest.mark.slow
def test_the_generated_region_check_agrees_with_numpy(tiny, mechanism, monkeypatch):
    """solve() takes the flag from the generated C (network and check in one call); it must say what the numpy
    check says, pose by pose, on poses drawn with a margin (about a third outside), and flag NaN legs."""
    _, path, _ = tiny
    dnn = make_estimator("dnn", mechanism, model_path=path, fallback=False)
    lengths = make_dataset(mechanism, 600, seed=17, margin=0.05).lengths
    flags, answers = [], []
    for sample in lengths:
        answers.append(dnn.solve(sample))
        flags.append(dnn.valid)
    expected = dnn.inside(lengths, dnn.network(lengths))
    assert 0.2 < np.mean(expected) < 0.9                  # both kinds present
    assert flags == expected.tolist()
    assert np.max(np.abs(np.array(answers) - dnn.network(lengths))) < 1e-12
    dnn.solve(np.full(5, np.nan))
    assert not dnn.valid
    # without a compiler: the numpy fallback, the same answers and flags
    from pm5dof_plant import codegen

    def no_compiler(*args, **kwargs):
        raise RuntimeError("no C compiler found")

    monkeypatch.setattr(codegen, "compile_functions", no_compiler)
    bounds = (dnn._input_low, dnn._input_high, dnn._lower, dnn._upper)
    fallback = dnn.network.checked("no-such-key", bounds)
    results = [fallback(sample) for sample in lengths]
    # numpy and the generated C round differently in the last bit: a pose within 1e-12 of a bound may be judged
    # either way (seen once in a full suite); every other sample must be judged alike
    q = np.array([q for q, _ in results])
    margins = np.min(np.hstack([q - bounds[2], bounds[3] - q, lengths - bounds[0], bounds[1] - lengths]), axis=1)
    borderline = np.abs(margins) < 1e-12
    assert borderline.sum() <= 2
    assert [inside for (_, inside), edge in zip(results, borderline, strict=True) if not edge] == \
        [flag for flag, edge in zip(flags, borderline, strict=True) if not edge]
    assert np.max(np.abs(np.array([q for q, _ in results]) - np.array(answers))) < 1e-12
    assert fallback(np.full(5, np.nan))[1] is False
    # the hybrid: valid when the start is (the same generated check) and Newton's answer lies in the region too
    hybrid = make_estimator("hybrid", mechanism, model_path=path)
    refined, hybrid_flags = [], []
    for sample in lengths:
        refined.append(hybrid.solve(sample))
        hybrid_flags.append(hybrid.valid)
    expected_hybrid = expected & dnn.inside(lengths, np.array(refined))
    assert 0.2 < np.mean(expected_hybrid)
    assert hybrid_flags == expected_hybrid.tolist()
    # the answer's own check matters: a trusted start inside the region whose Newton answer lies outside it is
    # flagged (made so here, not left to how far the time-budgeted tiny network happened to train)
    beyond = np.array([mechanism.limits.upper[0] + 0.002, 0.0, -0.65, 0.0, 0.0])
    start = beyond.copy()
    start[0] = mechanism.limits.upper[0] - 0.001
    hybrid.evaluate = lambda legs: (start.copy(), True)
    answer = hybrid.solve(mechanism.leg_lengths(beyond))
    assert np.max(np.abs(answer - beyond)) < 1e-9 and not hybrid.valid
    newton = make_estimator("newton", mechanism)  # its flag: the answer in the region, no margin
    newton_answers, newton_flags = [], []
    for sample in lengths:
        newton_answers.append(newton.solve(sample))
        newton_flags.append(newton.valid)
    newton_answers = np.array(newton_answers)
    expected_newton = (np.all(newton_answers >= mechanism.limits.lower, axis=1)
                       & np.all(newton_answers <= mechanism.limits.upper, axis=1))
    assert 0.2 < np.mean(expected_newton) < 0.9 and newton_flags == expected_newton.tolist()
    from pm5dof_plant.model import ForwardKinematicsError

    with pytest.raises(ForwardKinematicsError, match="did not converge"):  # NaN legs: Newton says so
        hybrid.solve(np.full(5, np.nan))


@pytest.mark.slow
def test_the_mirror_averaged_network_has_the_mechanisms_symmetry(tiny, mechanism, tmp_path):
    """The mechanism: L(S q) = P L(q) (legs 2/3 and 4/5 swap when x and beta change sign). The default dnn
    averages the network on L and on P L: its answer is (N(L) + S N(P L)) / 2, exactly mirror-equivariant, in C
    and in numpy; mirror=False is the network alone. A region without the symmetry is refused clearly."""
    import dataclasses

    from pm5dof_fk.symmetry import MIRROR_LEGS, MIRROR_SIGNS, check_mirror, mirror_violation

    legs, signs = list(MIRROR_LEGS), np.array(MIRROR_SIGNS)
    poses = make_dataset(mechanism, 50, seed=23).poses
    for q in poses:
        assert np.max(np.abs(mechanism.leg_lengths(signs * q) - mechanism.leg_lengths(q)[legs])) < 1e-14
    assert mirror_violation(mechanism) < 1e-14
    _, path, _ = tiny
    averaged = make_estimator("dnn", mechanism, model_path=path)
    single = make_estimator("dnn", mechanism, model_path=path, mirror=False)
    lengths = np.array([mechanism.leg_lengths(q) for q in poses])
    network = single.network
    expected = (network(lengths) + network(lengths[:, legs]) * signs) / 2
    assert np.max(np.abs(averaged.solve_batch(lengths) - expected)) < 1e-14
    assert np.max(np.abs(np.array([averaged.solve(row) for row in lengths]) - expected)) < 1e-12    # the C code
    assert np.max(np.abs(np.array([averaged.solve(row[legs]) for row in lengths]) - expected * signs)) < 1e-12
    assert np.max(np.abs(single.solve_batch(lengths) - network(lengths))) == 0
    assert np.max(np.abs(expected - network(lengths))) > 1e-6   # the average is not the network alone
    lopsided = Mechanism(mechanism.parameters, dataclasses.replace(mechanism.limits, x=(-0.1, 0.15)))
    assert mirror_violation(lopsided) == pytest.approx(0.05)
    with pytest.raises(ValueError, match="not symmetric about the y-z plane.*mirror=False"):
        check_mirror(lopsided)
    # a model trained for that region loads, but the mirror-averaged estimator refuses it; mirror=False runs
    model, info = load_model(path)
    save_model(tmp_path / "lopsided.json", model, lopsided, info["recipe"], info["accuracy"])
    with pytest.raises(ValueError, match="not symmetric"):
        make_estimator("dnn", lopsided, model_path=tmp_path / "lopsided.json")
    alone = make_estimator("dnn", lopsided, model_path=tmp_path / "lopsided.json", mirror=False)
    assert np.max(np.abs(alone.solve(lengths[0]) - network(lengths[0]))) < 1e-12


def test_a_missing_corrupt_or_mismatched_model_file_fails_clearly(tiny, mechanism, tmp_path):
    _, path, _ = tiny
    with pytest.raises(ModelFileError, match="no forward-kinematics model here; train one with"):
        load_model(tmp_path / "none.json")
    broken = tmp_path / "broken.json"
    broken.write_text(path.read_text()[:200])
    with pytest.raises(ModelFileError, match="not a readable model file"):
        load_model(broken)
    body = json.loads(path.read_text())
    body["weights"][0][0][0] += 1e-3
    edited = tmp_path / "edited.json"
    edited.write_text(json.dumps(body))
    with pytest.raises(ModelFileError, match="contents do not match its checksum"):
        load_model(edited)
    body = json.loads(path.read_text())
    body["format"] = "something-else/9"
    other = tmp_path / "other.json"
    other.write_text(json.dumps(body))
    with pytest.raises(ModelFileError, match="expected 'pm5dof-fk-dnn/1'"):
        load_model(other)
    import dataclasses
    wide = Mechanism(mechanism.parameters, dataclasses.replace(mechanism.limits, x=(-0.2, 0.2)))
    with pytest.raises(ModelFileError, match="trained on the region .* retrain for this region"):
        load_model(path, wide)
    heavy = Mechanism(dataclasses.replace(mechanism.parameters, m3=20.0), mechanism.limits)
    load_model(path, heavy)  # the legs-to-pose map does not depend on the masses: a heavier tool keeps the network
    smaller = Mechanism(dataclasses.replace(mechanism.parameters, R2=0.06), mechanism.limits)
    with pytest.raises(ModelFileError, match=r"another geometry \(H, R1, R2\)"):
        load_model(path, smaller)


def test_the_shipped_model_loads_fits_the_config_and_keeps_its_recorded_accuracy(mechanism):
    """The model file in the repository: it loads against config/mechanism.yaml, its recorded test accuracy is
    reproduced exactly from its recipe's data, fresh poses see the same median error as its test split (within
    1.5x; neither the max nor the RMS over a few thousand poses is a check, the errors are heavy-tailed at the
    corners), the mirror average lowers every
    MSE, and hybrid refines it to 1e-10."""
    from pm5dof_fk.model_file import DEFAULT_MODEL

    network, info = load_model(DEFAULT_MODEL, mechanism)
    recipe, recorded = info["recipe"], info["accuracy"]["test"]
    test = region_part(mechanism, training_data(mechanism, recipe["samples"], recipe["seed"],
                                                recipe.get("margin", 0.0))[2])
    again = accuracy(network, test, mechanism)
    fresh = make_dataset(mechanism, 3000, seed=777)
    error = network(fresh.lengths) - fresh.poses
    # the median error, not the RMS: a single corner pose can carry half of a set's MSE
    typical_test = np.median(np.abs(network(test.lengths) - test.poses), axis=0)
    for i, name in enumerate(("x", "y", "z", "alpha", "beta")):
        assert again[name]["max"] == pytest.approx(recorded[name]["max"], rel=1e-9), name
        assert again[name]["mse"] == pytest.approx(recorded[name]["mse"], rel=1e-9), name
        ratio = np.median(np.abs(error[:, i])) / typical_test[i]
        assert 1 / 1.5 < ratio < 1.5, name
    # the default dnn, averaged over the mirror symmetry: the errors at a pose and at its mirror image are
    # nearly independent, so every MSE falls well below the one-pass network's
    averaged = make_estimator("dnn", mechanism).solve_batch(fresh.lengths) - fresh.poses
    assert np.all(np.mean(averaged ** 2, axis=0) < 0.8 * np.mean(error ** 2, axis=0))
    hybrid = make_estimator("hybrid", mechanism)
    refined = np.array([hybrid.solve(legs) for legs in fresh.lengths[:300]])
    assert np.max(np.abs(refined - fresh.poses[:300])) <= 1e-10
    assert info["recipe"]["hidden"] == [30, 30, 20, 20, 20]


def test_compiled_caches_are_keyed_by_their_generators_source(tmp_path):
    """An edit of a generator (the symbolic model; the network's expression or its mirror) changes the cache key,
    so a stale library is never loaded (issue 25: a wrong leg permutation planted in the generator kept loading
    the old .so); and the shipped network's C path equals its numpy path."""
    from pm5dof_fk import network, symmetry
    from pm5dof_plant import codegen, compiled, symbolic

    def edited(module) -> Path:
        copy = tmp_path / Path(module.__file__).name
        copy.write_text(Path(module.__file__).read_text() + "\n# an edit\n")
        return copy

    model_sources = [symbolic.__file__, compiled.parameters.__file__, compiled.__file__, codegen.__file__]
    assert compiled.source_hash() == compiled.source_hash(model_sources)
    assert compiled.source_hash([edited(symbolic), *model_sources[1:]]) != compiled.source_hash()
    assert compiled.source_hash([*model_sources[:3], edited(codegen)]) != compiled.source_hash()
    network_sources = [symmetry.__file__, network.__file__, codegen.__file__]
    assert list(symmetry.MirrorAveraged.generator_sources()) == network_sources
    assert list(network.NumpyNetwork.generator_sources()) == network_sources[1:]
    key = network.network_cache_key("weights+bounds", network_sources)
    assert network.network_cache_key("weights+bounds", [symmetry.__file__, edited(network), codegen.__file__]) != key
    assert network.network_cache_key("weights+bounds", [edited(symmetry), *network_sources[1:]]) != key
    assert network.network_cache_key("other weights", network_sources) != key
    dnn = make_estimator("dnn", Mechanism.from_config())
    rng = np.random.default_rng(3)
    limits = Mechanism.from_config().limits
    poses = limits.lower + rng.random((200, 5)) * (limits.upper - limits.lower)
    legs = np.array([Mechanism.from_config().leg_lengths(q) for q in poses])
    c_path = np.array([dnn.evaluate(sample)[0] for sample in legs])
    assert np.max(np.abs(c_path - dnn.network(legs))) < 1e-12


def test_the_networks_region_is_its_training_range_widened_by_a_nanometre(mechanism):
    """The legs are trusted up to 1e-9 m outside the range the network was trained on, on either side, and not
    1.5e-9 m outside it (``margin``)."""
    dnn = make_estimator("dnn", mechanism)
    norm = dnn.network.norm
    low = np.asarray(norm.input_offset) - np.asarray(norm.input_scale)
    high = np.asarray(norm.input_offset) + np.asarray(norm.input_scale)
    middle = (mechanism.limits.lower + mechanism.limits.upper) / 2
    centre = np.asarray(norm.input_offset, dtype=float)
    for leg in range(5):
        for edge, direction in ((low, -1.0), (high, 1.0)):
            lengths = centre.copy()
            lengths[leg] = edge[leg] + direction * 0.5e-9
            assert dnn.inside(lengths, middle), (leg, direction)
            lengths[leg] = edge[leg] + direction * 1.5e-9
            assert not dnn.inside(lengths, middle), (leg, direction)


def test_a_first_sample_outside_the_region_is_answered_by_the_fallback_from_its_own_start(mechanism):
    """No earlier answer to warm-start from: the fallback starts from its initial guess and finds the pose."""
    pose = np.array([0.2, 0.02, -0.65, 0.05, -0.03])  # x beyond the region's 0.15 m
    dnn = make_estimator("dnn", mechanism)
    q = dnn.solve(mechanism.leg_lengths(pose))
    assert dnn.source == "newton" and dnn.fallbacks == 1 and np.max(np.abs(q - pose)) < 1e-8


def test_the_fallback_starts_from_the_networks_last_answer(mechanism):
    """A network answer inside the region takes no iteration; the next sample, outside it, is Newton's from that
    answer (as many iterations as a Newton started there, one fewer than one started from the home pose); a
    batch inside the region is valid as a bool."""
    from pm5dof_fk.estimators import NewtonEstimator

    inside, outside = np.array([0.14, 0.02, -0.65, 0.05, -0.03]), np.array([0.17, 0.02, -0.65, 0.05, -0.03])
    dnn = make_estimator("dnn", mechanism)
    answer = dnn.solve(mechanism.leg_lengths(inside))
    assert (dnn.source, dnn.iterations, dnn.valid) == ("dnn", 0, True)
    dnn.solve(mechanism.leg_lengths(outside))
    warm = NewtonEstimator(mechanism, tolerance=1e-5, initial_guess=answer)
    warm.solve(mechanism.leg_lengths(outside))
    cold = NewtonEstimator(mechanism, tolerance=1e-5)
    cold.solve(mechanism.leg_lengths(outside))
    assert dnn.source == "newton" and dnn.iterations == warm.iterations < cold.iterations
    batch = dnn.solve_batch(np.array([mechanism.leg_lengths(inside)] * 3))
    assert batch.shape == (3, 5) and dnn.valid is True


def test_the_networks_region_of_poses_is_the_configured_one_widened_by_a_nanometre(mechanism):
    """An answer up to 1e-9 outside the configured limits (limits.*) on either side is inside the region, and
    1.5e-9 outside is not."""
    dnn = make_estimator("dnn", mechanism)
    lengths = np.asarray(dnn.network.norm.input_offset, dtype=float)  # the middle of the trained legs
    lower, upper = mechanism.limits.lower, mechanism.limits.upper
    for coordinate in range(5):
        for edge, direction in ((lower, -1.0), (upper, 1.0)):
            q = (lower + upper) / 2
            q[coordinate] = edge[coordinate] + direction * 0.5e-9
            assert dnn.inside(lengths, q), (coordinate, direction)
            q[coordinate] = edge[coordinate] + direction * 1.5e-9
            assert not dnn.inside(lengths, q), (coordinate, direction)
