"""Elastostatic calibration: stiffnesses identified from measured tips, with error bars.

:class:`Measurements` (tips measured under known loads, from arrays or a CSV file),
:func:`identify` (weighted least squares on the compliances, linear or nonlinear beam
model, with the covariance of the result), :func:`design_experiment` (the measurements
to take) and :func:`sensitivity` (the tips and their derivative w.r.t. the compliances,
the seam of a design of experiments). Parameter names:
:mod:`.parameters`.
"""

from .design import ExperimentDesign, design_experiment
from .fit import CONDITION_LIMIT, IdentificationResult, identify
from .measurements import Measurements
from .parameters import parameter_names
from .sensitivity import sensitivity

__all__ = [
    "CONDITION_LIMIT",
    "ExperimentDesign",
    "IdentificationResult",
    "Measurements",
    "design_experiment",
    "identify",
    "parameter_names",
    "sensitivity",
]
