"""Training the forward-kinematics network (section 5.1, pm5dof_fk_training): the data, the three phases, the
tail and output weights, the training command, its model file and recipe."""
import numpy as np
import pytest

from pm5dof_fk import load_model
from pm5dof_fk.network import make_dataset, split
from pm5dof_fk_training.training import Trainer


def test_data_is_seeded_uniform_in_the_region_and_split_80_10_10(mechanism):
    first, second = make_dataset(mechanism, 1000, seed=3), make_dataset(mechanism, 1000, seed=3)
    assert np.array_equal(first.poses, second.poses) and np.array_equal(first.lengths, second.lengths)
    assert np.all(first.poses >= mechanism.limits.lower) and np.all(first.poses <= mechanism.limits.upper)
    assert np.allclose(first.lengths[7], mechanism.leg_lengths(first.poses[7]), rtol=0, atol=0)
    train, validation, test = split(first, seed=4)
    assert (len(train.poses), len(validation.poses), len(test.poses)) == (800, 100, 100)
    together = np.vstack([train.poses, validation.poses, test.poses])
    assert len(np.unique(together, axis=0)) == 1000


def test_training_lowers_the_loss_in_every_phase(tiny):
    trainer, _, (start, after_adam, after_lm, after_full) = tiny
    assert after_adam < 0.2 * start
    assert after_lm < after_adam
    assert after_full < after_lm
    full = [entry["loss"] for entry in trainer.history if entry["phase"] == "full_lm"]
    # every full-batch step is a descent
    assert len(full) >= 3 and all(b <= a for a, b in zip(full, full[1:], strict=False))


def test_preconditioned_cg_solves_the_system():
    import torch

    from pm5dof_fk_training.training import _preconditioned_cg

    rng = np.random.default_rng(3)
    basis = rng.standard_normal((40, 40))
    matrix = torch.tensor(basis @ basis.T + 40 * np.eye(40))
    rhs = torch.tensor(rng.standard_normal(40))
    approximate = matrix + torch.tensor(np.diag(rng.uniform(0, 5, 40)))  # a nearby matrix as preconditioner
    solution = _preconditioned_cg(lambda v: matrix @ v, rhs, torch.linalg.cholesky(approximate), 40, 1e-12)
    assert torch.allclose(matrix @ solution, rhs, rtol=0, atol=1e-9)


def test_the_linearisation_agrees_with_torch_autodiff(tiny):
    """J v, J^T u and the outputs of the hand-written passes equal torch's autodiff: reverse mode (torch.func.vjp),
    and J v by reverse mode twice (torch.autograd.functional.jvp; torch.func.jvp's forward mode scripts its
    decompositions with the deprecated torch.jit.script, a warning in every run)."""
    import torch
    from torch.func import vjp

    def jvp(function, primals, tangents):
        return torch.autograd.functional.jvp(function, primals, tangents, create_graph=True)
    from torch.nn.utils import parameters_to_vector

    from pm5dof_fk_training.linearisation import Linearisation, functional_model, layer_shapes, outputs

    trainer = tiny[0]
    net, x, y = trainer.net, trainer.x[:500], trainer.y[:500]
    model = functional_model(net, x)
    theta = parameters_to_vector(net.parameters()).detach().clone()
    linear = Linearisation(theta, layer_shapes(net), x, y)
    generator = torch.Generator().manual_seed(2)
    v = torch.randn(theta.numel(), generator=generator)
    u = torch.randn(linear.residual.numel(), generator=generator)
    output, vjp_fn = vjp(model, theta)
    assert torch.allclose(linear.residual, output - y.reshape(-1), rtol=0, atol=1e-14)
    assert torch.allclose(linear.jvp(v), jvp(model, (theta,), (v,))[1], rtol=1e-12, atol=1e-12)
    assert torch.allclose(linear.vjp(u), vjp_fn(u)[0], rtol=1e-12, atol=1e-12)
    assert torch.allclose(linear.normal_product(v), vjp_fn(jvp(model, (theta,), (v,))[1])[0], rtol=1e-12, atol=1e-11)
    single = Linearisation(theta.float(), layer_shapes(net), x.float(), y.float())  # phase 3's float32 products
    exact = linear.normal_product(v)
    assert float((single.normal_product(v.float()).double() - exact).norm() / exact.norm()) < 1e-5
    moved = theta + 0.01 * v
    assert torch.allclose(outputs(moved, layer_shapes(net), x).reshape(-1), model(moved), rtol=0, atol=1e-14)
    # weighted: r = sqrt(w) (net - y), its Jacobian sqrt(w) J
    weights = torch.rand(linear.residual.numel(), generator=generator) * 3
    weighted = Linearisation(theta, layer_shapes(net), x, y, weights)
    root = weights.sqrt()
    assert torch.allclose(weighted.residual, root * (output - y.reshape(-1)), rtol=0, atol=1e-14)
    assert torch.allclose(weighted.residual_at(moved), root * (model(moved) - y.reshape(-1)), rtol=0, atol=1e-14)
    assert torch.allclose(weighted.jvp(v), root * jvp(model, (theta,), (v,))[1], rtol=1e-12, atol=1e-12)
    assert torch.allclose(weighted.vjp(u), vjp_fn(root * u)[0], rtol=1e-12, atol=1e-12)
    # the residuals' second derivative along v (geodesic acceleration), against the directional derivative twice
    step = 1e-3 * v
    exact = jvp(lambda t: jvp(model, (t,), (step,))[1], (theta,), (step,))[1].detach()
    for linearised, root_weights in ((linear, 1.0), (weighted, root)):
        estimate = linearised.second_directional_derivative(theta, step)
        assert float((estimate - root_weights * exact).norm() / (root_weights * exact).norm()) < 0.02


