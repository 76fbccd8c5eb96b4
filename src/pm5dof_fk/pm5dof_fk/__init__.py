"""pm5dof_fk: forward-kinematics estimators (Newton; the DNN of section 5.1) and the FK node."""
from .estimators import METHODS, DnnEstimator, Estimator, HybridEstimator, NewtonEstimator, make_estimator
from .model_file import ModelFileError, load_model

__all__ = ["METHODS", "DnnEstimator", "Estimator", "HybridEstimator", "NewtonEstimator", "make_estimator",
           "ModelFileError", "load_model"]
