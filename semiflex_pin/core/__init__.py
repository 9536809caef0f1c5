"""The core model of a flexible arm: the extended Pinocchio model, its layout, single FK.

:class:`ArmModel` (names, frames, configuration, single forward kinematics, the attached
deflection model) is what the layers above take; :class:`ArmLayout` its immutable index
maps and the one per-arm cache; :mod:`.pinocchio_data` the one seam between the
arm's kinematics and Pinocchio's ``Data`` (at most one per model and thread, none for a
large model). The compiled chain of a frame, shared by the single
linearised FK and the batch kinematics, is internal machinery (``core.chain``, re-exported
here for the layers above; not part of the public API).
"""

from .chain import (
    LINEARIZATION_WARN_ANGLE,
    PLANAR_TOL,
    ChainProgram,
    Work,
    frame_program,
    linearized_block,
    program,
    warn_linearization,
)
from .layout import ArmLayout, find_frame
from .loads import (
    EXPRESSED,
    PLANE_TOL,
    BoundWrench,
    LoadPlane,
    Payload,
    Wrench,
    arm_gravity,
    as_payload,
    batch_payloads,
    bind_wrenches,
    load_plane,
    planar_payload,
)
from .model import ArmModel, DeflectionProvider
from .pinocchio_data import (
    DATA_LIMIT,
    Placements,
    aligned_frame_jacobian,
    frame_placement,
    joint_twists,
    new_data,
    placements,
    uses_data,
)

__all__ = [
    "DATA_LIMIT",
    "LINEARIZATION_WARN_ANGLE",
    "PLANAR_TOL",
    "PLANE_TOL",
    "ArmLayout",
    "ArmModel",
    "BoundWrench",
    "ChainProgram",
    "DeflectionProvider",
    "EXPRESSED",
    "LoadPlane",
    "Payload",
    "Placements",
    "Work",
    "Wrench",
    "aligned_frame_jacobian",
    "arm_gravity",
    "as_payload",
    "batch_payloads",
    "bind_wrenches",
    "find_frame",
    "frame_placement",
    "frame_program",
    "joint_twists",
    "load_plane",
    "linearized_block",
    "new_data",
    "placements",
    "planar_payload",
    "program",
    "uses_data",
    "warn_linearization",
]
