"""The linear beam model: each flexible link a cantilever loaded by the arm's statics."""

from __future__ import annotations

import math
import warnings
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from ..exceptions import (
    BeamRangeWarning,
    InvalidOptionError,
    ParameterError,
    ShapeError,
    UnknownNameError,
    UnsupportedJointError,
)
from ..validation import DEFAULT_CHUNK, as_array, check_workers, positive
from ..validation import is_numeric as _numeric
from ..validation import outside_stacklevel as _outside_stacklevel
from .base import DeflectionModel
from .sections import Material, Section

if TYPE_CHECKING:
    from ..core import ArmModel


#: Configurations evaluated at once inside :meth:`BeamModel.batch`: bounds the memory and
#: keeps the temporaries in cache (8192 was the fastest of 1k–100k here).
BATCH_CHUNK = DEFAULT_CHUNK  # the one chunk constant (semiflex_pin.validation)

#: Estimated relative error of the linear beam model above which :class:`BeamModel` warns
#: (:class:`BeamRangeWarning`; 1 %, see :meth:`BeamModel.geometric_error`).
BEAM_RANGE_LIMIT = 0.01

#: What the :class:`BeamRangeWarning` advises.
BEAM_RANGE_ADVICE = (
    "use a stiffer section, a smaller load, or the geometrically nonlinear model "
    "(BeamModel(..., nonlinear=True))"
)

#: u = ½∫w'² dx = (3/5)·δ²/L: shortening of a tip-loaded cantilever per δ²/L (w: the cubic).
SHORTENING = 3.0 / 5.0

#: Δδ/δ = (2/5)·N·L²/(E·I): first-order change of a cantilever's tip deflection by an axial
#: tip force N (compression raises it, tension lowers it), ∫N w'² dx / ∫E·I w''² dx.
AXIAL_AMPLIFICATION = 2.0 / 5.0

#: Where :class:`BeamModel` puts each flexible link's own weight (``weight_placement``):
#: at the URDF centre of mass (:func:`link_weight`), or as a uniform bar on the axis.
WEIGHT_PLACEMENTS = ("com", "uniform")

#: Axial distances of the centre of mass from mid-span and offsets from the axis below this
#: fraction of the link length are rounding of the frames (the uniform bar, bit for bit).
WEIGHT_ROUNDING = 1e-12

#: Rows of the 6-vector (δx, δy, δz, dψ, dβ, dφ) kept in a deflection array, per ``dofs``.
_ROWS = {"planar": np.array([0, 1, 5]), "spatial": np.arange(6)}

_FLOAT64 = np.dtype(np.float64)


# ---------------------------------------------------------------------- beam model
def beam_compliance(
    length: float, section: Section, material: Material, timoshenko: bool = False
) -> tuple[np.ndarray, np.ndarray]:
    """Tip compliance of a cantilever clamped at x = 0, in its beam frame (x along the axis).

    Euler–Bernoulli, linear (e.g. Gere & Timoshenko, *Mechanics of Materials*, table G-1):

    * tip load (Fx, Fy, Fz, Mx, My, Mz) → (δx, δy, δz, rx, ry, rz):
      δx = L/EA·Fx; δy = L³/3EIz·Fy + L²/2EIz·Mz, rz = L²/2EIz·Fy + L/EIz·Mz;
      δz = L³/3EIy·Fz − L²/2EIy·My, ry = −L²/2EIy·Fz + L/EIy·My (the signs follow from
      ry = −dδz/dx); torsion rx = L/GJ·Mx;
    * uniform load per length (qx, qy, qz) → the same rows: δx = qx L²/2EA,
      δy = qy L⁴/8EIz, rz = qy L³/6EIz, δz = qz L⁴/8EIy, ry = −qz L³/6EIy;
    * ``timoshenko``: shear deflection L/(κGA)·F for a tip force and qL²/(2κGA) for a
      uniform load, added to δy and δz (section rotations unchanged).

    Args:
        length: L [m].
        section: Cross-section (its y is the beam frame's y).
        material: Material.
        timoshenko: Add the shear terms.

    Returns:
        ``(C, D)``: C (6, 6) maps the tip wrench [N, N·m] to (δ, r) [m, rad]; D (6, 3)
        maps the distributed load [N/m] to (δ, r).
    """
    L = positive(length, "link length", "m")
    E, G = material.youngs_modulus, material.shear_modulus
    assert G is not None  # Material.__post_init__ sets it (None: from E and ν)
    A, Iy, Iz, J = section.area, section.iy, section.iz, section.torsion_constant
    C = np.zeros((6, 6))
    C[0, 0] = L / (E * A)
    C[1, 1] = L**3 / (3 * E * Iz)
    C[1, 5] = C[5, 1] = L**2 / (2 * E * Iz)
    C[5, 5] = L / (E * Iz)
    C[2, 2] = L**3 / (3 * E * Iy)
    C[2, 4] = C[4, 2] = -(L**2) / (2 * E * Iy)
    C[4, 4] = L / (E * Iy)
    C[3, 3] = L / (G * J)
    D = np.zeros((6, 3))
    D[0, 0] = L**2 / (2 * E * A)
    D[1, 1] = L**4 / (8 * E * Iz)
    D[5, 1] = L**3 / (6 * E * Iz)
    D[2, 2] = L**4 / (8 * E * Iy)
    D[4, 2] = -(L**3) / (6 * E * Iy)
    if timoshenko:
        shear = 1.0 / (section.shear_factor(material.poissons_ratio) * G * A)
        C[1, 1] += L * shear
        C[2, 2] += L * shear
        D[1, 1] += L**2 / 2 * shear
        D[2, 2] += L**2 / 2 * shear
    return C, D