def test_tail_weights_lean_on_residuals_beyond_the_threshold():
    import torch

    from pm5dof_fk_training.linearisation import tail_weights

    errors = torch.tensor([[1.0, 0.1], [-1.0, 0.1], [3.0, -0.1], [-3.0, 0.5]])  # rms: sqrt(5), sqrt(0.07)
    weights = tail_weights(errors, 1.0, 2.0).view(4, 2)
    rms = errors.pow(2).mean(0).sqrt()
    assert torch.allclose(weights[:, 0], torch.tensor([1.0, 1.0, 9.0 / 5.0, 9.0 / 5.0]))
    assert torch.allclose(weights[:, 1], torch.tensor([1.0, 1.0, 1.0, (0.5 / rms[1]) ** 2]))
    assert torch.equal(tail_weights(errors, 0.0, 2.0), torch.ones(8, dtype=errors.dtype))


def test_smoothed_tail_weights_average_each_squared_error_over_the_nearest_poses():
    import torch

    from pm5dof_fk_training.linearisation import local_mean_squares, tail_weights

    rng = np.random.default_rng(4)
    positions, errors = rng.uniform(-1, 1, (300, 3)), rng.normal(0, 1, (300, 2))
    errors[17] = (30.0, -20.0)  # one sample far in the tails, its neighbours not
    squares = errors ** 2
    # brute force: the 8 nearest by sorting all distances
    nearest = np.argsort(((positions[:, None, :] - positions[None, :, :]) ** 2).sum(-1), axis=1)[:, :8]
    expected = squares[nearest].mean(axis=1)
    assert np.allclose(local_mean_squares(squares, positions, 8), expected, rtol=1e-12, atol=0)
    # at other points: the same means over the training rows nearest them (here the first five rows themselves)
    assert np.allclose(local_mean_squares(squares, positions, 8, at=positions[:5]), expected[:5], rtol=1e-12, atol=0)
    pointwise = tail_weights(torch.tensor(errors), 2.0, 2.0).view(300, 2)
    smoothed = tail_weights(torch.tensor(errors), 2.0, 2.0, positions, 8).view(300, 2)
    assert torch.allclose(smoothed, torch.clamp(torch.tensor(expected) / (4 * torch.tensor(squares.mean(0))),
                                                min=1.0))
    # the outlier's pin is spread over the region around it: its own weight falls, its neighbours' rise
    assert smoothed[17, 0] < pointwise[17, 0] / 4
    around = [i for i in nearest[17, 1:] if 17 in nearest[i]]
    assert around and all(bool(smoothed[i, 0] > pointwise[i, 0]) for i in around)
    assert torch.equal(tail_weights(torch.tensor(errors), 2.0, 2.0, positions, 0).view(300, 2), pointwise)
    with pytest.raises(ValueError, match="positions"):
        tail_weights(torch.tensor(errors), 2.0, 2.0, None, 8)
    with pytest.raises(ValueError, match="neighbours"):
        local_mean_squares(squares, positions, 301)


