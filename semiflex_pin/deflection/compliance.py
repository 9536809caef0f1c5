"""Linear cantilever compliances (Euler–Bernoulli, optionally Timoshenko) and the beam frame."""

from __future__ import annotations

import numpy as np

from ..validation import positive
from .sections import Material, Section
from .weight import skew

__all__ = [
    "POINT_ROUNDING",
    "beam_compliance",
    "beam_frame",
    "beam_moment_compliance",
    "point_compliance",
]

#: A load within this fraction of the length of a beam's clamp is at the clamp (no load),
#: within it of the beam's end at the end (the rounding of the frames).
POINT_ROUNDING = 1e-12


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


def point_compliance(
    position: np.ndarray,
    length: float,
    rotation: np.ndarray,
    section: Section,
    material: Material,
    timoshenko: bool = False,
) -> np.ndarray:
    """Tip response of a cantilever to a wrench at a point rigidly on it, in its tip frame.

    The cantilever is clamped at x = 0 and has its tip at x = L (the frame the result is
    in: the tip's). A point p (in that frame) at the axial position a = L + (p·u) from the
    clamp and the lateral offset e from the axis (u the axis) carries a force F and a free
    torque M. Linear superposition, exact for the linear cantilever:

    * 0 < a < L: the beam from the clamp to a is a cantilever of length a loaded at its
      end by (F, M + e × F) (:func:`beam_compliance` of length a, Timoshenko alike), and
      the rest of the beam, unloaded, follows rigidly: r = r_a, δ = δ_a + r_a × (L − a)·u;
    * a ≥ L: the load rides rigidly on the tip: C(L)·(F, M + p × F);
    * a ≤ 0: at the clamp, nothing (within :data:`POINT_ROUNDING`·L of either end counts
      as there).

    Args:
        position: p [m], shape (3,), in the tip frame.
        length: L [m].
        rotation: The beam frame in the tip frame (columns x = u, y, z, see
            :func:`beam_frame`).
        section: Cross-section.
        material: Material.
        timoshenko: Add the shear terms.

    Returns:
        (6, 6): (F, M) [N, N·m] at p, in tip-frame axes → the tip's (δ, r) [m, rad].
    """
    p = np.asarray(position, dtype=float)
    L = float(length)
    R = np.asarray(rotation, dtype=float)
    u = R[:, 0]
    a = L + float(p @ u)
    out = np.zeros((6, 6))
    if a <= POINT_ROUNDING * L:
        return out
    B = np.zeros((6, 6))
    B[:3, :3] = B[3:, 3:] = R
    lever = np.eye(6)
    if a >= L * (1.0 - POINT_ROUNDING):
        lever[3:, :3] = skew(p)
        C, _ = beam_compliance(L, section, material, timoshenko)
        return B @ C @ B.T @ lever
    e = p - (a - L) * u
    lever[3:, :3] = skew(e)
    C, _ = beam_compliance(a, section, material, timoshenko)
    transfer = np.eye(6)
    transfer[:3, 3:] = -skew((L - a) * u)
    return transfer @ B @ C @ B.T @ lever
