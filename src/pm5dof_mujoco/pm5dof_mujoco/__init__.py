"""The mechanism in MuJoCo, generated from config/mechanism.yaml, to validate the Lagrangian model (section 4)."""
from .engine import MujocoPlant, euler_from_rotation
from .mjcf import EngineSettings, build_mjcf

__all__ = ["EngineSettings", "MujocoPlant", "build_mjcf", "euler_from_rotation"]
