"""The core model of a flexible arm: the extended Pinocchio model, its layout, single FK.

:class:`ArmModel` (names, frames, configuration, single forward kinematics, the attached
deflection model) is what the layers above take; :class:`ArmLayout` its immutable index
maps and the one per-arm cache; :class:`ChainProgram` the compiled chain of a frame, shared
by the single linearised FK and the batch kinematics.
"""

from .chain import PLANAR_TOL, ChainProgram, Work, frame_program, linearized_block, program
from .layout import ArmLayout, find_frame
from .loads import (
    EXPRESSED,
    BoundWrench,
    Payload,
    Wrench,
    as_payload,
    batch_payloads,
    bind_wrenches,
)
from .model import LINEARIZATION_WARN_ANGLE, ArmModel, DeflectionProvider

__all__ = [
    "LINEARIZATION_WARN_ANGLE",
    "PLANAR_TOL",
    "ArmLayout",
    "ArmModel",
    "BoundWrench",
    "ChainProgram",
    "DeflectionProvider",
    "EXPRESSED",
    "Payload",
    "Work",
    "Wrench",
    "as_payload",
    "batch_payloads",
    "bind_wrenches",
    "find_frame",
    "frame_program",
    "linearized_block",
    "program",
]
