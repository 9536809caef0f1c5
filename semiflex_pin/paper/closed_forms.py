"""The paper's closed-form kinematics as plain numpy functions (eq 10, 17-19, 27, 32-58)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from semiflex_pin.exceptions import ShapeError

__all__ = [
    "deflection_transform",
    "dh_transform",
    "linearized_deflection_transform",
    "planar_deflection_transform",
    "planar_two_link_pose",
    "planar_two_link_position_linearized",
    "two_link_pose",
]

FloatArray = NDArray[np.float64]


def _last_axis(x: ArrayLike, sizes: tuple[int, ...], name: str) -> FloatArray:
    """Return ``x`` as a float array whose last axis has one of ``sizes`` entries.

    Args:
        x: Array-like input.
        sizes: Allowed lengths of the last axis.
        name: Argument name, for the error message.

    Returns:
        The input as a float64 array.

    Raises:
        ShapeError: If the last axis has the wrong length.
    """
    arr = np.asarray(x, dtype=float)
    if arr.ndim == 0 or arr.shape[-1] not in sizes:
        allowed = " or ".join(f"(..., {n})" for n in sizes)
        raise ShapeError(f"{name} must have shape {allowed}, got {arr.shape}")
    return arr


def _two_link_inputs(theta: ArrayLike, deflection: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Check the shapes of the joint angles and the planar deflection rows of a two-link arm.

    Args:
        theta: Joint angles, shape (..., 2) [rad].
        deflection: Planar deflection rows (δx, δy, dφ) per link, shape (..., 2, 3) [m, m, rad].

    Returns:
        ``theta`` and ``deflection`` as float64 arrays.

    Raises:
        ShapeError: If a shape is wrong.
    """
    th = _last_axis(theta, (2,), "theta")
    defl = np.asarray(deflection, dtype=float)
    if defl.ndim < 2 or defl.shape[-2:] != (2, 3):
        raise ShapeError(f"deflection must have shape (..., 2, 3), got {defl.shape}")
    return th, defl


