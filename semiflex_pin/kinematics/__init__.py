"""Kinematics of many configurations (batches) and Jacobians of a flexible arm."""

from .batch import deflection_batch, forward_kinematics_batch, tip_position_batch
from .jacobians import (
    frame_jacobian,
    frame_jacobians,
    linearized_pose_derivatives,
    total_jacobian,
)

__all__ = [
    "deflection_batch",
    "forward_kinematics_batch",
    "frame_jacobian",
    "frame_jacobians",
    "linearized_pose_derivatives",
    "tip_position_batch",
    "total_jacobian",
]