def beam_moment_compliance(length: float, section: Section, material: Material) -> np.ndarray:
    """Tip response of a cantilever to a uniform distributed moment, in its beam frame.

    A moment μ = (μx, μy, μz) per length [N·m/m] along the whole beam leaves the section
    at x the moment μ·(L − x) and no shear force, so (Euler–Bernoulli, r' = M/EI,
    δ' = r × x̂): rx = μx L²/2GJ; δy = μz L³/3EIz, rz = μz L²/2EIz; δz = −μy L³/3EIy,
    ry = μy L²/2EIy (a tip force F gives the same bending with μ × x̂ = F). There is no
    shear deflection, Timoshenko or not, and no axial one.

    Args:
        length: L [m].
        section: Cross-section (its y is the beam frame's y).
        material: Material.

    Returns:
        (6, 3): the distributed moment [N·m/m] to (δ, r) [m, rad].
    """
    L = positive(length, "link length", "m")
    E, G = material.youngs_modulus, material.shear_modulus
    assert G is not None  # Material.__post_init__ sets it (None: from E and ν)
    Iy, Iz, J = section.iy, section.iz, section.torsion_constant
    Dm = np.zeros((6, 3))
    Dm[3, 0] = L**2 / (2 * G * J)
    Dm[1, 2] = L**3 / (3 * E * Iz)
    Dm[5, 2] = L**2 / (2 * E * Iz)
    Dm[2, 1] = -(L**3) / (3 * E * Iy)
    Dm[4, 1] = L**2 / (2 * E * Iy)
    return Dm


