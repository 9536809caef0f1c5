"""The FlexibleArm façade: the core model with batches, Jacobians, IK and the viewer.

:class:`FlexibleArm` is :class:`~semiflex_pin.core.ArmModel` (names, frames, single
forward kinematics, the deflection model) plus one-line delegates to the layers above the
core, so that ``arm.solve_ik(...)``, ``arm.modes(...)`` or ``arm.show(...)`` work without
those layers depending on this class. :func:`load_reference_arm` builds the paper's arm.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from .core import ArmModel, Payload, Wrench, find_frame
from .deflection import CallableDeflection, DeflectionModel
from .dynamics import Modes, Simulation, modes, simulate
from .exceptions import InvalidOptionError
from .ik import IKResult, solve_ik
from .kinematics import batch, jacobians
from .paper.sweep import paper_sweep_grid
from .validation import DEFAULT_CHUNK, Workers
from .viz import ArmViewer, show, show_modes, show_simulation

__all__ = ["FlexibleArm", "find_frame", "load_reference_arm"]


class FlexibleArm(ArmModel):
    """A serial robot whose links bend, as a Pinocchio model with virtual deflection joints.

    Build it with :meth:`from_urdf` or :func:`semiflex_pin.load_reference_arm`. The native
    Pinocchio objects stay reachable as :attr:`model`, :attr:`data`, :attr:`visual_model`
    and :attr:`collision_model`; :meth:`configuration` gives the full Pinocchio ``q``.
    Everything of :class:`~semiflex_pin.core.ArmModel`, plus the batch kinematics, the
    Jacobians, the compensating IK, the vibration (modes, simulation) and the meshcat viewer
    as methods.
    """

    def set_deflection_model(
        self, model: DeflectionModel | Callable[[NDArray[np.float64], float], object] | None
    ) -> None:
        """Attach a deflection model; a function ``f(theta, payload) -> (m, k)`` is wrapped.

        Args:
            model: A :class:`~semiflex_pin.deflection.DeflectionModel` (e.g. ``BeamModel``),
                any function ``f(theta, payload) -> (m, k)`` (wrapped in a
                ``CallableDeflection``), or None to detach.

        Raises:
            InvalidOptionError: Neither a model, a callable nor None.
        """
        if model is None or isinstance(model, DeflectionModel):
            super().set_deflection_model(model)
        elif callable(model):
            super().set_deflection_model(
                CallableDeflection(model, shape=self.deflection_shape, arm=self)
            )
        else:
            raise InvalidOptionError(
                f"deflection model must be a DeflectionModel, a function "
                f"f(theta, payload) or None, got {model!r}"
            )

    # ------------------------------------------------------------------ batches
    def forward_kinematics_batch(
        self,
        thetas: ArrayLike,
        deflections: ArrayLike | None = None,
        linearized: bool = False,
        frame: str | None = None,
        chunk_size: int = DEFAULT_CHUNK,
        joint_deflections: ArrayLike | None = None,
    ) -> NDArray[np.float64]:
        """:func:`semiflex_pin.kinematics.batch.forward_kinematics_batch` of this arm."""
        return batch.forward_kinematics_batch(
            self, thetas, deflections, linearized, frame, chunk_size, joint_deflections
        )

    def deflection_batch(
        self,
        thetas: ArrayLike,
        payloads: ArrayLike | Payload,
        chunk_size: int = DEFAULT_CHUNK,
        workers: Workers = None,
        loads: Sequence[Wrench] = (),
    ) -> NDArray[np.float64]:
        """:func:`semiflex_pin.kinematics.batch.deflection_batch` of this arm."""
        return batch.deflection_batch(self, thetas, payloads, chunk_size, workers, loads)

    def joint_deflection_batch(
        self,
        thetas: ArrayLike,
        payloads: ArrayLike | Payload,
        chunk_size: int = DEFAULT_CHUNK,
        workers: Workers = None,
        loads: Sequence[Wrench] = (),
    ) -> NDArray[np.float64]:
        """:func:`semiflex_pin.kinematics.batch.joint_deflection_batch` of this arm."""
        return batch.joint_deflection_batch(self, thetas, payloads, chunk_size, workers, loads)

    def tip_position_batch(
        self,
        thetas: ArrayLike,
        payloads: ArrayLike | Payload,
        linearized: bool = False,
        chunk_size: int = DEFAULT_CHUNK,
        workers: Workers = None,
        loads: Sequence[Wrench] = (),
    ) -> NDArray[np.float64]:
        """:func:`semiflex_pin.kinematics.batch.tip_position_batch` of this arm."""
        return batch.tip_position_batch(
            self, thetas, payloads, linearized, chunk_size, workers, loads
        )

    # ------------------------------------------------------------------ Jacobians and IK
    def jacobian(
        self,
        theta: ArrayLike,
        deflection: ArrayLike | None = None,
        linearized: bool = False,
        frame: str | None = None,
        wrt: str = "theta",
    ) -> NDArray[np.float64]:
        """:func:`semiflex_pin.kinematics.jacobians.frame_jacobian` of this arm."""
        return jacobians.frame_jacobian(self, theta, deflection, linearized, frame, wrt)

    def total_jacobian(
        self,
        theta: ArrayLike,
        payload: float | Payload = 0.0,
        linearized: bool = False,
        frame: str | None = None,
        loads: Sequence[Wrench] = (),
    ) -> NDArray[np.float64]:
        """:func:`semiflex_pin.kinematics.jacobians.total_jacobian` of this arm."""
        return jacobians.total_jacobian(self, theta, payload, linearized, frame, loads)

    def solve_ik(
        self,
        target: ArrayLike | pin.SE3,
        payload: float | Payload = 0.0,
        compensate: bool = True,
        linearized: bool = False,
        theta0: ArrayLike | None = None,
        tol: float = 1e-10,
        rot_tol: float | None = None,
        max_iterations: int = 50,
        raise_on_failure: bool = True,
        orientation_weight: float | None = None,
        loads: Sequence[Wrench] = (),
    ) -> IKResult:
        """:func:`semiflex_pin.ik.solve_ik` of this arm."""
        return solve_ik(
            self,
            target,
            payload,
            compensate,
            linearized,
            theta0,
            tol,
            rot_tol,
            max_iterations,
            raise_on_failure,
            orientation_weight,
            loads,
        )

    # ------------------------------------------------------------------ vibration
    def modes(
        self,
        theta: ArrayLike,
        payload: float | Payload = 0.0,
        count: int = 3,
        segments: int | None = None,
        joint_stiffness: ArrayLike | None = None,
        loads: Sequence[Wrench] = (),
    ) -> Modes:
        """:func:`semiflex_pin.dynamics.modes` of this arm (its attached BeamModel).

        ``joint_stiffness`` is deprecated: the beam model's is the one place for it.
        """
        return modes(self, theta, payload, count, segments, joint_stiffness, loads)

    def simulate(
        self,
        theta: ArrayLike | Callable[[float], Any],
        duration: float,
        payload: float | Payload = 0.0,
        damping_ratio: float = 0.0,
        segments: int | None = None,
        start: str = "undeformed",
        dt: float | None = None,
        loads: Sequence[Wrench | Callable[[float], Any]] | Callable[[float], Any] = (),
        **options: Any,
    ) -> Simulation:
        """:func:`semiflex_pin.dynamics.simulate` of this arm (its attached BeamModel).

        ``loads``: wrenches, or functions t ↦ Wrench or a sequence of Wrenches.
        """
        return simulate(
            self, theta, duration, payload, damping_ratio, segments, start, dt, loads, **options
        )

    # ------------------------------------------------------------------ visualisation
    def show(
        self,
        theta: ArrayLike,
        payload: float | Payload = 0.0,
        exaggerate: float | None = None,
        linearized: bool = False,
        deflection: ArrayLike | None = None,
        frames: bool = True,
        viewer: Any | None = None,
        open: bool = False,
        sweep: ArrayLike | None = None,
        loads: Sequence[Wrench] = (),
    ) -> ArmViewer:
        """:func:`semiflex_pin.viz.show` of this arm; ``sweep`` None: the paper's for 2 joints."""
        if sweep is None and len(self.joint_names) == 2:
            sweep = paper_sweep_grid()
        return show(
            self,
            theta,
            payload,
            exaggerate,
            linearized,
            deflection,
            frames,
            viewer,
            open,
            sweep,
            loads,
        )

    def show_modes(
        self,
        theta: ArrayLike,
        payload: float | Payload = 0.0,
        count: int = 3,
        segments: int | None = None,
        which: Sequence[int] | int | None = None,
        amplitude: float | None = None,
        viewer: Any | None = None,
        open: bool = False,
        **options: Any,
    ) -> ArmViewer:
        """:func:`semiflex_pin.viz.show_modes` of this arm: its modes at θ, animated."""
        return show_modes(
            self, theta, payload, count, segments, which, amplitude, viewer, open, **options
        )

    def show_simulation(
        self,
        simulation: Simulation,
        exaggerate: float | None = None,
        viewer: Any | None = None,
        open: bool = False,
        **options: Any,
    ) -> ArmViewer:
        """:func:`semiflex_pin.viz.show_simulation` of this arm: a simulated motion, animated."""
        return show_simulation(self, simulation, exaggerate, viewer, open, **options)


def load_reference_arm(dofs: str = "planar") -> FlexibleArm:
    """The bundled 2-DOF arm of the paper (``urdf/semiflex_2dof.urdf``), links 1 and 2 flexible.

    Args:
        dofs: ``"planar"`` (δx, δy, dφ per link, the paper's case) or ``"spatial"``.

    Returns:
        The reference arm, a1 = 0.50 m, a2 = 0.40 m, with the rig's beam model attached
        (:meth:`semiflex_pin.paper.rig.ReferenceRig.beam_model`: rectangular aluminium bars).
    """
    # imported here: ``python -m semiflex_pin.paper.rig`` runs that module as __main__,
    # which must not be imported with the package before (runpy warns)
    from .paper.rig import REFERENCE_URDF, ReferenceRig, data_path

    arm = FlexibleArm.from_urdf(
        data_path(REFERENCE_URDF), flexible_links=None, dofs=dofs, tip_frame="tip"
    )
    arm.set_deflection_model(ReferenceRig.from_json().beam_model(arm))
    return arm
