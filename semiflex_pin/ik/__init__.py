"""Inverse kinematics, rigid and deflection-compensating.

:func:`solve_ik` (:mod:`.solve`) finds θ that puts the deflected tip on a target: the
target and the arm's geometry (:mod:`.targets`), the solver's one iteration loop
(:mod:`.solver`), and its outcome (:mod:`.result`).
"""

from .result import IKResult
from .solve import solve_ik, tip_error

__all__ = ["IKResult", "solve_ik", "tip_error"]