def test_smoothed_tail_weights_in_training_need_fresh_weights(tiny, mechanism):
    import copy

    trainer = Trainer(mechanism, samples=3000, seed=5, hidden=(12, 12), threads=1)
    trainer.load(copy.deepcopy(tiny[0].state()))
    from pm5dof_fk_training.linearisation import tail_weights

    with trainer.torch.no_grad():
        expected = tail_weights(trainer.net(trainer.x) - trainer.y, 2.0, 2.0, trainer.y.numpy(), 16)
    trainer.full_batch_levenberg_marquardt(trainer.full_lm_seconds + 60.0, preconditioner_subset=600,
                                           tail_threshold=2.0, tail_neighbours=16, max_steps=3)
    assert [entry["phase"] for entry in trainer.history[-3:]] == ["full_lm_tails_smoothed"] * 3
    # the weights the call set (and keeps for --tail-keep) are the start's errors averaged over 16 neighbours
    assert trainer.tail_weights is not None and float(trainer.tail_weights.max()) > 1.0
    assert trainer.torch.equal(trainer.tail_weights, expected)
    for options in ({"tail_threshold": 0.0, "tail_neighbours": 16}, {"tail_threshold": 2.0, "tail_neighbours": 1},
                    {"keep_tails": True, "tail_neighbours": 16}):
        with pytest.raises(ValueError, match="tail_neighbours"):
            trainer.full_batch_levenberg_marquardt(trainer.full_lm_seconds + 1.0, max_steps=1, **options)


def test_tail_weighted_training_lowers_the_largest_error_and_records_the_plain_loss(warm, mechanism):
    trainer = _from(warm, mechanism)  # bounded by steps, not seconds: the same steps on any machine, any load
    with trainer.torch.no_grad():
        largest = float((trainer.net(trainer.x) - trainer.y).abs().max())
    trainer.full_batch_levenberg_marquardt(600.0, preconditioner_subset=600, tail_threshold=2.0, tail_power=2.0,
                                           max_steps=8)
    entries = [entry for entry in trainer.history if entry["phase"] == "full_lm_tails"]
    assert len(entries) >= 3
    assert entries[-1]["loss"] == pytest.approx(trainer.loss(), rel=1e-9)  # the plain MSE, not the weighted sum
    with trainer.torch.no_grad():
        assert float((trainer.net(trainer.x) - trainer.y).abs().max()) < largest


def _from(warm, mechanism):
    import copy

    trainer = Trainer(mechanism, samples=3000, seed=5, hidden=(12, 12), threads=1)
    trainer.load(copy.deepcopy(warm.state()))
    return trainer


def test_float32_cg_products_take_the_float64_steps(mechanism, warm):
    """Phase 3 with single-precision CG products: nearly the steps of float64 ones (the products only steer CG;
    trial and acceptance are float64), each a descent, and max_steps bounds the call exactly."""
    import copy

    runs = {}
    for precision in ("float64", "float32"):
        trainer = _from(warm, mechanism)
        before = len(trainer.history)
        trainer.full_batch_levenberg_marquardt(trainer.full_lm_seconds + 600.0, preconditioner_subset=600,
                                               cg_precision=precision, max_steps=4)
        runs[precision] = [entry["loss"] for entry in trainer.history[before:]]
        assert trainer.net[0].weight.dtype == trainer.torch.float64  # the network itself stays float64
    assert len(runs["float64"]) == len(runs["float32"]) == 4
    start = warm.history[-1]["loss"]
    for losses in runs.values():
        assert all(b <= a for a, b in zip([start] + losses, losses, strict=False)) and losses[-1] < start
    # CG stops at a relative residual of 1e-3 and its path shifts with the products' rounding: the steps are
    # not bit-equal, but they buy the same
    assert start - runs["float32"][-1] == pytest.approx(start - runs["float64"][-1], rel=0.2)
    kept = copy.deepcopy(trainer.state())
    with pytest.raises(ValueError, match="cg_precision"):
        trainer.full_batch_levenberg_marquardt(trainer.full_lm_seconds + 1.0, tail_threshold=2.0,
                                               cg_precision="float16")
    assert trainer.tail_weights is kept["tail_weights"] is None and trainer.history == kept["history"]


