"""pm5dof_plant: the mechanism model, the plant integrator and the plant node.

The library parts (everything but ``node``) import without ROS.
"""
from pm5dof_graph.params import ConfigError

from .disturbance import CuttingDisturbance
from .friction import limb_friction
from .model import COORDINATES, ForwardKinematicsError, Mechanism, WorkspaceError
from .parameters import load_mechanism, load_plant
from .plant import Plant

__all__ = ["ConfigError", "CuttingDisturbance", "limb_friction", "COORDINATES", "ForwardKinematicsError",
           "Mechanism", "WorkspaceError", "load_mechanism", "load_plant", "Plant"]
