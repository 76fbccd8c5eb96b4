"""pm5dof_control: the control laws of eqs. 32-34 (plug-ins of ``pm5dof.laws``), the controller's step (``step``)
and the controller node; the plain closed loop that assembles them with the plant is ``pm5dof_loop``."""
from .laws import ControlLaw, ControlSettings, LawContext, Sample, law_names, load_control, make_law

__all__ = ["ControlLaw", "ControlSettings", "LawContext", "Sample", "law_names", "load_control", "make_law"]
