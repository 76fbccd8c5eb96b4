"""pm5dof_control: the control laws of eqs. 32-34 (plug-ins of ``pm5dof.laws``), a ROS-free closed-loop
simulation, and the controller node."""
from .laws import ControlLaw, ControlSettings, LawContext, Sample, law_names, load_control, make_law

__all__ = ["ControlLaw", "ControlSettings", "LawContext", "Sample", "law_names", "load_control", "make_law"]
