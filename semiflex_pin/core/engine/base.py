"""What a rigid-body engine offers: the Pinocchio algorithms the segmented models use.

:class:`Engine` is the seam between the segmented statics and dynamics
(:mod:`semiflex_pin.deflection.nonlinear`, :mod:`semiflex_pin.dynamics`) and the algorithms
on their Pinocchio model: placements, Jacobians, the static torque and its derivatives, the
joint-space inertia, the inverse dynamics and the energies. Both implementations
(:class:`~.pinocchio_engine.PinocchioEngine`, :class:`~.world.WorldEngine`) give the same
numbers to rounding; the calls are stateful as Pinocchio's are (a call that takes ``q``
leaves the placements of ``q`` for the getters that follow it).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence

import numpy as np
import pinocchio as pin

__all__ = ["Engine"]


class Engine(ABC):
    """The rigid-body algorithms on one Pinocchio model (which it shares, and may change).

    The model's gravity (``model.gravity``, a spatial acceleration with no angular part)
    is read at every call; its bodies' inertias are changed through :meth:`set_inertia`
    only (an engine may keep them in arrays of its own). Not thread-safe: the owner of
    an engine holds a lock around each use (:mod:`semiflex_pin.threads`).

    Attributes:
        model: The Pinocchio model.
        kind: ``"pinocchio"`` or ``"world"``.
    """

    model: pin.Model
    kind: str

    @abstractmethod
    def __init__(self, model: pin.Model) -> None:
        """An engine on ``model`` (shared, not copied)."""

    @abstractmethod
    def set_inertia(self, joint: int, inertia: pin.Inertia) -> None:
        """Put a new body on ``joint`` (``model.inertias[joint] = inertia``, and the engine's)."""

    # ---------------------------------------------------------------- placements
    @abstractmethod
    def kinematics(self, q: np.ndarray) -> None:
        """Forward kinematics of ``q``: the joint placements (``pinocchio.forwardKinematics``)."""

    @abstractmethod
    def joint_rotation(self, joint: int) -> np.ndarray:
        """Rotation (3, 3) of a joint frame in the world, after :meth:`kinematics`."""

    @abstractmethod
    def frame_placement(self, frame: int) -> pin.SE3:
        """Placement of a frame in the world, after :meth:`kinematics` or :meth:`jacobians`."""

    def frame_placements(self, frames: Sequence[int]) -> list[pin.SE3]:
        """:meth:`frame_placement` of several frames."""
        return [self.frame_placement(int(f)) for f in frames]

    # ---------------------------------------------------------------- Jacobians
    @abstractmethod
    def jacobians(self, q: np.ndarray) -> None:
        """Placements and joint Jacobians of ``q`` (``pinocchio.computeJointJacobians``)."""

    @abstractmethod
    def joint_jacobian(self, joint: int, reference: pin.ReferenceFrame) -> np.ndarray:
        """Jacobian (6, nv) of a joint frame after :meth:`jacobians` (rows: linear, angular).

        Args:
            joint: Joint id.
            reference: ``pin.LOCAL``, ``pin.WORLD`` or ``pin.LOCAL_WORLD_ALIGNED``.
        """

    @abstractmethod
    def frame_jacobian(self, frame: int, reference: pin.ReferenceFrame) -> np.ndarray:
        """Jacobian (6, nv) of a frame after :meth:`jacobians` (``getFrameJacobian``)."""

    def frame_jacobians(self, frames: Sequence[int], reference: pin.ReferenceFrame) -> np.ndarray:
        """:meth:`frame_jacobian` of several frames, (len(frames), 6, nv)."""
        return np.array([self.frame_jacobian(int(f), reference) for f in frames])

    # ---------------------------------------------------------------- statics
    @abstractmethod
    def gravity_derivatives(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Generalised gravity g (nv,) and ∂g/∂q (nv, nv) at ``q`` [N, N·m].

        ``pinocchio.computeGeneralizedGravityDerivatives`` (g: ``data.g``). The arrays may
        be the engine's own buffers, valid until its next call (copy what is kept).
        """

    @abstractmethod
    def static_torque_derivatives(
        self, q: np.ndarray, fext: Sequence[pin.Force]
    ) -> tuple[np.ndarray, np.ndarray]:
        """Static torque τ = g − Σ Jᵀ·f (nv,) and ∂τ/∂q (nv, nv) at ``q``.

        ``pinocchio.computeStaticTorqueDerivatives``: ``fext`` has one force per joint, in
        its joint's frame, which it follows (a follower load). The caller may change ∂τ/∂q
        in place; both may be the engine's buffers, valid until its next call.
        """

    # ---------------------------------------------------------------- dynamics
    @abstractmethod
    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """Joint-space inertia M(q) (nv, nv): its upper triangle at least (``pinocchio.crba``).

        It may be the engine's buffer, valid until its next call.
        """

    @abstractmethod
    def rnea(
        self,
        q: np.ndarray,
        v: np.ndarray,
        a: np.ndarray,
        fext: Sequence[pin.Force] | None = None,
    ) -> np.ndarray:
        """Inverse dynamics τ(q, v, a) (nv,) with external forces (``pinocchio.rnea``)."""

    def plain_rnea(self) -> Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]:
        """:meth:`rnea` without external forces as a function of (q, v, a), for hot loops.

        The same values as :meth:`rnea`; an engine may return a function with fewer
        Python frames (a simulation step evaluates it a few times per step).
        """
        return self.rnea

    @abstractmethod
    def kinetic_energy(self, q: np.ndarray, v: np.ndarray) -> float:
        """Kinetic energy ½·vᵀ·M(q)·v [J] (``pinocchio.computeKineticEnergy``)."""

    @abstractmethod
    def potential_energy(self, q: np.ndarray) -> float:
        """Potential energy of gravity −Σ m·gᵀ·c [J] (``pinocchio.computePotentialEnergy``)."""
