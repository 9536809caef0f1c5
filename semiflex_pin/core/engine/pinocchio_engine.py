"""The engine on Pinocchio's own algorithms, with one ``pinocchio.Data`` (33 B·nv³ in pin 4.1)."""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence

import numpy as np
import pinocchio as pin

from .base import Engine

__all__ = ["PinocchioEngine"]


class PinocchioEngine(Engine):
    """Each call is the Pinocchio algorithm of the same name, on one Data created here.

    The fastest for small models: the calls are those the segmented models made before
    the seam existed, in the same order, so their results are the same bits. Its Data
    costs about :data:`~semiflex_pin.memory.DATA_BYTES_PER_NV3` · nv³.

    Attributes:
        model: The model.
        data: Its Data (``pin.Data(model)``; not ``createData()``, which copies the model).
    """

    kind = "pinocchio"

    def __init__(self, model: pin.Model) -> None:
        """An engine on ``model`` (shared, not copied)."""
        self.model = model
        self.data = pin.Data(model)

    def __getstate__(self) -> dict[str, object]:
        """The model alone (its Data is made anew when the engine is loaded)."""
        return {"model": self.model}

    def __setstate__(self, state: dict[str, object]) -> None:
        """Restore the model and make its Data."""
        self.__init__(state["model"])  # type: ignore[misc]

    def set_inertia(self, joint: int, inertia: pin.Inertia) -> None:
        """Put a new body on ``joint``."""
        self.model.inertias[joint] = inertia

    def kinematics(self, q: np.ndarray) -> None:
        """``pinocchio.forwardKinematics``."""
        pin.forwardKinematics(self.model, self.data, q)

    def joint_rotation(self, joint: int) -> np.ndarray:
        """``data.oMi[joint].rotation``."""
        return np.asarray(self.data.oMi[joint].rotation)

    def frame_placement(self, frame: int) -> pin.SE3:
        """``pinocchio.updateFramePlacement``."""
        return pin.updateFramePlacement(self.model, self.data, frame)

    def jacobians(self, q: np.ndarray) -> None:
        """``pinocchio.computeJointJacobians``."""
        pin.computeJointJacobians(self.model, self.data, q)

    def joint_jacobian(self, joint: int, reference: pin.ReferenceFrame) -> np.ndarray:
        """``pinocchio.getJointJacobian``."""
        return np.asarray(pin.getJointJacobian(self.model, self.data, joint, reference))

    def frame_jacobian(self, frame: int, reference: pin.ReferenceFrame) -> np.ndarray:
        """``pinocchio.getFrameJacobian``."""
        return np.asarray(pin.getFrameJacobian(self.model, self.data, frame, reference))

    def gravity_derivatives(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``pinocchio.computeGeneralizedGravityDerivatives`` and ``data.g``."""
        dg = pin.computeGeneralizedGravityDerivatives(self.model, self.data, q)
        return self.data.g, dg

    def static_torque_derivatives(
        self, q: np.ndarray, fext: Sequence[pin.Force]
    ) -> tuple[np.ndarray, np.ndarray]:
        """``pinocchio.computeStaticTorqueDerivatives`` (a copy) and ``data.tau``."""
        dtau = np.array(pin.computeStaticTorqueDerivatives(self.model, self.data, q, fext))
        return self.data.tau, dtau

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """``pinocchio.crba`` (its upper triangle)."""
        return np.asarray(pin.crba(self.model, self.data, q))

    def rnea(
        self,
        q: np.ndarray,
        v: np.ndarray,
        a: np.ndarray,
        fext: Sequence[pin.Force] | None = None,
    ) -> np.ndarray:
        """``pinocchio.rnea``."""
        if fext is None:
            return pin.rnea(self.model, self.data, q, v, a)
        return pin.rnea(self.model, self.data, q, v, a, fext)

    def plain_rnea(self) -> Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]:
        """``pinocchio.rnea`` bound to the model and its Data (no Python frame)."""
        return functools.partial(pin.rnea, self.model, self.data)

    def kinetic_energy(self, q: np.ndarray, v: np.ndarray) -> float:
        """``pinocchio.computeKineticEnergy``."""
        return float(pin.computeKineticEnergy(self.model, self.data, q, v))

    def potential_energy(self, q: np.ndarray) -> float:
        """``pinocchio.computePotentialEnergy``."""
        return float(pin.computePotentialEnergy(self.model, self.data, q))
