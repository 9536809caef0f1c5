"""The kinematic chain of one frame, compiled from the Pinocchio model into small typed ops.

A :class:`ChainProgram` evaluates the pose of one frame of an arm, exact or with the
first-order deflection blocks of eq (19), on one configuration (Python floats:
:meth:`ChainProgram.pose_scalar`) or on whole chunks of configurations (numpy): the single
linearised FK of :class:`~semiflex_pin.core.ArmModel` and the batch kinematics
(:mod:`semiflex_pin.kinematics.batch`) run the same program.

Modules: :mod:`.steps` reads the chain from the Pinocchio model; :mod:`.planar` and
:mod:`.spatial` compile and run its program (complex numbers in the x-y plane, rotations
and vectors otherwise); :mod:`.compiled` is the compiled chain of a frame.
"""

from .compiled import VARIANTS, ChainProgram, Work, frame_program, program, single_function
from .steps import LINEARIZATION_WARN_ANGLE, PLANAR_TOL, linearized_block, warn_linearization

__all__ = [
    "LINEARIZATION_WARN_ANGLE",
    "PLANAR_TOL",
    "VARIANTS",
    "ChainProgram",
    "Work",
    "frame_program",
    "linearized_block",
    "program",
    "single_function",
    "warn_linearization",
]
