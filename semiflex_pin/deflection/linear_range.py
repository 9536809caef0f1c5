"""The range of the linear beam model: an estimate of what its linearity leaves out.

The estimate e = hypot((3/5)·δ⊥/L, (2/5)·(A·L/I)·δa) of
:meth:`~semiflex_pin.deflection.BeamModel.geometric_error`, per link, from its deflection
rows, and the :class:`~semiflex_pin.exceptions.BeamRangeWarning` where it exceeds
:data:`BEAM_RANGE_LIMIT`.
"""

from __future__ import annotations

import numpy as np

from .sections import Section

__all__ = [
    "AXIAL_AMPLIFICATION",
    "BEAM_RANGE_ADVICE",
    "BEAM_RANGE_LIMIT",
    "SHORTENING",
    "range_error",
    "range_map",
]

#: Estimated relative error of the linear beam model above which it warns
#: (:class:`BeamRangeWarning`; 1 %, see :meth:`~semiflex_pin.deflection.BeamModel.geometric_error`).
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


def range_map(length: float, section: Section, Rb: np.ndarray, dofs: str) -> np.ndarray:
    """R (3, 3) with ‖R·δ‖ the estimate e of a link's range (the module docstring).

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


def range_error(R: np.ndarray, deflection: np.ndarray) -> np.ndarray:
    """The estimate e = ‖R·δ‖ of a link's range (the module docstring), shape (N,).

    Args:
        R: The link's map (3, t) from its translation rows (δx, δy[, δz]) [m] to the vector
            whose norm is e (see :func:`range_map`).
        deflection: The link's deflection rows, shape (k, N) (the first t are used).
    """
    y = R @ deflection[: R.shape[1]]
    return np.sqrt(np.einsum("rn,rn->n", y, y))
