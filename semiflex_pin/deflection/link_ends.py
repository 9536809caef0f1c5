"""The deflection rows of a segmented link: the transform from O_i^I to its deformed end."""

from __future__ import annotations

import numpy as np

__all__ = ["link_end_rows"]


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
    E, t = E[:, 0], t[:, 0]
    phi = np.arctan2(E[:, 1, 0], 1.0 + E[:, 0, 0])
    beta = np.arctan2(-E[:, 2, 0], np.hypot(1.0 + E[:, 0, 0], E[:, 1, 0]))
    psi = np.arctan2(E[:, 2, 1], 1.0 + E[:, 2, 2])
    return np.column_stack([t, psi, beta, phi])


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
