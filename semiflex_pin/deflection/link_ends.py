"""Deflection rows and the transforms they stand for.

A link's deflection block is a chain of virtual joints from its ideal distal frame O_i^I to
the deformed end O_i^a: Trans(δx, δy)·Rz(dφ) for planar rows (δx, δy, dφ), and
Trans(δx, δy, δz)·Rz(dφ)·Ry(dβ)·Rx(dψ) for spatial rows (δx, δy, δz, dψ, dβ, dφ). Here
the rows of a segmented link's deformed end (:func:`link_end_rows`, the nonlinear model),
and those of one block relative to another (:func:`relative_rows`, the reference shape of
:class:`~semiflex_pin.deflection.relative.RelativeDeflection`) with their derivative
(:func:`relative_rows_jacobian`). Rotations are kept as R − I, so that small deflections
keep their relative precision.
"""

from __future__ import annotations

import numpy as np

__all__ = ["link_end_rows", "relative_rows", "relative_rows_jacobian"]

_ACCUMULATE = np.add.accumulate  # np.cumsum without its Python frames
_SUM = np.add.reduce

# Spatial blocks: the entries of Rz(dφ) − I, Ry(dβ) − I, Rx(dψ) − I (matrix, row, column)
# as indices into (cos − 1 of dφ, dβ, dψ; sin of the same; −sin of the same; 0)
_AXIS_TAKE = np.array(
    [
        [[0, 6, 9], [3, 0, 9], [9, 9, 9]],  # Rz(dφ) − I
        [[1, 9, 4], [9, 9, 9], [7, 9, 1]],  # Ry(dβ) − I
        [[9, 9, 9], [9, 2, 8], [9, 5, 2]],  # Rx(dψ) − I
    ]
).ravel()