def test_geodesic_acceleration_follows_the_valley_further_than_plain_steps(mechanism, warm):
    """Transtrum and Sethna's geodesic acceleration: from the same start, 20 accelerated steps lower the loss
    more than 20 plain ones, each a descent, at a smaller mu (longer steps accepted); a limit on |a| / |v| that
    no step meets rejects every step and leaves the weights as they were."""
    import torch
    from torch.nn.utils import parameters_to_vector

    losses, mus = {}, {}
    for accelerated in (False, True):
        trainer = _from(warm, mechanism)
        before = len(trainer.history)
        trainer.full_batch_levenberg_marquardt(trainer.full_lm_seconds + 600.0, preconditioner_subset=600,
                                               max_steps=20, geodesic_acceleration=accelerated)
        losses[accelerated] = [entry["loss"] for entry in trainer.history[before:]]
        mus[accelerated] = trainer.full_mu
        assert trainer.history[-1]["phase"] == ("full_lm_accelerated" if accelerated else "full_lm")
    start = warm.history[-1]["loss"]
    assert all(b <= a for a, b in zip([start] + losses[True], losses[True], strict=False))
    # further than the plain steps; by how much depends on the machine's BLAS kernels (the LM path's rounding):
    # 1.23 times on an AMD EPYC here (2026-12-16), above 1.5 times on the machine the test was written on
    assert start - losses[True][-1] > 1.05 * (start - losses[False][-1])
    assert mus[True] < mus[False]
    stuck = _from(warm, mechanism)
    theta = parameters_to_vector(stuck.net.parameters()).detach().clone()
    stuck.full_batch_levenberg_marquardt(stuck.full_lm_seconds + 600.0, preconditioner_subset=600, max_steps=2,
                                         geodesic_acceleration=True, acceleration_limit=1e-12)
    assert torch.equal(parameters_to_vector(stuck.net.parameters()).detach(), theta)
    assert [entry["loss"] for entry in stuck.history[-2:]] == pytest.approx([start, start], rel=1e-12)
    assert stuck.full_mu > warm.full_mu
    with pytest.raises(ValueError, match="acceleration_limit"):
        stuck.full_batch_levenberg_marquardt(stuck.full_lm_seconds + 1.0, geodesic_acceleration=True,
                                             acceleration_limit=float("nan"))


def test_accumulated_tail_weights_multiply_into_the_previous_ones_and_survive_a_checkpoint(tiny, mechanism):
    import copy

    import torch
    from torch.nn.utils import parameters_to_vector

    from pm5dof_fk_training.linearisation import layer_shapes, outputs, tail_weights

    trainer = Trainer(mechanism, samples=3000, seed=5, hidden=(12, 12), threads=1)
    trainer.load(copy.deepcopy(tiny[0].state()))
    with pytest.raises(ValueError, match="earlier weighted call"):
        trainer.full_batch_levenberg_marquardt(trainer.full_lm_seconds + 1.0, tail_threshold=2.0,
                                               accumulate_tails=True)
    with pytest.raises(ValueError, match="earlier weighted call"):
        trainer.full_batch_levenberg_marquardt(trainer.full_lm_seconds + 1.0, keep_tails=True)

    def weights_now():
        theta = parameters_to_vector(trainer.net.parameters()).detach()
        with torch.no_grad():
            return tail_weights(outputs(theta, layer_shapes(trainer.net), trainer.x) - trainer.y, 2.0, 2.0)

    first = weights_now()
    trainer.full_batch_levenberg_marquardt(trainer.full_lm_seconds + 600.0, preconditioner_subset=600,
                                           tail_threshold=2.0, max_steps=2)
    assert torch.equal(trainer.tail_weights, first)
    again = Trainer(mechanism, samples=3000, seed=5, hidden=(12, 12), threads=1)
    again.load(copy.deepcopy(trainer.state()))  # the weights travel in the checkpoint
    second = weights_now()
    assert not torch.equal(second, torch.ones_like(second))  # the tails moved: a real product is tested
    again.full_batch_levenberg_marquardt(again.full_lm_seconds + 600.0, preconditioner_subset=600,
                                         tail_threshold=2.0, max_steps=2, accumulate_tails=True)
    assert torch.equal(again.tail_weights, second * first)
    assert again.history[-1]["phase"] == "full_lm_tails_accumulated"
    assert again.history[-1]["loss"] == pytest.approx(again.loss(), rel=1e-9)
    # kept: the same objective goes on, its weights untouched, each step a descent of the weighted sum
    kept = again.tail_weights.clone()
    with pytest.raises(ValueError, match="exclude"):
        again.full_batch_levenberg_marquardt(again.full_lm_seconds + 1.0, keep_tails=True, accumulate_tails=True,
                                             tail_threshold=2.0)

    def weighted_sum():
        with torch.no_grad():
            return float((((again.net(again.x) - again.y).reshape(-1)) ** 2 * kept).sum())

    before = weighted_sum()
    again.full_batch_levenberg_marquardt(again.full_lm_seconds + 600.0, preconditioner_subset=600, max_steps=2,
                                         keep_tails=True)
    assert torch.equal(again.tail_weights, kept) and again.history[-1]["phase"] == "full_lm_tails_kept"
    assert weighted_sum() < before


