"""The linear beam model: each flexible link a cantilever loaded by the arm's statics."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike

from ..core import Placements, placements
from ..core.loads import (
    Payload,
    Wrench,
    arm_gravity,
    batch_payloads,
    bind_wrenches,
    planar_payload,
)
from ..exceptions import (
    InvalidOptionError,
    ShapeError,
)
from ..validation import (
    DEFAULT_CHUNK,
    Workers,
    as_array,
    check_payload,
    check_workers,
    is_plain,
)
from ..validation import is_numeric as _numeric
from .attached import LinkAttachments, frame_links
from .beams import ArmBeams, BeamsModel
from .compliance import beam_compliance, beam_moment_compliance, point_compliance
from .linear_range import (
    BEAM_RANGE_LIMIT,
    range_error,
    range_map,
)
from .sections import Material, Section
from .statics import PLAIN, BeamPoint, Signature, Statics, StaticsFunction
from .validity import LinearValidity, fallback

if TYPE_CHECKING:
    import pinocchio as pin

    from ..core import ArmModel

__all__ = ["BATCH_CHUNK", "BeamModel"]


#: Configurations evaluated at once inside :meth:`BeamModel.batch`: bounds the memory and
#: keeps the temporaries in cache (8192 was the fastest of 1k–100k here).
BATCH_CHUNK = DEFAULT_CHUNK  # the one chunk constant (semiflex_pin.validation)

#: Rows of the 6-vector (δx, δy, δz, dψ, dβ, dφ) kept in a deflection array, per ``dofs``.
_ROWS = {"planar": np.array([0, 1, 5]), "spatial": np.arange(6)}


@dataclass
class _BeamPoints:
    """The points on the beams whose compliance the statics need (:meth:`BeamModel._setup`).

    Attributes:
        beam_points: Frame id → the point of the frames fixed along a link.
        branch_points: Joint id → the point where a side branch starts on a link.
    """

    beam_points: dict[int, BeamPoint] = field(default_factory=dict)
    branch_points: dict[int, BeamPoint] = field(default_factory=dict)

    def add(
        self,
        i: int,
        beam: tuple[float, np.ndarray, Section, Material, bool],
        attached: LinkAttachments,
        oM_ideal: pin.SE3,
        data: Placements,
        frame_link: list[str | None],
    ) -> None:
        """Add link i's frames and branches.

        Args:
            i: The flexible link's index.
            beam: Its beam (the arguments of ``point_compliance`` after the point).
            attached: What is attached to it.
            oM_ideal: Its O_i^I at θ = 0.
            data: The placements at θ = 0.
            frame_link: Frame id → the name of the link it is fixed to.
        """
        for fid, name in enumerate(frame_link):
            if name in attached.links:
                origin = oM_ideal.actInv(data.oMf[fid]).translation
                self.beam_points[fid] = BeamPoint(i, point_compliance(origin, *beam))
        for branch in attached.branches:
            self.branch_points[branch.joint_id] = BeamPoint(
                i, point_compliance(branch.origin, *beam)
            )


class BeamModel(BeamsModel):
    """Each flexible link as a linear Euler–Bernoulli cantilever loaded by the arm's statics.

    Link i is a straight beam of length L = ``arm.link_lengths[i]`` clamped at its own frame,
    its axis running from that frame's origin to its distal frame O_i^I. Its loads at
    configuration θ, linear theory (statics on the undeformed arm, deflections neglected):

    * the wrench across O_i^I: the weight of every body beyond O_i^I (masses and centres of
      mass from the URDF inertias, joints off the chain held at their neutral value) plus the
      payload hanging at the tip frame, at zero deflection (what Pinocchio's static RNEA
      gives as ``−data.f[j]``, j the link's first virtual joint; see :meth:`wrenches`),
      by the statics compiled at construction (:mod:`semiflex_pin.deflection.statics`: one
      computation for the single call, batches and Jacobians);
    * the link's own weight where its mass is (:class:`LinkWeight`, the distribution the
      nonlinear model shares): with a the axial position of the link's URDF centre of
      mass and e its offset from the axis, a fraction f = 2·min(a, L − a)/L of its mass m
      as a uniform load w = f·m·g/L, the rest at the end nearer to the centre of mass (a
      tip load when a > L/2; at the clamp, no load, when a < L/2), all at the offset e
      (a distributed moment e × w and a tip moment); a centre of mass beyond the link's
      end is a rigid tip load. A bar with its centre of mass at mid-span on the axis (the
      rig's) is the uniform load w = m·g/L. ``weight_placement="uniform"`` takes that
      uniform bar for every link whatever its centre of mass (the model before the
      centre of mass was used; the other links' loads keep the URDF centre of mass).

    These go through the compliances of :func:`beam_compliance` in a beam frame (x along the
    axis, see :func:`beam_frame`; for the reference arm it is O_i^I itself), and the tip
    displacement and small-rotation vector are rotated into O_i^I. Planar rows are
    (δx, δy, dφ), e.g. with the beam along x and the centre of mass at mid-span on the axis:
    δy = PL³/3EI + ML²/2EI + wL⁴/8EI; a distributed moment μ adds μL³/3EI
    (:func:`beam_moment_compliance`); spatial rows (δx, δy, δz, dψ, dβ, dφ). Gravity is
    ``arm.model.gravity`` (world frame), read at each call.

    Notes:
        The self-weight term takes the link's URDF mass and centre of mass, not its
        rotary inertia. The bodies fixed to the link before O_i^I load it as point loads
        where their centres of mass are; a side branch that moves with θ (a joint of θ or
        a mimic joint hanging off the link before O_i^I) loads it at its joint's origin by
        the weight and wrenches of everything beyond that joint, placed at θ.
        The model is linear beams whose rows go through exact kinematics (small
        deflections). A fully linear frame, the same rows with the tip displacement to
        first order, differs from it by a median 1.3 % of the tip deflection on the
        spatial reference arm under tilted gravity and 0.6 % on a soft ur5, where the
        model's own error is 1 % or more (``examples/validity_study.py``).
        :meth:`geometric_error` measures what the model leaves out at the tip, and every
        evaluation warns (:class:`BeamRangeWarning`) where it exceeds 1 % of the tip
        deflection.
        :meth:`__call__`, :meth:`batch` and :meth:`jacobian` use the joint placements, axes,
        inertias and compliances captured at construction: build a new model after editing
        ``arm.model`` (other than its gravity) or ``compliance``.

    The beams themselves (sections, materials, where each link's weight is, the joints'
    stiffness) are :attr:`beams`, an :class:`~semiflex_pin.deflection.beams.ArmBeams`
    that the nonlinear model (:class:`~semiflex_pin.deflection.NonlinearBeamModel`) takes
    as well; their values read through (``model.sections``, ``model.link_weights``, ...:
    :class:`~semiflex_pin.deflection.beams.BeamsModel`). ``BeamModel(..., nonlinear=True)``
    builds the nonlinear model instead (:meth:`__new__`), which is not a BeamModel: ask
    ``model.nonlinear``, or for either model the
    :class:`~semiflex_pin.deflection.base.BeamLinks` protocol.

    Attributes:
        arm: The arm.
        beams: The beams (:class:`~semiflex_pin.deflection.beams.ArmBeams`): sections,
            materials, ``timoshenko``, ``include_self_weight``, ``weight_placement``,
            link masses and weights (:class:`LinkWeight`), beam frames, attachments and
            joint stiffness, each also an attribute of the model.
        compliance: (m, 6, 6) tip compliance per link in O_i^I, rows/cols (δ, r) / (F, M).
        self_weight_compliance: (m, 6, 3) map from gravity in O_i^I [m/s²] to (δ, r) by the
            link's own weight (zero when ``include_self_weight`` is False).
        body_compliance: (m, 6, 3) map from gravity in O_i^I [m/s²] to (δ, r) by the
            bodies fixed on the link before O_i^I (each a point load where its centre of
            mass is: :func:`~semiflex_pin.deflection.compliance.point_compliance`).
        statics: The compiled statics (:class:`~semiflex_pin.deflection.statics.Statics`).
        nonlinear: False (a class attribute; True on the nonlinear model).
        segments: Segments per link of the dynamics by default
            (:func:`~semiflex_pin.dynamics.dynamics_of`).
    """

    nonlinear: ClassVar[bool] = False
    batch_returns_new: ClassVar[bool] = True  # its batch fills a new np.empty

    def __new__(
        cls,
        arm: ArmModel | None = None,
        sections: Section | Mapping[str, Section] | None = None,
        material: Material | Mapping[str, Material] | None = None,
        timoshenko: bool = False,
        include_self_weight: bool = True,
        nonlinear: bool = False,
        segments: int = 8,
        weight_placement: str = "com",
        joint_stiffness: float | Mapping[str, float] | None = None,
    ) -> Any:
        """The linear model, or with ``nonlinear=True`` a :class:`NonlinearBeamModel`.

        ``BeamModel(arm, ..., nonlinear=True, segments=k)`` is the constructor of the
        nonlinear model with the linear model's arguments: it returns
        ``NonlinearBeamModel(arm, sections, material, timoshenko, include_self_weight,
        segments, weight_placement, joint_stiffness)``, which is not a BeamModel (the two
        models share their beams, :class:`~semiflex_pin.deflection.beams.ArmBeams`, and
        the :class:`~semiflex_pin.deflection.base.BeamLinks` protocol, not their class).

        Raises:
            InvalidOptionError: ``nonlinear`` not a bool.
        """
        if not isinstance(nonlinear, (bool, np.bool_)):
            raise InvalidOptionError(f"nonlinear must be True or False, got {nonlinear!r}")
        if not nonlinear:
            return super().__new__(cls)
        from .nonlinear_model import NonlinearBeamModel

        return NonlinearBeamModel(
            arm,  # type: ignore[arg-type]
            sections,
            material,
            timoshenko,
            include_self_weight,
            segments,
            weight_placement,
            joint_stiffness,
        )

    def __init__(
        self,
        arm: ArmModel,
        sections: Section | Mapping[str, Section] | None = None,
        material: Material | Mapping[str, Material] | None = None,
        timoshenko: bool = False,
        include_self_weight: bool = True,
        nonlinear: bool = False,
        segments: int = 8,
        weight_placement: str = "com",
        joint_stiffness: float | Mapping[str, float] | None = None,
    ) -> None:
        """Set up the beams of every flexible link of ``arm`` and compile their statics.

        Args:
            arm: The flexible arm.
            sections: One section for every flexible link, or a dict link name → section.
            material: One material for every link, or a dict link name → material.
            timoshenko: Add the Timoshenko shear deflection L/(κGA).
            include_self_weight: Load each link by its own weight.
            nonlinear: False here; True makes the constructor return a
                :class:`~semiflex_pin.deflection.NonlinearBeamModel` instead
                (:meth:`__new__`).
            segments: Segments per link of this model's dynamics
                (:func:`~semiflex_pin.dynamics.dynamics_of`, ``arm.modes``) by default, an
                integer >= 1.
            weight_placement: ``"com"``: each link's weight at its URDF centre of mass
                (:class:`LinkWeight`); ``"uniform"``: as a uniform bar on its axis.
            joint_stiffness: Stiffness of the actuated joints [N·m/rad, N/m for prismatic
                joints]: one number for every joint, or a dict joint name → stiffness;
                None: rigid joints. A mimic joint has no stiffness of its own: it gives
                with the joint it follows (its multiplier times that joint's Δθ), whose
                torque includes the mimic's own times its multiplier.

        Raises:
            ParameterError: A wrong section or material, a link missing from a dict, a
                link of zero length, a joint stiffness that is not a number > 0 or is
                given to a mimic joint, or ``arm.model``'s body inertias edited after the
                arm was built (they are no longer the URDF's); a bad ``segments``.
            NonFiniteError: A joint stiffness that is NaN or inf.
            UnknownNameError: A dict key that is not a flexible link, or a joint stiffness
                for a joint that is not an actuated joint (the message names the closest).
            InvalidOptionError: ``nonlinear`` not a bool, an unknown ``weight_placement``.
        """
        from .lumping import check_segments

        self.segments = check_segments(segments)
        self.beams = ArmBeams(
            arm, sections, material, timoshenko, include_self_weight, weight_placement,
            joint_stiffness,
        )  # fmt: skip
        self.arm = arm
        self._rows = _ROWS[arm.dofs]
        self._setup()

    # ------------------------------------------------------------------ set-up
    def _setup(self) -> None:
        """Compute the per-link compliances, the points on the beams and the statics."""
        arm, beams = self.arm, self.beams
        model = arm.model
        # the placements at θ = 0 (the beams took their frames from them too): on the
        # thread's Data of the arm (None: a large model, without one)
        data = placements(model, arm.layout.neutral, arm.thread_data())
        infos = arm.extended.flexible
        m = len(infos)
        first_virtual = [model.getJointId(info.joints[0]) for info in infos]
        frame_link = frame_links(model) if m else []
        # compliances, rotated from the beam frame into O_i^I
        self.body_compliance = np.zeros((m, 6, 3))
        points = _BeamPoints()
        self.compliance = np.zeros((m, 6, 6))
        self.self_weight_compliance = np.zeros((m, 6, 3))
        self._range_maps = np.zeros((m, 4, len(self._rows)))  # the bound's map per link
        for i in range(m):
            oM_ideal = data.oMi[first_virtual[i]]
            beam = self._link_compliance(i)
            for piece in beams.attachments[i].bodies:
                self.body_compliance[i] += point_compliance(piece.com, *beam)[:, :3] * piece.mass
            points.add(i, beam, beams.attachments[i], oM_ideal, data, frame_link)
        self._make_statics(first_virtual, points, data)

    def _link_compliance(self, i: int) -> tuple[float, np.ndarray, Section, Material, bool]:
        """Link i's compliances, weight compliance and range map, in O_i^I axes.

        Args:
            i: The flexible link's index.

        Returns:
            The beam: (length [m], beam frame in O_i^I, section, material, timoshenko), the
            arguments of :func:`~semiflex_pin.deflection.compliance.point_compliance`.
        """
        arm, beams = self.arm, self.beams
        info = arm.extended.flexible[i]
        length = float(arm.link_lengths[i])
        section, material = beams.sections[info.link], beams.materials[info.link]
        Rb = beams.beam_rotations[i]
        C, D = beam_compliance(
            length, section, material, beams.timoshenko, name=f"link {info.link!r}"
        )
        B = np.zeros((6, 6))
        B[:3, :3] = B[3:, 3:] = Rb
        self.compliance[i] = B @ C @ B.T
        if beams.include_self_weight:
            Dm = beam_moment_compliance(length, section, material, f"link {info.link!r}")
            Dm = B @ Dm @ Rb.T
            self.self_weight_compliance[i] = beams.link_weights[i].gravity_compliance(
                self.compliance[i], B @ D @ Rb.T, Dm
            )
        self._range_maps[i] = range_map(length, section, Rb, arm.dofs)[:, self._rows]
        return (length, Rb, section, material, beams.timoshenko)

    def _make_statics(
        self, first_virtual: list[int], points: _BeamPoints, data: Placements
    ) -> None:
        """Build :attr:`statics` and the offsets of its values.

        Args:
            first_virtual: Each flexible link's first virtual joint.
            points: The points on the beams.
            data: The placements at θ = 0 (None: a large model).
        """
        arm = self.arm
        n, m = len(arm.joint_names), len(first_virtual)
        stiffness = self.beams.joint_stiffness
        self.statics = Statics(
            arm.model,
            arm.layout,
            first_virtual,
            self.compliance,
            self.self_weight_compliance + self.body_compliance,
            self._range_maps,
            self._rows,
            None if stiffness is None else 1.0 / stiffness,
            points.beam_points,
            points.branch_points,
            data,
        )
        self._out_shape = (m, len(self._rows))
        self._size = self._out_shape[0] * self._out_shape[1]
        self._theta_shape = (n,)
        self._joints = self.statics.joints
        # where each quantity starts in the compiled statics' values: the rows (_size), the
        # squared bound terms (m), the joint deflections (_joints), then in the Jacobian
        # programs dε/dθ (_size·n) and dΔθ/dθ (n·n)
        self._at_joints = self._size + m
        self._at_jacobian = self._at_joints + self._joints
        self._at_joint_jacobian = self._at_jacobian + self._size * n
        # the bound Σ b_i can pass the limit only if a squared term passes (limit / m)²
        self._range_floor = (BEAM_RANGE_LIMIT / max(m, 1)) ** 2
        self._validity = LinearValidity(self)

    # ------------------------------------------------------------------ the statics
    def _loads(
        self, payload: object, loads: object, count: int | None
    ) -> tuple[float | np.ndarray, Signature, list[float | np.ndarray]]:
        """The payload mass(es), the signature and the extra inputs X of checked loads.

        Args:
            payload: A mass or a Payload (``count`` None), or a batch's payloads.
            loads: The wrenches.
            count: The batch size; None for one configuration.

        Returns:
            The mass (one configuration) or the (N,) masses; the :data:`Signature`; the
            inputs X (floats, or (N,) arrays for the wrenches with rows per configuration).
        """
        if count is None:
            body = payload if isinstance(payload, Payload) and not payload.is_point else None
            mass: float | np.ndarray = (
                payload.mass if isinstance(payload, Payload) else check_payload(payload)
            )
        else:
            mass, body = batch_payloads(payload, count)
        planar_payload(self.arm, mass if body is None else body)
        bound = bind_wrenches(self.arm, loads, count) if loads else ()
        signature: Signature = (body is not None, tuple((b.frame_id, b.local) for b in bound))
        X: list[float | np.ndarray] = [] if body is None else body.first_moment.tolist()
        for b in bound:
            for values in (b.force, b.torque):
                X += (
                    values.tolist()
                    if values.ndim == 1
                    else [np.ascontiguousarray(c) for c in values.T]
                )
        return mass, signature, X

    def _evaluate(
        self,
        function: StaticsFunction,
        theta: np.ndarray,
        payload: float,
        X: list[float | np.ndarray] | None = None,
        warn: bool = True,
        body: Payload | None = None,
        loads: Sequence[Wrench] = (),
    ) -> tuple[float, ...]:
        """A compiled function of the statics at one checked configuration; warns out of range.

        Its values start with the deflection rows, the squared terms of the range bound and
        (compliant joints) the joint deflections; ``body`` and ``loads`` are the payload
        body and the wrenches behind ``X``, for :meth:`_check_range`.
        """
        args = (theta.tolist(), payload, *arm_gravity(self.arm, payload), math.sin, math.cos)
        values = function(*args) if X is None else function(*args, X)
        ranges = values[self._size : self._at_joints]
        if warn and ranges and max(ranges) > self._range_floor:
            terms = np.sqrt(np.array(ranges))
            if terms.sum() > BEAM_RANGE_LIMIT:
                width = self._at_jacobian  # rows, bound terms and Δθ
                self._check_range(
                    terms[None], theta[None], np.array([payload]),
                    np.array([values[:width]]), body, loads,
                )  # fmt: skip
        return values

    def _chunked(
        self,
        function: StaticsFunction,
        thetas: np.ndarray,
        payloads: np.ndarray,
        out: np.ndarray,
        start_at: int,
        X: list[float | np.ndarray] | None = None,
        warn: bool = True,
        body: Payload | None = None,
        loads: Sequence[Wrench] = (),
    ) -> None:
        """A compiled function over N checked configurations, in chunks of :data:`BATCH_CHUNK`.

        ``out`` (N, ...) receives the values from ``start_at`` on (as many as it holds per
        configuration); warns out of range (:meth:`_check_range`; ``body`` and ``loads`` as
        in :meth:`_evaluate`).
        """
        count = thetas.shape[0]
        m, size = self._out_shape[0], self._size
        terms = np.empty((m, count))
        flagged: list[np.ndarray] = []  # rows, bound terms and Δθ of the flagged ones
        flat = out.reshape(count, math.prod(out.shape[1:]))
        width = flat.shape[1]
        gravity = arm_gravity(self.arm, payloads)
        for start in range(0, count, BATCH_CHUNK):
            stop = min(start + BATCH_CHUNK, count)
            rows = np.ascontiguousarray(thetas[start:stop].T)
            args = (rows, payloads[start:stop], *gravity, np.sin, np.cos)
            if X is None:
                values = function(*args)
            else:
                chunk_X = [x if isinstance(x, float) else x[start:stop] for x in X]
                values = function(*args, chunk_X)
            # each value (an array of the chunk, or a float where it is constant) straight
            # into its column of out: no (values × chunk) copy, whose MBs a call would
            # allocate and free again (glibc then trims and faults the pages back in)
            columns = flat[start:stop].T
            for r in range(width):
                columns[r] = values[start_at + r]
            for i in range(m):
                np.sqrt(values[size + i], out=terms[i, start:stop])
            if warn:
                over = terms[:, start:stop].sum(axis=0) > BEAM_RANGE_LIMIT
                if over.any():
                    shape = (stop - start,)
                    flagged.append(
                        np.stack(
                            [np.broadcast_to(v, shape)[over] for v in values[: self._at_jacobian]],
                            axis=1,
                        )
                    )
        if flagged:
            bounds = terms.sum(axis=0)
            index = np.flatnonzero(bounds > BEAM_RANGE_LIMIT)
            self._check_range(
                terms[:, index].T, thetas[index], payloads[index], np.concatenate(flagged),
                body, loads, index, count,
            )  # fmt: skip

    def _check_range(
        self,
        terms: np.ndarray,
        thetas: np.ndarray,
        masses: np.ndarray,
        values: np.ndarray,
        body: Payload | None,
        loads: Sequence[Wrench],
        index: np.ndarray | None = None,
        count: int = 1,
    ) -> None:
        """Measure the error where the bound flags it; one BeamRangeWarning above the limit.

        Args:
            terms: (F, m) each link's term of the bound at the F flagged configurations.
            thetas: (F, n) their joint angles [rad].
            masses: (F,) their payload masses [kg].
            values: (F, ≥ m·k + m + joints) their values of the compiled statics.
            body: The payload body (None: point masses).
            loads: The wrenches of the call (rows per configuration of the whole call).
            index: (F,) their row numbers in the call (None: the single one, 0).
            count: N, the configurations of the call.
        """
        m, k = self._out_shape
        rows = values[:, : m * k].reshape(-1, m, k)
        joints = values[:, m * k + m : m * k + m + self._joints] if self._joints else None
        self._validity.warn(
            count,
            np.zeros(1, int) if index is None else index,
            terms,
            thetas,
            masses,
            rows,
            joints,
            body,
            loads,
        )

    def _single(
        self,
        theta: ArrayLike,
        payload: object,
        loads: object,
        jacobian: bool,
        warn: bool = True,
    ) -> tuple[tuple[float, ...], np.ndarray]:
        """The values of the compiled statics at one configuration, and the checked θ."""
        theta_arr = self.arm.check_theta(theta)
        mass, signature, X = self._loads(payload, loads, None)
        program = self.statics.program(signature)
        function = program.jacobian if jacobian else program.deflection
        values = self._evaluate(
            function,
            theta_arr,
            float(mass),
            X if signature != PLAIN else None,
            warn,
            payload if isinstance(payload, Payload) and signature[0] else None,
            loads or (),  # type: ignore[arg-type]
        )
        return values, theta_arr

    def _batched(
        self,
        thetas: object,
        payloads: object,
        loads: object,
        shape: tuple[int, ...],
        start_at: int,
        jacobian: bool,
        warn: bool = True,
    ) -> np.ndarray:
        """The compiled statics over a batch: out (N, *shape) from value ``start_at`` on."""
        thetas_arr = self.check_thetas(thetas)
        count = thetas_arr.shape[0]
        masses, signature, X = self._loads(payloads, loads, count)
        program = self.statics.program(signature)
        function = program.jacobian if jacobian else program.deflection
        out = np.empty((count, *shape))
        plain = signature == PLAIN
        self._chunked(
            function,
            thetas_arr,
            np.asarray(masses),
            out,
            start_at,
            None if plain else X,
            warn,
            payloads if isinstance(payloads, Payload) and signature[0] else None,
            loads or (),  # type: ignore[arg-type]
        )
        return out

    def wrenches(
        self, theta: np.ndarray, payload: float | Payload = 0.0, loads: Sequence[Wrench] = ()
    ) -> np.ndarray:
        """The load on each link's tip: force and moment about O_i^I, in O_i^I.

        It is the weight of everything beyond O_i^I, the payload and the wrenches beyond
        O_i^I (the wrench that the bodies beyond exert on the link; Pinocchio's static RNEA
        gives it as ``−data.f[j]``, j the link's first virtual joint, at zero deflection,
        with the wrenches as external forces).

        Args:
            theta: Joint angles, shape (n,) [rad].
            payload: Mass hanging at the tip frame [kg], or a Payload.
            loads: External wrenches.

        Returns:
            Shape (m, 6): (Fx, Fy, Fz, Mx, My, Mz) [N, N·m] per link.
        """
        theta_arr = self.arm.check_theta(theta)
        mass, signature, X = self._loads(payload, loads, None)
        function = self.statics.program(signature).wrenches
        args = (theta_arr.tolist(), float(mass), *arm_gravity(self.arm, mass), math.sin, math.cos)
        values = function(*args) if signature == PLAIN else function(*args, X)
        return np.array(values).reshape(-1, 6)

    def __call__(
        self, theta: np.ndarray, payload: float | Payload = 0.0, loads: Sequence[Wrench] = ()
    ) -> np.ndarray:
        """Deflection of every flexible link at θ under the loads (see :class:`BeamModel`).

        Args:
            theta: Joint angles, shape (n,) [rad].
            payload: Mass hanging at the tip frame [kg], >= 0, or a Payload (a body held
                at the tip frame: its weight acts at its centre of mass).
            loads: External wrenches (:class:`~semiflex_pin.Wrench`) at frames of the arm:
                one beyond a link's O_i^I loads its tip, one at a frame on a link before
                O_i^I the link where it acts.

        Returns:
            Shape (m, 3) planar or (m, 6) spatial [m, rad], in each O_i^I.

        Raises:
            ShapeError: ``theta`` of the wrong shape.
            NonFiniteError: A NaN or inf.
            ParameterError: A negative payload.
            UnknownNameError: A wrench at a frame the arm does not have.

        Warns:
            BeamRangeWarning: The linear model and its :meth:`geometric_error` above 1 %
                (likewise :meth:`batch`, :meth:`jacobian`, :meth:`batch_jacobian`).
        """
        if (  # plain inputs skip the full checks (same errors otherwise)
            not loads
            and type(payload) is float
            and 0.0 <= payload < math.inf
            and is_plain(theta, self._theta_shape)
        ):
            values = self._evaluate(self.statics.deflection, theta, payload)
        else:
            values = self._single(theta, payload, loads, False)[0]
        return np.array(values[: self._size]).reshape(self._out_shape)

    def batch(
        self,
        thetas: np.ndarray,
        payloads: object,
        workers: Workers = None,
        loads: Sequence[Wrench] = (),
        *,
        check_range: bool = True,
    ) -> np.ndarray:
        """Deflections of N configurations at once, vectorised with numpy.

        The compiled statics of the single call (:mod:`semiflex_pin.deflection.statics`)
        run on numpy arrays, in chunks of :data:`BATCH_CHUNK` configurations: equal to
        :meth:`__call__` to rounding, in this process.

        Args:
            thetas: Joint angles, shape (N, n) [rad].
            payloads: Payload per configuration, shape (N,) [kg], one mass for every row,
                or one Payload for every row.
            workers: Checked and ignored (the interface's; the nonlinear model spreads its
                equilibria over processes): the vectorised statics run in this process.
            loads: External wrenches; one with (N, 3) rows gives one wrench per row.
            check_range: False skips the linear model's range check and its warning
                (the identification evaluates trial models, whose fit the χ² judges).

        Returns:
            Shape (N, m, k) [m, rad].

        Raises:
            ParameterError: A bad ``workers`` (not None or an integer >= 1).
        """
        check_workers(workers)
        return self._batched(thetas, payloads, loads, self._out_shape, 0, False, bool(check_range))

    def jacobian(
        self, theta: np.ndarray, payload: float | Payload = 0.0, loads: Sequence[Wrench] = ()
    ) -> np.ndarray:
        """dε/dθ, analytic (exact derivative of the linear beam model).

        The compiled statics carry the derivatives of every operation along (forward mode):
        a joint at or before link i turns gravity (and the world wrenches) in O_i^I, a
        joint beyond O_i^I moves the bodies and the wrenches beyond it (mimic joints by
        their multiplier).

        Args:
            theta: Joint angles, shape (n,) [rad].
            payload: Mass hanging at the tip frame [kg], or a Payload.
            loads: External wrenches.

        Returns:
            Shape (m, k, n) [m/rad, rad/rad].
        """
        values, _ = self._single(theta, payload, loads, True)
        start, stop = self._at_jacobian, self._at_joint_jacobian
        return np.array(values[start:stop]).reshape(self._out_shape + self._theta_shape)

    def batch_jacobian(
        self,
        thetas: np.ndarray,
        payloads: object,
        workers: Workers = None,
        loads: Sequence[Wrench] = (),
    ) -> np.ndarray:
        """:meth:`jacobian` of N configurations at once, shape (N, m, k, n).

        Warns like :meth:`batch`; ``workers`` and ``loads`` as there.
        """
        check_workers(workers)
        shape = self._out_shape + self._theta_shape
        return self._batched(thetas, payloads, loads, shape, self._at_jacobian, True)

    # ------------------------------------------------------------------ compliant joints
    def joint_deflection(
        self, theta: np.ndarray, payload: float | Payload = 0.0, loads: Sequence[Wrench] = ()
    ) -> np.ndarray:
        """Deflection Δθ = K⁻¹·τ of the compliant joints, shape (n,) [rad, m].

        τ is the static torque (force, for a prismatic joint) that gravity, the payload and
        the wrenches exert about each joint on the undeformed arm at θ: the axis component
        of the load of the subtree beyond the joint (a mimic joint adds its multiplier
        times its own to the joint it follows), i.e. minus Pinocchio's generalised static
        torque. The joint's link side sits at θ + Δθ while its motor holds θ. Zeros for
        a model without compliant joints.

        Args:
            theta: Joint angles, shape (n,) [rad].
            payload: Mass hanging at the tip frame [kg], or a Payload.
            loads: External wrenches.

        Returns:
            Shape (n,), in the order of ``arm.joint_names``.
        """
        if not self._joints:
            return super().joint_deflection(theta, payload, loads)
        values, _ = self._single(theta, payload, loads, False, warn=False)
        return np.array(values[self._at_joints : self._at_jacobian])

    def deformation(
        self, theta: np.ndarray, payload: float | Payload = 0.0, loads: Sequence[Wrench] = ()
    ) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`__call__` and :meth:`joint_deflection` from one statics.

        One evaluation of the compiled statics: the same values as the two calls, at half
        the cost; warns like :meth:`__call__`.
        Arguments and result as :meth:`DeflectionModel.deformation`.
        """
        if not self._joints:
            return self(theta, payload, loads), super().joint_deflection(theta, payload, loads)
        values, _ = self._single(theta, payload, loads, False)
        eps = np.array(values[: self._size]).reshape(self._out_shape)
        return eps, np.array(values[self._at_joints : self._at_jacobian])

    def joint_deflection_batch(
        self,
        thetas: np.ndarray,
        payloads: object,
        workers: Workers = None,
        loads: Sequence[Wrench] = (),
    ) -> np.ndarray:
        """:meth:`joint_deflection` of N configurations, shape (N, n); ``workers`` ignored."""
        check_workers(workers)
        if not self._joints:
            return super().joint_deflection_batch(thetas, payloads, workers, loads)
        return self._batched(
            thetas, payloads, loads, self._theta_shape, self._at_joints, False, False
        )

    def joint_jacobian(
        self, theta: np.ndarray, payload: float | Payload = 0.0, loads: Sequence[Wrench] = ()
    ) -> np.ndarray:
        """dΔθ/dθ, analytic, shape (n, n): entry [a, j] is dΔθ_a/dθ_j."""
        if not self._joints:
            return super().joint_jacobian(theta, payload, loads)
        values, _ = self._single(theta, payload, loads, True, warn=False)
        n = self._theta_shape[0]
        start = self._at_joint_jacobian
        return np.array(values[start : start + n * n]).reshape(n, n)

    def joint_jacobian_batch(
        self,
        thetas: np.ndarray,
        payloads: object,
        workers: Workers = None,
        loads: Sequence[Wrench] = (),
    ) -> np.ndarray:
        """:meth:`joint_jacobian` of N configurations, shape (N, n, n)."""
        check_workers(workers)
        if not self._joints:
            return super().joint_jacobian_batch(thetas, payloads, workers, loads)
        n = self._theta_shape[0]
        return self._batched(thetas, payloads, loads, (n, n), self._at_joint_jacobian, True, False)

    # ------------------------------------------------------------------ validity
    def geometric_error(
        self, theta: np.ndarray, payload: float | Payload = 0.0, loads: Sequence[Wrench] = ()
    ) -> float:
        """Estimated error of the linear beam model at θ: its tip error over the tip deflection.

        The linear model is *linear beams whose rows go through exact kinematics*: it
        leaves out the geometry of the bent arm (each beam's shortening, axial loads acting
        through its deflection, torsion turning its bending, every link's deflection moving
        the loads of the others). Its error is measured where the user meets it, at the tip
        frame: e = |p(θ, ε_lin) − p(θ, ε_nl)| / |p(θ, ε_nl) − p(θ, 0)|, p the tip position by
        exact forward kinematics, ε_lin this model's rows and ε_nl = ε_lin plus the
        nonlinear correction of the geometrically nonlinear model of the same beams at
        :data:`~semiflex_pin.deflection.validity.VALIDITY_SEGMENTS` = 3 segments per link
        under the same payload, wrenches and joint stiffness
        (:mod:`semiflex_pin.deflection.validity`; against k = 32 the ratio is 0.98-1.02 on
        random spatial arms, torsion, payload bodies and wrenches included). It costs two
        nonlinear solves (about 180 to 290 linear calls on the reference arm; the first
        one builds the solver). :meth:`__call__`, :meth:`batch`, :meth:`jacobian` and
        :meth:`batch_jacobian` warn (:class:`BeamRangeWarning`) where
        it exceeds :data:`BEAM_RANGE_LIMIT` (1 %), and solve it only where the free
        :meth:`error_bound` exceeds the limit.

        Args:
            theta: Joint angles, shape (n,) [rad].
            payload: Mass hanging at the tip frame [kg], or a Payload.
            loads: External wrenches.

        Returns:
            e [-]: inf where the nonlinear model finds no stable equilibrium (buckling, or a
            load too large); where the nonlinear model does not apply (mimic joints, a
            planar link that bends out of its plane, a wrench at a frame the segmented
            model does not have), the bound's largest term without its factor
            (:func:`~semiflex_pin.deflection.validity.fallback`).
        """
        values, theta_arr = self._single(theta, payload, loads, False, warn=False)
        m, k = self._out_shape
        rows = np.array(values[: m * k]).reshape(m, k)
        terms = np.sqrt(np.array(values[m * k : m * k + m]))
        joints = np.array(values[m * k + m : m * k + m + self._joints]) if self._joints else None
        return self._validity.estimate(theta_arr, payload, loads, rows, joints, fallback(terms))[0]

    def geometric_error_batch(
        self, thetas: np.ndarray, payloads: object, loads: Sequence[Wrench] = ()
    ) -> np.ndarray:
        """:meth:`geometric_error` of N configurations, shape (N,) (one solve each).

        Args:
            thetas: Joint angles, shape (N, n) [rad].
            payloads: Payload per configuration, shape (N,) [kg], one mass or one Payload.
            loads: External wrenches; one with (N, 3) rows gives one wrench per row.
        """
        thetas_arr = self.check_thetas(thetas)
        masses, body = batch_payloads(payloads, thetas_arr.shape[0])
        return np.array(
            [
                self.geometric_error(
                    theta,
                    float(masses[a]) if body is None else body,
                    [w.row(a) for w in loads],
                )
                for a, theta in enumerate(thetas_arr)
            ]
        )

    def error_bound(self, deflection: object) -> float | np.ndarray:
        """The cheap bound b on :meth:`geometric_error`, from this model's deflection rows.

        b = F·Σ_i hypot((3/5)·δ⊥/L, (2/5)·(A·L/I)·δa, c_t·ψ) over the flexible links, for
        each link's tip deflection δ⊥ across its axis, δa along it, twist ψ [rad], and L,
        A, I its length, area and second moment (about the plane's normal for planar arms,
        the smaller of Iy, Iz for spatial ones): the shortening of the bent beam, the axial
        force N = E·A·δa/L acting through the deflection, and torsion
        (:mod:`semiflex_pin.deflection.linear_range`; F = 6, c_t = 1). It comes with the
        rows out of the compiled statics (free); every evaluation solves the nonlinear
        estimate only where b exceeds :data:`BEAM_RANGE_LIMIT`. It was above the estimate
        wherever it decides (the estimate above 1 %, or the bound below it) in the 120
        random spatial configurations of ``examples/validity_study.py``.

        Args:
            deflection: A deflection array of this model, shape (m, k) or (N, m, k)
                [m, rad].

        Returns:
            b [-], a float or shape (N,).

        Raises:
            ShapeError: Not of shape (m, k) or (N, m, k).
            NonFiniteError: A NaN or inf.
        """
        shape = self._out_shape
        arr = np.asarray(deflection, dtype=float) if _numeric(deflection) else None
        if arr is None or arr.shape[-2:] != shape or arr.ndim not in (2, 3):
            got = f"shape {arr.shape}" if arr is not None else repr(deflection)
            raise ShapeError(
                f"deflection must have shape {shape} or (N, {shape[0]}, {shape[1]}) [m, rad], "
                f"got {got}"
            )
        arr = as_array(arr, arr.shape, "deflection", " [m, rad]")
        rows = arr.reshape(-1, *shape).T  # (k, m, N)
        bounds = np.zeros(rows.shape[2])
        for i, R in enumerate(self._range_maps):
            bounds += range_error(R, rows[:, i])
        return float(bounds[0]) if arr.ndim == 2 else bounds

    def shape(
        self, theta: np.ndarray, payload: float | Payload = 0.0, loads: Sequence[Wrench] = ()
    ) -> dict[str, np.ndarray]:
        """The deformed centrelines, which the linear model does not have: refused.

        The nonlinear model has them (:meth:`~semiflex_pin.deflection.NonlinearBeamModel.shape`).

        Raises:
            InvalidOptionError: Always: the linear model has no centreline of its own.
        """
        raise InvalidOptionError("shape() needs BeamModel(..., nonlinear=True)")

    def __repr__(self) -> str:
        extra = ""
        if self.weight_placement != "com":
            extra = f", weight_placement={self.weight_placement!r}"
        return (
            f"BeamModel(links={list(self.arm.flexible_links)}, timoshenko={self.timoshenko}, "
            f"include_self_weight={self.include_self_weight}{extra})"
        )
