"""The springs of the segmented model: each segment's block a linear spring on its strain."""

from __future__ import annotations

import numpy as np

from ..threads import new_lock

__all__ = ["BlockSprings"]

# Spatial blocks (δx, δy, δz, dφ, dβ, dψ): the entries (row·6 + column) of the Hessian's
# geometric term, which force (0: F₃, 1: F₄, 2: F₅) and sign each takes.
_GEO = np.array([4 * 6 + 5, 5 * 6 + 4, 3 * 6 + 5, 5 * 6 + 3, 3 * 6 + 4, 4 * 6 + 3])
_GEO_FORCE = np.array([0, 0, 1, 1, 2, 2])
_GEO_SIGN = np.array([-1.0, -1.0, 1.0, 1.0, -1.0, -1.0])

# Spatial blocks in flat work arrays, one row of n = m·k values per quantity (each numpy
# call on contiguous data). The input rows taken from z: the angles of the signed halves
# −ψ/2, ψ/2, −β/2, φ/2, −φ/2 (the strain Jacobian's off-diagonal entries; the last three
# the factors of the strain's second-order terms), the angles those factors multiply
# (ψ, ψ, β), the first-order terms (φ, β, ψ), and (δx, δy, δz):
# e₃ = dφ + (−β/2)·ψ, e₄ = dβ + (φ/2)·ψ, e₅ = dψ + (−φ/2)·β (a − b·c is a + (−b)·c
# exactly; −(a/2) is (−½)·a exactly).
_INPUT_ANGLES = np.array([5, 5, 4, 3, 3, 5, 5, 4, 3, 4, 5, 0, 1, 2])
_HALF_SIGNS = np.array([-0.5, 0.5, -0.5, 0.5, -0.5])
_HALF_OF = {(3, 4): 0, (4, 3): 1, (3, 5): 2, (5, 3): 2, (4, 5): 3, (5, 4): 4}  # J entry: half
# the geometric term's factors from F (row·6 + column of F per entry of _GEO) and signs
_GEO_TAKE = 3 + _GEO_FORCE
_GEO_HALVES = 0.5 * _GEO_SIGN