def test_softened_tail_weights_descend_their_own_objective_and_leave_the_stored_weights(warm, mechanism):
    """keep_tails with tail_exponent 0.5 against plain keep_tails, the same steps from the same state: the softened
    run ends lower in the sum weighted by the kept weights' square roots, the kept run lower in the one weighted by
    the kept weights (each descends its own objective); the stored weights stay as they were (a resumed run
    softens once, not twice); the stage has its own name; a bad exponent, or one without kept weights, is refused."""
    import copy

    import torch

    base = _from(warm, mechanism)
    with pytest.raises(ValueError, match="pass keep_tails=True"):
        base.full_batch_levenberg_marquardt(base.full_lm_seconds + 1.0, tail_exponent=0.5)
    base.full_batch_levenberg_marquardt(base.full_lm_seconds + 600.0, preconditioner_subset=600,
                                        tail_threshold=2.0, max_steps=1)
    kept = base.tail_weights.clone()
    assert float(kept.max()) > 4.0  # tails weigh: the square root differs from the weights
    for exponent in (0.0, -1.0, float("nan")):
        with pytest.raises(ValueError, match="tail_exponent must be a positive number"):
            base.full_batch_levenberg_marquardt(base.full_lm_seconds + 1.0, keep_tails=True, tail_exponent=exponent)

    def run(exponent):
        trainer = Trainer(mechanism, samples=3000, seed=5, hidden=(12, 12), threads=1)
        trainer.load(copy.deepcopy(base.state()))
        trainer.full_batch_levenberg_marquardt(trainer.full_lm_seconds + 600.0, preconditioner_subset=600,
                                               max_steps=4, keep_tails=True, tail_exponent=exponent)
        assert torch.equal(trainer.tail_weights, kept)
        assert trainer.history[-1]["loss"] == pytest.approx(trainer.loss(), rel=1e-9)  # the plain MSE, as ever
        with torch.no_grad():
            squares = (trainer.net(trainer.x) - trainer.y).reshape(-1) ** 2
        return trainer, float((squares * kept.sqrt()).sum()), float((squares * kept).sum())

    softened, softened_root, softened_full = run(0.5)
    plain_kept, kept_root, kept_full = run(1.0)
    assert softened.history[-1]["phase"] == "full_lm_tails_softened"
    assert plain_kept.history[-1]["phase"] == "full_lm_tails_kept"
    assert softened_root < kept_root and kept_full < softened_full


def test_output_weights_move_the_fit_towards_their_output_and_stay_out_of_the_tail_weights(warm, mechanism):
    """Phase 3 with a factor of 30 on x's residuals: from the same weights, the same steps buy a smaller x error
    than without it (and a larger one elsewhere: the effort moved); the history still records the plain MSE;
    the stored tail weights are left as they were (none here, the kept ones with keep_tails). From ``warm``, not
    ``tiny``: from tiny's seconds-bounded state the x ratio ranged 0.63-0.82 with the machine's load (0.64 here)."""
    import torch

    def run(factors, **options):
        trainer = _from(warm, mechanism)
        trainer.full_batch_levenberg_marquardt(trainer.full_lm_seconds + 600.0, preconditioner_subset=600,
                                               max_steps=4, output_weights=factors, **options)
        with torch.no_grad():
            rms = (trainer.net(trainer.x) - trainer.y).pow(2).mean(0).sqrt()
        return trainer, rms

    plain, plain_rms = run(None)
    leaning, leaning_rms = run([30.0, 1.0, 1.0, 1.0, 1.0])
    assert leaning_rms[0] < 0.8 * plain_rms[0]
    assert float(leaning_rms[1:].pow(2).sum()) > float(plain_rms[1:].pow(2).sum())
    assert leaning.history[-1]["phase"] == "full_lm_outputs_weighted"
    assert leaning.history[-1]["loss"] == pytest.approx(leaning.loss(), rel=1e-9)  # the plain MSE
    assert leaning.tail_weights is None
    with pytest.raises(ValueError, match="output_weights must be 5 positive"):
        leaning.full_batch_levenberg_marquardt(leaning.full_lm_seconds + 1.0, output_weights=[1.0, 1.0, -1.0, 1.0, 1.0])
    leaning.full_batch_levenberg_marquardt(leaning.full_lm_seconds + 600.0, preconditioner_subset=600,
                                           max_steps=1, tail_threshold=2.0)
    kept = leaning.tail_weights.clone()
    leaning.full_batch_levenberg_marquardt(leaning.full_lm_seconds + 600.0, preconditioner_subset=600,
                                           max_steps=2, keep_tails=True, output_weights=[3.0, 1.0, 1.0, 1.0, 1.0])
    assert torch.equal(leaning.tail_weights, kept)
    assert leaning.history[-1]["phase"] == "full_lm_tails_kept_outputs_weighted"
    assert leaning.history[-1]["loss"] == pytest.approx(leaning.loss(), rel=1e-9)


