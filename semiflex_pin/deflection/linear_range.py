"""The range of the linear beam model: the cheap bound that decides when to measure it.

The linear model's error e (the tip error relative to the tip deflection, see
:mod:`semiflex_pin.deflection.validity`) is measured by a nonlinear solve only where the
bound b = F·Σ_i hypot((3/5)·δ⊥/L, (2/5)·(A·L/I)·δa, c_t·ψ) over the flexible links i says
it may exceed :data:`BEAM_RANGE_LIMIT`; b comes out of the compiled statics with the rows
(:func:`range_map`), so that the calls that stay in range pay nothing for the check.
"""

from __future__ import annotations

import numpy as np

from .sections import Section

__all__ = [
    "AXIAL_AMPLIFICATION",
    "BEAM_RANGE_ADVICE",
    "BEAM_RANGE_LIMIT",
    "BOUND_FACTOR",
    "SHORTENING",
    "TWIST_WEIGHT",
    "range_error",
    "range_map",
]

#: Estimated tip error of the linear beam model, relative to the tip deflection, above which
#: it warns (:class:`BeamRangeWarning`; 1 %, see
#: :meth:`~semiflex_pin.deflection.BeamModel.geometric_error`).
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

#: c_t: weight of a link's twist ψ [rad] (its rotation about its own axis) in the bound.
TWIST_WEIGHT = 1.0

#: F: the factor that makes the bound conservative. With F = 1, the sum over the links came
#: within a factor 3.2 of the measured error e from below on the 87 random spatial
#: configurations with e >= 1 % of examples/validity_study.py: F = 6 keeps a margin of 1.9
#: over the worst (a median 5).
BOUND_FACTOR = 6.0


def range_map(length: float, section: Section, Rb: np.ndarray, dofs: str) -> np.ndarray:
    """R (4, 6) with ‖R·(δ, r)‖ a link's term of the bound b (the module docstring).

    Rows 0-2: F·((3/5)/L·(1 − a aᵀ) + (2/5)·(A·L/I)·a aᵀ) on the tip displacement δ, the two
    projections orthogonal; row 3: F·c_t·aᵀ on the small rotation r (its twist ψ = a·r),
    all in the frame of ``Rb`` (a = Rb's x, the beam axis).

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
    R = np.zeros((4, 6))
    R[:3, :3] = (
        SHORTENING / length * (np.eye(3) - along)
        + AXIAL_AMPLIFICATION * section.area * length / inertia * along
    )
    R[3, 3:] = TWIST_WEIGHT * axis
    return BOUND_FACTOR * R


def range_error(R: np.ndarray, deflection: np.ndarray) -> np.ndarray:
    """A link's term ‖R·ε‖ of the bound b (the module docstring), shape (N,).

    Args:
        R: The link's map (4, c) from its deflection rows to the vector whose norm is its
            term (the columns of :func:`range_map` for the rows that the arm keeps).
        deflection: The link's deflection rows, shape (c, N) [m, rad].
    """
    y = R @ deflection
    return np.sqrt(np.einsum("rn,rn->n", y, y))