class BlockSprings:
    """The elastic energy U = ½·Σ eᵀ·K·e of the segments and its derivatives.

    Spatial blocks are evaluated in work arrays made once, all segments in each numpy call
    (the call count is the cost at these sizes), with the plain formulas' arithmetic, so
    the results are their bits; the work arrays are used holding :attr:`lock` (threads may
    share the object), and the pickled state is the stiffness alone.

    Attributes:
        shape: (m, k, b) of the block coordinates z.
        dofs: ``"planar"`` or ``"spatial"``.
        per_segment: (m·k, b, b) stiffness of each segment's block, link-major.
        matrix: (nz, nz) block-diagonal stiffness (the planar Hessian).
        lock: Held while the work arrays are in use.
    """

    def __init__(self, stiffness: np.ndarray, segments: int, dofs: str) -> None:
        """Springs of k segments per link.

        Args:
            stiffness: (m, b, b) stiffness of one segment's block per link, chain order.
            segments: k.
            dofs: ``"planar"`` or ``"spatial"``.
        """
        self._stiffness = np.array(stiffness, dtype=float)
        m, nb = self._stiffness.shape[0], self._stiffness.shape[1]
        k = segments
        self.shape = (m, k, nb)
        self.dofs = dofs
        self.per_segment = np.repeat(self._stiffness, k, axis=0)  # (m·k, b, b)
        n, nz = m * k, m * k * nb
        self.matrix = np.zeros((nz, nz))
        _diagonal_blocks(self.matrix, n, nb)[...] = self.per_segment
        self.lock = new_lock()
        if dofs == "spatial":
            self._prepare_spatial(n, nz)

    def _prepare_spatial(self, n: int, nz: int) -> None:
        """The flat work arrays and their index arrays (see the module's constants)."""
        rows = np.arange(n)
        # the work array: input rows (14·n), signed halves (5·n), 1, 0, products (3·n),
        # rotation strains (3·n)
        work = np.zeros(25 * n + 2)
        one, zero = 19 * n, 19 * n + 1
        work[one] = 1.0
        self._input = work[: 14 * n]
        self._input_take = (rows[None, :] * 6 + _INPUT_ANGLES[:, None]).ravel()
        self._halves = work[14 * n : 19 * n]
        self._half_signs = np.repeat(_HALF_SIGNS, n)
        self._turned = work[: 5 * n]  # the halves' angles
        self._factors, self._by = work[16 * n : 19 * n], work[5 * n : 8 * n]
        self._products = work[19 * n + 2 : 22 * n + 2]
        self._first = work[8 * n : 11 * n]
        self._rotation = work[22 * n + 2 :]
        self._work = work
        entry = np.where(np.eye(6) == 1.0, one, zero)
        J_take = np.repeat(entry[None], n, axis=0)
        for (r, c), h in _HALF_OF.items():
            J_take[:, r, c] = 14 * n + h * n + rows
        self._J_take = J_take.ravel()
        E_take = np.empty((n, 6), dtype=int)
        E_take[:, :3] = 11 * n + np.arange(3)[None, :] * n + rows[:, None]
        E_take[:, 3:] = 22 * n + 2 + np.arange(3)[None, :] * n + rows[:, None]
        self._E_take = E_take.ravel()
        self._E = np.empty((n, 6))  # the strain e
        self._J = np.empty((n, 6, 6))
        self._E_flat, self._J_flat = self._E.reshape(-1), self._J.reshape(-1)
        self._Jt = self._J.transpose(0, 2, 1)
        self._F = np.empty((n, 6))
        self._JtK = np.empty((n, 6, 6))
        self._H = np.empty((n, 6, 6))
        self._geometric_take = (rows[:, None] * 6 + _GEO_TAKE[None, :]).ravel()
        self._geometric_signs = np.tile(_GEO_HALVES, n)
        self._geometric = np.empty(6 * n)
        row, column = np.divmod(_GEO, 6)
        at = (rows[:, None] * 6 + row) * nz + rows[:, None] * 6 + column
        self._geometric_at = at.ravel()
        self._tangent = np.zeros((nz, nz))
        self._tangent_flat = self._tangent.reshape(-1)
        self._tangent_blocks = _diagonal_blocks(self._tangent, n, 6)

    def __getstate__(self) -> dict[str, object]:
        """The stiffness, segments and dofs (the work arrays and the lock are made anew)."""
        return {"stiffness": self._stiffness, "segments": self.shape[1], "dofs": self.dofs}

    def __setstate__(self, state: dict[str, object]) -> None:
        """Restore from :meth:`__getstate__`."""
        self.__init__(state["stiffness"], state["segments"], state["dofs"])  # type: ignore[misc]

    def _spatial_terms(self, z: np.ndarray) -> None:
        """Spatial blocks: the strain Jacobian into ``_J`` (m·k, 6, 6), the strain into ``_E``.

        d strain / d z per segment: the identity, and at (3, 4), (3, 5), (4, 3), (4, 5),
        (5, 3), (5, 4) the halves of −ψ, −β, ψ, φ, −β, −φ. Called holding :attr:`lock`.
        """
        z.take(self._input_take, None, self._input, "clip")
        np.multiply(self._turned, self._half_signs, out=self._halves)
        self._work.take(self._J_take, None, self._J_flat, "clip")
        np.multiply(self._factors, self._by, out=self._products)
        np.add(self._first, self._products, out=self._rotation)
        self._work.take(self._E_take, None, self._E_flat, "clip")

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
        if self.dofs == "planar":
            return np.array(Z).reshape(self.shape)
        with self.lock:
            self._spatial_terms(Z)
            return self._E.reshape(self.shape).copy()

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
        with self.lock:
            self._spatial_terms(z)
            F = np.einsum("nij,nj->ni", self.per_segment, self._E, out=self._F)
            return np.einsum("nji,nj->ni", self._J, F).ravel()

    def force_derivative(self, z: np.ndarray, d_stiffness: np.ndarray) -> np.ndarray:
        """∂(∂U/∂z)/∂p (nz,) at flat ``z`` for a change dK/dp of each link's block stiffness.

        U = ½·Σ eᵀ·K·e, so ∂U/∂z = Σ (∂e/∂z)ᵀ·K·e and its derivative w.r.t. a parameter p
        that changes K (not z) is Σ (∂e/∂z)ᵀ·(dK/dp)·e, one term per segment.

        Args:
            z: Virtual coordinates, flat (nz,) [m, rad].
            d_stiffness: (m, b, b) dK/dp of one segment's block per link, chain order.
        """
        k, nb = self.shape[1], self.shape[2]
        per_segment = np.repeat(np.asarray(d_stiffness, dtype=float), k, axis=0)
        if self.dofs == "planar":
            return np.einsum("nij,nj->ni", per_segment, self.strain(z).reshape(-1, nb)).ravel()
        with self.lock:
            self._spatial_terms(z)
            F = np.einsum("nij,nj->ni", per_segment, self._E, out=self._F)
            return np.einsum("nji,nj->ni", self._J, F).ravel()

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
        with self.lock:
            self._spatial_terms(z)
            J, H, geometric = self._J, self._H, self._geometric
            F = np.einsum("nij,nj->ni", self.per_segment, self._E, out=self._F)
            np.matmul(np.matmul(self._Jt, self.per_segment, out=self._JtK), J, out=H)
            self._tangent_blocks[...] = H
            # (4, 5), (5, 4) −= F₃/2; (3, 5), (5, 3) += F₄/2; (3, 4), (4, 3) −= F₅/2 (a − b
            # is a + (−b) exactly, (b/2)·(−1) is b·(−½); each entry once)
            F.take(self._geometric_take, None, geometric, "clip")
            np.multiply(geometric, self._geometric_signs, out=geometric)
            self._tangent_flat[self._geometric_at] += geometric
            return np.einsum("nji,nj->ni", J, F).ravel(), self._tangent.copy()


def _diagonal_blocks(matrix: np.ndarray, n: int, b: int) -> np.ndarray:
    """The n diagonal (b, b) blocks of a C-ordered (n·b, n·b) ``matrix``, a (n, b, b) view."""
    step = matrix.strides[1]
    return np.lib.stride_tricks.as_strided(
        matrix, (n, b, b), (b * (n * b + 1) * step, n * b * step, step), writeable=True
    )