def test_training_can_start_from_a_model_file(tiny, mechanism):
    trainer, path, _ = tiny
    network, _ = load_model(path)
    fresh = Trainer(mechanism, samples=3000, seed=5, hidden=(12, 12), threads=1)
    assert fresh.loss() > 2 * trainer.loss()
    fresh.initialise_from(network)
    assert fresh.loss() == pytest.approx(trainer.loss(), rel=1e-12)


def test_a_training_margin_widens_the_data_but_not_the_scaling_or_the_evaluation(mechanism):
    from pm5dof_fk.network import inside_region, training_box

    lower, upper = training_box(mechanism, 0.1)
    width = mechanism.limits.upper - mechanism.limits.lower
    assert np.allclose(lower, mechanism.limits.lower - 0.1 * width)
    assert np.allclose(upper, mechanism.limits.upper + 0.1 * width)
    wide = make_dataset(mechanism, 2000, seed=3, margin=0.1)
    inside = inside_region(mechanism, wide.poses)
    assert 0.33 < inside.mean() < 0.47  # the region is (1/1.2)^5 = 0.40 of the widened box
    plain = Trainer(mechanism, samples=3000, seed=5, hidden=(8,), threads=1)
    widened = Trainer(mechanism, samples=3000, seed=5, hidden=(8,), threads=1, margin=0.1)
    assert np.array_equal(plain.norm.output_scale, widened.norm.output_scale)
    assert np.allclose(plain.norm.input_scale, widened.norm.input_scale, rtol=0.1)  # min/max of fewer samples
    assert np.all(inside_region(mechanism, widened.region_test().poses))
    assert len(widened.region_test().poses) < len(widened.test.poses) == len(plain.region_test().poses)
    with pytest.raises(ValueError, match="margin"):
        plain.load(widened.state())


def test_a_widened_network_starts_from_the_file_function_and_trains_its_new_units(tiny, mechanism):
    trainer, path, _ = tiny
    network, _ = load_model(path, mechanism)
    wide = Trainer(mechanism, samples=3000, seed=5, hidden=(16, 14), threads=1)
    with pytest.raises(ValueError, match="--widen"):
        wide.initialise_from(network)
    wide.initialise_from(network, widen=True, widen_noise=1e-3)
    with wide.torch.no_grad():  # the file's function, but for the copies' noise, to second order in it
        change = float((wide.net(wide.x) - trainer.net(trainer.x)).abs().max())
        exact = Trainer(mechanism, samples=3000, seed=5, hidden=(16, 14), threads=1)
        exact.initialise_from(network, widen=True, widen_noise=0.0)
        assert float((exact.net(exact.x) - trainer.net(trainer.x)).abs().max()) < 1e-13
        louder = Trainer(mechanism, samples=3000, seed=5, hidden=(16, 14), threads=1)
        louder.initialise_from(network, widen=True, widen_noise=1e-2)
        louder_change = float((louder.net(louder.x) - trainer.net(trainer.x)).abs().max())
    assert 0 < change < 1e-3 and 50 < louder_change / change < 200  # ten times the noise: a hundred times the change
    linear = [layer for layer in wide.net if hasattr(layer, "weight")]
    first = linear[0].weight.detach().numpy()
    copied = [min(range(12), key=lambda j: np.abs(first[unit] - first[j]).max()) for unit in range(12, 16)]
    assert all(0 < np.abs(first[unit] - first[j]).max() < 1e-2 * np.abs(first[j]).max()
               for unit, j in zip(range(12, 16), copied, strict=True))  # copies of old units, their symmetry broken
    start = wide.loss()
    wide.full_batch_levenberg_marquardt(60.0, preconditioner_subset=600, max_steps=3)
    assert wide.loss() < start
    narrow = Trainer(mechanism, samples=3000, seed=5, hidden=(16, 10), threads=1)
    with pytest.raises(ValueError, match="none narrower"):
        narrow.initialise_from(network, widen=True)


