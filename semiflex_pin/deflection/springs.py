"""The springs of the segmented model: each segment's block a linear spring on its strain."""

from __future__ import annotations

import numpy as np

__all__ = ["BlockSprings"]

# Spatial blocks (δx, δy, δz, dφ, dβ, dψ): the off-diagonal entries (row·6 + column) of the
# strain Jacobian, which half-angle (0: φ, 1: β, 2: ψ) and sign each takes, and those of
# the Hessian's geometric term, which force (0: F₃, 1: F₄, 2: F₅) and sign.
_OFF = np.array([3 * 6 + 4, 3 * 6 + 5, 4 * 6 + 3, 4 * 6 + 5, 5 * 6 + 3, 5 * 6 + 4])
_OFF_ANGLE = np.array([2, 1, 2, 0, 1, 0])
_OFF_SIGN = np.array([-1.0, -1.0, 1.0, 1.0, -1.0, -1.0])
_GEO = np.array([4 * 6 + 5, 5 * 6 + 4, 3 * 6 + 5, 5 * 6 + 3, 3 * 6 + 4, 4 * 6 + 3])
_GEO_FORCE = np.array([0, 0, 1, 1, 2, 2])
_GEO_SIGN = np.array([-1.0, -1.0, 1.0, 1.0, -1.0, -1.0])


