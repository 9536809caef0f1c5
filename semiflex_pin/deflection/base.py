"""The interface of a deflection model ε = E(F, q) (paper eq 25), and any callable as one."""

from __future__ import annotations

import abc
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..exceptions import InvalidOptionError, NonFiniteError, ParameterError, ShapeError
from ..validation import as_array, check_payload, check_payloads, check_workers
from ..validation import is_numeric as _numeric

if TYPE_CHECKING:
    from ..core import ArmModel

__all__ = ["FD_STEP", "CallableDeflection", "DeflectionModel"]

#: Central finite-difference step of :meth:`DeflectionModel.jacobian` [rad] (prismatic: [m]).
FD_STEP = 1e-6


# ---------------------------------------------------------------------- interface
class DeflectionModel(abc.ABC):
    """A deflection model ε = E(F, q) (paper eq 25): joint angles and payload to deflections.

    A model returns, for joint angles θ and a payload mass hanging at the tip frame, the
    deflection array of its arm: one row per flexible link, (δx, δy, dφ) for planar arms or
    (δx, δy, δz, dψ, dβ, dφ) for spatial ones [m, rad], in the link's distal frame O_i^I.
    Subclasses implement :meth:`__call__` (use :meth:`check_inputs` on its arguments);
    :meth:`batch` and :meth:`jacobian` have generic defaults.

    Attributes:
        arm: The arm the model is built for, or None when it does not know one.
    """

    arm: ArmModel | None = None

    @abc.abstractmethod
    def __call__(self, theta: np.ndarray, payload: float = 0.0) -> np.ndarray:
        """Deflection of every flexible link.

        Args:
            theta: Joint angles, shape (n,) [rad].
            payload: Mass hanging at the tip frame [kg], >= 0.

        Returns:
            The deflection array, shape (m, k) [m, rad].
        """

    def check_inputs(self, theta: ArrayLike, payload: object) -> tuple[NDArray[np.float64], float]:
        """Validated ``theta`` (shape (n,), finite) and ``payload`` (finite, >= 0 [kg]).

        Raises:
            ShapeError: ``theta`` of the wrong shape, ``payload`` not a number.
            NonFiniteError: A NaN or inf.
            ParameterError: A negative payload.
        """
        if self.arm is not None:
            return self.arm.check_theta(theta), check_payload(payload)
        raw = np.asarray(theta, dtype=float) if _numeric(theta) else None
        if raw is None or raw.ndim != 1:
            raise ShapeError(f"theta must be a 1-D numeric array [rad], got {theta!r}")
        theta_arr = as_array(raw, raw.shape, "theta", " [rad]")
        return theta_arr, check_payload(payload)

    def check_batch_inputs(
        self, thetas: object, payloads: object
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Validated ``thetas`` (shape (N, n), finite) and ``payloads`` ((N,), >= 0 [kg]).

        Raises:
            ShapeError: A wrong shape, or thetas and payloads of different N.
            NonFiniteError: A NaN or inf.
            ParameterError: A negative payload.
        """
        if self.arm is not None:
            n = len(self.arm.joint_names)
        else:
            arr = np.asarray(thetas, dtype=float) if _numeric(thetas) else None
            if arr is None or arr.ndim != 2:
                raise ShapeError(f"thetas must be a 2-D numeric array (N, n) [rad], got {thetas!r}")
            n = arr.shape[1]
        arr = np.asarray(thetas, dtype=float) if _numeric(thetas) else None
        count = arr.shape[0] if arr is not None and arr.ndim == 2 else -1
        if count < 0:
            raise ShapeError(
                f"thetas must be a numeric array of shape (N, {n}) [rad], got "
                f"{'shape ' + str(arr.shape) if arr is not None else repr(thetas)}"
            )
        theta_arr = as_array(arr, (count, n), "thetas", " [rad], one row per configuration")
        return theta_arr, check_payloads(payloads, count)

    def batch(
        self, thetas: np.ndarray, payloads: np.ndarray, workers: int | None = None
    ) -> np.ndarray:
        """Deflections of N configurations (default: a loop over :meth:`__call__`).

        Args:
            thetas: Joint angles, shape (N, n) [rad].
            payloads: Payload per configuration, shape (N,) [kg].
            workers: None or 1: the loop runs in this process, the only place it runs (a
                wrapped function need not survive pickling); more is refused.

        Returns:
            Shape (N, m, k) [m, rad].

        Raises:
            ParameterError: ``workers`` not None or an integer >= 1.
            InvalidOptionError: ``workers`` > 1.
        """
        self.check_in_process(workers)
        thetas, payloads = self.check_batch_inputs(thetas, payloads)
        out = [np.asarray(self(t, p), dtype=float) for t, p in zip(thetas, payloads)]
        if not out:
            shape = self.arm.deflection_shape if self.arm is not None else (0, 0)
            return np.zeros((0, *shape))
        return np.stack(out)

    def check_in_process(self, workers: object) -> None:
        """Accept ``workers`` of a model whose batch runs only in the calling process.

        Raises:
            ParameterError: ``workers`` not None or an integer >= 1.
            InvalidOptionError: ``workers`` > 1 (the message names the model).
        """
        count = check_workers(workers)
        if count is not None and count > 1:
            raise InvalidOptionError(
                f"workers={count}: deflection model {self!r} evaluates its batch in this "
                "process only; pass workers=None or 1 (BeamModel(..., nonlinear=True) runs "
                "over processes)"
            )

    def jacobian(self, theta: np.ndarray, payload: float = 0.0) -> np.ndarray:
        """dε/dθ by central finite differences, step :data:`FD_STEP` (1e-6 rad).

        The truncation error is O(h²) ≈ 1e-12 relative for smooth models, the rounding
        error about 1e-10 relative.

        Args:
            theta: Joint angles, shape (n,) [rad].
            payload: Mass hanging at the tip frame [kg].

        Returns:
            Shape (m, k, n): entry [i, r, j] is d ε[i, r] / d θ_j [m/rad, rad/rad].
        """
        theta, payload = self.check_inputs(theta, payload)
        cols = []
        for j in range(theta.size):
            step = np.zeros_like(theta)
            step[j] = FD_STEP
            plus = np.asarray(self(theta + step, payload), dtype=float)
            minus = np.asarray(self(theta - step, payload), dtype=float)
            cols.append((plus - minus) / (2 * FD_STEP))
        return np.stack(cols, axis=-1)

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"


class CallableDeflection(DeflectionModel):
    """Any function ``f(theta, payload) -> (m, k)`` as a deflection model.

    Example:
        ``arm.set_deflection_model(sf.CallableDeflection(lambda th, p: 1e-4 * p * ones))``
    """

    def __init__(
        self,
        f: Callable[[np.ndarray, float], object],
        shape: tuple[int, int] | None = None,
        arm: ArmModel | None = None,
    ) -> None:
        """Wrap a function.

        Args:
            f: Called as ``f(theta, payload)`` with theta (n,) [rad] and payload [kg].
            shape: Expected output shape (m, k); None: any 2-D array (the arm checks it
                when the model is attached with :meth:`FlexibleArm.set_deflection_model`).
            arm: Arm whose ``theta`` shape is checked; None: any 1-D theta.

        Raises:
            ParameterError: ``f`` is not callable.
        """
        if not callable(f):
            raise ParameterError(f"f must be callable as f(theta, payload), got {f!r}")
        self.f = f
        self.shape = None if shape is None else tuple(int(s) for s in shape)
        self.arm = arm
        self.name = getattr(f, "__qualname__", None) or repr(f)

    def __call__(self, theta: np.ndarray, payload: float = 0.0) -> np.ndarray:
        """``f(theta, payload)``, checked for shape and finiteness.

        Raises:
            ShapeError: The output is not numeric or not of the expected shape.
            NonFiniteError: The output has a NaN or inf.
        """
        theta, payload = self.check_inputs(theta, payload)
        raw = self.f(theta, payload)
        if not _numeric(raw):
            raise ShapeError(f"deflection function {self.name} returned {raw!r}, not an array")
        out = np.asarray(raw, dtype=float)
        expected = self.shape if self.shape is not None else out.shape
        if out.ndim != 2 or out.shape != expected:
            want = f"shape {self.shape}" if self.shape is not None else "a 2-D array (m, k)"
            raise ShapeError(
                f"deflection function {self.name} must return {want}, got shape {out.shape}"
            )
        if not np.isfinite(out).all():
            raise NonFiniteError(
                f"deflection function {self.name} returned a non-finite value at "
                f"theta={theta.tolist()}, payload={payload}: {out.tolist()}"
            )
        return out

    def __repr__(self) -> str:
        return f"CallableDeflection({self.name})"
