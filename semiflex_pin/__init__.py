"""semiflex_pin: semi-flexible robot links for Pinocchio.

Virtual deflection joints inserted per link of any serial URDF, exact and first-order
(small-angle) forward kinematics, and the paper's closed forms (Jweeg & Al-Khafaji, 2012).
"""

from .arm import FlexibleArm, load_reference_arm
from .core import Payload, Wrench
from .deflection import (
    BeamModel,
    CallableDeflection,
    CircularSection,
    DeflectionModel,
    Material,
    NonlinearBeamModel,
    RectangularSection,
    RelativeDeflection,
    Section,
    TubeSection,
)
from .dynamics import DynamicsModel, Modes, Simulation, dynamics_model, modes, simulate
from .exceptions import (
    BeamRangeWarning,
    ConvergenceError,
    DynamicsWarning,
    InvalidOptionError,
    LinearizationWarning,
    MeasurementError,
    MemoryBudgetError,
    MissingDependencyError,
    ModelLoadError,
    NonFiniteError,
    OutOfPlaneError,
    OutOfRangeError,
    OutputError,
    ParameterError,
    SemiflexError,
    ShapeError,
    SingularityError,
    TargetWarning,
    TopologyError,
    UnknownNameError,
    UnreachableTargetError,
    UnsupportedJointError,
)
from .identification import (
    ExperimentDesign,
    IdentificationResult,
    Measurements,
    design_experiment,
    identify,
)
from .ik import IKResult, solve_ik, tip_error
from .kinematics.jacobians import frame_jacobians, total_jacobian
from .memory import get_memory_budget, memory_budget, set_memory_budget
from .paper.experiment import calibrate_height, reproduce
from .paper.measured import MeasuredDeflection
from .paper.sweep import paper_sweep, run_sweep
from .spec import ArmSpec, load_arm_spec
from .urdf import extend_urdf, serial_chain_urdf, urdf_from_dh, urdf_from_model
from .workspace import ErrorMap, error_map, write_error_map

__version__ = "0.2.0"

__all__ = [
    "BeamModel",
    "BeamRangeWarning",
    "CallableDeflection",
    "CircularSection",
    "DeflectionModel",
    "ErrorMap",
    "Material",
    "NonlinearBeamModel",
    "RectangularSection",
    "RelativeDeflection",
    "Section",
    "TubeSection",
    "ConvergenceError",
    "DynamicsModel",
    "DynamicsWarning",
    "FlexibleArm",
    "Modes",
    "Simulation",
    "ArmSpec",
    "ExperimentDesign",
    "IKResult",
    "IdentificationResult",
    "InvalidOptionError",
    "LinearizationWarning",
    "MeasuredDeflection",
    "Measurements",
    "MeasurementError",
    "MemoryBudgetError",
    "MissingDependencyError",
    "ModelLoadError",
    "NonFiniteError",
    "OutOfPlaneError",
    "OutOfRangeError",
    "OutputError",
    "ParameterError",
    "Payload",
    "SemiflexError",
    "ShapeError",
    "SingularityError",
    "TargetWarning",
    "TopologyError",
    "UnknownNameError",
    "UnreachableTargetError",
    "UnsupportedJointError",
    "Wrench",
    "__version__",
    "calibrate_height",
    "design_experiment",
    "dynamics_model",
    "error_map",
    "extend_urdf",
    "frame_jacobians",
    "get_memory_budget",
    "identify",
    "load_arm_spec",
    "load_reference_arm",
    "memory_budget",
    "modes",
    "paper_sweep",
    "reproduce",
    "run_sweep",
    "serial_chain_urdf",
    "set_memory_budget",
    "simulate",
    "solve_ik",
    "tip_error",
    "total_jacobian",
    "urdf_from_dh",
    "urdf_from_model",
    "write_error_map",
]
