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
    from pm5dof_control.laws import law_class, own_parameters
    from pm5dof_fk.estimators import estimator_class, section
    from pm5dof_trajectory.signals import PREFIX, signal_class

    def laws(name):
        return law_class(name), own_parameters(law_class(name))

    def estimators(name):
        cls = estimator_class(name)
        return cls, plugins.declared_as(section(cls), cls.parameters, True, name)

    def signals(name):
        cls = signal_class(name)
        return cls, plugins.declared_as(PREFIX, cls.parameters, False, name)

    parts = []
    headings = {"law": ("control laws (--controller, --switch; the controller's kp, kv and friction_compensation "
                        "are given to every law)", laws),
                "estimator": ("forward-kinematics estimators (--fk; fk's tolerance, fallback, mirror and model are "
                              "given to every estimator)", estimators),
                "signal": ("signal kinds (signal.kind in a signal's params file)", signals)}
    for kind, (heading, describe) in headings.items():
        parts.append(f"{heading}:")
        for name, registration in plugins.registered(kind).items():
            try:
                cls, declared = describe(name)
            except plugins.PluginError as exc:
                parts.append(f"  {name} ({registration.distribution}): cannot be loaded: {exc}")
                continue
            needs = " [needs the FK estimate]" if getattr(cls, "needs_estimate", False) else ""
            parts.append(f"  {name} ({registration.distribution}){needs}: {plugins.summary(cls)}")
            parts.extend(_parameters(declared))
    parts.append("A class not installed: package.module:Class (imported with the current directory on the path).")
    return "\n".join(parts)
