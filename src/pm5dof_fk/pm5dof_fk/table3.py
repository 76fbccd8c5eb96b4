"""The paper's Table 3 (section 5.1; ``docs/model.md``, "Figures to compare with"): its DNN's max abs error and
MSE on 10,000 fresh poses, per output and for ||IK(q_hat) - L||, the targets of the ``dnn`` estimator.
The one place these figures are written; the benchmarks divide by them."""
import numpy as np

OUTPUTS = ("x", "y", "z", "alpha", "beta")
# symbol: (max abs error, MSE), in m and m^2 for x, y, z and ||L||, rad and rad^2 for alpha and beta
TABLE3 = {"x": (3.04e-6, 3.84e-13), "y": (3.50e-6, 3.32e-13), "z": (4.82e-6, 7.05e-13),
          "alpha": (1.32e-5, 5.06e-12), "beta": (2.62e-5, 8.41e-12), "L": (6.98e-6, 3.33e-12)}
TABLE3_MAX = np.array([TABLE3[name][0] for name in OUTPUTS])
TABLE3_MSE = np.array([TABLE3[name][1] for name in OUTPUTS])


def accuracy(network, dataset, mechanism) -> dict:
    """Table 3's figures: max |error| and MSE per coordinate, and of ||IK(q^) - L||."""
    estimate = network(dataset.lengths)
    error = estimate - dataset.poses
    residual = np.array([np.linalg.norm(mechanism.leg_lengths(q) - legs)
                         for q, legs in zip(estimate, dataset.lengths, strict=True)])
    names = ("x", "y", "z", "alpha", "beta")
    result = {name: {"max": float(np.max(np.abs(error[:, i]))), "mse": float(np.mean(error[:, i] ** 2))}
              for i, name in enumerate(names)}
    result["L"] = {"max": float(residual.max()), "mse": float(np.mean(residual ** 2))}
    return result
