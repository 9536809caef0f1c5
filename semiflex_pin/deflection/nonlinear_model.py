"""The geometrically nonlinear beam model: the arm's beams as co-rotating segments.

:class:`NonlinearBeamModel` is the :class:`~semiflex_pin.deflection.DeflectionModel` of
the segmented solver (:class:`~semiflex_pin.deflection.nonlinear.SegmentedBeams`, held as
:attr:`NonlinearBeamModel.segmented`): the same beams as the linear
:class:`~semiflex_pin.deflection.BeamModel` (one
:class:`~semiflex_pin.deflection.beams.ArmBeams`), solved for the equilibrium of the
deformed arm. ``BeamModel(..., nonlinear=True, segments=k)`` builds one too.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from ..core.loads import Payload, Wrench
from ..exceptions import InvalidOptionError
from ..threads import restore_state
from ..validation import Workers
from .beams import ArmBeams, BeamsModel
from .lumping import check_segments
from .nonlinear import SegmentedBeams
from .sections import Material, Section
from .weight import check_weight_placement

if TYPE_CHECKING:
    from ..core import ArmModel

__all__ = ["NonlinearBeamModel"]


class NonlinearBeamModel(BeamsModel):
    """Each flexible link as k co-rotating linear segments, at the deformed arm's equilibrium.

    The beams are those of the linear model (:attr:`beams`, an
    :class:`~semiflex_pin.deflection.beams.ArmBeams`: sections, materials, each link's
    weight at its URDF centre of mass, the joints' stiffness); every link becomes
    ``segments`` straight segments, each a linear beam in its own frame, and the static
    equilibrium of the deformed arm under gravity, the payload and the wrenches is found
    by Newton's method (:class:`~semiflex_pin.deflection.nonlinear.SegmentedBeams`, the
    solver :attr:`segmented`; see there for the model and the solver). Its rows are the
    exact transform from each O_i^I to the deformed link end, so exact forward kinematics
    of the arm with them puts the tip where the segments have it. Its small-load limit is
    the linear model's (k >= 2 with a lateral centre-of-mass offset).

    One model for statics and dynamics: the dynamics of the same k share :attr:`segmented`
    (:meth:`segmented_beams`). Not a :class:`~semiflex_pin.deflection.BeamModel`: both
    satisfy the :class:`~semiflex_pin.deflection.base.BeamLinks` protocol, and
    ``model.nonlinear`` tells them apart.

    Attributes:
        arm: The arm.
        beams: The beams (:class:`~semiflex_pin.deflection.beams.ArmBeams`), whose values
            are also attributes of the model (``sections``, ``materials``,
            ``link_weights``, ``beam_rotations``, ``joint_stiffness``, ...).
        segments: k, segments per flexible link.
        segmented: The solver (:class:`~semiflex_pin.deflection.nonlinear.SegmentedBeams`):
            its equilibria, rows, springs and segmented Pinocchio model.
        nonlinear: True (a class attribute).
    """

    nonlinear: ClassVar[bool] = True

    def __init__(
        self,
        arm: ArmModel,
        sections: Section | Mapping[str, Section] | None = None,
        material: Material | Mapping[str, Material] | None = None,
        timoshenko: bool = False,
        include_self_weight: bool = True,
        segments: int = 8,
        weight_placement: str = "com",
        joint_stiffness: float | Mapping[str, float] | None = None,
    ) -> None:
        """Set up the beams of every flexible link of ``arm`` and their segmented model.

        Args:
            arm: The flexible arm.
            sections: One section for every flexible link, or a dict link name → section.
            material: One material for every link, or a dict link name → material.
            timoshenko: Add the Timoshenko shear compliance to every segment.
            include_self_weight: Load each link by its own weight (spread over its
                segments as :class:`~semiflex_pin.deflection.LinkWeight`).
            segments: Segments per flexible link, an integer >= 1.
            weight_placement: ``"com"`` only (each link's weight at its URDF centre of
                mass; ``"uniform"`` is the linear model's approximation).
            joint_stiffness: Stiffness of the actuated joints [N·m/rad, N/m for prismatic
                joints]: one number for every joint, or a dict joint name → stiffness;
                None: rigid joints (as :class:`~semiflex_pin.deflection.BeamModel`).

        Raises:
            ParameterError: ``segments`` not an integer >= 1; the beams' errors
                (:class:`~semiflex_pin.deflection.beams.ArmBeams`).
            NonFiniteError, UnknownNameError: The beams' errors.
            InvalidOptionError: An unknown ``weight_placement`` or ``"uniform"``, a
                planar link that bends out of its plane.
            MemoryLimitError: A segmented model too large for the memory.
        """
        self.segments = check_segments(segments)
        check_weight_placement(weight_placement)
        if weight_placement != "com":
            raise InvalidOptionError(
                f"weight_placement={weight_placement!r} is a linear-model approximation; "
                "nonlinear=True places each link's weight at its centre of mass "
                "(weight_placement='com')"
            )
        self.beams = ArmBeams(
            arm, sections, material, timoshenko, include_self_weight, weight_placement,
            joint_stiffness,
        )  # fmt: skip
        self.arm = arm
        self.segmented = SegmentedBeams(self.beams, self.segments)

    def segmented_beams(
        self, segments: int, section_inertia: np.ndarray | None = None
    ) -> SegmentedBeams:
        """The segmented model of k segments: :attr:`segmented` when k is its own.

        The shared solver is given ``section_inertia`` (under its lock:
        :meth:`~semiflex_pin.deflection.nonlinear.SegmentedBeams.set_section_inertia`,
        which changes no gravity term, so no equilibrium); another k is a new solver.

        Args:
            segments: k, an integer >= 1.
            section_inertia: None, or (m, 3, 3) the rotary inertia of each link's sections
                [kg·m²].

        Raises:
            ParameterError: ``segments`` not an integer >= 1.
            ShapeError: ``section_inertia`` not of shape (m, 3, 3).
        """
        if check_segments(segments) != self.segments:
            return super().segmented_beams(segments, section_inertia)
        seg = self.segmented
        if section_inertia is not None:  # its statics may run in other threads: under its lock
            with seg.lock:
                seg.set_section_inertia(section_inertia)
        return seg

    # ------------------------------------------------------------------ the interface
    def __call__(
        self, theta: np.ndarray, payload: float | Payload = 0.0, loads: Sequence[Wrench] = ()
    ) -> np.ndarray:
        """Deflection rows of every flexible link at the equilibrium under the loads.

        Args:
            theta: Joint angles, shape (n,) [rad].
            payload: Mass hanging at the tip frame [kg], >= 0, or a Payload (a body held
                at the tip frame).
            loads: External wrenches (:class:`~semiflex_pin.Wrench`) at frames of the arm
                (not at a link's ``<link>_ideal`` frame nor between its virtual joints).

        Returns:
            Shape (m, 3) planar or (m, 6) spatial [m, rad], in each O_i^I
            (:meth:`~semiflex_pin.deflection.nonlinear.SegmentedBeams.rows`).

        Raises:
            ShapeError, NonFiniteError, ParameterError: Bad ``theta`` or ``payload``.
            UnknownNameError, InvalidOptionError: A wrench at a frame the arm or the
                segmented model does not have.
            ConvergenceError: No stable equilibrium found (buckling, snap-through, or a
                load too large for the solver).
        """
        return self.segmented.deflection(theta, payload, loads)

    def batch(
        self,
        thetas: np.ndarray,
        payloads: object,
        workers: Workers = None,
        loads: Sequence[Wrench] = (),
        *,
        check_range: bool = True,
    ) -> np.ndarray:
        """Deflections of N configurations, one equilibrium each, shape (N, m, k).

        Args:
            thetas: Joint angles, shape (N, n) [rad].
            payloads: Payload per configuration, shape (N,) [kg], one mass for every row,
                or one Payload for every row.
            workers: Processes to spread the equilibria over, or a
                :class:`concurrent.futures.Executor` to run them on
                (:func:`semiflex_pin.deflection.workers.run_parallel`,
                :func:`~semiflex_pin.deflection.workers.run_on_executor`: equal to
                ``workers=1`` bit for bit); None or 1: this process.
            loads: External wrenches; one with (N, 3) rows gives one wrench per row.
            check_range: Taken as :meth:`~semiflex_pin.deflection.BeamModel.batch` takes
                it, so that a caller passes it to either model; the nonlinear model has no
                linear range to check.

        Raises:
            ParameterError: A bad ``workers`` (not None, an integer >= 1 or an Executor).
            ConvergenceError: No equilibrium for a configuration (the first one in order).
        """
        return self.segmented.batch(thetas, payloads, workers, loads)

    def jacobian(
        self, theta: np.ndarray, payload: float | Payload = 0.0, loads: Sequence[Wrench] = ()
    ) -> np.ndarray:
        """dε/dθ at the equilibrium, by the implicit-function theorem, shape (m, k, n).

        See :meth:`~semiflex_pin.deflection.nonlinear.SegmentedBeams.jacobian`.
        """
        return self.segmented.jacobian(theta, payload, loads)

    def batch_jacobian(
        self,
        thetas: np.ndarray,
        payloads: object,
        workers: Workers = None,
        loads: Sequence[Wrench] = (),
    ) -> np.ndarray:
        """:meth:`jacobian` of N configurations, shape (N, m, k, n); as :meth:`batch`."""
        return self.segmented.batch_jacobian(thetas, payloads, workers, loads)

    def joint_deflection(
        self, theta: np.ndarray, payload: float | Payload = 0.0, loads: Sequence[Wrench] = ()
    ) -> np.ndarray:
        """Δθ of the compliant joints at the equilibrium, shape (n,) [rad, m].

        Solved in the same equilibrium as the segments (zeros where rigid, and without
        compliant joints after the input checks).
        """
        return self.segmented.joint_deflection(theta, payload, loads)

    def deformation(
        self, theta: np.ndarray, payload: float | Payload = 0.0, loads: Sequence[Wrench] = ()
    ) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`__call__` and :meth:`joint_deflection` from one equilibrium.

        Arguments and result as :meth:`DeflectionModel.deformation`.
        """
        eq = self.segmented.equilibrium(theta, payload, loads)
        return self.segmented.rows(eq.z), eq.joint_deflection.copy()

    def joint_deflection_batch(
        self,
        thetas: np.ndarray,
        payloads: object,
        workers: Workers = None,
        loads: Sequence[Wrench] = (),
    ) -> np.ndarray:
        """:meth:`joint_deflection` of N configurations, shape (N, n); as :meth:`batch`."""
        return self.segmented.joint_deflection_batch(thetas, payloads, workers, loads)

    def joint_jacobian(
        self, theta: np.ndarray, payload: float | Payload = 0.0, loads: Sequence[Wrench] = ()
    ) -> np.ndarray:
        """dΔθ/dθ at the equilibrium, shape (n, n) (zeros without compliant joints)."""
        return self.segmented.joint_jacobian(theta, payload, loads)

    def joint_jacobian_batch(
        self,
        thetas: np.ndarray,
        payloads: object,
        workers: Workers = None,
        loads: Sequence[Wrench] = (),
    ) -> np.ndarray:
        """:meth:`joint_jacobian` of N configurations, shape (N, n, n); as :meth:`batch`."""
        return self.segmented.joint_jacobian_batch(thetas, payloads, workers, loads)

    def shape(
        self, theta: np.ndarray, payload: float | Payload = 0.0, loads: Sequence[Wrench] = ()
    ) -> dict[str, np.ndarray]:
        """Each link's deformed centreline, link name → (k + 1, 4, 4) frames in O0.

        See :meth:`semiflex_pin.deflection.nonlinear.SegmentedBeams.shape`.
        """
        return self.segmented.shape(theta, payload, loads)

    # ------------------------------------------------------------------ pickling
    def __setstate__(self, state: dict[str, object]) -> None:
        """Restore a pickled model; its solver is linked to its beams again.

        The solver pickles without its beams (a worker process needs neither them nor the
        arm: :meth:`~semiflex_pin.deflection.nonlinear.SegmentedBeams.__getstate__`).
        """
        restore_state(self, state)
        self.segmented.beams = self.beams

    def __repr__(self) -> str:
        return (
            f"NonlinearBeamModel(links={list(self.arm.flexible_links)}, "
            f"segments={self.segments}, timoshenko={self.timoshenko}, "
            f"include_self_weight={self.include_self_weight})"
        )
