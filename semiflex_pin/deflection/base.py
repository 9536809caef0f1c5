"""The interface of a deflection model ε = E(F, q) (paper eq 25), and any callable as one."""

from __future__ import annotations

import abc
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, ClassVar, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..core.loads import (
    LoadPlane,
    Payload,
    Wrench,
    as_payload,
    batch_payloads,
    bind_wrenches,
)
from ..exceptions import (
    InvalidOptionError,
    NonFiniteError,
    ParameterError,
    ShapeError,
    UnknownNameError,
)
from ..validation import Workers, as_array, check_payload, check_workers
from ..validation import is_numeric as _numeric

if TYPE_CHECKING:
    from ..core import ArmModel
    from .beams import ArmBeams
    from .nonlinear import SegmentedBeams

__all__ = ["FD_STEP", "BeamLinks", "CallableDeflection", "DeflectionModel", "check_thetas"]

#: Central finite-difference step of :meth:`DeflectionModel.jacobian` [rad] (prismatic: [m]).
FD_STEP = 1e-6


# ---------------------------------------------------------------------- interface
class DeflectionModel(abc.ABC):
    """A deflection model ε = E(F, q) (paper eq 25): joint angles and loads to deflections.

    A model returns, for joint angles θ, a payload at the tip frame and external wrenches,
    the deflection array of its arm: one row per flexible link, (δx, δy, dφ) for planar arms
    or (δx, δy, δz, dψ, dβ, dφ) for spatial ones [m, rad], in the link's distal frame O_i^I;
    and (:meth:`joint_deflection`) the deflection Δθ of its compliant joints (zeros for a
    model without any, the default here).
    Subclasses implement :meth:`__call__` (use :meth:`check_inputs` on its arguments);
    :meth:`batch` and :meth:`jacobian` have generic defaults. A model that takes no external
    wrenches refuses non-empty ``loads`` (:meth:`refuse_loads`), and one that takes only a
    point payload refuses a :class:`~semiflex_pin.Payload` with a centre of mass or an
    inertia (:meth:`check_inputs` does).

    Attributes:
        arm: The arm the model is built for, or None when it does not know one.
    """

    arm: ArmModel | None = None

    #: True when :meth:`batch` returns a new array that shares nothing with the model, so
    #: that ``arm.deflection_batch`` of one chunk may return it without a copy (True on
    #: BeamModel). A subclass whose batch may return a view of its own state (a cache, a
    #: buffer) sets it False, a subclass of BeamModel included.
    batch_returns_new: ClassVar[bool] = False

    @abc.abstractmethod
    def __call__(
        self, theta: np.ndarray, payload: float | Payload = 0.0, loads: Sequence[Wrench] = ()
    ) -> np.ndarray:
        """Deflection of every flexible link.

        Args:
            theta: Joint angles, shape (n,) [rad].
            payload: Mass hanging at the tip frame [kg], >= 0, or a
                :class:`~semiflex_pin.Payload`.
            loads: External wrenches (:class:`~semiflex_pin.Wrench`).

        Returns:
            The deflection array, shape (m, k) [m, rad].
        """

    # ------------------------------------------------------------------ input checks
    def check_inputs(self, theta: ArrayLike, payload: object) -> tuple[NDArray[np.float64], float]:
        """Validated ``theta`` (shape (n,), finite) and payload mass (finite, >= 0 [kg]).

        A point :class:`~semiflex_pin.Payload` counts as its mass.

        Raises:
            ShapeError: ``theta`` of the wrong shape, ``payload`` not a number.
            NonFiniteError: A NaN or inf.
            ParameterError: A negative payload.
            InvalidOptionError: A Payload with a centre of mass or an inertia (this model
                takes a point mass only).
        """
        mass = self.point_mass(payload)
        if self.arm is not None:
            return self.arm.check_theta(theta), mass
        raw = np.asarray(theta, dtype=float) if _numeric(theta) else None
        if raw is None or raw.ndim != 1:
            raise ShapeError(f"theta must be a 1-D numeric array [rad], got {theta!r}")
        theta_arr = as_array(raw, raw.shape, "theta", " [rad]")
        return theta_arr, mass

    def point_mass(self, payload: object) -> float:
        """The mass [kg] of a payload this model takes as a point mass at the tip frame.

        Raises:
            ShapeError: Not a number nor a Payload.
            NonFiniteError: A NaN or inf.
            ParameterError: A negative mass.
            InvalidOptionError: A Payload with a centre of mass or an inertia.
        """
        if isinstance(payload, Payload):
            if not payload.is_point:
                raise InvalidOptionError(
                    f"deflection model {self!r} takes the payload as a point mass at the tip "
                    f"frame; got {payload!r} (pass its mass, or use a model that takes a "
                    "payload body, e.g. sf.BeamModel)"
                )
            return payload.mass
        return check_payload(payload)

    def check_batch_inputs(
        self, thetas: object, payloads: object
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Validated ``thetas`` (shape (N, n), finite) and payload masses ((N,), >= 0 [kg]).

        ``payloads`` may be (N,) masses, one mass for every row or one point Payload.

        Raises:
            ShapeError: A wrong shape, or thetas and payloads of different N.
            NonFiniteError: A NaN or inf.
            ParameterError: A negative payload.
            InvalidOptionError: A Payload with a centre of mass or an inertia.
        """
        theta_arr = self.check_thetas(thetas)
        if isinstance(payloads, Payload):
            self.point_mass(payloads)
        masses, _ = batch_payloads(payloads, theta_arr.shape[0])
        return theta_arr, masses

    def check_thetas(self, thetas: object) -> NDArray[np.float64]:
        """Validated ``thetas``, shape (N, n), finite [rad] (:func:`check_thetas`).

        Raises:
            ShapeError: A wrong shape.
            NonFiniteError: A NaN or inf.
        """
        if self.arm is not None:
            return check_thetas(thetas, len(self.arm.joint_names))
        arr = np.asarray(thetas, dtype=float) if _numeric(thetas) else None
        if arr is None or arr.ndim != 2:
            raise ShapeError(f"thetas must be a 2-D numeric array (N, n) [rad], got {thetas!r}")
        return check_thetas(arr, arr.shape[1])

    def refuse_loads(self, loads: object) -> None:
        """Accept ``loads`` of a model that takes no external wrench: None or empty.

        Raises:
            ParameterError: ``loads`` not a sequence of Wrench.
            InvalidOptionError: A wrench (the message names the model).
        """
        if loads is None:
            return
        if isinstance(loads, Wrench) or (
            not isinstance(loads, (str, bytes)) and isinstance(loads, Sequence) and loads
        ):
            first = loads if isinstance(loads, Wrench) else loads[0]
            raise InvalidOptionError(
                f"deflection model {self!r} takes no external loads; got {first!r} "
                "(use a model that takes them, e.g. sf.BeamModel)"
            )
        if isinstance(loads, (str, bytes)) or not isinstance(loads, Sequence):
            raise ParameterError(f"loads must be a sequence of sf.Wrench, got {loads!r}")

    def check_loads(self, loads: object, count: int | None = None) -> None:
        """Check ``loads`` against the model's arm (frames by name), or refuse them.

        Args:
            loads: A sequence of :class:`~semiflex_pin.Wrench`.
            count: The batch size (None: a single configuration).

        Raises:
            ParameterError, UnknownNameError, ShapeError: As
                :func:`semiflex_pin.core.bind_wrenches`.
        """
        if self.arm is not None:
            bind_wrenches(self.arm, loads, count)
        elif loads:
            bind_wrenches(_NoFrames(), loads, count)

    def check_in_process(self, workers: object) -> None:
        """Accept ``workers`` of a model whose batch runs only in the calling process.

        Raises:
            ParameterError: ``workers`` not None, an integer >= 1 or an Executor.
            InvalidOptionError: ``workers`` > 1 or an Executor (the message names the
                model).
        """
        count = check_workers(workers)
        if count is not None and count != 1:
            raise InvalidOptionError(
                f"workers={count!r}: deflection model {self!r} evaluates its batch in this "
                "process only; pass workers=None or 1 (BeamModel(..., nonlinear=True) runs "
                "over processes)"
            )

    # ------------------------------------------------------------------ defaults
    def batch(
        self,
        thetas: np.ndarray,
        payloads: object,
        workers: Workers = None,
        loads: Sequence[Wrench] = (),
    ) -> np.ndarray:
        """Deflections of N configurations (default: a loop over :meth:`__call__`).

        Args:
            thetas: Joint angles, shape (N, n) [rad].
            payloads: Payload per configuration, shape (N,) [kg], one mass for every row,
                or one Payload.
            workers: None or 1: the loop runs in this process, the only place it runs (a
                wrapped function need not survive pickling); more is refused.
            loads: External wrenches; one with (N, 3) rows gives one wrench per row.

        Returns:
            Shape (N, m, k) [m, rad].

        Raises:
            ParameterError: ``workers`` not None or an integer >= 1.
            InvalidOptionError: ``workers`` > 1.
        """
        self.check_in_process(workers)
        thetas = self.check_thetas(thetas)
        count = thetas.shape[0]
        bodies = _rows_of(payloads, count)
        if loads:
            self.check_loads(loads, count)
            out = [
                np.asarray(self(t, p, [w.row(r) for w in loads]), dtype=float)
                for r, (t, p) in enumerate(zip(thetas, bodies))
            ]
        else:
            out = [np.asarray(self(t, p), dtype=float) for t, p in zip(thetas, bodies)]
        if not out:
            shape = self.arm.deflection_shape if self.arm is not None else (0, 0)
            return np.zeros((0, *shape))
        return np.stack(out)

    def jacobian(
        self, theta: np.ndarray, payload: float | Payload = 0.0, loads: Sequence[Wrench] = ()
    ) -> np.ndarray:
        """dε/dθ by central finite differences, step :data:`FD_STEP` (1e-6 rad).

        The truncation error is O(h²) ≈ 1e-12 relative for smooth models, the rounding
        error about 1e-10 relative.

        Args:
            theta: Joint angles, shape (n,) [rad].
            payload: Mass hanging at the tip frame [kg], or a Payload.
            loads: External wrenches.

        Returns:
            Shape (m, k, n): entry [i, r, j] is d ε[i, r] / d θ_j [m/rad, rad/rad].
        """
        theta = self.check_inputs(theta, 0.0)[0]
        extra = (loads,) if loads else ()
        cols = []
        for j in range(theta.size):
            step = np.zeros_like(theta)
            step[j] = FD_STEP
            plus = np.asarray(self(theta + step, payload, *extra), dtype=float)
            minus = np.asarray(self(theta - step, payload, *extra), dtype=float)
            cols.append((plus - minus) / (2 * FD_STEP))
        return np.stack(cols, axis=-1)

    # ------------------------------------------------------------------ compliant joints
    @property
    def joint_stiffness(self) -> NDArray[np.float64] | None:
        """Stiffness of each joint, shape (n,) [N·m/rad or N/m], inf where rigid; None here.

        A model without compliant joints (this default) has None.
        """
        return None

    def joint_deflection(
        self, theta: np.ndarray, payload: float | Payload = 0.0, loads: Sequence[Wrench] = ()
    ) -> np.ndarray:
        """Deflection Δθ of the compliant joints, shape (n,) [rad, m]: zeros here.

        The joint's link side sits at θ + Δθ while its motor holds θ. This default (a model
        without compliant joints) checks its inputs and gives zeros.

        Args:
            theta: Joint angles, shape (n,) [rad].
            payload: Mass hanging at the tip frame [kg], or a Payload.
            loads: External wrenches.

        Returns:
            Shape (n,), in the order of ``arm.joint_names``.
        """
        theta = self.check_inputs(theta, 0.0)[0]
        as_payload(payload)
        self.check_loads(loads)
        return np.zeros(theta.shape[0])

    def deformation(
        self, theta: np.ndarray, payload: float | Payload = 0.0, loads: Sequence[Wrench] = ()
    ) -> tuple[np.ndarray, np.ndarray]:
        """The links' and the joints' deflection together: ``(self(...), joint_deflection(...))``.

        This default calls both; a model that solves them together (one statics for the
        links and the joints) overrides it to solve once.

        Args:
            theta: Joint angles, shape (n,) [rad].
            payload: Mass hanging at the tip frame [kg], or a Payload.
            loads: External wrenches.

        Returns:
            (ε (m, k) [m, rad], Δθ (n,) [rad, m]).
        """
        return self(theta, payload, loads), self.joint_deflection(theta, payload, loads)

    def joint_deflection_batch(
        self,
        thetas: np.ndarray,
        payloads: object,
        workers: Workers = None,
        loads: Sequence[Wrench] = (),
    ) -> np.ndarray:
        """:meth:`joint_deflection` of N configurations, shape (N, n): zeros here."""
        check_workers(workers)
        thetas = self.check_thetas(thetas)
        self.check_loads(loads, thetas.shape[0])
        return np.zeros(thetas.shape)

    def joint_jacobian(
        self, theta: np.ndarray, payload: float | Payload = 0.0, loads: Sequence[Wrench] = ()
    ) -> np.ndarray:
        """dΔθ/dθ, shape (n, n): zeros here (no compliant joint)."""
        n = self.joint_deflection(theta, payload, loads).shape[0]
        return np.zeros((n, n))

    def joint_jacobian_batch(
        self,
        thetas: np.ndarray,
        payloads: object,
        workers: Workers = None,
        loads: Sequence[Wrench] = (),
    ) -> np.ndarray:
        """:meth:`joint_jacobian` of N configurations, shape (N, n, n): zeros here."""
        out = self.joint_deflection_batch(thetas, payloads, workers, loads)
        return np.zeros((*out.shape, out.shape[1]))

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"


def check_thetas(thetas: object, n: int) -> NDArray[np.float64]:
    """Validated ``thetas`` of an arm of n joints: shape (N, n), finite [rad].

    Raises:
        ShapeError: A wrong shape.
        NonFiniteError: A NaN or inf.
    """
    arr = np.asarray(thetas, dtype=float) if _numeric(thetas) else None
    count = arr.shape[0] if arr is not None and arr.ndim == 2 else -1
    if count < 0:
        raise ShapeError(
            f"thetas must be a numeric array of shape (N, {n}) [rad], got "
            f"{'shape ' + str(arr.shape) if arr is not None else repr(thetas)}"
        )
    return as_array(arr, (count, n), "thetas", " [rad], one row per configuration")


@runtime_checkable
class BeamLinks(Protocol):
    """A deflection model whose flexible links are beams: what the dynamics ask of a model.

    Both beam models satisfy it (:class:`~semiflex_pin.deflection.BeamModel`, the linear
    one, and :class:`~semiflex_pin.deflection.NonlinearBeamModel`): the dynamics and the
    validity estimate take any model that does (``isinstance(model, BeamLinks)``), not a
    class. The error budget and the identification, which rebuild a model with other
    sections or stiffnesses, take the two beam models' common base
    (:class:`~semiflex_pin.deflection.beams.BeamsModel`).

    Attributes:
        beams: The description of the beams (:class:`~semiflex_pin.deflection.beams.ArmBeams`:
            sections, materials, weights, joint stiffness).
        segments: Segments per link that the dynamics take by default.
    """

    beams: ArmBeams
    segments: int

    def segmented_beams(
        self, segments: int, section_inertia: NDArray[np.float64] | None = None
    ) -> SegmentedBeams:
        """The segmented model of these beams with k segments per link.

        The nonlinear model gives its own solver when k is its own (with
        ``section_inertia`` set on it: one model for statics and dynamics), any other a
        new one.

        Args:
            segments: k, an integer >= 1.
            section_inertia: None, or (m, 3, 3) the rotary inertia of each link's sections
                [kg·m²].
        """
        ...


class _NoFrames:
    """An arm without frames, for the checks of a model that knows no arm."""

    frame_names: tuple[str, ...] = ()
    load_plane: LoadPlane | None = None  # no arm, no plane to check

    def frame_id(self, name: str) -> int:
        raise UnknownNameError(f"the deflection model knows no arm to find frame {name!r} on")


def _rows_of(payloads: object, count: int) -> list[float | Payload]:
    """The payload of each row of a batch: masses (N,), one mass, or one Payload."""
    if isinstance(payloads, Payload):
        return [payloads] * count
    masses, _ = batch_payloads(payloads, count)
    return [float(p) for p in masses]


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

    def __call__(
        self, theta: np.ndarray, payload: float | Payload = 0.0, loads: Sequence[Wrench] = ()
    ) -> np.ndarray:
        """``f(theta, payload)``, checked for shape and finiteness.

        The function takes a payload mass: a point :class:`~semiflex_pin.Payload` passes its
        mass; a Payload with a centre of mass or an inertia, and external ``loads``, are
        refused.

        Raises:
            ShapeError: The output is not numeric or not of the expected shape.
            NonFiniteError: The output has a NaN or inf.
            InvalidOptionError: Non-empty ``loads``, or a payload body.
        """
        self.refuse_loads(loads)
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