@pytest.mark.parametrize("option", [["--tail-threshold", "-1"], ["--tail-power", "0"], ["--margin", "0.7"],
                                    ["--full-lm-steps", "0"], ["--tail-accumulate"],
                                    ["--tail-keep", "--tail-accumulate", "--tail-threshold", "2"],
                                    ["--output-weights", "2", "2", "1", "1", "0"],
                                    ["--output-weights", "2", "2", "1", "1", "nan"], ["--tail-exponent", "0.5"],
                                    ["--tail-exponent", "0", "--tail-keep"], ["--status-every", "-1"],
                                    ["--tail-weights-from", "w.tails.npz", "--resume"],
                                    ["--tail-weights-from", "w.tails.npz", "--tail-threshold", "2"],
                                    ["--tail-neighbours", "16"], ["--widen"],
                                    ["--tail-neighbours", "1", "--tail-threshold", "2"]])
def test_the_training_command_refuses_bad_options_before_any_work(option, tmp_path, capsys):
    from pm5dof_fk_training.training import main

    with pytest.raises(SystemExit) as exit_info:
        main(["--out", str(tmp_path / "model.json"), *option])
    assert exit_info.value.code == 2
    assert option[0] in capsys.readouterr().err
    assert not list(tmp_path.iterdir())  # nothing written


def test_the_training_command_trains_records_its_recipe_and_resumes(tmp_path, capsys, mechanism):
    """The command end to end on a tiny network: the three phases run in order and each lowers the loss, the
    model file loads with its recipe, status lines come without a terminal, and --resume goes on from the
    checkpoint (its history extended, phase 1 not rerun)."""
    import torch

    from pm5dof_fk.model_file import load_model
    from pm5dof_fk_training.training import main

    out = tmp_path / "m.json"
    common = ["--out", str(out), "--samples", "3000", "--seed", "5", "--hidden", "12", "12", "--threads", "1",
              "--status-every", "0", "--preconditioner-subset", "600"]
    assert main(common + ["--adam-minutes", "0.03", "--lm-minutes", "0.03", "--full-lm-minutes", "0.03"]) == 0
    err = capsys.readouterr().err
    assert "training: " in err and ", adam, loss " in err and ", lm, loss " in err and ", full_lm, loss " in err
    network, info = load_model(out, mechanism)
    stages = info["recipe"]["stages"]
    assert [stage["phase"] for stage in stages] == ["adam", "lm", "full_lm"]
    assert stages[0]["loss"] > stages[1]["loss"] > stages[2]["loss"]
    assert info["recipe"]["hidden"] == [12, 12] and info["recipe"]["seed"] == 5
    first = torch.load(out.with_suffix(".checkpoint"), weights_only=False)
    assert main(common + ["--resume", "--adam-minutes", "0.03", "--lm-minutes", "0.03",
                          "--full-lm-minutes", "0.06"]) == 0
    again = torch.load(out.with_suffix(".checkpoint"), weights_only=False)
    assert again["history"][:len(first["history"])] == first["history"]
    assert len(again["history"]) > len(first["history"]) and again["adam_seconds"] == first["adam_seconds"]
    assert again["history"][-1]["phase"] == "full_lm" and again["history"][-1]["loss"] < stages[2]["loss"]
    # both commands in the recipe, and the second's phase 3 a stage of its own though its phase is the same
    recipe = load_model(out, mechanism)[1]["recipe"]
    assert [call["history_start"] for call in recipe["calls"]] == [0, len(first["history"])]
    assert [call["options"]["resume"] for call in recipe["calls"]] == [False, True]
    assert recipe["calls"][1]["options"]["full_lm_minutes"] == 0.06
    assert "full_lm" not in recipe  # no summary of phase 3 that holds only the last command's options
    assert [stage["phase"] for stage in recipe["stages"]] == ["adam", "lm", "full_lm", "full_lm"]
    assert recipe["stages"][2] == stages[2]
    assert sum(stage["steps"] for stage in recipe["stages"]) == len(again["history"])