@dataclass(frozen=True)
class LinkWeight:
    """How a flexible link's own weight is spread along its beam (linear and nonlinear).

    With m the link's URDF mass, L its length, a the axial position of its URDF centre of
    mass from the link's start and e the centre of mass's offset from the axis:

    * a fraction f = 2·min(a, L − a)/L of m is uniform along the axis (w = f·m·g/L);
    * the rest, (1 − f)·m, is a point mass at the end nearer to the centre of mass
      (x = L when a > L/2, else x = 0, where the clamp carries it);
    * all of it sits at the lateral offset e: the uniform part is then also a distributed
      moment e × w, the point mass a moment e × (1 − f)·m·g about the link's end;
    * a centre of mass beyond an end (a ≥ L or a ≤ 0) puts all of m rigidly at it.

    Mass and centre of mass stay the URDF's. With ``placement="uniform"`` (the uniform bar:
    a = L/2, e = 0 whatever the URDF says) f = 1. Within :data:`WEIGHT_ROUNDING`·L of
    mid-span and of the axis the centre of mass counts as there (the rig's bars).

    Attributes:
        mass: m [kg].
        length: L [m].
        axis: u, the unit vector along the link in O_i^I.
        axial: a [m].
        offset: e, shape (3,), in O_i^I, orthogonal to u [m].
        uniform: f [-].
        point: Axial position of the point mass (1 − f)·m [m]: L, 0, or a beyond an end;
            None when f = 1.
    """

    mass: float
    length: float
    axis: np.ndarray
    axial: float
    offset: np.ndarray
    uniform: float
    point: float | None

    def inertia(self) -> np.ndarray:
        """Inertia of this distribution about its centre of mass, in O_i^I axes [kg·m²].

        All of it lies on the line through the centre of mass along u, so it is
        S·(1 − u·uᵀ) with S = f·m·(L²/12 + (L/2 − a)²) + (1 − f)·m·(x_p − a)², x_p the
        point mass's position (:attr:`point`); 0 when all of m sits at one point.
        """
        if self.uniform == 0.0:
            return np.zeros((3, 3))
        L, a, m, f = self.length, self.axial, self.mass, self.uniform
        spread = f * m * (L * L / 12 + (L / 2 - a) ** 2)
        if self.point is not None:
            spread += (1.0 - f) * m * (self.point - a) ** 2
        return spread * (np.eye(3) - np.outer(self.axis, self.axis))

    def gravity_compliance(
        self, tip: np.ndarray, distributed: np.ndarray, moment: np.ndarray
    ) -> np.ndarray:
        """The (6, 3) map from gravity in O_i^I [m/s²] to the link's (δ, r) by this weight.

        Linear superposition: (f·m/L)·(D + Dμ·[e]×) for the uniform part and its moment,
        plus, for a point mass s·m at axial position x ≥ L, C·(I; [p]×)·s·m with
        p = (x − L)·u + e its position from the link's end.

        Args:
            tip: C (6, 6), the link's tip compliance in O_i^I (wrench about its end).
            distributed: D (6, 3), per uniform load [N/m] in O_i^I.
            moment: Dμ (6, 3), per uniform distributed moment [N·m/m] in O_i^I.
        """
        W = distributed * (self.uniform * self.mass / self.length)
        if self.uniform > 0 and self.offset.any():
            W = W + moment @ _skew(self.offset) * (self.uniform * self.mass / self.length)
        if self.point is not None and self.point >= self.length:
            lever = (self.point - self.length) * self.axis + self.offset
            share = (1.0 - self.uniform) * self.mass
            W = W + (tip[:, :3] + tip[:, 3:] @ _skew(lever)) * share
        return W


def check_weight_placement(placement: object) -> str:
    """``placement`` if it is one of :data:`WEIGHT_PLACEMENTS`, else an InvalidOptionError."""
    if not isinstance(placement, str) or placement not in WEIGHT_PLACEMENTS:
        raise InvalidOptionError(
            f"weight_placement must be one of {', '.join(map(repr, WEIGHT_PLACEMENTS))}, "
            f"got {placement!r}"
        )
    return placement


def link_weight(
    mass: float, com: np.ndarray, length: float, axis: np.ndarray, placement: str = "com"
) -> LinkWeight:
    """The :class:`LinkWeight` of a link (see there for the distribution).

    Args:
        mass: The link's mass m [kg].
        com: Its centre of mass from the link's start, in O_i^I [m].
        length: L [m], > 0.
        axis: Direction of the link in O_i^I (any length > 0).
        placement: ``"com"`` or ``"uniform"`` (:data:`WEIGHT_PLACEMENTS`).

    Raises:
        InvalidOptionError: An unknown ``placement``.
    """
    check_weight_placement(placement)
    u = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    L = float(length)
    if placement == "uniform":
        return LinkWeight(float(mass), L, u, L / 2, np.zeros(3), 1.0, None)
    c = np.asarray(com, dtype=float)
    a = float(c @ u)
    e = c - a * u
    if np.abs(e).max() <= WEIGHT_ROUNDING * L:
        e = np.zeros(3)
    if abs(a - L / 2) <= WEIGHT_ROUNDING * L:
        return LinkWeight(float(mass), L, u, L / 2, e, 1.0, None)
    if a >= L or a <= 0:
        return LinkWeight(float(mass), L, u, a, e, 0.0, a)
    f = 2.0 * min(a, L - a) / L
    return LinkWeight(float(mass), L, u, a, e, f, L if a > L / 2 else 0.0)


