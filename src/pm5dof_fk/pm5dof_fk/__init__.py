"""pm5dof_fk: forward-kinematics estimators (Newton; the DNN of section 5.1; plug-ins of ``pm5dof.estimators``)
and the FK node."""
from .estimators import (
    DnnEstimator,
    Estimator,
    EstimatorContext,
    HybridEstimator,
    NewtonEstimator,
    make_estimator,
    method_names,
)
from .model_file import ModelFileError, load_model

__all__ = ["DnnEstimator", "Estimator", "EstimatorContext", "HybridEstimator", "NewtonEstimator", "make_estimator",
           "method_names", "ModelFileError", "load_model"]