def test_tail_weights_go_to_a_file_that_a_run_from_the_model_file_continues_with(tmp_path, capsys, mechanism):
    """A weighted run writes its tail weights beside its model file; a run started from that model file with
    --tail-weights-from goes on with the same weights (the checkpoint, which holds them too, may be gone);
    weights of another training set, or a damaged file, are refused with a clear message before any training."""
    import torch

    from pm5dof_fk_training.tail_file import tails_path
    from pm5dof_fk_training.training import main

    out = tmp_path / "m.json"
    common = ["--samples", "3000", "--seed", "5", "--hidden", "12", "12", "--threads", "1", "--status-every", "0",
              "--preconditioner-subset", "600", "--adam-minutes", "0.02", "--lm-minutes", "0"]
    assert main(["--out", str(out), *common, "--full-lm-minutes", "0.02"]) == 0
    assert not tails_path(out).exists()  # the unweighted command before writes none
    assert main(["--out", str(out), *common, "--resume", "--full-lm-minutes", "0.04", "--tail-threshold", "1"]) == 0
    assert "tail weights" in capsys.readouterr().out
    written = torch.load(out.with_suffix(".checkpoint"), weights_only=False)["tail_weights"].numpy()
    assert 0 < np.count_nonzero(written != 1.0) < written.size  # some residuals in the tails, not all
    moved = tmp_path / "elsewhere" / "next.json"
    assert main(["--out", str(moved), *common, "--adam-minutes", "0", "--full-lm-minutes", "0.02", "--full-lm-steps",
                 "1", "--init-from", str(out), "--tail-weights-from", str(tails_path(out)), "--tail-keep"]) == 0
    continued = torch.load(moved.with_suffix(".checkpoint"), weights_only=False)["tail_weights"].numpy()
    assert np.allclose(continued, written, rtol=1e-6, atol=0) and not np.array_equal(continued, np.ones_like(written))
    recipe = load_model(moved, mechanism)[1]["recipe"]
    assert recipe["calls"][-1]["options"]["tail_weights_from"] == str(tails_path(out))
    capsys.readouterr()
    other_set = ["--samples", "3000", "--seed", "6", "--hidden", "12", "12", "--threads", "1"]
    assert main(["--out", str(tmp_path / "o.json"), *other_set, "--init-from", str(out), "--tail-weights-from",
                 str(tails_path(out)), "--tail-keep"]) == 2
    assert "seed" in capsys.readouterr().err and not (tmp_path / "o.json").exists()
    damaged = tmp_path / "d.tails.npz"
    damaged.write_bytes(tails_path(out).read_bytes()[:100])
    assert main(["--out", str(tmp_path / "d.json"), *common, "--init-from", str(out), "--tail-weights-from",
                 str(damaged), "--tail-keep"]) == 2
    assert "not a readable tail-weights file" in capsys.readouterr().err and not (tmp_path / "d.json").exists()


def test_a_fold_lies_just_outside_the_regions_corner_and_its_mirror_image(mechanism):
    """det W keeps its sign over the region, and changes it a little beyond the corner where the network's
    largest errors sit (x, y high, alpha, beta low: benchmarks/fk_fold.py), at the same distance beyond the
    mirror image of that corner (the mechanism's symmetry: x -> -x, beta -> -beta)."""
    from pm5dof_fk_training.fold import fold_distance

    lower, upper = mechanism.limits.lower, mechanism.limits.upper
    centre, half = (upper + lower) / 2, (upper - lower) / 2
    poses = make_dataset(mechanism, 2000, seed=17).poses
    determinants = np.array([np.linalg.det(mechanism.jacobian(q)) for q in poses])
    assert np.all(determinants > 0)
    corner = centre + half * np.array([0.92, 0.95, -0.83, -0.98, -0.84])
    distance = fold_distance(mechanism, corner)
    assert 1.0 < distance < 1.2
    direction = (corner - centre) / half
    direction /= np.abs(direction).max()
    before, after = (np.linalg.det(mechanism.jacobian(centre + half * direction * (distance + d)))
                     for d in (-1e-6, 1e-6))
    assert before > 0 > after
    mirrored = corner * np.array([-1, 1, 1, 1, -1])
    assert fold_distance(mechanism, mirrored) == pytest.approx(distance, abs=1e-6)
    # towards the opposite corner (x, y low, alpha, beta high) the region is far from any fold
    assert fold_distance(mechanism, centre - (corner - centre)) > 1.5
    with pytest.raises(ValueError, match="centre"):
        fold_distance(mechanism, centre)
