"""Exceptions raised by semiflex_pin: one base class, one subclass per kind of failure."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


class SemiflexError(Exception):
    """Base class of every error semiflex_pin raises on purpose."""


class ModelLoadError(SemiflexError):
    """A URDF file is missing, unreadable or malformed."""


class UnknownNameError(SemiflexError, KeyError):
    """A link, frame or joint name that the model does not have.

    Attributes:
        name: The name given; None when the raiser has none.
        candidates: The names that would do (all of them, or the closest), in the order
            the message lists them; empty when the raiser has none.
    """

    def __init__(
        self, message: str, *, name: str | None = None, candidates: Sequence[str] = ()
    ) -> None:
        super().__init__(message)
        self.name = name
        self.candidates = tuple(candidates)

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0]) if self.args else ""


class TopologyError(SemiflexError):
    """The kinematic tree does not allow what was asked (no distal frame, a branch, ...)."""


class UnsupportedJointError(SemiflexError):
    """A joint type that semiflex_pin cannot model (floating, planar, ...)."""


class InvalidOptionError(SemiflexError, ValueError):
    """An option outside its allowed set, e.g. ``dofs`` other than planar or spatial."""


class ShapeError(SemiflexError, ValueError):
    """An array of the wrong shape."""


class NonFiniteError(SemiflexError, ValueError):
    """A NaN or an infinity where a finite number is needed."""


class ParameterError(SemiflexError, ValueError):
    """A physical parameter out of its range (negative payload, non-positive E or length, ...)."""


class MeasurementError(SemiflexError, ValueError):
    """A measurement file that cannot be used (missing column, NaN, too few loads, ...)."""


class OutOfRangeError(SemiflexError, ValueError):
    """A configuration outside the range that a model was built for (no extrapolation)."""


class UnreachableTargetError(SemiflexError):
    """An inverse-kinematics target that the arm cannot reach.

    Attributes:
        closest: The closest reachable point found, (3,) in O0 [m]; None when the raiser
            has none.
    """

    def __init__(self, message: str, *, closest: np.ndarray | None = None) -> None:
        super().__init__(message)
        self.closest = None if closest is None else np.array(closest, dtype=float)


class ConvergenceError(SemiflexError):
    """An iterative solver that did not converge.

    Attributes:
        result: What the solver reached (e.g. the failed ``IKResult``); None when the
            raiser has nothing to return.
    """

    def __init__(self, message: str, *, result: object | None = None) -> None:
        super().__init__(message)
        self.result = result


class SingularityError(SemiflexError):
    """A singular configuration where a regular one is needed."""


class OutputError(SemiflexError, OSError):
    """An output file or directory that cannot be written."""


class MemoryBudgetError(SemiflexError, MemoryError):
    """A call that would allocate more memory than the budget (:mod:`semiflex_pin.memory`).

    Raised before anything is allocated, with what reduces the need.

    Attributes:
        estimate: What the call would allocate [bytes].
        budget: The budget in force [bytes].
    """

    def __init__(self, message: str, *, estimate: float, budget: float) -> None:
        super().__init__(message)
        self.estimate = float(estimate)
        self.budget = float(budget)


class MissingDependencyError(SemiflexError, ImportError):
    """An optional dependency (meshcat, sympy, ...) that is not installed."""


class LinearizationWarning(UserWarning):
    """The deflection is large enough that the first-order model (eq 19) is poor."""


class BeamRangeWarning(UserWarning):
    """A beam bends so far that the linear (small-deflection) beam model errs by over 1 %."""


class TargetWarning(UserWarning):
    """An IK target was adjusted.

    A pose's rotation orthonormal to a few digits only (float32, printed) is replaced by the
    nearest rotation.
    """


class DynamicsWarning(UserWarning):
    """A dynamics input was completed or adjusted.

    Rotary inertia taken from the beam section, or a time step halved where the implicit
    solve did not converge.
    """


__all__ = [
    "BeamRangeWarning",
    "DynamicsWarning",
    "ConvergenceError",
    "InvalidOptionError",
    "LinearizationWarning",
    "MeasurementError",
    "MemoryBudgetError",
    "MissingDependencyError",
    "ModelLoadError",
    "NonFiniteError",
    "OutOfRangeError",
    "OutputError",
    "ParameterError",
    "SemiflexError",
    "ShapeError",
    "SingularityError",
    "TargetWarning",
    "TopologyError",
    "UnknownNameError",
    "UnreachableTargetError",
    "UnsupportedJointError",
]