def _homogeneous(rows: list[list[ArrayLike]]) -> FloatArray:
    """Assemble a (..., 4, 4) homogeneous matrix from its first three rows.

    Args:
        rows: Three rows of four array-likes each, broadcastable to a common shape.

    Returns:
        The matrices, shape (..., 4, 4), last row (0, 0, 0, 1).
    """
    flat = np.broadcast_arrays(*[np.asarray(v, dtype=float) for row in rows for v in row])
    shape = flat[0].shape
    out = np.zeros(shape + (4, 4))
    for k, value in enumerate(flat):
        out[..., k // 4, k % 4] = value
    out[..., 3, 3] = 1.0
    return out


def dh_transform(theta: ArrayLike, d: ArrayLike, a: ArrayLike, alpha: ArrayLike) -> FloatArray:
    """Standard Denavit-Hartenberg matrix, eq (10): ``Rz(θ)·Tz(d)·Tx(a)·Rx(α)``.

    All arguments broadcast against each other.

    Args:
        theta: Joint angle θ [rad].
        d: Offset along the previous z axis [m].
        a: Common-normal length along the new x axis [m].
        alpha: Twist α about the new x axis [rad].

    Returns:
        The homogeneous matrices, shape (broadcast shape..., 4, 4).
    """
    ct, st = np.cos(theta), np.sin(theta)
    ca, sa = np.cos(alpha), np.sin(alpha)
    return _homogeneous(
        [
            [ct, -st * ca, st * sa, np.multiply(a, ct)],
            [st, ct * ca, -ct * sa, np.multiply(a, st)],
            [np.zeros_like(ct), sa, ca, d],
        ]
    )


def deflection_transform(deflection: ArrayLike) -> FloatArray:
    """Exact spatial deflection block, eq (17)/(18).

    ``E = Trans(δx, δy, δz)·Rz(dφ)·Ry(dβ)·Rx(dψ)`` with the standard right-handed ``Ry``
    (the paper's printed eq 13 is its transpose, and its printed b22 is wrong; this is the
    derived matrix).

    Args:
        deflection: Rows (δx, δy, δz, dψ, dβ, dφ), shape (..., 6) [m, m, m, rad, rad, rad].

    Returns:
        The rigid transforms, shape (..., 4, 4), expressed in the DH frame of the link.

    Raises:
        ShapeError: If the last axis does not have 6 entries.
    """
    q = _last_axis(deflection, (6,), "deflection")
    dx, dy, dz, dpsi, dbeta, dphi = np.moveaxis(q, -1, 0)
    cps, sps = np.cos(dpsi), np.sin(dpsi)
    cb, sb = np.cos(dbeta), np.sin(dbeta)
    cph, sph = np.cos(dphi), np.sin(dphi)
    return _homogeneous(
        [
            [cph * cb, cph * sb * sps - sph * cps, cph * sb * cps + sph * sps, dx],
            [sph * cb, sph * sb * sps + cph * cps, sph * sb * cps - cph * sps, dy],
            [-sb, cb * sps, cb * cps, dz],
        ]
    )


def planar_deflection_transform(deflection: ArrayLike) -> FloatArray:
    """Exact planar deflection block, eq (27): ``Trans(δx, δy, 0)·Rz(dφ)``.

    Args:
        deflection: Rows (δx, δy, dφ), shape (..., 3) [m, m, rad].

    Returns:
        The rigid transforms, shape (..., 4, 4).

    Raises:
        ShapeError: If the last axis does not have 3 entries.
    """
    q = _last_axis(deflection, (3,), "deflection")
    dx, dy, dphi = np.moveaxis(q, -1, 0)
    c, s = np.cos(dphi), np.sin(dphi)
    zero = np.zeros_like(c)
    return _homogeneous([[c, -s, zero, dx], [s, c, zero, dy], [zero, zero, 1.0, zero]])


def linearized_deflection_transform(deflection: ArrayLike) -> FloatArray:
    """First-order deflection block, eq (19).

    ``[[1, -dφ, dβ, δx], [dφ, 1, -dψ, δy], [-dβ, dψ, 1, δz], [0, 0, 0, 1]]``. This is not a
    rigid transform (its 3×3 part is orthonormal only to first order).

    Args:
        deflection: Planar rows (δx, δy, dφ), shape (..., 3), taken with δz = dψ = dβ = 0, or
            spatial rows (δx, δy, δz, dψ, dβ, dφ), shape (..., 6) [m, rad].

    Returns:
        The matrices, shape (..., 4, 4).

    Raises:
        ShapeError: If the last axis has neither 3 nor 6 entries.
    """
    q = _last_axis(deflection, (3, 6), "deflection")
    if q.shape[-1] == 3:
        dx, dy, dphi = np.moveaxis(q, -1, 0)
        dz = dpsi = dbeta = np.zeros_like(dx)
    else:
        dx, dy, dz, dpsi, dbeta, dphi = np.moveaxis(q, -1, 0)
    one = np.ones_like(dx)
    return _homogeneous([[one, -dphi, dbeta, dx], [dphi, one, -dpsi, dy], [-dbeta, dpsi, one, dz]])


def two_link_pose(
    theta: ArrayLike,
    deflection: ArrayLike,
    a: ArrayLike,
    d: ArrayLike = (0.0, 0.0),
    alpha: ArrayLike = (0.0, 0.0),
) -> FloatArray:
    """End pose ``T = A1·E1·A2·E2`` of a two-link arm with planar deflection blocks, eq (32)-(43).

    Each entry (n, o, t, p) is written out in closed form (derived with sympy; the printed
    eq 35 and eq 37 are wrong, see ``semiflex_pin.paper.audit``). Abbreviations: ``u = θ2 + dφ1``
    (the deflection rotation of link 1 adds to the second joint angle) and ``v = dφ2``.

    Args:
        theta: Joint angles (θ1, θ2), shape (..., 2) [rad].
        deflection: Planar rows (δx, δy, dφ) of link 1 and link 2, shape (..., 2, 3)
            [m, m, rad].
        a: DH lengths (a1, a2), broadcastable to (..., 2) [m].
        d: DH offsets (d1, d2), broadcastable to (..., 2) [m].
        alpha: DH twists (α1, α2), broadcastable to (..., 2) [rad].

    Returns:
        The end poses, shape (..., 4, 4).

    Raises:
        ShapeError: If ``theta`` or ``deflection`` has the wrong shape.
    """
    th, defl = _two_link_inputs(theta, deflection)
    a_, d_, al = (np.asarray(x, dtype=float) for x in (a, d, alpha))
    a1, a2 = a_[..., 0], a_[..., 1]
    d1, d2 = d_[..., 0], d_[..., 1]
    c1, s1 = np.cos(th[..., 0]), np.sin(th[..., 0])
    u = th[..., 1] + defl[..., 0, 2]
    cu, su = np.cos(u), np.sin(u)
    cv, sv = np.cos(defl[..., 1, 2]), np.sin(defl[..., 1, 2])
    ca1, sa1 = np.cos(al[..., 0]), np.sin(al[..., 0])
    ca2, sa2 = np.cos(al[..., 1]), np.sin(al[..., 1])
    dx1, dy1 = defl[..., 0, 0], defl[..., 0, 1]
    dx2, dy2 = defl[..., 1, 0], defl[..., 1, 1]

    n_x = c1 * (cu * cv - su * ca2 * sv) - s1 * (ca1 * (su * cv + cu * ca2 * sv) - sa1 * sa2 * sv)
    n_y = s1 * (cu * cv - su * ca2 * sv) + c1 * (ca1 * (su * cv + cu * ca2 * sv) - sa1 * sa2 * sv)
    n_z = sa1 * (su * cv + cu * ca2 * sv) + ca1 * sa2 * sv

    o_x = -c1 * (cu * sv + su * ca2 * cv) - s1 * (ca1 * (cu * ca2 * cv - su * sv) - sa1 * sa2 * cv)
    o_y = -s1 * (cu * sv + su * ca2 * cv) + c1 * (ca1 * (cu * ca2 * cv - su * sv) - sa1 * sa2 * cv)
    o_z = sa1 * (cu * ca2 * cv - su * sv) + ca1 * sa2 * cv

    t_x = c1 * su * sa2 + s1 * (ca1 * cu * sa2 + sa1 * ca2)
    t_y = s1 * su * sa2 - c1 * (ca1 * cu * sa2 + sa1 * ca2)
    t_z = -sa1 * cu * sa2 + ca1 * ca2

    # Position: l = link-2 vector in the frame after E1, then through Rx(α1) and Rz(θ1).
    l_x = dx1 + cu * (a2 + dx2) - su * ca2 * dy2
    l_y = dy1 + su * (a2 + dx2) + cu * ca2 * dy2
    l_z = d2 + sa2 * dy2
    w_x = a1 + l_x
    w_y = ca1 * l_y - sa1 * l_z
    p_x = c1 * w_x - s1 * w_y
    p_y = s1 * w_x + c1 * w_y
    p_z = d1 + sa1 * l_y + ca1 * l_z

    return _homogeneous([[n_x, o_x, t_x, p_x], [n_y, o_y, t_y, p_y], [n_z, o_z, t_z, p_z]])


def planar_two_link_pose(theta: ArrayLike, deflection: ArrayLike, a: ArrayLike) -> FloatArray:
    """End pose of the planar two-link arm (α = d = 0), eq (44)-(56), exact deflection blocks.

    ``n_x = o_y = cos(θ1 + θ2 + dφ1 + dφ2)``, ``n_y = -o_x = sin(θ1 + θ2 + dφ1 + dφ2)``
    (the printed eq 45, 47 and 48 are wrong), and eq (53), (54)::

        p_x = c1 (a1 + δx1) - s1 δy1 + cos(θ1 + θ2 + dφ1) (a2 + δx2) - sin(θ1 + θ2 + dφ1) δy2
        p_y = s1 (a1 + δx1) + c1 δy1 + sin(θ1 + θ2 + dφ1) (a2 + δx2) + cos(θ1 + θ2 + dφ1) δy2

    Args:
        theta: Joint angles (θ1, θ2), shape (..., 2) [rad].
        deflection: Planar rows (δx, δy, dφ) of link 1 and link 2, shape (..., 2, 3)
            [m, m, rad].
        a: Link lengths (a1, a2), broadcastable to (..., 2) [m].

    Returns:
        The end poses, shape (..., 4, 4).

    Raises:
        ShapeError: If ``theta`` or ``deflection`` has the wrong shape.
    """
    th, defl = _two_link_inputs(theta, deflection)
    a_ = np.asarray(a, dtype=float)
    a1, a2 = a_[..., 0], a_[..., 1]
    dx1, dy1, dphi1 = defl[..., 0, 0], defl[..., 0, 1], defl[..., 0, 2]
    dx2, dy2, dphi2 = defl[..., 1, 0], defl[..., 1, 1], defl[..., 1, 2]
    c1, s1 = np.cos(th[..., 0]), np.sin(th[..., 0])
    mid = th[..., 0] + th[..., 1] + dphi1
    cm, sm = np.cos(mid), np.sin(mid)
    end = mid + dphi2
    ce, se = np.cos(end), np.sin(end)
    zero = np.zeros_like(ce)
    p_x = c1 * (a1 + dx1) - s1 * dy1 + cm * (a2 + dx2) - sm * dy2
    p_y = s1 * (a1 + dx1) + c1 * dy1 + sm * (a2 + dx2) + cm * dy2
    return _homogeneous([[ce, -se, zero, p_x], [se, ce, zero, p_y], [zero, zero, 1.0, zero]])


def planar_two_link_position_linearized(
    theta: ArrayLike, deflection: ArrayLike, a: ArrayLike
) -> FloatArray:
    """End position of the planar two-link arm with first-order blocks (eq 19), eq (57), (58).

    It is the position of ``A1·L1·A2·L2`` with ``L`` the eq (19) block (α = d = 0); it keeps
    products such as ``dφ1·δy2``. With ``c12 = cos(θ1 + θ2)`` and ``s12 = sin(θ1 + θ2)``::

        p_x = c1 (a1 + δx1) - s1 δy1 + (c12 - dφ1 s12) (a2 + δx2) - (s12 + dφ1 c12) δy2
        p_y = s1 (a1 + δx1) + c1 δy1 + (s12 + dφ1 c12) (a2 + δx2) + (c12 - dφ1 s12) δy2

    ``dφ2`` does not enter.

    Args:
        theta: Joint angles (θ1, θ2), shape (..., 2) [rad].
        deflection: Planar rows (δx, δy, dφ) of link 1 and link 2, shape (..., 2, 3)
            [m, m, rad].
        a: Link lengths (a1, a2), broadcastable to (..., 2) [m].

    Returns:
        The positions (p_x, p_y), shape (..., 2) [m].

    Raises:
        ShapeError: If ``theta`` or ``deflection`` has the wrong shape.
    """
    th, defl = _two_link_inputs(theta, deflection)
    a_ = np.asarray(a, dtype=float)
    a1, a2 = a_[..., 0], a_[..., 1]
    dx1, dy1, dphi1 = defl[..., 0, 0], defl[..., 0, 1], defl[..., 0, 2]
    dx2, dy2 = defl[..., 1, 0], defl[..., 1, 1]
    c1, s1 = np.cos(th[..., 0]), np.sin(th[..., 0])
    c12, s12 = np.cos(th[..., 0] + th[..., 1]), np.sin(th[..., 0] + th[..., 1])
    p_x = c1 * (a1 + dx1) - s1 * dy1 + (c12 - dphi1 * s12) * (a2 + dx2) - (s12 + dphi1 * c12) * dy2
    p_y = s1 * (a1 + dx1) + c1 * dy1 + (s12 + dphi1 * c12) * (a2 + dx2) + (c12 - dphi1 * s12) * dy2
    return np.stack(np.broadcast_arrays(p_x, p_y), axis=-1)
