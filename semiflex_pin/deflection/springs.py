"""The springs of the segmented model: each segment's block a linear spring on its strain."""

from __future__ import annotations

import numpy as np

__all__ = ["BlockSprings"]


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
        E = np.array(z, dtype=float).reshape(self.shape)
        if self.dofs == "spatial":
            phi, beta, psi = E[..., 3].copy(), E[..., 4].copy(), E[..., 5].copy()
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
        phi, beta, psi = Z[:, 3], Z[:, 4], Z[:, 5]
        J = np.zeros((Z.shape[0], 6, 6))  # d strain / d z per segment
        J[:, range(6), range(6)] = 1.0
        J[:, 3, 4], J[:, 3, 5] = -0.5 * psi, -0.5 * beta
        J[:, 4, 3], J[:, 4, 5] = 0.5 * psi, 0.5 * phi
        J[:, 5, 3], J[:, 5, 4] = -0.5 * beta, -0.5 * phi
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
        H[:, 4, 5] -= 0.5 * F[:, 3]
        H[:, 5, 4] -= 0.5 * F[:, 3]
        H[:, 3, 5] += 0.5 * F[:, 4]
        H[:, 5, 3] += 0.5 * F[:, 4]
        H[:, 3, 4] -= 0.5 * F[:, 5]
        H[:, 4, 3] -= 0.5 * F[:, 5]
        tangent = np.zeros((z.size, z.size))
        tangent[self.blocks] = H
        return np.einsum("nji,nj->ni", J, F).ravel(), tangent
