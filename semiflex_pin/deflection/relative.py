"""The reference shape: a URDF whose geometry is the arm's loaded shape at one configuration.

By default the URDF's geometry is the arm's stress-free shape, and every load (gravity
included) bends the links away from it. A URDF calibrated on the real arm (its link lengths
and joint offsets identified from measured tip poses) holds instead the shape the arm had
under its own weight in the calibration pose: there its tip is where the URDF puts it, and
counting the sag from the URDF's geometry counts it twice. :class:`RelativeDeflection`
wraps a deflection model so that the URDF's geometry is the loaded shape at a reference
configuration θ_ref under a reference payload and loads: each link's deflection is that
of the block T(ε_ref)⁻¹·T(ε(θ)) (:func:`~semiflex_pin.deflection.link_ends.relative_rows`),
and each joint's Δθ(θ) − Δθ_ref.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..core.loads import Payload, Wrench, bind_wrenches
from ..exceptions import ParameterError
from ..threads import restore_state
from ..validation import Workers
from .base import DeflectionModel
from .link_ends import relative_rows, relative_rows_jacobian

if TYPE_CHECKING:
    from ..core import ArmModel

__all__ = ["RelativeDeflection"]


def _read_only(arr: NDArray[np.float64]) -> NDArray[np.float64]:
    out = np.array(arr, dtype=float)
    out.setflags(write=False)
    return out


class RelativeDeflection(DeflectionModel):
    """A deflection model whose zero is the loaded shape at a reference configuration.

    ``sf.RelativeDeflection(model, theta_ref, payload_ref, loads_ref)`` reports the
    deflections of ``model`` relative to those at (θ_ref, payload_ref, loads_ref): the rows
    ε' of each link with T(ε') = T(ε_ref)⁻¹·T(ε(θ)) (T the link's deflection block, a chain
    of virtual joints), and the joint deflection Δθ(θ) − Δθ_ref. At the reference the tip is
    exactly where the URDF puts it (rigid forward kinematics); elsewhere the links bend and
    the joints give by what the load adds to or takes from the reference load.

    It is exact for the kinematics: the deformed block of the stress-free link,
    T(ε_ref)⁻¹ applied to the URDF's geometry, composed with T(ε(θ)), is the block of the
    rows it reports. The loads are those of ``model``, which computes them on the URDF's
    geometry (the same approximation as the linear model's, computed on the undeformed
    arm): a difference of the order of ε_ref·ε.

    Attach it like any model: ``arm.set_deflection_model(sf.RelativeDeflection(beam,
    theta_ref))``.

    Attributes:
        model: The wrapped model (deflections from the stress-free shape).
        arm: Its arm.
        theta_ref: The reference configuration θ_ref (n,) [rad].
        payload_ref: The payload at the reference [kg or Payload].
        loads_ref: The wrenches at the reference.
        reference: ε_ref (m, k) [m, rad], the model's deflection at the reference.
        joint_reference: Δθ_ref (n,) [rad, m], the model's joint deflection there.
    """

    def __init__(
        self,
        model: DeflectionModel,
        theta_ref: ArrayLike,
        payload_ref: float | Payload = 0.0,
        loads_ref: Sequence[Wrench] = (),
    ) -> None:
        """Wrap a model and evaluate it at the reference.

        Args:
            model: A deflection model built for an arm (``model.arm`` set), e.g. a
                :class:`~semiflex_pin.deflection.BeamModel`.
            theta_ref: The configuration in which the URDF's geometry is the loaded shape
                (e.g. the calibration pose), shape (n,) [rad].
            payload_ref: The payload held then [kg], or a Payload (default: none).
            loads_ref: The wrenches acting then (default: none).

        Raises:
            ParameterError: ``model`` not a DeflectionModel of an arm, or already relative.
            ShapeError, NonFiniteError, UnknownNameError, InvalidOptionError: A bad
                reference, as the model's own call raises them.
        """
        if not isinstance(model, DeflectionModel) or model.arm is None:
            raise ParameterError(
                f"model must be a deflection model built for an arm (e.g. sf.BeamModel), "
                f"got {model!r}"
            )
        if isinstance(model, RelativeDeflection):
            raise ParameterError(
                f"model is already relative to a reference: {model!r}; wrap its .model"
            )
        arm: ArmModel = model.arm
        self.model = model
        self.arm = arm
        self.theta_ref = _read_only(arm.check_theta(theta_ref))
        self.payload_ref = payload_ref
        self.loads_ref = tuple(w.wrench for w in bind_wrenches(arm, loads_ref))
        extra = (self.loads_ref,) if self.loads_ref else ()
        self.reference = _read_only(np.asarray(model(self.theta_ref, payload_ref, *extra)))
        self.joint_reference = _read_only(
            np.asarray(model.joint_deflection(self.theta_ref, payload_ref, *extra), dtype=float)
        )

    def __setstate__(self, state: dict[str, object]) -> None:
        """Restore a pickled or copied model; its reference arrays read-only again."""
        restore_state(self, state)
        for name in ("theta_ref", "reference", "joint_reference"):
            setattr(self, name, _read_only(getattr(self, name)))

    # ------------------------------------------------------------------ links
    def __call__(
        self, theta: np.ndarray, payload: float | Payload = 0.0, loads: Sequence[Wrench] = ()
    ) -> np.ndarray:
        """The links' deflection relative to the reference shape, (m, k) [m, rad].

        Args:
            theta: Joint angles, shape (n,) [rad].
            payload: Mass at the tip frame [kg], or a Payload.
            loads: External wrenches.

        Returns:
            The rows of T(ε_ref)⁻¹·T(ε(θ)) per link (zero at the reference).
        """
        extra = (loads,) if loads else ()
        return relative_rows(self.reference, self.model(theta, payload, *extra))

    def batch(
        self,
        thetas: np.ndarray,
        payloads: object,
        workers: Workers = None,
        loads: Sequence[Wrench] = (),
    ) -> np.ndarray:
        """:meth:`__call__` of N configurations, (N, m, k), from the model's own batch."""
        extra = (loads,) if loads else ()
        eps = self.model.batch(thetas, payloads, workers, *extra)
        return relative_rows(self.reference, eps)

    def jacobian(
        self, theta: np.ndarray, payload: float | Payload = 0.0, loads: Sequence[Wrench] = ()
    ) -> np.ndarray:
        """dε'/dθ (m, k, n): the model's dε/dθ through the derivative of the relative rows."""
        extra = (loads,) if loads else ()
        eps = self.model(theta, payload, *extra)
        D = self.model.jacobian(theta, payload, *extra)
        return np.einsum("mrc,mcn->mrn", relative_rows_jacobian(self.reference, eps), D)

    # ------------------------------------------------------------------ joints
    @property
    def joint_stiffness(self) -> NDArray[np.float64] | None:
        """The model's joint stiffness (n,) [N·m/rad, N/m], inf where rigid; or None."""
        return self.model.joint_stiffness

    def joint_deflection(
        self, theta: np.ndarray, payload: float | Payload = 0.0, loads: Sequence[Wrench] = ()
    ) -> np.ndarray:
        """Δθ(θ) − Δθ_ref, shape (n,) [rad, m] (zero at the reference)."""
        extra = (loads,) if loads else ()
        return self.model.joint_deflection(theta, payload, *extra) - self.joint_reference

    def joint_deflection_batch(
        self,
        thetas: np.ndarray,
        payloads: object,
        workers: Workers = None,
        loads: Sequence[Wrench] = (),
    ) -> np.ndarray:
        """:meth:`joint_deflection` of N configurations, (N, n)."""
        extra = (loads,) if loads else ()
        out = self.model.joint_deflection_batch(thetas, payloads, workers, *extra)
        return out - self.joint_reference

    def joint_jacobian(
        self, theta: np.ndarray, payload: float | Payload = 0.0, loads: Sequence[Wrench] = ()
    ) -> np.ndarray:
        """dΔθ/dθ (n, n), the model's (a constant offset changes no derivative)."""
        extra = (loads,) if loads else ()
        return self.model.joint_jacobian(theta, payload, *extra)

    def joint_jacobian_batch(
        self,
        thetas: np.ndarray,
        payloads: object,
        workers: Workers = None,
        loads: Sequence[Wrench] = (),
    ) -> np.ndarray:
        """:meth:`joint_jacobian` of N configurations, (N, n, n), the model's."""
        extra = (loads,) if loads else ()
        return self.model.joint_jacobian_batch(thetas, payloads, workers, *extra)

    def __repr__(self) -> str:
        theta = ", ".join(f"{t:.6g}" for t in self.theta_ref)
        parts = [f"{self.model!r}", f"theta_ref=[{theta}]"]
        if not (isinstance(self.payload_ref, (int, float)) and self.payload_ref == 0):
            parts.append(f"payload_ref={self.payload_ref!r}")
        if self.loads_ref:
            parts.append(f"loads_ref={list(self.loads_ref)!r}")
        return f"RelativeDeflection({', '.join(parts)})"
