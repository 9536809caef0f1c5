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
from .dynamics import DynamicsModel, Modes, Simulation, dynamics_model, modes, simulate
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
        """Poses of a frame in O0 for N configurations at once, exact or first-order.

        Equal to :meth:`forward_kinematics` of each row (to 1e-15 of the largest entry of
        each pose), with no Python loop over N: the compiled chain runs on whole chunks of
        configurations with numpy (:func:`semiflex_pin.kinematics.batch.forward_kinematics_batch`).

        Args:
            thetas: Joint angles, shape (N, n) [rad].
            deflections: Deflection arrays, shape (N, m, k) [m, rad]; None for no deflection.
            linearized: Use the first-order deflection block (eq 19).
            frame: Frame name; None for the tip frame.
            chunk_size: Configurations evaluated at once (bounds the working memory).
            joint_deflections: Deflections Δθ of the compliant joints, shape (N, n)
                [rad, m]: the joints sit at θ + Δθ. None: rigid joints.

        Returns:
            The (N, 4, 4) homogeneous matrices.

        Raises:
            ShapeError: A wrong shape, or thetas and deflections of different N.
            NonFiniteError: A NaN or inf (the message names the first bad row).
            UnknownNameError: An unknown frame name.
            InvalidOptionError: A chunk size below 1.
        """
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
        """Deflections of N configurations from the attached deflection model, chunk by chunk.

        Equal to :meth:`deflection` of each row
        (:func:`semiflex_pin.kinematics.batch.deflection_batch`).

        Args:
            thetas: Joint angles, shape (N, n) [rad].
            payloads: Mass hanging at the tip frame per configuration, shape (N,) [kg], one
                mass for every row, or one :class:`~semiflex_pin.Payload` for every row.
            chunk_size: Configurations passed to the model's ``batch`` at once.
            workers: Processes for the nonlinear ``BeamModel`` (the linear one ignores
                it; a ``CallableDeflection`` refuses more than 1); None: not passed.
            loads: External wrenches (:class:`~semiflex_pin.Wrench`); one with (N, 3)
                force or torque rows gives one wrench per configuration.

        Returns:
            The (N, m, k) deflection arrays [m, rad].

        Raises:
            InvalidOptionError: No deflection model attached, a chunk size below 1, or
                loads the model cannot take.
            ShapeError: A wrong shape, or payloads of another length than thetas.
            NonFiniteError: A NaN or inf in the inputs or the model output (first bad row).
            ParameterError: A negative payload, or a bad ``workers``.
            UnknownNameError: A wrench at a frame the arm does not have.
        """
        return batch.deflection_batch(self, thetas, payloads, chunk_size, workers, loads)

    def joint_deflection_batch(
        self,
        thetas: ArrayLike,
        payloads: ArrayLike | Payload,
        chunk_size: int = DEFAULT_CHUNK,
        workers: Workers = None,
        loads: Sequence[Wrench] = (),
    ) -> NDArray[np.float64]:
        """Joint deflections Δθ = K⁻¹τ of N configurations from the attached model.

        Equal to :meth:`joint_deflection` of each row; zeros for a model without
        compliant joints (``joint_stiffness`` of the ``BeamModel``)
        (:func:`semiflex_pin.kinematics.batch.joint_deflection_batch`).

        Args:
            thetas: Joint angles, shape (N, n) [rad].
            payloads: Mass hanging at the tip frame per configuration, shape (N,) [kg], one
                mass for every row, or one :class:`~semiflex_pin.Payload` for every row.
            chunk_size: Configurations passed to the model at once.
            workers: As in :meth:`deflection_batch`.
            loads: External wrenches (:class:`~semiflex_pin.Wrench`); one with (N, 3)
                force or torque rows gives one wrench per configuration.

        Returns:
            The (N, n) joint deflections [rad, m], in :attr:`joint_names` order.

        Raises:
            InvalidOptionError: No deflection model attached, or a chunk size below 1.
            ShapeError, NonFiniteError, ParameterError, UnknownNameError: As
                :meth:`deflection_batch`.
        """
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
        """Tip positions in O0 of N configurations, deflected by the attached model.

        Equal to :meth:`tip_position` of each row: each chunk goes through the deflection
        model's ``batch`` (and its joint deflections Δθ when it has compliant joints: the
        joints then sit at θ + Δθ) and then the compiled chain
        (:func:`semiflex_pin.kinematics.batch.tip_position_batch`).

        Args:
            thetas: Joint angles, shape (N, n) [rad].
            payloads: Mass hanging at the tip frame per configuration, shape (N,) [kg], one
                mass for every row, or one :class:`~semiflex_pin.Payload` for every row.
            linearized: Use the first-order deflection block (eq 19), as eq (57, 58).
            chunk_size: Configurations evaluated at once.
            workers: Passed to the deflection model's batch, as in :meth:`deflection_batch`.
            loads: External wrenches (:class:`~semiflex_pin.Wrench`); one with (N, 3)
                force or torque rows gives one wrench per configuration.

        Returns:
            The (N, 3) tip positions [m].

        Raises:
            InvalidOptionError: No deflection model attached, or a chunk size below 1.
            ShapeError, NonFiniteError, ParameterError, UnknownNameError: As
                :meth:`deflection_batch`.
            UnsupportedJointError: A joint on the chain neither revolute nor prismatic.
        """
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
        """Jacobian of a frame's pose in O0 w.r.t. θ or w.r.t. the deflection ε.

        Rows (v_x, v_y, v_z, ω_x, ω_y, ω_z) in O0: the frame origin's velocity and the
        angular velocity (linearised model: vee(skew(dR·Rᵀ)) of its 3×3 block); see
        :func:`semiflex_pin.kinematics.jacobians.frame_jacobian`.

        Args:
            theta: Joint angles, shape (n,) [rad].
            deflection: Deflection array (m, k) [m, rad]; None: zeros.
            linearized: Differentiate the first-order model (eq 19 blocks).
            frame: Frame name; None for the tip frame.
            wrt: ``"theta"`` → shape (6, n); ``"deflection"`` → shape (6, m, k).

        Returns:
            The Jacobian.

        Raises:
            InvalidOptionError: ``wrt`` neither theta nor deflection.
            ShapeError: ``theta`` or ``deflection`` of the wrong shape.
            NonFiniteError: A NaN or inf in the inputs.
            UnknownNameError: An unknown frame name.
        """
        return jacobians.frame_jacobian(self, theta, deflection, linearized, frame, wrt)

    def total_jacobian(
        self,
        theta: ArrayLike,
        payload: float | Payload = 0.0,
        linearized: bool = False,
        frame: str | None = None,
        loads: Sequence[Wrench] = (),
    ) -> NDArray[np.float64]:
        """Total derivative of a frame's pose w.r.t. θ through the attached deflection model.

        d/dθ f(θ + Δθ, E(F, θ)) = ∂f/∂θ·(I + dΔθ/dθ) + ∂f/∂ε · dε/dθ (paper eq 26, with the
        compliant joints' Δθ when the model has them), with ε, Δθ and their derivatives
        from the deflection model for the payload and loads
        (:func:`semiflex_pin.kinematics.jacobians.total_jacobian`).

        Args:
            theta: Joint angles, shape (n,) [rad].
            payload: Mass hanging at the tip frame [kg], or a :class:`~semiflex_pin.Payload`.
            linearized: Use the first-order kinematics for ∂f/∂θ and ∂f/∂ε.
            frame: Frame name; None for the tip frame.
            loads: External wrenches (:class:`~semiflex_pin.Wrench`) on the arm.

        Returns:
            The (6, n) Jacobian in O0, rows as in :meth:`jacobian`.

        Raises:
            InvalidOptionError: No deflection model attached, or loads it cannot take.
            ShapeError: ``theta`` of the wrong shape, or a payload that is not a number.
            NonFiniteError: A NaN or inf in ``theta`` or the payload.
            UnknownNameError: An unknown frame name.
            ParameterError: A negative payload.
        """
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
        """Joint angles that put the (deflected) tip on a target.

        ``compensate=True`` solves f(θ, E(F, θ)) = target (paper eq 26): the tip, deflected
        by the attached model at that θ and payload, reaches the target; ``False`` is rigid
        IK. Levenberg–Marquardt on the total Jacobian from the rigid solution, joint limits
        respected; a pose target an arm of fewer than 6 joints cannot match is solved in
        least squares. The method in full: :func:`semiflex_pin.ik.solve_ik`.

        Args:
            target: Planar arm: tip position (x, y) or (x, y, z) in O0 [m]. Other arms: a
                position (x, y, z) in O0 [m], or a pose, ``pin.SE3`` or (4, 4) homogeneous
                matrix in O0.
            payload: Mass hanging at the tip frame [kg], or a :class:`~semiflex_pin.Payload`
                (compensated IK only).
            compensate: Compensate the deflection (needs a deflection model).
            linearized: Use the first-order deflection blocks (eq 19).
            theta0: Initial guess / preferred branch, shape (n,) [rad].
            tol: Tolerance on the tip position error [m].
            rot_tol: Tolerance on the orientation error [rad] (pose targets); None: ``tol``.
            max_iterations: Most iterations per run.
            raise_on_failure: Raise when not converged (default); False returns the
                result with ``converged=False`` and the reason in ``message``.
            orientation_weight: w [m/rad] of a pose target's orientation error in the
                least squares; None: the arm's reach.
            loads: External wrenches (:class:`~semiflex_pin.Wrench`; compensated IK only:
                the rigid IK ignores them, but their frames are checked).

        Returns:
            The solution, an :class:`~semiflex_pin.ik.IKResult` (``theta``, ``converged``,
            ``reached``, ``residual``, ...).

        Raises:
            InvalidOptionError: A pose target for a planar arm; no deflection model
                attached while compensating.
            ShapeError, NonFiniteError, ParameterError: Bad inputs.
            UnreachableTargetError: The target is out of reach (``closest``: the closest
                reachable point found).
            SingularityError: The solver stopped at a singular configuration off the target.
            ConvergenceError: No convergence within ``max_iterations``.

        Warns:
            BeamRangeWarning: Once, where the deflection model warns at the solution.
            LinearizationWarning: A deflection angle above 0.1 rad at the solution of the
                linearised compensation.
        """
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
        """Natural frequencies [Hz] and mode shapes about the static equilibrium at θ.

        The segmented dynamic model of the attached ``BeamModel`` (:meth:`dynamics_model`),
        K_t·φ = ω²·M·φ with the tangent stiffness (springs, the geometric stiffness of
        gravity and of the wrenches) at the equilibrium; compliant joints on the beam
        model's springs (``BeamModel(joint_stiffness=...)``), the others locked
        (:func:`semiflex_pin.dynamics.modes`).

        Args:
            theta: Joint angles, shape (n,) [rad].
            payload: Mass at the tip frame [kg], >= 0, or a :class:`~semiflex_pin.Payload`
                (its mass, centre of mass and inertia in the mass matrix).
            count: Number of modes (the lowest).
            segments: Segments per flexible link (None: the beam model's, 8 by default).
            joint_stiffness: Deprecated (a ``DeprecationWarning``): joints on springs about
                θ, one stiffness or one per joint [N·m/rad, N/m for prismatic joints];
                give it to the beam model instead. None: the beam model's.
            loads: External wrenches (:class:`~semiflex_pin.Wrench`).

        Returns:
            The :class:`~semiflex_pin.dynamics.Modes` (``frequencies``, ``shapes``, ...).

        Raises:
            InvalidOptionError: No BeamModel attached, or ``joint_stiffness`` given with a
                beam model that has its own.
            ShapeError, NonFiniteError, ParameterError: Bad inputs.
            ConvergenceError: No stable equilibrium at θ.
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
        """Simulate the vibrating arm, joints held at θ or following θ(t).

        The segmented dynamic model of the attached ``BeamModel`` (:meth:`dynamics_model`)
        integrated by Gauss–Legendre collocation (:func:`semiflex_pin.dynamics.simulate`;
        the method, the step and the damping:
        :func:`semiflex_pin.dynamics.simulation.run_simulation`). Compliant joints of the
        beam model move on their springs, their motors at θ.

        Args:
            theta: Joint angles (n,) [rad] held fixed, or a function t ↦ θ(t) [s → rad]
                (it may return (θ, θ̇, θ̈)).
            duration: Simulated time [s], > 0.
            payload: Mass at the tip frame [kg], >= 0, or a :class:`~semiflex_pin.Payload`.
            damping_ratio: ζ >= 0 (0: undamped).
            segments: Segments per flexible link (None: the beam model's).
            start: ``"undeformed"`` (released under its weight) or ``"equilibrium"``.
            dt: Time step [s]; None: from the accuracy of the lowest mode.
            loads: External wrenches (:class:`~semiflex_pin.Wrench`), or functions
                t ↦ Wrench or a sequence of Wrenches [s → N, N·m].
            **options: ``damping`` (``"modal"`` or ``"rayleigh"``), ``frequency_error``,
                ``accurate_modes``, ``tolerance``, ``stages`` (1 or 2).

        Returns:
            The :class:`~semiflex_pin.dynamics.Simulation` (``time``, ``theta``, ``z``,
            ``tip``, ``deflection``, ``joint_deflection``, ``energy()``), one sample per
            step.

        Raises:
            InvalidOptionError: No BeamModel attached, a bad ``start`` or ``damping``.
            ParameterError: A bad duration, step, damping ratio, option or load.
            ShapeError, NonFiniteError: A bad θ (or θ(t) at some t).
            UnknownNameError: A wrench at a frame the arm does not have.
            MemoryBudgetError: Samples beyond the memory budget (refused before allocating).
            ConvergenceError: No static equilibrium at θ(0), or a step that does not converge.
        """
        return simulate(
            self, theta, duration, payload, damping_ratio, segments, start, dt, loads, **options
        )

    def dynamics_model(
        self,
        segments: int | None = None,
        payload: float | Payload = 0.0,
        damping_ratio: float = 0.0,
        theta: ArrayLike | None = None,
        damping: str = "modal",
    ) -> DynamicsModel:
        """The dynamic model that :meth:`modes` and :meth:`simulate` use, as a Pinocchio model.

        For a simulator or an optimal-control library: ``arm.model`` has massless virtual
        joints (its ABA is ill-posed); this model has each flexible link as ``segments``
        segments carrying the link's mass and rotary inertia, and returns the springs and
        dampers as the generalised force ``generalized_force(q, v)`` to add to the
        torques; with a beam model of compliant joints (``joint_stiffness``), a compliant
        joint's entry of ``q`` is its link side θ_m + Δθ, Δθ a coordinate of x (as in
        :meth:`modes` and :meth:`simulate`), and its spring to the motor is in the force
        (``generalized_force(q, v, motor=θ_m, motor_velocity=θ̇_m)``). See
        :func:`semiflex_pin.dynamics.dynamics_model`.

        Args:
            segments: Segments per flexible link (None: the beam model's, 8 by default).
            payload: Mass at the tip frame [kg], >= 0, a point mass on the model; or a
                :class:`~semiflex_pin.Payload` (at its centre of mass, with its inertia).
            damping_ratio: ζ >= 0 of the damping (0: none).
            theta: Joint angles (n,) [rad] whose modes set the damping; needed when
                ``damping_ratio`` > 0.
            damping: ``"modal"`` or ``"rayleigh"``.

        Returns:
            The :class:`~semiflex_pin.dynamics.DynamicsModel`: ``.model`` (a new
            ``pin.Model``), the indices ``theta_q``, ``theta_v``, ``x_q``, ``x_v``,
            ``z_q``, ``z_v``, ``configuration(theta, x)``, ``state(q, motor)``,
            ``generalized_force(q, v, motor=None, motor_velocity=None)``, ``stiffness``,
            ``damping``, ``joint_stiffness``.

        Raises:
            InvalidOptionError: No BeamModel attached, a bad ``damping``, or a damping
                ratio > 0 without ``theta``.
            ParameterError: A bad ``segments``, payload or damping ratio.
        """
        return dynamics_model(self, segments, payload, damping_ratio, theta, damping)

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
        """Show the rigid arm as a ghost and the deflected arm, exaggerated, in meshcat.

        See :func:`semiflex_pin.viz.show` and :class:`~semiflex_pin.viz.ArmViewer`.
        The inputs are checked before a meshcat server is started.

        Args:
            theta: Joint angles, shape (n,) [rad].
            payload: Mass hanging at the tip frame [kg], or a :class:`~semiflex_pin.Payload`;
                drawn as a steel sphere.
            exaggerate: Factor on every deflection parameter for display; None: the tip
                moves by about 5 % of the reach.
            linearized: Draw the deflected arm with the first-order blocks (eq 19).
            deflection: Deflection array (m, k) [m, rad]; None: from the attached model
                for this payload (zero without one).
            frames: Show triads at each flexible link's ideal and actual frames.
            viewer: A ``meshcat.Visualizer`` to share; None starts a meshcat server on
                localhost.
            open: Open the viewer in the web browser.
            sweep: Default configurations of ``animate_sweep``, (N, n) or (rows, N, n)
                [rad]; None: the paper's sweep for an arm of two joints.
            loads: External wrenches (:class:`~semiflex_pin.Wrench`) on the deflected arm.

        Returns:
            The :class:`~semiflex_pin.viz.ArmViewer`.

        Raises:
            ShapeError: ``theta``, ``deflection`` or ``sweep`` of the wrong shape.
            ParameterError: A negative or non-finite exaggeration or payload.
            MissingDependencyError: meshcat is not installed.
        """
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
        """A meshcat viewer playing the arm's vibration modes at θ, exaggerated.

        The modes of :meth:`modes`, each oscillating about the static equilibrium; see
        :meth:`semiflex_pin.viz.ArmViewer.animate_modes`. The modes and the frames are
        computed before a meshcat server is started (bad inputs fail there).

        Args:
            theta: Joint angles (n,) [rad].
            payload: Mass at the tip frame [kg].
            count: Number of modes computed (the lowest).
            segments: Segments per flexible link (None: the beam model's).
            which: Mode numbers to play (1 = lowest), in order; None: all ``count``.
            amplitude: Largest centreline displacement shown [m]; None: a fraction of
                the reach.
            viewer: A ``meshcat.Visualizer`` to share; None starts a meshcat server.
            open: Open the viewer in the web browser.
            **options: ``joint_stiffness``, ``cycles``, ``period``,
                ``frames_per_cycle``, ``play``, ``repetitions``, and ``found`` (the
                modes of these inputs, if already computed).

        Returns:
            The :class:`~semiflex_pin.viz.ArmViewer`.

        Raises:
            InvalidOptionError: No BeamModel attached.
            ShapeError, ParameterError: Bad inputs.
        """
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
        """A meshcat viewer playing a simulated motion of this arm, slowed down.

        See :meth:`semiflex_pin.viz.ArmViewer.animate_simulation`.

        Args:
            simulation: The :class:`~semiflex_pin.dynamics.Simulation` of this arm
                (:meth:`simulate`).
            exaggerate: Factor on the deflection; None: automatic.
            viewer: A ``meshcat.Visualizer`` to share; None starts a meshcat server.
            open: Open the viewer in the web browser.
            **options: ``slow_motion`` (displayed seconds per simulated second), ``fps``,
                ``play``, ``repetitions``.

        Returns:
            The :class:`~semiflex_pin.viz.ArmViewer`.

        Raises:
            InvalidOptionError: Not a Simulation, or one of another arm.
            ParameterError: A bad factor, slow motion or rate.
        """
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
