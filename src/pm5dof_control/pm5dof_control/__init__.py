"""pm5dof_control: the control laws of eqs. 32-34, a ROS-free closed-loop simulation, and the controller node."""
from .laws import CONTROLLERS, ControlSettings, Sample, load_control, make_law

__all__ = ["CONTROLLERS", "ControlSettings", "Sample", "load_control", "make_law"]
