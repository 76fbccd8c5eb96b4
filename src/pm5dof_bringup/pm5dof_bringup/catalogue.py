"""What is installed: the control laws, forward-kinematics estimators and signal kinds a run can name, each with
its one-line description and its own parameters (``scripts/run.sh --list-laws``, ``scripts/pm5dof-param laws``).
"""
from __future__ import annotations

from pm5dof_graph import plugins


def _parameters(declared) -> list[str]:
    rows = []
    for param in declared:
        default = "" if repr(param.default) == "REQUIRED" else f" = {param.default!r}"
        allowed = param.allowed()
        rows.append(f"      {param.name}{default}{'  [' + allowed + ']' if allowed else ''}: {param.description}")
    return rows


def catalogue_text() -> str:
    """The plug-ins of every kind, by kind: name, distribution, description and parameters (as a params file
    names them), or the one-line reason one cannot be loaded."""
    from pm5dof_control.laws import LAWS
    from pm5dof_fk.estimators import ESTIMATORS
    from pm5dof_plant.physics import PLANTS
    from pm5dof_trajectory.signals import SIGNALS

    parts = []
    headings = ((LAWS, "control laws (--controller, --switch; the controller's kp, kv and friction_compensation are "
                       "given to every law, kp and kv settable live)"),
                (ESTIMATORS, "forward-kinematics estimators (--fk; fk's tolerance, fallback, mirror and model are "
                             "given to every estimator)"),
                (SIGNALS, "signal kinds (signal.kind in a signal's params file)"),
                (PLANTS, "plants (--plant; the plant node's sensors, drives, disturbance, guard and end stops act on "
                         "every plant alike)"))
    for kind, heading in headings:
        parts.append(f"{heading}:")
        for name, registration in kind.registered().items():
            try:
                cls = kind.load(name)
                declared = kind.own_parameters(cls)
            except plugins.PluginError as exc:
                parts.append(f"  {name} ({registration.distribution}): cannot be loaded: {exc}")
                continue
            needs = " [needs the FK estimate]" if getattr(cls, "needs_estimate", False) else ""
            parts.append(f"  {name} ({registration.distribution}){needs}: {plugins.summary(cls)}")
            parts.extend(_parameters(declared))
    parts.append("A class not installed: package.module:Class (imported with the current directory on the path).")
    return "\n".join(parts)
