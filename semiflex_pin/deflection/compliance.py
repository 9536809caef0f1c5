"""Linear cantilever compliances (Euler–Bernoulli, optionally Timoshenko) and the beam frame."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from ..exceptions import ParameterError
from ..validation import positive
from .sections import NORMAL_RANGE, Material, Section
from .weight import skew

__all__ = [
    "POINT_ROUNDING",
    "beam_compliance",
    "beam_frame",
    "beam_moment_compliance",
    "compliance_entry",
    "point_compliance",
]

#: A load within this fraction of the length of a beam's clamp is at the clamp (no load),
#: within it of the beam's end at the end (the rounding of the frames).
POINT_ROUNDING = 1e-12


def beam_compliance(
    length: float,
    section: Section,
    material: Material,
    timoshenko: bool = False,
    name: str = "beam",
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

    Every entry is checked (see :func:`compliance_entry`): a compliance that overflows or
    underflows the normal floats (a link of 1e100 m, or of 1e-100 m) is refused.

    Args:
        length: L [m].
        section: Cross-section (its y is the beam frame's y).
        material: Material.
        timoshenko: Add the shear terms.
        name: What the beam is, for the messages (e.g. ``"link 'link1'"``).

    Returns:
        ``(C, D)``: C (6, 6) maps the tip wrench [N, N·m] to (δ, r) [m, rad]; D (6, 3)
        maps the distributed load [N/m] to (δ, r).

    Raises:
        ParameterError: A length that is not > 0, a section whose properties are not
            normal floats (:meth:`Section.check_properties`), or a compliance entry out of
            the normal floats; the message names ``name`` and the value.
    """
    L = positive(length, "link length", "m")
    E, G = material.youngs_modulus, material.shear_modulus
    assert G is not None  # Material.__post_init__ sets it (None: from E and ν)
    A, Iy, Iz, J = _properties(section, name)

    def entry(label: str, unit: str, make: Callable[[], float]) -> float:
        return compliance_entry(make, label, unit, name, L, section, material)

    C = np.zeros((6, 6))
    C[0, 0] = entry("L/(E·A)", "m/N", lambda: L / (E * A))
    C[1, 1] = entry("L³/(3·E·Iz)", "m/N", lambda: L**3 / (3 * E * Iz))
    C[1, 5] = C[5, 1] = entry("L²/(2·E·Iz)", "1/N", lambda: L**2 / (2 * E * Iz))
    C[5, 5] = entry("L/(E·Iz)", "1/(N·m)", lambda: L / (E * Iz))
    C[2, 2] = entry("L³/(3·E·Iy)", "m/N", lambda: L**3 / (3 * E * Iy))
    C[2, 4] = C[4, 2] = -entry("L²/(2·E·Iy)", "1/N", lambda: L**2 / (2 * E * Iy))
    C[4, 4] = entry("L/(E·Iy)", "1/(N·m)", lambda: L / (E * Iy))
    C[3, 3] = entry("L/(G·J)", "1/(N·m)", lambda: L / (G * J))
    D = np.zeros((6, 3))
    D[0, 0] = entry("L²/(2·E·A)", "m²/N", lambda: L**2 / (2 * E * A))
    D[1, 1] = entry("L⁴/(8·E·Iz)", "m²/N", lambda: L**4 / (8 * E * Iz))
    D[5, 1] = entry("L³/(6·E·Iz)", "m/N", lambda: L**3 / (6 * E * Iz))
    D[2, 2] = entry("L⁴/(8·E·Iy)", "m²/N", lambda: L**4 / (8 * E * Iy))
    D[4, 2] = -entry("L³/(6·E·Iy)", "m/N", lambda: L**3 / (6 * E * Iy))
    if timoshenko:
        kappa = section.shear_factor(material.poissons_ratio)
        shear = entry("1/(κ·G·A)", "1/N", lambda: 1.0 / (kappa * G * A))
        C[1, 1] += entry("L/(κ·G·A)", "m/N", lambda: L * shear)
        C[2, 2] += L * shear
        D[1, 1] += entry("L²/(2·κ·G·A)", "m²/N", lambda: L**2 / 2 * shear)
        D[2, 2] += L**2 / 2 * shear
    return C, D


def compliance_entry(
    make: Callable[[], float],
    label: str,
    unit: str,
    name: str,
    length: float,
    section: Section,
    material: Material,
) -> float:
    """One compliance term, ``make()``, checked to be a normal float (magnitude in range).

    Args:
        make: Computes the term (an overflow there counts as an infinite term).
        label: Its formula, e.g. ``"L³/(3·E·Iz)"``.
        unit: Its unit.
        name: The beam, for the message.
        length: L [m], for the message.
        section: The section, for the message.
        material: The material, for the message.

    Raises:
        ParameterError: The term overflows (inf) or underflows (below 2.2e-308).
    """
    try:
        value = float(make())
    except (OverflowError, ZeroDivisionError):
        value = math.inf
    lo, hi = NORMAL_RANGE
    if not lo <= abs(value) <= hi:
        trouble = "underflows" if abs(value) < lo else "overflows"
        raise ParameterError(
            f"{name}: its compliance {label} = {value:.4g} {unit} {trouble} (length "
            f"{length!r} m, {section!r}, E = {material.youngs_modulus!r} Pa, G = "
            f"{material.shear_modulus!r} Pa); a compliance must be a normal float, "
            f"{lo:.4g} to {hi:.4g}"
        )
    return value


def _properties(section: Section, name: str) -> tuple[float, float, float, float]:
    """A, Iy, Iz, J of ``section``, checked (:meth:`Section.check_properties`)."""
    try:
        section.check_properties()
    except ParameterError as err:
        raise ParameterError(f"{name}: {err}") from err
    return section.area, section.iy, section.iz, section.torsion_constant


def beam_moment_compliance(
    length: float, section: Section, material: Material, name: str = "beam"
) -> np.ndarray:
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
        name: What the beam is, for the messages.

    Returns:
        (6, 3): the distributed moment [N·m/m] to (δ, r) [m, rad].

    Raises:
        ParameterError: As :func:`beam_compliance`.
    """
    L = positive(length, "link length", "m")
    E, G = material.youngs_modulus, material.shear_modulus
    assert G is not None  # Material.__post_init__ sets it (None: from E and ν)
    _, Iy, Iz, J = _properties(section, name)

    def entry(label: str, unit: str, make: Callable[[], float]) -> float:
        return compliance_entry(make, label, unit, name, L, section, material)

    Dm = np.zeros((6, 3))
    Dm[3, 0] = entry("L²/(2·G·J)", "1/N", lambda: L**2 / (2 * G * J))
    Dm[1, 2] = entry("L³/(3·E·Iz)", "m/N", lambda: L**3 / (3 * E * Iz))
    Dm[5, 2] = entry("L²/(2·E·Iz)", "1/N", lambda: L**2 / (2 * E * Iz))
    Dm[2, 1] = -entry("L³/(3·E·Iy)", "m/N", lambda: L**3 / (3 * E * Iy))
    Dm[4, 1] = entry("L²/(2·E·Iy)", "1/N", lambda: L**2 / (2 * E * Iy))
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
