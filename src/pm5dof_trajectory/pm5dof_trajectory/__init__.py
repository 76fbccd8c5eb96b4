"""pm5dof_trajectory: the paper's leading signals and the trajectory node."""
from .signals import SinusoidalSignal, load_signal, load_signals
from .validation import check_trajectory

__all__ = ["SinusoidalSignal", "load_signal", "load_signals", "check_trajectory"]