class BlockSprings:
    """The elastic energy U = ½·Σ eᵀ·K·e of the segments and its derivatives.

    Attributes:
        shape: (m, k, b) of the block coordinates z.
        dofs: ``"planar"`` or ``"spatial"``.
        per_segment: (m·k, b, b) stiffness of each segment's block, link-major.
        matrix: (nz, nz) block-diagonal stiffness (the planar Hessian).
        blocks: Index arrays of each segment's (b, b) block in an (nz, nz) matrix.
    """

    def __init__(self, stiffness: np.ndarray, segments: int, dofs: str) -> None:
        """Springs of k segments per link.

        Args:
            stiffness: (m, b, b) stiffness of one segment's block per link, chain order.
            segments: k.
            dofs: ``"planar"`` or ``"spatial"``.
        """
        m, nb = stiffness.shape[0], stiffness.shape[1]
        k = segments
        self.shape = (m, k, nb)
        self.dofs = dofs
        self.per_segment = np.repeat(stiffness, k, axis=0)  # (m·k, b, b)
        self.matrix = np.zeros((m * k * nb, m * k * nb))
        for i in range(m):
            for s in range(k):
                a = (i * k + s) * nb
                self.matrix[a : a + nb, a : a + nb] = stiffness[i]
        self._identity = np.broadcast_to(np.eye(nb), (m * k, nb, nb)).copy()
        first_row = np.arange(m * k)[:, None, None] * nb
        self.blocks = (
            (first_row + np.arange(nb)[None, :, None]).repeat(nb, axis=2),
            (first_row + np.arange(nb)[None, None, :]).repeat(nb, axis=1),
        )

    def strain(self, z: np.ndarray) -> np.ndarray:
        """The strain measure of each segment's block, shape (m, k, b), chain order.

        Planar: the block's coordinates (δx, δy, dφ) themselves. Spatial: (δx, δy, δz) and
        the rotation vector of Rz(dφ)·Ry(dβ)·Rx(dψ) to second order (Baker–Campbell–
        Hausdorff), (dφ − dβ·dψ/2, dβ + dφ·dψ/2, dψ − dφ·dβ/2) about (z, y, x): the
        Euler angles alone would twist a rod bent in an oblique plane by dφ·dβ/2 per
        segment (a first-order error in k of the tip's rotation).

        Args:
            z: Segment coordinates, shape (m, k, b) or flat [m, rad].
        """
        Z = np.asarray(z, dtype=float)
        E = np.array(Z).reshape(self.shape)
        if self.dofs == "spatial":
            Z = Z.reshape(self.shape)
            phi, beta, psi = Z[..., 3], Z[..., 4], Z[..., 5]
            E[..., 3] -= 0.5 * beta * psi
            E[..., 4] += 0.5 * phi * psi
            E[..., 5] -= 0.5 * phi * beta
        return E

    def energy(self, z: np.ndarray) -> float:
        """Elastic energy ½·Σ eᵀ·K·e of the segments [J] (e: :meth:`strain`, K: stiffness)."""
        E = self.strain(z).reshape(-1, self.shape[2])
        return 0.5 * float(np.einsum("ni,nij,nj->", E, self.per_segment, E))

    def force(self, z: np.ndarray) -> np.ndarray:
        """Gradient ∂U/∂z (nz,) of :meth:`energy` at flat ``z`` alone [N, N·m].

        What :meth:`gradient_and_hessian` gives first, without the Hessian (cheaper on
        spatial arms).
        """
        if self.dofs == "planar":
            return self.matrix @ z
        J, F = self._strain_terms(z)
        return np.einsum("nji,nj->ni", J, F).ravel()

    def force_derivative(self, z: np.ndarray, d_stiffness: np.ndarray) -> np.ndarray:
        """∂(∂U/∂z)/∂p (nz,) at flat ``z`` for a change dK/dp of each link's block stiffness.

        U = ½·Σ eᵀ·K·e, so ∂U/∂z = Σ (∂e/∂z)ᵀ·K·e and its derivative w.r.t. a parameter p
        that changes K (not z) is Σ (∂e/∂z)ᵀ·(dK/dp)·e, one term per segment.

        Args:
            z: Virtual coordinates, flat (nz,) [m, rad].
            d_stiffness: (m, b, b) dK/dp of one segment's block per link, chain order.
        """
        m, k, nb = self.shape
        per_segment = np.repeat(np.asarray(d_stiffness, dtype=float), k, axis=0)
        E = self.strain(z).reshape(-1, nb)
        F = np.einsum("nij,nj->ni", per_segment, E)
        if self.dofs == "planar":
            return F.ravel()
        J, _ = self._strain_terms(z)
        return np.einsum("nji,nj->ni", J, F).ravel()

    def _strain_terms(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Spatial blocks: the strain Jacobian (m·k, 6, 6) and the forces K·e (m·k, 6)."""
        Z = z.reshape(-1, 6)
        E = self.strain(z).reshape(-1, 6)
        # d strain / d z per segment: the identity, and at (3, 4), (3, 5), (4, 3), (4, 5),
        # (5, 3), (5, 4) the halves of −ψ, −β, ψ, φ, −β, −φ (a sign is exact: one write)
        J = self._identity.copy()
        J.reshape(-1, 36)[:, _OFF] = (0.5 * Z[:, 3:])[:, _OFF_ANGLE] * _OFF_SIGN
        return J, np.einsum("nij,nj->ni", self.per_segment, E)

    def gradient_and_hessian(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Gradient (nz,) and Hessian (nz, nz) of :meth:`energy` at flat ``z``.

        U = ½·Σ eᵀ·K·e on the segments' strains e (:meth:`strain`): K·z and K for planar
        blocks; spatial blocks add the second-order terms of the rotation vector.

        Args:
            z: Virtual coordinates, flat (nz,) link, segment, joint of the block [m, rad].

        Returns:
            (∂U/∂z [N, N·m], ∂²U/∂z² [N/m, N, N·m/rad]); the planar Hessian is the model's
            own array (do not modify it).
        """
        if self.dofs == "planar":
            return self.matrix @ z, self.matrix
        J, F = self._strain_terms(z)
        H = J.transpose(0, 2, 1) @ self.per_segment @ J
        # (4, 5), (5, 4) −= F₃/2; (3, 5), (5, 3) += F₄/2; (3, 4), (4, 3) −= F₅/2 (a − b is
        # a + (−b) exactly; each entry once)
        H.reshape(-1, 36)[:, _GEO] += (0.5 * F[:, 3:])[:, _GEO_FORCE] * _GEO_SIGN
        tangent = np.zeros((z.size, z.size))
        tangent[self.blocks] = H
        return np.einsum("nji,nj->ni", J, F).ravel(), tangent
