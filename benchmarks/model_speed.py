#!/usr/bin/env python3
"""Speed of the model: the compiled CasADi model against the plain-numpy finite-difference model.

Both are timed in the same run, call by call, through their Python APIs, on the same states.
    python benchmarks/model_speed.py [--repeat 7]
Prints a markdown table: median microseconds per call and the ratio numpy / compiled.
"""
import argparse
import statistics
import time

import numpy as np

from pm5dof_plant import Mechanism, Plant, compiled, load_plant
from pm5dof_plant.numeric_model import NumericModel


def per_call(function, calls, repeat):
    """Median over ``repeat`` rounds of the mean time of ``calls`` calls, in microseconds."""
    rounds = []
    for _ in range(repeat):
        start = time.perf_counter()
        for _ in range(calls):
            function()
        rounds.append((time.perf_counter() - start) / calls * 1e6)
    return statistics.median(rounds)


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeat", type=int, default=7)
    args = parser.parse_args()
    mechanism = Mechanism.from_config()
    numeric = NumericModel(mechanism.parameters)
    friction, _, integrator = load_plant()
    q = np.array([0.05, -0.04, -0.62, 0.1, -0.08])
    qd = np.array([0.3, 0.2, -0.1, 0.5, -0.4])
    force = mechanism.holding_forces(q)
    plant = Plant(mechanism, integrator, friction, q, qd)

    def numeric_sample():
        # the same RK4 sample (substeps x 4 stages) driven by the numpy model
        h = integrator.sample_period / integrator.substeps
        state_q, state_qd = q.copy(), qd.copy()
        for _ in range(integrator.substeps):
            def rhs(a, b):
                rates = numeric.jacobian(a) @ b
                ff = friction.coulomb * np.tanh(rates / friction.smoothing_velocity) + friction.viscous * rates
                return numeric.forward_dynamics(a, b, force, None, ff)
            k1 = rhs(state_q, state_qd)
            k2 = rhs(state_q + h / 2 * state_qd, state_qd + h / 2 * k1)
            k3 = rhs(state_q + h / 2 * (state_qd + h / 2 * k1), state_qd + h / 2 * k2)
            k4 = rhs(state_q + h * (state_qd + h / 2 * k2), state_qd + h * k3)
            state_q = state_q + h / 6 * (6 * state_qd + h * (k1 + k2 + k3))
            state_qd = state_qd + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)

    rows = [
        ("forward_dynamics(q, qd, F)", lambda: mechanism.forward_dynamics(q, qd, force),
         lambda: numeric.forward_dynamics(q, qd, force), 20000, 3),
        ("mass_matrix(q)", lambda: mechanism.mass_matrix(q), lambda: numeric.mass_matrix(q), 20000, 3),
        ("coriolis(q, qd)", lambda: mechanism.coriolis(q, qd), lambda: numeric.coriolis(q, qd), 20000, 3),
        ("gravity(q)", lambda: mechanism.gravity(q), lambda: numeric.gravity(q), 20000, 10),
        ("jacobian(q)", lambda: mechanism.jacobian(q), lambda: numeric.jacobian(q), 20000, 100),
        (f"plant sample (1 ms, {integrator.substeps} RK4 substeps)", lambda: plant.step(force),
         numeric_sample, 5000, 1),
    ]
    print(f"backend: {compiled.backend()}")
    print(f"median of {args.repeat} rounds, microseconds per call\n")
    print("| quantity | compiled CasADi (us) | numpy finite differences (us) | ratio |")
    print("|---|---:|---:|---:|")
    for name, fast, slow, fast_calls, slow_calls in rows:
        fast_us = per_call(fast, fast_calls, args.repeat)
        slow_us = per_call(slow, slow_calls, args.repeat)
        print(f"| {name} | {fast_us:.1f} | {slow_us:,.0f} | {slow_us / fast_us:,.0f}x |")


if __name__ == "__main__":
    main()