def link_end_rows(z: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Deflection rows of each link from its segments' block coordinates.

    The transform Π_s C_s, C_s = Trans(−d_s)·B_s·Trans(d_s) with B_s segment s's block and
    d_s its distance to the link's end (see
    :meth:`~semiflex_pin.deflection.nonlinear.SegmentedBeams.rows`), with rotations kept
    as R − I so that small deflections keep their relative precision.

    Args:
        z: Block coordinates, shape (m, k, 3) planar (δx, δy, dφ) or (m, k, 6) spatial
            (δx, δy, δz, dφ, dβ, dψ, chain order) [m, rad].
        d: The offsets d_s, shape (m, k, 3) [m].

    Returns:
        Shape (m, 3) planar (δx, δy, dφ) or (m, 6) spatial (δx, δy, δz, dψ, dβ, dφ).
    """
    if z.shape[2] == 3:  # planar: rotations about z commute, angles add up
        return _planar_rows(z, d)
    return _spatial_rows(z, d)


def _planar_rows(z: np.ndarray, d: np.ndarray) -> np.ndarray:
    """(δx, δy, dφ) of Π_s C_s per link (see :func:`link_end_rows`), ``z`` and ``d`` (m, k, 3).

    C_s moves the link end by c_s = (δx, δy) + (Rz(dφ) − I)·d_s, cos − 1 as −2·sin²(dφ/2);
    the product turns c_s by the angles before it. The three sums are one reduction of
    an (m, 3, k) array (the same pairwise sums as one per row: the call count is the cost
    at these sizes).
    """
    m, k = z.shape[0], z.shape[1]
    phi = z[:, :, 2]
    d0, d1 = d[:, :, 0], d[:, :, 1]
    s = np.sin(phi)
    half = np.sin(0.5 * phi)
    cm1 = -2.0 * (half * half)
    cx = z[:, :, 0] + cm1 * d0
    cx -= s * d1
    cy = z[:, :, 1] + s * d0
    cy += cm1 * d1
    before = _ACCUMULATE(phi, 1)
    before -= phi
    sb, cb = np.sin(before), np.cos(before)
    terms = np.empty((m, 3, k))
    x, y = terms[:, 0], terms[:, 1]
    np.multiply(cb, cx, out=x)
    x -= sb * cy
    np.multiply(sb, cx, out=y)
    y += cb * cy
    terms[:, 2] = phi
    return _SUM(terms, 2)


def _spatial_rows(z: np.ndarray, d: np.ndarray) -> np.ndarray:
    """(δx, δy, δz, dψ, dβ, dφ) of Π_s C_s per link (see :func:`link_end_rows`).

    ``z`` (m, k, 6), ``d`` (m, k, 3). The C_s are kept as (R − I, t) and multiplied in
    pairs, (E_a, t_a)·(E_b, t_b) = (E_a + E_b + E_a·E_b, t_a + t_b + E_a·t_b), all links
    and pairs at once, until one product per link is left.
    """
    E = _rotations_minus_identity(z[..., 3:])  # (m, k, 3, 3)
    t = z[..., :3] + np.einsum("mkij,mkj->mki", E, d)
    while E.shape[1] > 1:
        if E.shape[1] % 2:  # pad with the identity
            E = np.concatenate([E, np.zeros_like(E[:, :1])], axis=1)
            t = np.concatenate([t, np.zeros_like(t[:, :1])], axis=1)
        Ea, Eb, ta, tb = E[:, 0::2], E[:, 1::2], t[:, 0::2], t[:, 1::2]
        t = ta + tb + np.einsum("mkij,mkj->mki", Ea, tb)
        E = Ea + Eb + Ea @ Eb
    return _rows_of(E[:, 0], t[:, 0])


def _rows_of(E: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Spatial rows (δx, δy, δz, dψ, dβ, dφ) of blocks (R − I, t), shapes (..., 3, 3), (..., 3)."""
    out = np.empty((*t.shape[:-1], 6))
    out[..., :3] = t
    c00 = 1.0 + E[..., 0, 0]
    np.arctan2(E[..., 2, 1], 1.0 + E[..., 2, 2], out=out[..., 3])  # ψ
    np.arctan2(-E[..., 2, 0], np.hypot(c00, E[..., 1, 0]), out=out[..., 4])  # β
    np.arctan2(E[..., 1, 0], c00, out=out[..., 5])  # φ
    return out


