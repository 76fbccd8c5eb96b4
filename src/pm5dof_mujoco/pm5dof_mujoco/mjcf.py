"""An MJCF model of the SPR-4SPU mechanism, generated from the mechanism's parameters (config/mechanism.yaml).

The same mechanism as the Lagrangian model (docs/model.md), built the way a multibody engine sees it:
- the end-effector is a free body with its frame at o' (bottom centre), mass m3 at ``e3 H`` above o' and the
  principal inertias Ixx, Iyy, Izz;
- each limb i is a *sleeve* body with a ball joint at B_i (mass m1, CoM e1 behind B_i, inertia Jc1 about the
  axes normal to the limb) carrying a *screw* body on a slide joint along the limb (mass m2, CoM e2 from its
  platform end, inertia Jc2). The slide coordinate is the leg length L_i: the screw's frame sits at its
  platform end, which is at B_i + L_i u_i. Both get a tiny inertia ``axial_inertia`` about the limb axis,
  which the paper's model ignores (it keeps the spin about the axis from being massless);
- the loops are closed by ``connect`` equalities between sites: at P_i for the four S-P-U limbs (the universal
  joint's axes are free, as a ball's), and for the S-P-R limb 1 at P_1 and at a second point ``revolute_arm``
  along the revolute axis (the end-effector's x axis), which makes the screw and the end-effector share that
  axis: the plane constraint of eq. 4;
- a force actuator on each slide (positive extends the leg, as F in eq. 31); no contacts; RK4 at ``timestep``
  with stiff constraint settings.
"""
from __future__ import annotations

from dataclasses import dataclass
from xml.sax.saxutils import quoteattr

import numpy as np

from pm5dof_plant import symbolic
from pm5dof_plant.parameters import MechanismParameters


@dataclass(frozen=True)
class EngineSettings:
    """How the MuJoCo model is integrated (not a property of the mechanism)."""

    timestep: float = 1e-4          # s; RK4
    axial_inertia: float = 1e-9     # kg m^2 about each limb axis (the paper's model has none; see the report)
    revolute_arm: float = 0.1       # m between the two connect points of the S-P-R limb
    solref: tuple = (2e-4, 1.0)     # equality constraints: time constant (s, >= 2 timesteps) and damping ratio
    solimp: tuple = (0.9999, 0.9999, 0.001, 0.5, 2.0)
    iterations: int = 200
    tolerance: float = 1e-14


def base_points(p: MechanismParameters) -> np.ndarray:
    """B_1..B_5 in the base frame (appendix A1): the model's own definition, as a (5, 3) array."""
    return np.array([np.array(point).ravel() for point in symbolic.base_points(p.R1)], dtype=float)


def platform_points(p: MechanismParameters) -> np.ndarray:
    """P_1'..P_5' in the end-effector frame (appendix A2 with the b_k erratum): the model's own definition."""
    return np.array([np.array(point).ravel() for point in symbolic.platform_points(p.R2, p.H)], dtype=float)


def _vec(values) -> str:
    return " ".join(repr(float(v)) for v in values)


def build_mjcf(p: MechanismParameters, settings: EngineSettings = EngineSettings()) -> str:
    """The MJCF text of the mechanism with parameters ``p``."""
    base, platform = base_points(p), platform_points(p)
    eps = settings.axial_inertia
    solref, solimp = _vec(settings.solref), _vec(settings.solimp)
    limbs = []
    for i in range(5):
        n = i + 1
        limbs.append(f"""
    <body name="sleeve{n}" pos={quoteattr(_vec(base[i]))}>
      <joint name="ball{n}" type="ball"/>
      <inertial pos="0 0 {-p.e1!r}" mass="{p.m1!r}" diaginertia="{p.Jc1 or eps!r} {p.Jc1 or eps!r} {eps!r}"/>
      <body name="screw{n}">
        <joint name="leg{n}" type="slide" axis="0 0 1"/>
        <inertial pos="0 0 {-p.e2!r}" mass="{p.m2!r}" diaginertia="{p.Jc2 or eps!r} {p.Jc2 or eps!r} {eps!r}"/>
        <site name="tip{n}" pos="0 0 0"/>{f'''
        <site name="tip_axis{n}" pos="{settings.revolute_arm!r} 0 0"/>''' if n == 1 else ""}
      </body>
    </body>""")
    platform_sites = "".join(f"""
      <site name="p{i + 1}" pos={quoteattr(_vec(platform[i]))}/>""" for i in range(5))
    axis_site = platform[0] + np.array([settings.revolute_arm, 0.0, 0.0])
    com = [0.0, 0.0, p.e3 * p.H]
    equalities = "".join(f"""
    <connect site1="tip{i + 1}" site2="p{i + 1}" solref="{solref}" solimp="{solimp}"/>""" for i in range(5))
    equalities += f"""
    <connect site1="tip_axis1" site2="p1_axis" solref="{solref}" solimp="{solimp}"/>"""
    actuators = "".join(f"""
    <motor name="force{i + 1}" joint="leg{i + 1}" gear="1"/>""" for i in range(5))
    return f"""<mujoco model="pm5dof_spr_4spu">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{settings.timestep!r}" integrator="RK4" gravity="0 0 {-p.g!r}" iterations="{settings.iterations}"
          tolerance="{settings.tolerance!r}" solver="Newton" cone="pyramidal">
    <flag contact="disable" warmstart="enable"/>
  </option>
  <worldbody>{"".join(limbs)}
    <body name="end_effector">
      <freejoint name="platform"/>
      <inertial pos={quoteattr(_vec(com))} mass="{p.m3!r}" diaginertia="{p.Ixx!r} {p.Iyy!r} {p.Izz!r}"/>{platform_sites}
      <site name="p1_axis" pos={quoteattr(_vec(axis_site))}/>
    </body>
  </worldbody>
  <equality>{equalities}
  </equality>
  <actuator>{actuators}
  </actuator>
</mujoco>
"""


def main(argv=None) -> int:
    """Print (or write) the MJCF of a mechanism parameters file:
    ``python -m pm5dof_mujoco.mjcf [--config F] [--out F]``."""
    import argparse
    import sys
    from pathlib import Path

    from pm5dof_plant.parameters import load_mechanism

    parser = argparse.ArgumentParser(prog="python -m pm5dof_mujoco.mjcf", description=main.__doc__)
    parser.add_argument("--config", type=Path, help="a mechanism params file (default: config/mechanism.yaml)")
    parser.add_argument("--out", type=Path, help="write here instead of printing")
    args = parser.parse_args(argv)
    parameters, _ = load_mechanism(args.config)
    text = build_mjcf(parameters)
    if args.out:
        args.out.write_text(text)
    else:
        sys.stdout.write(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
