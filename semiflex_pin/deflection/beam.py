"""The linear beam model: each flexible link a cantilever loaded by the arm's statics."""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from ..exceptions import (
    BeamRangeWarning,
    InvalidOptionError,
    ParameterError,
    ShapeError,
    UnknownNameError,
)
from ..validation import DEFAULT_CHUNK, as_array, check_workers
from ..validation import is_numeric as _numeric
from ..validation import outside_stacklevel as _outside_stacklevel
from .base import DeflectionModel
from .compliance import beam_compliance, beam_frame, beam_moment_compliance
from .linear_range import (
    AXIAL_AMPLIFICATION,
    BEAM_RANGE_ADVICE,
    BEAM_RANGE_LIMIT,
    SHORTENING,
    range_error,
    range_map,
)
from .sections import Material, Section
from .statics import Statics, StaticsFunction
from .weight import (
    WEIGHT_PLACEMENTS,
    WEIGHT_ROUNDING,
    LinkWeight,
    check_weight_placement,
    link_weight,
)

if TYPE_CHECKING:
    from ..core import ArmModel

__all__ = [  # the beam model, and the names it was the home of (importable from here)
    "AXIAL_AMPLIFICATION",
    "BATCH_CHUNK",
    "BEAM_RANGE_ADVICE",
    "BEAM_RANGE_LIMIT",
    "SHORTENING",
    "WEIGHT_PLACEMENTS",
    "WEIGHT_ROUNDING",
    "BeamModel",
    "LinkWeight",
    "beam_compliance",
    "beam_frame",
    "beam_moment_compliance",
    "check_weight_placement",
    "link_weight",
]


#: Configurations evaluated at once inside :meth:`BeamModel.batch`: bounds the memory and
#: keeps the temporaries in cache (8192 was the fastest of 1k–100k here).
BATCH_CHUNK = DEFAULT_CHUNK  # the one chunk constant (semiflex_pin.validation)

#: Rows of the 6-vector (δx, δy, δz, dψ, dβ, dφ) kept in a deflection array, per ``dofs``.
_ROWS = {"planar": np.array([0, 1, 5]), "spatial": np.arange(6)}

_FLOAT64 = np.dtype(np.float64)


