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
)
from ..validation import DEFAULT_CHUNK, as_array, check_workers, positive
from ..validation import is_numeric as _numeric
from ..validation import outside_stacklevel as _outside_stacklevel
from .base import DeflectionModel
from .sections import Material, Section
from .statics import Statics, StaticsFunction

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
        q0 = arm.layout.configuration(np.zeros(n), np.zeros(arm.deflection_shape))
        pin.forwardKinematics(model, data, q0)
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
            self._range_maps[i] = _range_map(length, self.sections[info.link], Rb, arm.dofs)[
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
        self._out_shape = (m, self._rows.size)
        self._size = m * self._rows.size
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
