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
        phi = z[:, :, 2]
        s, cm1 = np.sin(phi), -2.0 * np.sin(0.5 * phi) ** 2
        cx = z[:, :, 0] + cm1 * d[:, :, 0] - s * d[:, :, 1]
        cy = z[:, :, 1] + s * d[:, :, 0] + cm1 * d[:, :, 1]
        before = np.cumsum(phi, axis=1) - phi
        sb, cb = np.sin(before), np.cos(before)
        return np.stack(
            [(cb * cx - sb * cy).sum(axis=1), (sb * cx + cb * cy).sum(axis=1), phi.sum(axis=1)],
            axis=1,
        )
    return _spatial_rows(z, d)


def _spatial_rows(z: np.ndarray, d: np.ndarray) -> np.ndarray:
    """(δx, δy, δz, dψ, dβ, dφ) of Π_s C_s per link (see :func:`link_end_rows`).

    ``z`` (m, k, 6), ``d`` (m, k, 3). The C_s are kept as (R − I, t) and multiplied in
    pairs, (E_a, t_a)·(E_b, t_b) = (E_a + E_b + E_a·E_b, t_a + t_b + E_a·t_b), all links
    and pairs at once, until one product per link is left.
    """
    E = _rotation_minus_identity(z[..., 3], z[..., 4], z[..., 5])  # (m, k, 3, 3)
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
    phi = np.arctan2(E[..., 1, 0], 1.0 + E[..., 0, 0])
    beta = np.arctan2(-E[..., 2, 0], np.hypot(1.0 + E[..., 0, 0], E[..., 1, 0]))
    psi = np.arctan2(E[..., 2, 1], 1.0 + E[..., 2, 2])
    return np.concatenate([t, np.stack([psi, beta, phi], axis=-1)], axis=-1)


def _block(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(R − I, t) of spatial rows (..., 6)."""
    return _rotation_minus_identity(rows[..., 5], rows[..., 4], rows[..., 3]), rows[..., :3]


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


def _rotation_minus_identity(phi: np.ndarray, beta: np.ndarray, psi: np.ndarray) -> np.ndarray:
    """Rz(φ)·Ry(β)·Rx(ψ) − I for arrays of angles, accurate to rounding relative to them."""
    z = _axis_rotation_minus_identity(phi, 2)
    y = _axis_rotation_minus_identity(beta, 1)
    x = _axis_rotation_minus_identity(psi, 0)
    zy = z + y + z @ y
    return zy + x + zy @ x


def _axis_rotation_minus_identity(angle: np.ndarray, axis: int) -> np.ndarray:
    s, cm1 = np.sin(angle), -2.0 * np.sin(0.5 * angle) ** 2
    a, b = (axis + 1) % 3, (axis + 2) % 3
    E = np.zeros((*np.shape(angle), 3, 3))
    E[..., a, a] = E[..., b, b] = cm1
    E[..., b, a] = s
    E[..., a, b] = -s
    return E
