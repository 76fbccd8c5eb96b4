"""Write tests/data/closed_loop.json: the plain closed loop's tracking errors over 0.5 s for each controller in
each case (computed torque with both FK estimators), the numbers tests/control/test_control.py pins.

    python tests/data/pin_closed_loop.py        # in the shell of the README; rerun only for a deliberate change

A change of gain, signal, tolerance, friction, disturbance or model moves them; the test then fails until this is
rerun and the change is explained in its commit.
"""
from __future__ import annotations

import json
from pathlib import Path

from pm5dof_bag.metrics import error_stats
from pm5dof_loop.simulation import simulate_scenario

DURATION = 0.5
CASES = [(case, controller, fk) for case in ("case1", "case2")
         for controller, fk in (("pd", None), ("feedforward", None), ("computed_torque", "dnn"),
                                ("computed_torque", "newton"))]


def pins() -> dict:
    result = {}
    for case, controller, fk in CASES:
        run = simulate_scenario(case, controller, DURATION, fk_method=fk)
        stats = error_stats(run.position_error)
        result[f"{case}/{controller}" + (f"/{fk}" if fk else "")] = {
            "rms": [stats[name]["rms"] for name in ("x", "y", "z", "alpha", "beta", "position")],
            "max": [stats[name]["max"] for name in ("x", "y", "z", "alpha", "beta", "position")],
            "final_q": run.truth[-1].tolist()}
    return result


if __name__ == "__main__":
    path = Path(__file__).with_name("closed_loop.json")
    path.write_text(json.dumps({"duration": DURATION, "runs": pins()}, indent=1) + "\n")
    print(f"wrote {path}")