def beam_frame(axis: np.ndarray) -> np.ndarray:
    """Rotation from a beam frame (x along ``axis``) to the frame ``axis`` is written in.

    The beam's y and z complete x from the frame's own axes: with e_a the frame axis most
    aligned with the beam axis and (e_a, e_b, e_c) cyclic, y is e_b made orthogonal to x and
    z = x × y. A beam along the frame's x gets the frame itself.

    Args:
        axis: Beam direction, shape (3,), any length > 0.

    Returns:
        R (3, 3) with columns (x, y, z) of the beam frame.
    """
    x = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    a = int(np.argmax(np.abs(x)))
    e = np.zeros(3)
    e[(a + 1) % 3] = 1.0
    y = e - (e @ x) * x
    y /= np.linalg.norm(y)
    return np.column_stack([x, y, np.cross(x, y)])


def _range_map(length: float, section: Section, Rb: np.ndarray, dofs: str) -> np.ndarray:
    """R (3, 3) with ‖R·δ‖ the estimate e of :meth:`BeamModel.geometric_error`.

    R = (3/5)/L·(1 − a aᵀ) + (2/5)·(A·L/I)·a aᵀ for the tip displacement δ in the frame
    of ``Rb`` (a = Rb's x, the beam axis): the two projections are orthogonal.

    Args:
        length: L [m].
        section: The link's section.
        Rb: Beam frame (columns x, y, z) in O_i^I.
        dofs: ``"planar"`` (I about O_i^I's z, the plane's normal, unless the link runs
            along that normal) or ``"spatial"`` (the smaller of Iy, Iz).
    """
    normal = Rb.T[:, 2]  # O_i^I's z in the beam frame
    inertia = section.iy * normal[1] ** 2 + section.iz * normal[2] ** 2
    if dofs != "planar" or not inertia > 1e-12 * min(section.iy, section.iz):
        # spatial, or a planar link along the plane's normal (its in-plane rows bend it
        # about both of its axes): the weaker one
        inertia = min(section.iy, section.iz)
    axis = Rb[:, 0]
    along = np.outer(axis, axis)
    return (
        SHORTENING / length * (np.eye(3) - along)
        + AXIAL_AMPLIFICATION * section.area * length / inertia * along
    )


def _range_error(R: np.ndarray, deflection: np.ndarray) -> np.ndarray:
    """The estimate e = ‖R·δ‖ of :meth:`BeamModel.geometric_error` for one link, (N,).

    Args:
        R: The link's map (3, t) from its translation rows (δx, δy[, δz]) [m] to the vector
            whose norm is e (see :func:`_range_map`).
        deflection: The link's deflection rows, shape (k, N) (the first t are used).
    """
    y = R @ deflection[: R.shape[1]]
    return np.sqrt(np.einsum("rn,rn->n", y, y))


