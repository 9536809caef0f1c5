"""How a segmented link's mass is lumped onto its segments (the nonlinear beam model)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..exceptions import ParameterError
from .weight import LinkWeight

__all__ = ["BLOCK_AT", "check_segments", "lumps_inertia", "moment_weights", "segment_lumps"]

#: Where each segment's block of virtual joints sits, as a fraction of the segment from its
#: start. At 2/3 a segment bent to constant curvature κ puts its end at the exact arc's
#: chord to O(h⁴) (x: h − (1 − ρ)κ²h³/2 = sin(κh)/κ + O(h⁵) for ρ = 2/3), so the tip
#: converges as 1/k³; a block at the segment's end (ρ = 1) converges as 1/k² with about
#: 30 times the error at k = 32 (measured on the tip-loaded elastica).
BLOCK_AT = 2.0 / 3.0


def check_segments(segments: object) -> int:
    """The number of segments per link as an int >= 1, or a ParameterError naming it."""
    if isinstance(segments, (bool, np.bool_)) or not isinstance(segments, (int, np.integer)):
        raise ParameterError(f"segments must be an integer >= 1, got {segments!r}")
    if segments < 1:
        raise ParameterError(f"segments must be an integer >= 1, got {segments!r}")
    return int(segments)


def moment_weights(segments: int) -> np.ndarray:
    """Weights of the k + 1 segment ends (x = s·h) that lump a uniform distributed moment.

    A lateral offset e of a link's mass makes its uniform weight w also a distributed moment
    μ = e × w. A moment on the body between two blocks acts as a moment at the segment end
    x_s = s·h, whose linear tip response is that of the continuous beam (rotation μ·x_s/EI,
    deflection μ·(L·x_s − x_s²/2)/EI): a quadrature of μ·φ(x) with φ of degree ≤ 2. The
    trapezoid rule (the two lumps of each segment at the offset e) misses the deflection by
    −1/(4k²); these weights, the trapezoid with Gregory's end corrections to second
    differences (Simpson's rule at k = 2, its 3/8 rule at k = 3), integrate quadratics
    exactly, so that the segmented model's small-load limit is the linear model's.
    k = 1 has two nodes only: the trapezoid (1/2, 1/2), which leaves −1/4 of the offset's
    deflection.

    Args:
        segments: k >= 1.

    Returns:
        Shape (k + 1,), in units of h, summing to k (the total moment is kept).
    """
    k = check_segments(segments)
    w = np.ones(k + 1)
    w[[0, -1]] = 0.5
    if k == 1:
        return w
    # T − (h/12)(∇f_k − Δf_0) − (h/24)(∇²f_k + Δ²f_0)
    w[[0, 1]] += np.array([-1.0, 1.0]) / 12.0
    w[[-1, -2]] += np.array([-1.0, 1.0]) / 12.0
    w[[0, 1, 2]] -= np.array([1.0, -2.0, 1.0]) / 24.0
    w[[-1, -2, -3]] -= np.array([1.0, -2.0, 1.0]) / 24.0
    return w


def segment_lumps(
    weight: LinkWeight, segments: int, h: float, u: np.ndarray, start: pin.SE3
) -> list[tuple[int, np.ndarray, float]]:
    """Where a link's mass goes: (body, point in that body's joint frame, share of m).

    Body 0 is the joint that carries the link, body s (1..k) the one after segment s's
    block (its frame at the block, 2h/3 into the segment). See
    :meth:`~semiflex_pin.deflection.nonlinear.SegmentedBeams.mass_points`.

    Args:
        weight: The link's weight distribution.
        segments: k.
        h: Segment length [m].
        u: Unit axis of the link in O_i^I.
        start: The link's start frame (O_i^I's orientation) in its carrier's frame.
    """
    k, L = segments, h * segments
    a, e, f = weight.axial, weight.offset, weight.uniform

    def at(body: int, x: float, offset: np.ndarray) -> np.ndarray:
        """Point at axial position x [m] from the link's start, in the body's frame."""
        if body == 0:
            return start.translation + start.rotation @ (x * u + offset)
        return (x - (body - 1 + BLOCK_AT) * h) * u + offset

    if f == 0.0:  # the centre of mass beyond an end: all of m rigidly there
        body = k if a >= L else 0
        return [(body, at(body, a, e), 1.0)]
    # the lumps on body s carry the moment of node s: their offset is e·w_s/(h·n_s),
    # n_s = 1 interior (two lumps of half a segment), 1/2 at the ends (one lump)
    w = moment_weights(k)
    lump = np.full(k + 1, 1.0)
    lump[[0, -1]] = 0.5
    node_offset = (w / lump)[:, None] * e
    points = []
    for s in range(1, k + 1):
        points.append((s - 1, at(s - 1, (s - 1) * h + h / 6, node_offset[s - 1]), f / (2 * k)))
        points.append((s, at(s, s * h - h / 6, node_offset[s]), f / (2 * k)))
    if weight.point is not None:  # (1 − f)·m at the nearer end
        body = k if weight.point >= L else 0
        points.append((body, at(body, weight.point, e), 1.0 - f))
    return points


def lumps_inertia(
    weight: LinkWeight,
    lumps: list[tuple[int, np.ndarray, float]],
    h: float,
    u: np.ndarray,
    start: pin.SE3,
) -> np.ndarray:
    """Inertia of a link's lumps about its centre of mass, in O_i^I axes [kg·m²].

    See :meth:`~semiflex_pin.deflection.nonlinear.SegmentedBeams.lumped_inertia`.

    Args:
        weight: The link's weight distribution (its mass > 0).
        lumps: Its :func:`segment_lumps`.
        h: Segment length [m].
        u: Unit axis of the link in O_i^I.
        start: The link's start frame in its carrier's frame.
    """
    step = h * u
    total = pin.Inertia.Zero()
    for body, point, share in lumps:
        # from the link's start in O_i^I axes: body 0 is the carrier's frame, body s
        # sits at (s − 1 + ρ)·h·u with the axes of O_i^I
        if body == 0:
            x = start.rotation.T @ (point - start.translation)
        else:
            x = point + (body - 1 + BLOCK_AT) * step
        total = total + pin.Inertia(weight.mass * share, x, np.zeros((3, 3)))
    return np.array(total.inertia)
