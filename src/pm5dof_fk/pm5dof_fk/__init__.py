"""pm5dof_fk: forward-kinematics estimators (Newton; the DNN of section 5.1) and the FK node."""
from .estimators import METHODS, Estimator, NewtonEstimator, make_estimator

__all__ = ["METHODS", "Estimator", "NewtonEstimator", "make_estimator"]