class BeamModel(DeflectionModel):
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
        rotary inertia; other bodies fixed to the link before O_i^I (e.g. a side branch)
        do not load it.
        The model is linear (small deflections): :meth:`geometric_error` estimates what
        that leaves out, and every evaluation warns (:class:`BeamRangeWarning`) where it
        exceeds 1 % of a link's bending deflection.
        :meth:`__call__`, :meth:`batch` and :meth:`jacobian` use the joint placements, axes,
        inertias and compliances captured at construction: build a new model after editing
        ``arm.model`` (other than its gravity) or ``compliance``.

    Attributes:
        arm: The arm.
        sections: Section per flexible link.
        materials: Material per flexible link.
        timoshenko: Shear deflection included.
        include_self_weight: The links' own weight included.
        weight_placement: ``"com"`` (at the URDF centre of mass) or ``"uniform"``.
        link_masses: Mass of each flexible link, from the URDF [kg].
        link_weights: How each link's own weight is spread (:class:`LinkWeight`; its mass
            is 0 without ``include_self_weight``).
        compliance: (m, 6, 6) tip compliance per link in O_i^I, rows/cols (δ, r) / (F, M).
        self_weight_compliance: (m, 6, 3) map from gravity in O_i^I [m/s²] to (δ, r) by the
            link's own weight (zero when ``include_self_weight`` is False).
        beam_rotations: (m, 3, 3) beam frame of each link in O_i^I (columns x, y, z).
        nonlinear: Geometrically nonlinear statics (see :mod:`semiflex_pin.deflection.nonlinear`).
        segments: Segments per link of the nonlinear model.
        segmented: The :class:`~semiflex_pin.deflection.nonlinear.SegmentedBeams` that the calls
            delegate to when ``nonlinear``, else None.
    """

    arm: ArmModel  # always an arm (the base class allows None)

    def __init__(
        self,
        arm: ArmModel,
        sections: Section | Mapping[str, Section],
        material: Material | Mapping[str, Material],
        timoshenko: bool = False,
        include_self_weight: bool = True,
        nonlinear: bool = False,
        segments: int = 8,
        weight_placement: str = "com",
    ) -> None:
        """Set up the beams of every flexible link of ``arm``.

        Args:
            arm: The flexible arm.
            sections: One section for every flexible link, or a dict link name → section.
            material: One material for every link, or a dict link name → material.
            timoshenko: Add the Timoshenko shear deflection L/(κGA).
            include_self_weight: Load each link by its own weight.
            nonlinear: Geometrically nonlinear statics: each link as ``segments``
                co-rotating linear segments, solved for the equilibrium of the deformed arm
                (:class:`semiflex_pin.deflection.nonlinear.SegmentedBeams`, held as
                :attr:`segmented`).
            segments: Segments per link of the nonlinear model, an integer >= 1.
            weight_placement: ``"com"``: each link's weight at its URDF centre of mass
                (:class:`LinkWeight`); ``"uniform"``: as a uniform bar on its axis (linear
                model only).

        Raises:
            ParameterError: A wrong section or material, a link missing from a dict, or a
                link of zero length.
            UnknownNameError: A dict key that is not a flexible link.
            InvalidOptionError: ``nonlinear`` not a bool, an unknown ``weight_placement``
                or ``"uniform"`` with ``nonlinear=True``, or a planar link that bends out
                of its plane with ``nonlinear=True``.
        """
        from ..core import ArmModel
        from .nonlinear import SegmentedBeams, check_segments

        if not isinstance(nonlinear, (bool, np.bool_)):
            raise InvalidOptionError(f"nonlinear must be True or False, got {nonlinear!r}")
        self.nonlinear = bool(nonlinear)
        self.segments = check_segments(segments)
        check_weight_placement(weight_placement)
        if self.nonlinear and weight_placement != "com":
            raise InvalidOptionError(
                f"weight_placement={weight_placement!r} is a linear-model approximation; "
                "nonlinear=True places each link's weight at its centre of mass "
                "(weight_placement='com')"
            )
        self.weight_placement = str(weight_placement)

        if not isinstance(arm, ArmModel):
            raise ParameterError(f"arm must be a FlexibleArm, got {arm!r}")
        self.arm = arm
        links = arm.flexible_links
        self.sections = _per_link(sections, Section, "sections", links)
        self.materials = _per_link(material, Material, "material", links)
        self.timoshenko = bool(timoshenko)
        self.include_self_weight = bool(include_self_weight)
        self._rows = _ROWS[arm.dofs]
        self._setup()
        self.segmented = SegmentedBeams(self, self.segments) if self.nonlinear else None

    # ------------------------------------------------------------------ set-up
    def _setup(self) -> None:
        arm = self.arm
        model = arm.model
        data = model.createData()
        n = len(arm.joint_names)
        pin.forwardKinematics(model, data, arm.layout.neutral)
        pin.updateFramePlacements(model, data)
        infos = arm.extended.flexible
        m = len(infos)
        first_virtual = [model.getJointId(info.joints[0]) for info in infos]
        # compliances, rotated from the beam frame into O_i^I
        urdf_links = {link.name: link for link in arm.extended.urdf.robot.links}
        self.link_masses = np.zeros(m)
        self.compliance = np.zeros((m, 6, 6))
        self.self_weight_compliance = np.zeros((m, 6, 3))
        self.link_weights: list[LinkWeight] = []
        self.beam_rotations = np.zeros((m, 3, 3))
        translations = 2 if arm.dofs == "planar" else 3  # (δx, δy) or (δx, δy, δz) rows
        self._range_maps = np.zeros((m, 3, translations))
        for i, info in enumerate(infos):
            length = float(arm.link_lengths[i])
            if not length > 0:
                raise ParameterError(
                    f"link {info.link!r} has length {length!r} m: a beam needs its distal "
                    "frame away from its own frame"
                )
            inertial = urdf_links[info.link].inertial
            mass = float(inertial.mass) if inertial is not None and inertial.mass else 0.0
            self.link_masses[i] = mass
            oM_link = data.oMf[arm.frame_id(info.link)]
            oM_ideal = data.oMi[first_virtual[i]]
            axis = oM_ideal.rotation.T @ (oM_ideal.translation - oM_link.translation)
            origin = (
                np.asarray(inertial.origin)[:3, 3]
                if inertial is not None and inertial.origin is not None
                else np.zeros(3)
            )
            com = oM_ideal.rotation.T @ (oM_link.rotation @ origin)  # from the link's start
            section, material = self.sections[info.link], self.materials[info.link]
            Rb = beam_frame(axis)
            self.beam_rotations[i] = Rb
            C, D = beam_compliance(length, section, material, self.timoshenko)
            B = np.zeros((6, 6))
            B[:3, :3] = B[3:, 3:] = Rb
            self.compliance[i] = B @ C @ B.T
            weight = link_weight(
                mass if self.include_self_weight else 0.0,
                com,
                length,
                axis,
                self.weight_placement,
            )
            self.link_weights.append(weight)
            if self.include_self_weight:
                Dm = B @ beam_moment_compliance(length, section, material) @ Rb.T
                self.self_weight_compliance[i] = weight.gravity_compliance(
                    self.compliance[i], B @ D @ Rb.T, Dm
                )
            self._range_maps[i] = range_map(length, self.sections[info.link], Rb, arm.dofs)[
                :, :translations
            ]
        self._statics = Statics(
            model,
            arm.layout,
            first_virtual,
            self.compliance,
            self.self_weight_compliance,
            self._range_maps,
            self._rows,
        )
        self._out_shape = self._statics.shape
        self._size = self._out_shape[0] * self._out_shape[1]
        self._theta_shape = (n,)

    # ------------------------------------------------------------------ the statics
    def _gravity(self) -> list[float]:
        """Gravity of ``arm.model`` in the world frame [m/s²], read at each call."""
        gravity: list[float] = self.arm.model.gravity.linear.tolist()
        return gravity

    def _evaluate(
        self, function: StaticsFunction, theta: np.ndarray, payload: float
    ) -> tuple[float, ...]:
        """A compiled function of the statics at one checked configuration; warns out of range.

        Its values start with the deflection rows and the squared range estimates.
        """
        values = function(theta.tolist(), payload, *self._gravity(), math.sin, math.cos)
        ranges = values[self._size : self._size + self._out_shape[0]]
        if max(ranges) > BEAM_RANGE_LIMIT**2:
            errors = np.sqrt(np.array(ranges))[:, None]
            self._warn_range(errors, theta[None], np.array([payload]))
        return values

    def _chunked(
        self, function: StaticsFunction, thetas: np.ndarray, payloads: np.ndarray, out: np.ndarray
    ) -> None:
        """A compiled function over N checked configurations, in chunks of :data:`BATCH_CHUNK`.

        ``out`` (N, ...) receives the values after the deflection rows and range estimates
        (the Jacobian), or the deflection rows when there are none; warns out of range.
        """
        count = thetas.shape[0]
        m, size = self._out_shape[0], self._size
        errors = np.empty((m, count))
        flat = out.reshape(count, int(np.prod(out.shape[1:])))
        gravity = self._gravity()
        for start in range(0, count, BATCH_CHUNK):
            stop = min(start + BATCH_CHUNK, count)
            rows = np.ascontiguousarray(thetas[start:stop].T)
            values = function(rows, payloads[start:stop], *gravity, np.sin, np.cos)
            chunk = np.empty((len(values), stop - start))
            for r, value in enumerate(values):
                chunk[r] = value
            np.sqrt(chunk[size : size + m], out=errors[:, start:stop])
            flat[start:stop] = (chunk[size + m :] if len(values) > size + m else chunk[:size]).T
        self._warn_range(errors, thetas, payloads)

    def wrenches(self, theta: np.ndarray, payload: float = 0.0) -> np.ndarray:
        """The load on each link's tip: force and moment about O_i^I, in O_i^I.

        It is the weight of everything beyond O_i^I plus the payload (the wrench that the
        bodies beyond exert on the link; Pinocchio's static RNEA gives it as ``−data.f[j]``,
        j the link's first virtual joint, at zero deflection).

        Args:
            theta: Joint angles, shape (n,) [rad].
            payload: Mass hanging at the tip frame [kg].

        Returns:
            Shape (m, 6): (Fx, Fy, Fz, Mx, My, Mz) [N, N·m] per link.
        """
        theta, payload = self.check_inputs(theta, payload)
        values = self._statics.wrenches(
            theta.tolist(), payload, *self._gravity(), math.sin, math.cos
        )
        return np.array(values).reshape(-1, 6)

    def __call__(self, theta: np.ndarray, payload: float = 0.0) -> np.ndarray:
        """Deflection of every flexible link at θ under the payload (see :class:`BeamModel`).

        Args:
            theta: Joint angles, shape (n,) [rad].
            payload: Mass hanging at the tip frame [kg], >= 0.

        Returns:
            Shape (m, 3) planar or (m, 6) spatial [m, rad], in each O_i^I.

        Raises:
            ShapeError: ``theta`` of the wrong shape.
            NonFiniteError: A NaN or inf.
            ParameterError: A negative payload.
            ConvergenceError: ``nonlinear=True`` and no stable equilibrium found.

        Warns:
            BeamRangeWarning: The linear model and a link's :meth:`geometric_error` above
                1 % (likewise :meth:`batch`, :meth:`jacobian`, :meth:`batch_jacobian`).
        """
        if self.segmented is not None:
            return self.segmented.deflection(theta, payload)
        if not (  # plain inputs skip the full checks (same errors otherwise)
            type(theta) is np.ndarray
            and theta.dtype is _FLOAT64
            and theta.shape == self._theta_shape
            and type(payload) is float
            and 0.0 <= payload < math.inf
            and math.isfinite(sum(theta.tolist()))
        ):
            theta, payload = self.check_inputs(theta, payload)
        values = self._evaluate(self._statics.deflection, theta, payload)
        return np.array(values[: self._size]).reshape(self._out_shape)

    def batch(
        self, thetas: np.ndarray, payloads: np.ndarray, workers: int | None = None
    ) -> np.ndarray:
        """Deflections of N configurations at once, vectorised with numpy.

        The compiled statics of the single call (:mod:`semiflex_pin.deflection.statics`)
        run on numpy arrays, in chunks of :data:`BATCH_CHUNK` configurations: equal to
        :meth:`__call__` to rounding. With ``nonlinear=True`` one equilibrium per
        configuration, in ``workers`` processes if asked
        (:func:`semiflex_pin.deflection.nonlinear.run_parallel`; equal to ``workers=1`` bit
        for bit).

        Args:
            thetas: Joint angles, shape (N, n) [rad].
            payloads: Payload per configuration, shape (N,) [kg].
            workers: Processes for the nonlinear model's equilibria; None or 1: this
                process. The linear model, vectorised, always runs in this process.

        Returns:
            Shape (N, m, k) [m, rad].

        Raises:
            ParameterError: A bad ``workers`` (not None or an integer >= 1).
        """
        check_workers(workers)
        thetas, payloads = self.check_batch_inputs(thetas, payloads)
        if self.segmented is not None:
            return self.segmented.batch(thetas, payloads, workers=workers)
        out = np.empty((thetas.shape[0],) + self._out_shape)
        self._chunked(self._statics.deflection, thetas, payloads, out)
        return out

    def jacobian(self, theta: np.ndarray, payload: float = 0.0) -> np.ndarray:
        """dε/dθ, analytic (exact derivative of the linear beam model).

        The compiled statics carry the derivatives of every operation along (forward mode):
        a joint at or before link i turns gravity in O_i^I, a joint beyond O_i^I moves the
        bodies beyond it (mimic joints by their multiplier).

        Args:
            theta: Joint angles, shape (n,) [rad].
            payload: Mass hanging at the tip frame [kg].

        Returns:
            Shape (m, k, n) [m/rad, rad/rad].
        """
        if self.segmented is not None:  # the implicit-function theorem at the equilibrium
            return self.segmented.jacobian(theta, payload)
        theta, payload = self.check_inputs(theta, payload)
        values = self._evaluate(self._statics.jacobian, theta, payload)
        start = self._size + self._out_shape[0]
        return np.array(values[start:]).reshape(self._out_shape + self._theta_shape)

    def batch_jacobian(
        self, thetas: np.ndarray, payloads: np.ndarray, workers: int | None = None
    ) -> np.ndarray:
        """:meth:`jacobian` of N configurations at once, shape (N, m, k, n).

        Warns like :meth:`batch`; ``workers`` as there.
        """
        thetas, payloads = self.check_batch_inputs(thetas, payloads)
        check_workers(workers)
        if self.segmented is not None:
            return self.segmented.batch_jacobian(thetas, payloads, workers=workers)
        out = np.empty((thetas.shape[0],) + self._out_shape + self._theta_shape)
        self._chunked(self._statics.jacobian, thetas, payloads, out)
        return out

    # ------------------------------------------------------------------ pickling
    def __setstate__(self, state: dict[str, object]) -> None:
        """Restore a pickled model; its nonlinear solver is linked to it again."""
        self.__dict__.update(state)
        if self.segmented is not None:
            self.segmented.beam = self

    # ------------------------------------------------------------------ validity
    def geometric_error(self, deflection: object) -> np.ndarray:
        """Estimated relative error of the linear beam model, per link, from its deflection.

        The linear cantilever leaves out the geometry of the bent beam. Its leading terms,
        for a tip deflection δ⊥ across the axis, an axial one δa, and L, A, I the link's
        length, area and second moment (E·I its bending, E·A its axial rigidity):

        * shortening: the bent centreline brings the tip back along the axis by
          u = ½∫w'² dx = (3/5)·δ⊥²/L (w the cubic of a tip-loaded cantilever; 4/7 for a
          uniform load, 2/3 for a tip moment), an error u/δ⊥ = (3/5)·δ⊥/L along the axis;
        * axial load through the deflection (the lever arm that moves with it): an axial
          force N changes δ⊥ by (2/5)·N·L²/(E·I) of itself (Rayleigh quotient
          ∫N w'² dx / ∫E·I w''² dx for the same cubic; compression raises it, buckling at
          N·L²/(E·I) = π²/4), across the axis. N = E·A·δa/L, the axial force that δa
          implies: the axial tip load plus half the link's own axial weight;

        so, the two at right angles::

            e = hypot((3/5)·δ⊥/L, (2/5)·(A·L/I)·δa)

        relative to the link's bending deflection δ⊥. I is the second moment about the
        plane's normal (planar arms) or the smaller of Iy, Iz (spatial). For a tip-loaded
        cantilever, e = 0.2·α with α = P·L²/(E·I): 1 % at α = 0.05, 10 % at 0.5, as a
        geometrically exact (elastica) solution gives within 1 % there (``tests``).

        Not included: the coupling through the arm (a link's deflection turning the loads
        of the links beyond it), shear and large twist. :meth:`__call__`, :meth:`batch`,
        :meth:`jacobian` and :meth:`batch_jacobian` warn (:class:`BeamRangeWarning`)
        where e exceeds :data:`BEAM_RANGE_LIMIT` (1 %).

        Args:
            deflection: A deflection array of this model, shape (m, k) or (N, m, k)
                [m, rad].

        Returns:
            e per link, shape (m,) or (N, m) [-].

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
        errors = np.array([range_error(R, rows[:, i]) for i, R in enumerate(self._range_maps)])
        return errors.T.reshape(arr.shape[:-1]).copy()

    def _warn_range(self, errors: np.ndarray, thetas: np.ndarray, payloads: np.ndarray) -> None:
        """One BeamRangeWarning where :meth:`geometric_error`, here (m, N), exceeds the limit.

        The warning names the first caller outside semiflex_pin (``arm.tip_position``,
        ``solve_ik``, ... pass it on), as Python 3.12's ``skip_file_prefixes`` would.
        """
        if errors.size == 0:
            return
        worst = errors.max(axis=0)
        if not worst.max() > BEAM_RANGE_LIMIT:
            return
        row = int(np.argmax(worst))
        link = self.arm.flexible_links[int(np.argmax(errors[:, row]))]
        where = (
            f"theta = [{', '.join(f'{t:.3g}' for t in thetas[row])}] rad, "
            f"payload {payloads[row]:.6g} kg"
        )
        count = int((worst > BEAM_RANGE_LIMIT).sum())
        many = f" in {count} of {len(worst)} configurations" if len(worst) > 1 else ""
        worst_at = f", the worst at row {row}:" if len(worst) > 1 else " at"
        warnings.warn(
            f"link {link!r} bends beyond the range of the linear beam model{many}: estimated "
            f"error {100 * worst[row]:.2g} % of its bending deflection (limit "
            f"{100 * BEAM_RANGE_LIMIT:g} %){worst_at} {where}; {BEAM_RANGE_ADVICE}",
            BeamRangeWarning,
            stacklevel=_outside_stacklevel(),
        )

    def shape(self, theta: np.ndarray, payload: float = 0.0) -> dict[str, np.ndarray]:
        """Each link's deformed centreline, link name → (k + 1, 4, 4) frames in O0.

        See :meth:`semiflex_pin.deflection.nonlinear.SegmentedBeams.shape`.

        Raises:
            InvalidOptionError: The model is linear (``nonlinear=False``).
        """
        if self.segmented is None:
            raise InvalidOptionError("shape() needs BeamModel(..., nonlinear=True)")
        return self.segmented.shape(theta, payload)

    def __repr__(self) -> str:
        extra = f", nonlinear=True, segments={self.segments}" if self.nonlinear else ""
        if self.weight_placement != "com":
            extra += f", weight_placement={self.weight_placement!r}"
        return (
            f"BeamModel(links={list(self.arm.flexible_links)}, timoshenko={self.timoshenko}, "
            f"include_self_weight={self.include_self_weight}{extra})"
        )


def _per_link(value: object, kind: type, name: str, links: tuple[str, ...]) -> dict:
    """One value for all links, or a dict link → value, as a dict over ``links``."""
    if isinstance(value, kind):
        return {link: value for link in links}
    if isinstance(value, Mapping):
        unknown = [key for key in value if key not in links]
        if unknown:
            raise UnknownNameError(
                f"{name} names {unknown[0]!r}, which is not a flexible link; flexible links "
                f"are: {', '.join(links)}"
            )
        missing = [link for link in links if link not in value]
        if missing:
            raise ParameterError(
                f"{name} has no entry for link {missing[0]!r}; give one for every flexible "
                f"link {links} or a single {kind.__name__}"
            )
        for key, item in value.items():
            if not isinstance(item, kind):
                raise ParameterError(f"{name}[{key!r}] must be a {kind.__name__}, got {item!r}")
        return dict(value)
    raise ParameterError(
        f"{name} must be a {kind.__name__} or a dict link name -> {kind.__name__}, got {value!r}"
    )
