"""Inverse kinematics, rigid and deflection-compensating."""

from .solver import IKResult, solve_ik, tip_error

__all__ = ["IKResult", "solve_ik", "tip_error"]