def _skew(w: np.ndarray) -> np.ndarray:
    """The matrix [w]× with [w]×·v = w × v."""
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product of column vectors, shape (3, N)."""
    return np.stack(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )


class BeamModel(DeflectionModel):
    """Each flexible link as a linear Euler–Bernoulli cantilever loaded by the arm's statics.

    Link i is a straight beam of length L = ``arm.link_lengths[i]`` clamped at its own frame,
    its axis running from that frame's origin to its distal frame O_i^I. Its loads at
    configuration θ, linear theory (statics on the undeformed arm, deflections neglected):

    * the wrench across O_i^I: the weight of every body beyond O_i^I (masses and centres of
      mass from the URDF inertias, joints off the chain held at their neutral value) plus the
      payload hanging at the tip frame; computed by a static RNEA pass of Pinocchio on the
      extended model at zero deflection (a private copy, the payload a point mass on one
      extra joint at the tip frame), ``−data.f[j]`` of the first virtual joint j of the
      link (``data.f[j]`` is what the link exerts on the bodies beyond; see :meth:`wrenches`);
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
        inertias and compliances captured at construction (the single call a private copy
        of ``arm.model``): build a new model after editing ``arm.model`` or ``compliance``.
        A model keeps one Pinocchio ``Data`` and buffers: do not share it between threads.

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
        self._data = model.createData()
        data = self._data
        n = len(arm.joint_names)
        q0 = arm.layout.configuration(np.zeros(n), np.zeros(arm.deflection_shape))
        pin.forwardKinematics(model, data, q0)
        pin.updateFramePlacements(model, data)
        pin.computeJointJacobians(model, data, q0)
        act = [model.getJointId(name) for name in arm.joint_names]
        chain_index = {j: k for k, j in enumerate(act)}
        # mimic joints that move with theta: the vectorised recursions below do not follow them
        ext = arm.extended
        self._moving_mimic = tuple(
            f
            for f, leader in ext.mimic.items()
            if (f in ext.chain or leader in arm.joint_names)
            and f not in arm.independent_mimic_joints
        )

        def attach(j: int) -> int:
            while j > 0 and j not in chain_index:
                j = model.parents[j]
            return chain_index.get(j, -1)

        def frame_of(a: int) -> pin.SE3:
            return data.oMi[act[a]] if a >= 0 else pin.SE3.Identity()

        # motion of each actuated joint: revolute about an axis or prismatic along it
        self._revolute = np.zeros(n, dtype=bool)
        self._axis = np.zeros((n, 3))
        self._rel_R = np.zeros((n, 3, 3))
        self._rel_p = np.zeros((n, 3))
        for k, j in enumerate(act):
            col = pin.getJointJacobian(model, data, j, pin.LOCAL)[:, model.joints[j].idx_v]
            self._revolute[k] = np.linalg.norm(col[3:]) > 0.5
            self._axis[k] = col[3:] if self._revolute[k] else col[:3]
            rel = frame_of(k - 1).actInv(data.oMi[j])
            self._rel_R[k], self._rel_p[k] = rel.rotation, rel.translation
        # per flexible link: first virtual joint, O_i^I relative to its actuated joint
        infos = arm.extended.flexible
        m = len(infos)
        self._jdx = [model.getJointId(info.joints[0]) for info in infos]
        self._link_attach = np.array([attach(j) for j in self._jdx], dtype=int)
        self._ideal_R = np.zeros((m, 3, 3))
        self._ideal_p = np.zeros((m, 3))
        for i, j in enumerate(self._jdx):
            rel = frame_of(int(self._link_attach[i])).actInv(data.oMi[j])
            self._ideal_R[i], self._ideal_p[i] = rel.rotation, rel.translation
        # bodies: mass and first moment attached to each actuated joint (index a + 1, 0 = world),
        # split by "beyond O_i^I" per link
        beyond_mass = np.zeros((m, n + 1))
        beyond_moment = np.zeros((m, n + 1, 3))
        total_mass = np.zeros(n + 1)
        total_moment = np.zeros((n + 1, 3))
        for j in range(1, model.njoints):
            inertia = model.inertias[j]
            if inertia.mass == 0.0:
                continue
            a = attach(j)
            com = frame_of(a).actInv(data.oMi[j].act(inertia.lever))
            total_mass[a + 1] += inertia.mass
            total_moment[a + 1] += inertia.mass * com
            support = set(model.supports[j])
            for i, jdx in enumerate(self._jdx):
                if jdx in support:
                    beyond_mass[i, a + 1] += inertia.mass
                    beyond_moment[i, a + 1] += inertia.mass * com
        self._beyond_mass, self._beyond_moment = beyond_mass, beyond_moment
        self._total_mass, self._total_moment = total_mass, total_moment
        # payload point: the tip frame
        tip_id = arm.layout.tip_frame_id
        tip = model.frames[tip_id]
        self._tip_joint = tip.parentJoint
        self._tip_attach = attach(tip.parentJoint)
        self._tip_p = frame_of(self._tip_attach).actInv(data.oMf[tip_id]).translation.copy()
        self._tip_local = tip.placement.copy()  # tip frame in its parent joint's frame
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
            oM_ideal = data.oMi[self._jdx[i]]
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
            self._range_maps[i] = _range_map(length, self.sections[info.link], Rb, arm.dofs)[
                :, :translations
            ]
        rows = self._rows
        self._CF = self.compliance[:, rows, :3].copy()
        self._CM = self.compliance[:, rows, 3:].copy()
        self._D = self.self_weight_compliance[:, rows].copy()
        self._K = np.array([_skew(w) for w in self._axis])
        self._K2 = self._K @ self._K
        # the single call: one map from (−f across each O_i^I, −gravity in each O_i^I) to ε
        k = rows.size
        A = np.zeros((m * k, 9 * m))
        for i in range(m):
            A[i * k : (i + 1) * k, 6 * i : 6 * i + 6] = -self.compliance[i][rows]
            A[i * k : (i + 1) * k, 6 * m + 3 * i : 6 * m + 3 * i + 3] = -self._D[i]
        # below the deflections, the vectors whose norms are the estimates of geometric_error
        ranges = [self._range_maps[i] @ A[i * k : i * k + translations] for i in range(m)]
        self._A = np.vstack([A, *ranges])
        self._size = m * k
        self._out_shape = (m, k)
        self._theta_shape = (n,)
        self._bind()

    def _bind(self) -> None:
        """The private Pinocchio model and data of the single call, buffers and live views.

        The model is a copy of ``arm.model`` with one more joint, fixed at q = 0 at the tip
        frame, that carries the payload as a point mass: the static RNEA pass then loads
        the arm with it, no external force to build. The views (numpy arrays on Pinocchio's
        own memory: ``data.f``, ``data.a_gf``, the gravity of both models) are read or
        written in place instead of building Force/SE3 objects; they stay valid while the
        models and ``self._data`` live (held here). A new ``arm.model`` binds again.
        """
        arm = self.arm
        self._model = arm.model
        own = self._own = pin.Model(arm.model)
        payload_joint = own.addJoint(
            self._tip_joint, pin.JointModelRX(), self._tip_local, "semiflex_payload"
        )
        self._payload_inertia = own.inertias[payload_joint]  # zero; its mass set per call
        data = self._data = own.createData()
        n = len(arm.joint_names)
        self._zero_v = np.zeros(own.nv)
        self._zero_defl = np.zeros(arm.deflection_shape)
        self._q = np.append(arm.layout.configuration(np.zeros(n), self._zero_defl), 0.0)
        self._q_direct = arm.layout.plain_q  # θ written into q as it is
        self._theta_q = arm.layout.theta_q_indices
        self._gravity = arm.model.gravity.vector  # read at each call ...
        self._own_gravity = own.gravity.vector  # ... into the private model
        self._forces = tuple(data.f[j].vector for j in self._jdx)
        self._parts = self._forces + tuple(data.a_gf[j].linear for j in self._jdx)

    # ------------------------------------------------------------------ single call
    def _static_pass(self, theta: np.ndarray, payload: float) -> None:
        """Pinocchio's static RNEA pass at zero deflection, payload at the tip frame.

        Afterwards ``data.f[j]`` (``self._forces``) is what each link exerts on the bodies
        beyond its O_i^I and ``data.a_gf[j].linear`` is minus gravity in O_i^I (j the link's
        first virtual joint): ``self._parts`` in that order.
        """
        if self.arm.model is not self._model:
            self._bind()
        if self._q_direct:
            q = self._q
            q[self._theta_q] = theta
        else:
            q = np.append(self.arm.layout.configuration(theta, self._zero_defl), 0.0)
        self._own_gravity[:] = self._gravity
        self._payload_inertia.mass = payload
        pin.rnea(self._own, self._data, q, self._zero_v, self._zero_v)

    def wrenches(self, theta: np.ndarray, payload: float = 0.0) -> np.ndarray:
        """The load on each link's tip: force and moment about O_i^I, in O_i^I.

        It is the weight of everything beyond O_i^I plus the payload, ``−data.f[j]`` of
        Pinocchio's static RNEA pass (j: the link's first virtual joint, whose frame is
        O_i^I at zero deflection; ``data.f[j]`` is what the link exerts on the bodies beyond).

        Args:
            theta: Joint angles, shape (n,) [rad].
            payload: Mass hanging at the tip frame [kg].

        Returns:
            Shape (m, 6): (Fx, Fy, Fz, Mx, My, Mz) [N, N·m] per link.
        """
        theta, payload = self.check_inputs(theta, payload)
        self._static_pass(theta, payload)
        return -np.array(self._forces)  # load exerted on the link's tip by the bodies beyond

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
        return self._single(theta, payload)

    def _single(self, theta: np.ndarray, payload: float) -> np.ndarray:
        """The deflection (m, k) at checked inputs; warns outside the linear range."""
        self._static_pass(theta, payload)
        both = self._A.dot(np.concatenate(self._parts))
        out = both[: self._size].reshape(self._out_shape)
        ranges = both[self._size :]  # their squares sum to Σ geometric_error², ≥ the largest²
        if ranges.dot(ranges) > BEAM_RANGE_LIMIT**2:
            errors = self.geometric_error(out)[:, None]
            self._warn_range(errors, theta[None], np.array([payload]))
        return out

    # ------------------------------------------------------------------ batch
    def _rotate(
        self, k: int, v: np.ndarray, s: np.ndarray, c: np.ndarray, inverse: bool
    ) -> np.ndarray:
        """Rotate column vectors (3, N) by joint k's placement and motion, or back.

        Forward (``inverse=False``): from the frame of joint k (after motion) into the frame of
        the previous actuated joint, v ↦ R_rel·Rot(θ)·v. Backward: v ↦ Rot(θ)ᵀ·R_relᵀ·v.
        Rot(θ) = I + sin θ K + (1 − cos θ) K² (Rodrigues).
        """
        K, K2, R = self._K[k], self._K2[k], self._rel_R[k]
        if inverse:
            v = R.T @ v
            if self._revolute[k]:
                v = v - s * (K @ v) + (1.0 - c) * (K2 @ v)
            return v
        if self._revolute[k]:
            v = v + s * (K @ v) + (1.0 - c) * (K2 @ v)
        return R @ v

    def _batch_chunk(
        self,
        thetas: np.ndarray,
        payloads: np.ndarray,
        jacobian: bool = False,
        errors: np.ndarray | None = None,
    ) -> np.ndarray:
        """Deflections (N, m, k) or their θ-derivatives (N, m, k, n), by vector recursions.

        ``errors`` (m, N), if given, receives :meth:`geometric_error` of the deflections.

        Forward over the actuated joints: gravity in each joint frame. Backward: mass and
        first moment (about the joint origin, in the joint frame) of each joint's subtree,
        payload included. Then per link: gravity g_i and first moment s_i of the bodies
        beyond O_i^I, in O_i^I; the load is F = M·g_i, M = s_i × g_i. Vectors are stored
        as (3, N) columns so that every operation runs on contiguous rows.
        """
        count, n = thetas.shape
        th = np.ascontiguousarray(thetas.T)
        sin, cos = np.sin(th), np.cos(th)
        s_of, c_of = list(sin), list(cos)
        # gravity in the world (index 0) and in each actuated joint frame (index k + 1)
        grav = [np.repeat(self.arm.model.gravity.linear[:, None], count, axis=1)]
        for k in range(n):
            grav.append(self._rotate(k, grav[-1], s_of[k], c_of[k], inverse=True))
        # subtree of each actuated joint: mass (N,) and first moment (3, N) in its frame;
        # child_first[a + 1]: the subtree of joint a + 1 in the frame of a (a = -1: world)
        sub_mass: list = [None] * (n + 1)
        sub_first: list = [None] * (n + 1)
        child_first: list = [None] * (n + 1)
        for b in range(n, 0, -1):  # b = k + 1
            k = b - 1
            mass = np.full(count, self._total_mass[b])
            first = np.repeat(self._total_moment[b][:, None], count, axis=1)
            if self._tip_attach == k:
                mass = mass + payloads
                first = first + self._tip_p[:, None] * payloads
            if b < n:
                mass = mass + sub_mass[b + 1]
                first = first + child_first[b + 1]
            sub_mass[b], sub_first[b] = mass, first
            moved = self._rotate(k, first, s_of[k], c_of[k], inverse=False)
            if self._revolute[k]:
                child_first[b] = moved + self._rel_p[k][:, None] * mass
            else:
                offset = self._rel_p[k][:, None] + (self._rel_R[k] @ self._axis[k])[:, None] * th[k]
                child_first[b] = moved + offset * mass
        m = len(self._jdx)
        rows = self._rows
        out = np.empty((count, m, rows.size) + ((n,) if jacobian else ()))
        for i in range(m):
            a = int(self._link_attach[i])
            mass_i = self._beyond_mass[i].sum() + payloads
            first = np.repeat(self._beyond_moment[i, a + 1][:, None], count, axis=1)
            if self._tip_attach == a:
                first = first + self._tip_p[:, None] * payloads
            if a + 1 < n:
                first = first + child_first[a + 2]
            RIT = self._ideal_R[i].T
            s_i = RIT @ (first - self._ideal_p[i][:, None] * mass_i)
            g_i = RIT @ grav[a + 1]
            CF, CM, D = self._CF[i], self._CM[i], self._D[i]
            if errors is not None or not jacobian:
                defl = mass_i * (CF @ g_i) + CM @ _cross(s_i, g_i) + D @ g_i
                if errors is not None:
                    errors[i] = _range_error(self._range_maps[i], defl)
                if not jacobian:
                    out[:, i] = defl.T
                    continue
            for k in range(n):
                if k <= a:  # joint at or before the link: everything beyond turns with O_i^I
                    if not self._revolute[k]:
                        out[:, i, :, k] = 0.0
                        continue
                    w = np.repeat(self._axis[k][:, None], count, axis=1)
                    for j in range(k + 1, a + 1):
                        w = self._rotate(j, w, s_of[j], c_of[j], inverse=True)
                    dg = -_cross(RIT @ w, g_i)
                    out[:, i, :, k] = (mass_i * (CF @ dg) + CM @ _cross(s_i, dg) + D @ dg).T
                else:  # joint beyond O_i^I: its subtree moves relative to O_i^I
                    if self._revolute[k]:
                        axis = np.repeat(self._axis[k][:, None], count, axis=1)
                        w = _cross(axis, sub_first[k + 1])
                    else:
                        w = self._axis[k][:, None] * sub_mass[k + 1]
                    for j in range(k, a, -1):
                        w = self._rotate(j, w, s_of[j], c_of[j], inverse=False)
                    out[:, i, :, k] = (CM @ _cross(RIT @ w, g_i)).T
        return out

    def batch(
        self, thetas: np.ndarray, payloads: np.ndarray, workers: int | None = None
    ) -> np.ndarray:
        """Deflections of N configurations at once, vectorised with numpy.

        The rigid chain's frames come from the joint placements and axes that Pinocchio
        gives at set-up; the gravity wrenches are sums of the precomputed masses and first
        moments beyond each O_i^I. Equal to :meth:`__call__` to rounding. Works in chunks
        of :data:`BATCH_CHUNK` configurations. With ``nonlinear=True`` one equilibrium
        per configuration, in ``workers`` processes if asked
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
        if self._moving_mimic:  # the loop over the single call follows mimic joints
            return super().batch(thetas, payloads)
        thetas, payloads = self.check_batch_inputs(thetas, payloads)
        if self.segmented is not None:
            return self.segmented.batch(thetas, payloads, workers=workers)
        errors = np.empty((len(self._jdx), thetas.shape[0]))
        out = self._chunked(thetas, payloads, jacobian=False, errors=errors)
        self._warn_range(errors, thetas, payloads)
        return out

    def _chunked(
        self,
        thetas: np.ndarray,
        payloads: np.ndarray,
        jacobian: bool,
        errors: np.ndarray | None = None,
    ) -> np.ndarray:
        count = thetas.shape[0]
        m, k = self.arm.deflection_shape
        shape = (count, m, k) + ((thetas.shape[1],) if jacobian else ())
        out = np.empty(shape)
        for start in range(0, count, BATCH_CHUNK):
            stop = min(start + BATCH_CHUNK, count)
            out[start:stop] = self._batch_chunk(
                thetas[start:stop],
                payloads[start:stop],
                jacobian,
                None if errors is None else errors[:, start:stop],
            )
        return out

    def jacobian(self, theta: np.ndarray, payload: float = 0.0) -> np.ndarray:
        """dε/dθ, analytic (exact derivative of the linear beam model).

        A joint k at or before link i turns gravity in O_i^I: dg_i/dθ_k = −ω_k × g_i (ω_k
        its axis in O_i^I; a prismatic one changes nothing). A joint beyond O_i^I moves its
        subtree: the first moment about O_i^I changes by ω_k × (S_k − M_k p_k) (revolute) or
        M_k·u_k (prismatic), S_k, M_k the first moment and mass of the subtree.

        Args:
            theta: Joint angles, shape (n,) [rad].
            payload: Mass hanging at the tip frame [kg].

        Returns:
            Shape (m, k, n) [m/rad, rad/rad].
        """
        if self.segmented is not None:  # the implicit-function theorem at the equilibrium
            return self.segmented.jacobian(theta, payload)
        theta, payload = self.check_inputs(theta, payload)
        self._refuse_moving_mimic()
        self._single(theta, payload)  # warns outside the linear range
        return self._batch_chunk(theta[None], np.array([payload]), jacobian=True)[0]

    def _refuse_moving_mimic(self) -> None:
        if self._moving_mimic:
            raise UnsupportedJointError(
                f"mimic joints {list(self._moving_mimic)} move with theta: the analytic "
                "derivative of the beam model does not follow them (the deflection itself, "
                "single and batch, does)"
            )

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
        self._refuse_moving_mimic()
        errors = np.empty((len(self._jdx), thetas.shape[0]))
        out = self._chunked(thetas, payloads, jacobian=True, errors=errors)
        self._warn_range(errors, thetas, payloads)
        return out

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
        errors = np.array([_range_error(R, rows[:, i]) for i, R in enumerate(self._range_maps)])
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