def _block(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(R − I, t) of spatial rows (..., 6)."""
    return _rotations_minus_identity(rows[..., 5:2:-1]), rows[..., :3]  # (dφ, dβ, dψ)


def relative_rows(reference: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """The rows of T(reference)⁻¹·T(rows), block by block.

    The deflection of a link measured from a reference shape: with T(ε) the block's
    transform (see the module docstring), the rows ε' with T(ε') = T(ε_ref)⁻¹·T(ε). For
    planar rows ε' = (Rz(−dφ_ref)·(δ − δ_ref), dφ − dφ_ref); for spatial rows the rotation
    R_refᵀ·R is decomposed again as Rz·Ry·Rx (angles in (−π, π], dβ in [−π/2, π/2]).

    Args:
        reference: Rows of the reference shape, (..., 3) planar or (..., 6) spatial, e.g.
            (m, k) [m, rad].
        rows: Rows of the same kind, broadcastable against ``reference`` (e.g. (N, m, k)).

    Returns:
        The relative rows, the broadcast shape [m, rad]; zero where ``rows`` equals
        ``reference``.
    """
    reference = np.asarray(reference, dtype=float)
    rows = np.asarray(rows, dtype=float)
    if rows.shape[-1] == 3:
        phi = reference[..., 2]
        c, s = np.cos(phi), np.sin(phi)
        dx, dy = rows[..., 0] - reference[..., 0], rows[..., 1] - reference[..., 1]
        return np.stack([c * dx + s * dy, c * dy - s * dx, rows[..., 2] - phi], axis=-1)
    E_ref, t_ref = _block(reference)
    E, t = _block(rows)
    Rt = np.swapaxes(E_ref, -1, -2) + np.eye(3)  # R_refᵀ
    E_rel = Rt @ (E - E_ref)  # R_refᵀ·R − I = R_refᵀ·(R − R_ref)
    t_rel = np.einsum("...ij,...j->...i", Rt, t - t_ref)
    return _rows_of(E_rel, t_rel)


def _rate_matrix(rows: np.ndarray) -> np.ndarray:
    """B (..., 3, 3): body angular velocity of Rz(φ)·Ry(β)·Rx(ψ) = B·(dψ, dβ, dφ)/dt."""
    psi, beta = rows[..., 3], rows[..., 4]
    cp, sp, cb, sb = np.cos(psi), np.sin(psi), np.cos(beta), np.sin(beta)
    B = np.zeros((*np.shape(psi), 3, 3))
    B[..., 0, 0] = 1.0
    B[..., 1, 1], B[..., 2, 1] = cp, -sp  # Rx(ψ)ᵀ·e_y
    B[..., 0, 2], B[..., 1, 2], B[..., 2, 2] = -sb, cb * sp, cb * cp  # Rx(ψ)ᵀ·Ry(β)ᵀ·e_z
    return B


def relative_rows_jacobian(reference: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """The derivative of :func:`relative_rows` with respect to ``rows``, block by block.

    Planar: blockdiag(Rz(−dφ_ref), 1), constant. Spatial: R_refᵀ on the translation, and
    B(ε')⁻¹·B(ε) on the angles, B the map from the angles' rates to the body angular
    velocity (which T(ε_ref)⁻¹ on the left leaves unchanged).

    Args:
        reference: Rows of the reference shape, (..., 3) or (..., 6).
        rows: Rows, broadcastable against ``reference``.

    Returns:
        Shape (..., k, k): entry [..., r, c] is d ε'[r] / d ε[c].
    """
    reference = np.asarray(reference, dtype=float)
    rows = np.asarray(rows, dtype=float)
    shape = np.broadcast_shapes(reference.shape, rows.shape)
    k = shape[-1]
    out = np.zeros((*shape, k))
    if k == 3:
        phi = np.broadcast_to(reference[..., 2], shape[:-1])
        c, s = np.cos(phi), np.sin(phi)
        out[..., 0, 0], out[..., 0, 1], out[..., 1, 0], out[..., 1, 1] = c, s, -s, c
        out[..., 2, 2] = 1.0
        return out
    E_ref, _ = _block(np.broadcast_to(reference, shape))
    out[..., :3, :3] = np.swapaxes(E_ref, -1, -2) + np.eye(3)
    rel = relative_rows(reference, rows)
    out[..., 3:, 3:] = np.linalg.solve(
        _rate_matrix(rel), _rate_matrix(np.broadcast_to(rows, shape))
    )
    return out


def _rotations_minus_identity(angles: np.ndarray) -> np.ndarray:
    """Rz(φ)·Ry(β)·Rx(ψ) − I (..., 3, 3) of angles (..., 3) = (φ, β, ψ).

    Each axis' R − I has cos − 1 = −2·sin²(a/2) on its diagonal and ±sin a off it, all
    three taken at once from those values; then (Rz − I)·(Ry − I) and the rest as products of
    the differences, so that small angles keep their relative precision.
    """
    lead = angles.shape[:-1]
    values = np.zeros((*lead, 10))
    half = np.sin(0.5 * angles)
    np.multiply(-2.0, half * half, out=values[..., 0:3])
    np.sin(angles, out=values[..., 3:6])
    np.negative(values[..., 3:6], out=values[..., 6:9])
    axes = values.take(_AXIS_TAKE, axis=-1).reshape(*lead, 3, 3, 3)
    z, y, x = axes[..., 0, :, :], axes[..., 1, :, :], axes[..., 2, :, :]
    zy = z + y + z @ y
    return zy + x + zy @ x
