"""The consistent mass of the flexible links: the finite-element beam's kinetic energy.

The segmented model (:class:`~.model.SegmentedDynamics`) carries each link's mass as point
masses on rigid segment bodies, two per segment at h/6 from its ends
(:meth:`~semiflex_pin.deflection.nonlinear.SegmentedBeams.mass_points`): exactly the
statics' weight, but a kinetic energy that sees only the rigid motion of the bodies. Its
frequencies converge as 1/k² (k segments per link): the lumps put m·h²/36 of rotary
inertia per segment about each node that the beam does not have, and a body's mass cannot
move with its neighbours' (the mass matrix of rigid bodies on the nodes is block-diagonal
node by node).

The segment ends are the nodes of a beam finite-element model whose stiffness the segments
already have exactly: a segment's block stiffness is its exact tip stiffness (Euler–Bernoulli
or Timoshenko, :func:`~semiflex_pin.deflection.segments.block_stiffness`), which is the
Hermite element's (the interdependent-interpolation element under shear). What the
segmented model lacks is that element's consistent mass. :class:`ConsistentMass` adds it:
for each segment the element mass matrix M_e (12 × 12 on the translations and rotations of
its two end nodes) of the link's uniform mass line (at the centre of mass's lateral offset
e) and of its sections' rotary inertia, from the element's own shape functions (cubic
Hermite, or the interdependent interpolation of Timoshenko's beam), minus the lumps the
rigid bodies carry. The mass matrix of the modes becomes

    M = M_CRBA(q) + Σ_e J_eᵀ·M_e·J_e − Σ_n J_nᵀ·Y_n·J_n,

J_n the Jacobian of node n (its frame's velocity and angular velocity, in the axes of the
element's first node for J_e), Y_n the spatial inertia of the lumps on node n's body.
M is the finite-element model's mass matrix with k elements per link, rigid bodies, joints
and payload as they are; the frequencies converge as 1/k⁴ (Euler–Bernoulli: 0.003 % for
the rig's third mode at k = 8, the finite-element code's figure) and from above (a
Rayleigh–Ritz bound without the geometric stiffness).

Only the modes use it: the simulation integrates the rigid-body model (see
:mod:`.simulation` for why the lumped model is what its step can use).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from ..deflection.weight import skew

if TYPE_CHECKING:
    from numpy.typing import ArrayLike

    from ..deflection.beams import ArmBeams
    from ..deflection.nonlinear import SegmentedBeams
    from .model import SegmentedDynamics

__all__ = [
    "ConsistentMass",
    "consistent_inertia",
    "element_mass",
    "node_jacobians",
    "shape_functions",
]

#: Gauss–Legendre points and weights on [0, 1]: exact for the degree-6 products of the
#: cubic shape functions.
_GAUSS = tuple((0.5 * (x + 1.0), 0.5 * w) for x, w in zip(*np.polynomial.legendre.leggauss(4)))


def shape_functions(xi: float, length: float, phi: float) -> tuple[np.ndarray, np.ndarray]:
    """Deflection and section-rotation shape functions of a beam element in one plane.

    The interdependent interpolation of Timoshenko's beam (Friedman & Kosmatka 1993): the
    element's static solution, whose stiffness is the exact one of the segment. With Φ = 0
    it is Euler–Bernoulli's cubic Hermite interpolation, the rotation the slope.

    Args:
        xi: Position along the element, x/h, 0 to 1 [-].
        length: h, the element's length [m].
        phi: Φ = 12·E·I/(κ·G·A·h²) [-]; 0 for Euler–Bernoulli.

    Returns:
        ``(N, P)``, each (4,): the deflection w(ξ) = N·(w₁, ψ₁, w₂, ψ₂) [m] and the
        section rotation ψ(ξ) = P·(w₁, ψ₁, w₂, ψ₂) [rad] from the end deflections [m] and
        rotations [rad] (ψ positive where it turns the axis toward +w).
    """
    h, c = length, 1.0 / (1.0 + phi)
    x2, x3 = xi * xi, xi * xi * xi
    N = c * np.array(
        [
            2 * x3 - 3 * x2 - phi * xi + 1 + phi,
            h * (x3 - (2 + phi / 2) * x2 + (1 + phi / 2) * xi),
            -2 * x3 + 3 * x2 + phi * xi,
            h * (x3 - (1 - phi / 2) * x2 - phi / 2 * xi),
        ]
    )
    P = c * np.array(
        [
            6 / h * (x2 - xi),
            3 * x2 - (4 + phi) * xi + 1 + phi,
            -6 / h * (x2 - xi),
            3 * x2 - (2 - phi) * xi,
        ]
    )
    return N, P


def element_mass(
    length: float,
    mass: float,
    axes: np.ndarray,
    offset: np.ndarray,
    rotary: np.ndarray,
    phis: tuple[float, float] = (0.0, 0.0),
) -> np.ndarray:
    """Consistent mass matrix of one beam element with an eccentric mass line [kg, kg·m, kg·m²].

    The kinetic energy ½·q̇ᵀ·M_e·q̇ of a mass line at the lateral offset e from the axis and
    of a rotary inertia along it, both moving with the element's displacement and rotation
    fields: translation along the axis and twist linear, deflection and section rotation in
    each bending plane from :func:`shape_functions`. The mass line moves as the axis point
    plus θ × e (so its axial motion includes the sections' rotation). Integrated by 4-point
    Gauss–Legendre quadrature (exact for these polynomials). The axis point's axial
    translation and the twist take the mean of that consistent mass and the lumped one
    (m/12·[[5, 1], [1, 5]] instead of m/6·[[2, 1], [1, 2]]): it keeps the rigid motions
    exact, adds a positive semi-definite term, and makes the rod's frequencies converge as
    h⁴ instead of h² (fixed-free: ω² = 12·(1 − cos ϑ)/(5 + cos ϑ)·c²/h²,
    ϑ = (2n − 1)π/(2k)).

    Args:
        length: h [m].
        mass: Mass of the element's line, ρ·A·h [kg].
        axes: (3, 3) columns u (the axis), a and b (the bending directions: the beam frame's
            y and z), right-handed, in the axes of the result.
        offset: e (3,), the mass line's offset from the axis, orthogonal to u [m].
        rotary: (3, 3) rotary inertia of the element's sections about the axis point [kg·m²]
            (per element, not per length).
        phis: Φ of the bending along a and along b (:func:`shape_functions`).

    Returns:
        (12, 12) on (translation, rotation) of the first node, then of the second, in the
        axes of ``axes``.
    """
    u, a, b = axes[:, 0], axes[:, 1], axes[:, 2]
    planes = ((a, b, phis[0]), (b, -a, phis[1]))  # (deflection, rotation axis, Φ)
    shear = -skew(np.asarray(offset, dtype=float))  # θ × e = −[e]×·θ
    M = np.zeros((12, 12))
    for xi, weight in _GAUSS:
        Nu = np.zeros((3, 12))  # translation of the axis point
        Nt = np.zeros((3, 12))  # rotation of the section
        Nu[:, 0:3] += (1 - xi) * np.outer(u, u)
        Nu[:, 6:9] += xi * np.outer(u, u)
        Nt[:, 3:6] += (1 - xi) * np.outer(u, u)
        Nt[:, 9:12] += xi * np.outer(u, u)
        for t, r, phi in planes:
            N, P = shape_functions(xi, length, phi)
            for end, (w_dof, r_dof) in enumerate(((0, 3), (6, 9))):
                Nu[:, w_dof : w_dof + 3] += N[2 * end] * np.outer(t, t)
                Nu[:, r_dof : r_dof + 3] += N[2 * end + 1] * np.outer(t, r)
                Nt[:, w_dof : w_dof + 3] += P[2 * end] * np.outer(r, t)
                Nt[:, r_dof : r_dof + 3] += P[2 * end + 1] * np.outer(r, r)
        Nm = Nu + shear @ Nt  # the mass line
        M += weight * (mass * Nm.T @ Nm + Nt.T @ rotary @ Nt)
    # axial translation and twist: the mean of the consistent and the lumped bar, whose
    # frequencies converge as h⁴ (each alone as h², from either side)
    bar = np.array([[1.0, -1.0], [-1.0, 1.0]]) / 12.0
    twist = float(u @ rotary @ u)
    for (r, c), value in np.ndenumerate(bar):
        M[6 * r : 6 * r + 3, 6 * c : 6 * c + 3] += mass * value * np.outer(u, u)
        M[6 * r + 3 : 6 * r + 6, 6 * c + 3 : 6 * c + 6] += twist * value * np.outer(u, u)
    return 0.5 * (M + M.T)


@dataclass(frozen=True)
class ConsistentMass:
    """The consistent mass of a segmented model's flexible links, on its nodes.

    See the module docstring. Node n of link i is frame ``segment_frames[i, n]`` of the
    model (``<link>_start``, then ``<link>_seg<s>_end``), with the axes of O_i^I.

    Attributes:
        frames: (m, k + 1) frame ids of the nodes.
        elements: (m, k, 12, 12) what segment s of link i adds to the rigid bodies' mass
            matrix, on the velocities (origin, then angular) of its two nodes, each in its
            own axes: the element's consistent mass M_e, and the spatial inertia (about
            the node) of the point part of the link's mass at a link end minus that of
            the lumps on the node's body (node s − 1's in segment s, the last node's also
            in segment k) [kg, kg·m, kg·m²].
        ids: The node frames as Python ints, in the order of ``frames.flat``.
        rows: The node velocities that move (indices 0 to 5 in (origin, angular), each
            node's own axes): all six, or for an arm whose nodes stay in their plane the
            three in it, (0, 1, 5) (the others are exactly zero at every configuration:
            :meth:`build`).
        matrix: (m, c·(k + 1), c·(k + 1)) :attr:`elements` assembled per link on the
            ``c = len(rows)`` moving velocities of its k + 1 nodes (node-major), the
            matrix G of :meth:`correction` [kg, kg·m, kg·m²].
    """

    frames: np.ndarray
    elements: np.ndarray
    ids: tuple[int, ...]
    rows: np.ndarray
    matrix: np.ndarray

    @classmethod
    def build(
        cls, beam: ArmBeams, segmented: SegmentedBeams, section_inertia: np.ndarray
    ) -> ConsistentMass:
        """The consistent mass of ``segmented`` (with the rotary inertia ``section_inertia``).

        The moving :attr:`rows`: the nodes' velocities in their own axes (Pinocchio's
        ``LOCAL`` frame Jacobians) at a generic configuration (joint angles and virtual
        coordinates drawn once, seeded); a row exactly zero for every node and every
        coordinate there is one that the model's joints cannot move (an arm whose
        joints all turn about the normal of its links' common plane, and whose virtual
        joints are that plane's δx, δy and dφ: (0, 1, 5)), and is left out. Runs the
        segmented model's engine (hold ``segmented.lock``).

        Args:
            beam: The beams (sections, materials, ``timoshenko``, link weights).
            segmented: The segmented model of the dynamics (its lumps and node frames).
            section_inertia: (m, 3, 3) rotary inertia I_s of each link's sections, O_i^I
                axes [kg·m²].
        """
        arm = beam.arm
        assert arm is not None  # the dynamics refuse a beam model without its arm
        model, frames = segmented.model, segmented.segment_frames
        m, k = len(arm.extended.flexible), segmented.segments
        elements = np.zeros((m, k, 12, 12))
        for i, info in enumerate(arm.extended.flexible):
            weight = beam.link_weights[i]
            axes = np.array(beam.beam_rotations[i], dtype=float)
            axes[:, 0] = weight.axis
            h = weight.length / k
            share = weight.uniform / k  # of the link's mass and rotary inertia, per segment
            phis = (0.0, 0.0)
            if beam.timoshenko:
                section, material = beam.sections[info.link], beam.materials[info.link]
                G = material.shear_modulus
                assert G is not None
                shear = section.shear_factor(material.poissons_ratio) * G * section.area * h * h
                E = material.youngs_modulus
                phis = (12 * E * section.iz / shear, 12 * E * section.iy / shear)
            elements[i] = element_mass(
                h,
                share * weight.mass,
                axes,
                weight.offset,
                share * section_inertia[i],
                phis,
            )
            # the node terms: the lumps the rigid bodies carry, each about its node
            nodes = np.zeros((k + 1, 6, 6))
            joint_of = {int(model.frames[int(f)].parentJoint): n for n, f in enumerate(frames[i])}
            for joint, point, lump in segmented.mass_points(i):
                n = joint_of[joint]
                at = model.frames[int(frames[i, n])].placement.actInv(np.asarray(point))
                rotary = lump / weight.mass * section_inertia[i]
                nodes[n] -= pin.Inertia(lump, at, rotary).matrix()
            if weight.point is not None and weight.uniform < 1.0:  # the point part stays
                n = 0 if weight.point <= 0.0 else k
                at = (weight.point - n * h) * weight.axis + weight.offset
                lump = (1.0 - weight.uniform) * weight.mass
                rotary = (1.0 - weight.uniform) * section_inertia[i]
                nodes[n] += pin.Inertia(lump, at, rotary).matrix()
            elements[i, :, :6, :6] += nodes[:-1]
            elements[i, -1, 6:, 6:] += nodes[-1]
        ids = tuple(int(f) for f in np.ravel(frames))
        rows = _moving_rows(segmented, ids)
        c = rows.size
        blocks = np.zeros((m, k + 1, 6, k + 1, 6))  # link, node, velocity, node, velocity
        for s in range(k):
            blocks[:, s : s + 2, :, s : s + 2, :] += elements[:, s].reshape(m, 2, 6, 2, 6)
        matrix = blocks[:, :, rows][:, :, :, :, rows].reshape(m, c * (k + 1), c * (k + 1))
        return cls(np.asarray(frames, dtype=int), elements, ids, rows, matrix)

    def correction(self, jacobians: np.ndarray) -> np.ndarray:
        """Σ_s J_sᵀ·:attr:`elements`·J_s on the coordinates: what the elements add.

        Computed as Σ_i J_iᵀ·G_i·J_i, G_i link i's :attr:`matrix`, J_i its nodes' rows
        :attr:`rows` of ``jacobians``.

        Args:
            jacobians: (m·(k + 1), 6, d) Jacobians of the nodes' frames in the order of
                :attr:`ids` (velocity of the origin, then angular velocity, both in the
                node's own axes: Pinocchio's ``LOCAL``), columns on the d coordinates.

        Returns:
            (d, d), symmetric [kg, kg·m, kg·m²]. Each node's velocities are taken in its
            own axes, which the lumps' bodies have; an element's two ends differ from the
            element's axes by the segment's bending under the static load (1e-4 rad on
            the reference arm), which changes the element's kinetic energy by that
            fraction of the difference between its axial and transverse coupling.
        """
        d = jacobians.shape[-1]
        J = jacobians[:, self.rows].reshape(self.matrix.shape[0], -1, d)
        out = J.reshape(-1, d).T @ (self.matrix @ J).reshape(-1, d)
        return 0.5 * (out + out.T)


def _moving_rows(segmented: SegmentedBeams, ids: tuple[int, ...]) -> np.ndarray:
    """The node velocities that the joints move (:meth:`ConsistentMass.build`), sorted."""
    if not ids:  # no flexible link
        return np.arange(6)
    rng = np.random.default_rng(20)  # a generic configuration: no angle a multiple of π/2
    theta = rng.uniform(0.3, 1.2, len(segmented.beams.arm.joint_names))
    z = rng.uniform(0.01, 0.1, segmented.z_q.size)
    engine = segmented.engine
    engine.jacobians(segmented.configuration(theta, z))
    moved = np.abs(engine.frame_jacobians(ids, pin.LOCAL)).max(axis=(0, 2)) > 0.0
    planar = np.zeros(6, dtype=bool)
    planar[[0, 1, 5]] = True
    return np.arange(6) if (moved & ~planar).any() else np.flatnonzero(planar)


def node_jacobians(
    dyn: SegmentedDynamics, q: np.ndarray, rows: np.ndarray
) -> tuple[np.ndarray, list[pin.SE3]]:
    """Jacobians and placements of the nodes (the links' centreline points) at q.

    Runs the engine's :meth:`~semiflex_pin.core.engine.Engine.jacobians` at q (hold
    ``dyn.lock``).

    Args:
        dyn: The model.
        q: Configuration of ``dyn.model``.
        rows: Indices in ``v`` of the coordinates
            (:meth:`~.model.SegmentedDynamics.coordinate_rows`).

    Returns:
        ``(J, placements)``: J (p, 6, d) the nodes' frame Jacobians (``LOCAL``: velocity
        of the origin, then angular velocity, in the node's own axes) on the d
        coordinates, placements the p frames' placements in the world (``pin.SE3``,
        copies: the engine's later calls do not change them); p = m·(k + 1) nodes in the
        order of ``segment_frames.flat``, or the tip frame alone for an arm without
        flexible links.
    """
    engine = dyn.engine
    engine.jacobians(q)
    ids = dyn.consistent_mass.ids or (dyn.tip_frame_id,)
    J = engine.frame_jacobians(ids, pin.LOCAL).take(rows, axis=2)
    return J, engine.frame_placements(ids)


def consistent_inertia(
    dyn: SegmentedDynamics,
    q: np.ndarray,
    joints: ArrayLike | bool = (),
    nodes: tuple[np.ndarray, list[pin.SE3]] | None = None,
) -> np.ndarray:
    """The mass matrix of the modes: the rigid bodies' (CRBA) with the links' consistent mass.

    M = :meth:`~.model.SegmentedDynamics.inertia` + :meth:`ConsistentMass.correction`
    (module docstring), on the rows of ``joints`` and the virtual joints.

    Args:
        dyn: The model (hold ``dyn.lock``).
        q: Configuration of ``dyn.model``.
        joints: Indices in θ of the joints whose rows come first, or True for every joint.
        nodes: :func:`node_jacobians` at q on these rows, if already computed.

    Returns:
        (d, d) [kg, kg·m, kg·m²].
    """
    M = dyn.inertia(q, joints)
    if not dyn.consistent_mass.ids:
        return M
    J = nodes[0] if nodes is not None else node_jacobians(dyn, q, dyn.coordinate_rows(joints))[0]
    M += dyn.consistent_mass.correction(J)
    return M
