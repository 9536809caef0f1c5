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

from ..threads import new_lock

__all__ = ["LinkEnds", "link_end_rows", "relative_rows", "relative_rows_jacobian"]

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
    return LinkEnds(d, z.shape[2]).rows(z)


class LinkEnds:
    """:func:`link_end_rows` for one set of offsets d, with its work arrays made once.

    Planar (rotations about z commute, angles add up): C_s moves the link end by
    c_s = (δx, δy) + (Rz(dφ) − I)·d_s, cos − 1 as −2·sin²(dφ/2) (its −2 taken by the
    offsets: exact, a power of two); the product turns c_s by the angles before it, and
    the three sums are one reduction of an (m, 3, k) array. Spatial: the C_s are kept as
    (R − I, t) and multiplied in pairs, (E_a, t_a)·(E_b, t_b) = (E_a + E_b + E_a·E_b,
    t_a + t_b + E_a·t_b), all links and pairs at once, until one product per link is
    left (an odd count padded with the identity). Each operation writes into an array
    made once (the call count is the cost at these sizes); the arithmetic is the plain
    formula's, so the rows are its bits.

    The work arrays are used holding :attr:`lock` (threads may share the object); the
    pickled state is the offsets alone.

    Attributes:
        d: The offsets d_s, (m, k, 3) [m].
        blocks: b, 3 (planar) or 6 (spatial).
        lock: Held while the work arrays are in use.
    """

    def __init__(self, d: np.ndarray, blocks: int) -> None:
        """The rows of z (m, k, b) with the offsets ``d`` (m, k, 3) [m], b = ``blocks``."""
        self.d = np.array(d, dtype=float)
        self.blocks = blocks
        self._prepare()

    def __getstate__(self) -> dict[str, object]:
        """The offsets and the block size (the work arrays and the lock are made anew)."""
        return {"d": self.d, "blocks": self.blocks}

    def __setstate__(self, state: dict[str, object]) -> None:
        """Restore from :meth:`__getstate__`."""
        self.__init__(state["d"], state["blocks"])  # type: ignore[misc]

    def _prepare(self) -> None:
        self.lock = new_lock()
        m, k = self.d.shape[0], self.d.shape[1]
        self._z = np.empty((m, k, self.blocks))
        if self.blocks == 3:
            self._prepare_planar(m, k)
        else:
            self._prepare_spatial(m, k)

    def _prepare_planar(self, m: int, k: int) -> None:
        n = m * k
        d0, d1 = self.d[:, :, 0].ravel(), self.d[:, :, 1].ravel()
        # (s, sin²(φ/2), sin²(φ/2), s) · this = (s·d0, (cos − 1)·d0, (cos − 1)·d1, −s·d1)
        self._d4 = np.concatenate([d0, -2.0 * d0, -2.0 * d1, -d1])
        # the inputs (δy, δx, before, φ, φ/2, φ/2, φ), taken from z (φ for each of the last
        # five), and (−sin, cos, sin) of before, (s, sin(φ/2), sin(φ/2), s) as rows of n
        inputs = np.empty(7 * n)
        self._take = (np.arange(n)[None, :] * 3 + np.array([1, 0, 2, 2, 2, 2, 2])[:, None]).ravel()
        self._inputs, self._yx, self._halves = inputs, inputs[: 2 * n], inputs[4 * n : 6 * n]
        self._phi, self._before = inputs[3 * n : 4 * n].reshape(m, k), inputs[2 * n : 3 * n]
        self._angles = inputs[2 * n :]
        values = np.empty(7 * n)
        self._minus_sin, self._cos, self._sines = values[:n], values[n : 2 * n], values[2 * n :]
        self._squares = values[4 * n : 6 * n]
        self._sin_terms = values[3 * n :]
        self._sin_cos, self._cos_sin = (
            values[: 2 * n].reshape(2, m, k),
            values[n : 3 * n].reshape(2, m, k),
        )
        self._products = np.empty(4 * n)
        self._c = np.empty(2 * n)  # (cy, cx)
        self._cy, self._cx = self._c[:n].reshape(m, k), self._c[n:].reshape(m, k)
        self._r = np.empty((2, m, k))
        self._terms = np.empty((m, 3, k))
        self._xy, self._angle = self._terms.transpose(1, 0, 2)[:2], self._terms[:, 2]

    def _prepare_spatial(self, m: int, k: int) -> None:
        # slots s-major: segment s of link i at s·m + i, so that the pairs of each level are
        # every other block of m and a level's products fill the next one's first blocks;
        # a slot holds (R − I, t) as 12 values
        segments = np.arange(k)[:, None] + np.arange(m)[None, :] * k  # (s, i) → i·k + s
        angles = segments.ravel()[None, :] * 6 + np.array([3, 4, 5])[:, None]
        self._rotation_work = _RotationWork(angles)
        self._d_slots = self.d.transpose(1, 0, 2).reshape(k * m, 3).copy()
        self._delta = self._z.transpose(1, 0, 2)[:, :, :3]
        self._moved = np.empty((k * m, 3))  # E·d
        self._block_rows = _BlockRows(m)
        length = k + k % 2 if k > 1 else 1  # an odd count ends with the identity (zeros)
        X = np.zeros((length, m, 12)) if k > 1 else self._block_rows.blocks.reshape(1, m, 12)
        self._first = (_matrices(X[:k].reshape(k * m, 12)), X[:k, :, 9:])
        self._levels = []
        n = k
        while n > 1:
            half = (n + n % 2) // 2
            shape = (half + half % 2 if half > 1 else half, m, 12)
            X_next = np.zeros(shape) if half > 1 else self._block_rows.blocks.reshape(shape)
            Xa, Xb, Y = X[0::2], X[1::2], np.empty((half, m, 12))
            pair = (Xa, Xb, _matrices(Xa), _matrices(Xb), Xb[..., 9:])
            self._levels.append((*pair, X_next[:half], Y, _matrices(Y), Y[..., 9:]))
            X, n = X_next, half

    def rows(self, z: np.ndarray) -> np.ndarray:
        """The rows of z (m, k, b) (:func:`link_end_rows`), a new (m, 3) or (m, 6) array."""
        with self.lock:
            if self.blocks == 3:
                return self._planar(z)
            self._z[...] = z
            return self._spatial()

    def _planar(self, z: np.ndarray) -> np.ndarray:
        z.take(self._take, None, self._inputs, "clip")
        halves, before, phi, values, c = self._halves, self._before, self._phi, self._sines, self._c
        np.multiply(halves, 0.5, out=halves)
        _ACCUMULATE(phi, 1, out=before.reshape(phi.shape))
        np.subtract(before, phi.reshape(-1), out=before)
        np.sin(self._angles, out=values)  # sin of (before, φ, φ/2, φ/2, φ)
        np.cos(before, out=self._cos)
        np.negative(values[: before.size], out=self._minus_sin)
        np.multiply(self._squares, self._squares, out=self._squares)  # sin²(φ/2)
        products = np.multiply(self._sin_terms, self._d4, out=self._products)
        np.add(products[: c.size], self._yx, out=c)  # (δy + s·d0, δx + (cos − 1)·d0)
        c += products[c.size :]  # (cy, cx)
        np.multiply(self._cos_sin, self._cx, out=self._xy)  # (cos·cx, sin·cx)
        self._xy += np.multiply(self._sin_cos, self._cy, out=self._r)  # (−sin·cy, cos·cy)
        self._angle[...] = phi
        return _SUM(self._terms, 2)

    def _spatial(self) -> np.ndarray:
        E, t = self._first
        self._rotation_work.rotations(self._z, E)
        np.einsum("nij,nj->ni", E, self._d_slots, out=self._moved)
        np.add(self._delta, self._moved.reshape(t.shape), out=t)
        for Xa, Xb, Ea, Eb, tb, X_next, Y, product, moved in self._levels:
            np.add(Xa, Xb, out=X_next)  # (E_a + E_b, t_a + t_b)
            np.matmul(Ea, Eb, out=product)
            np.einsum("...ij,...j->...i", Ea, tb, out=moved)
            X_next += Y
        return self._block_rows.rows()


def _matrices(X: np.ndarray) -> np.ndarray:
    """The R − I (..., 3, 3) view of slots (..., 12) = (R − I row-major, t)."""
    return X[..., :9].reshape(*X.shape[:-1], 3, 3)


class _RotationWork:
    """Rz(φ)·Ry(β)·Rx(ψ) − I of angles taken from a flat array, with work arrays made once.

    Each axis' R − I has cos − 1 = −2·sin²(a/2) on its diagonal and ±sin a off it, all
    three taken at once from those values; then (Rz − I)·(Ry − I) and the rest as products
    of the differences, so that small angles keep their relative precision. The values are
    kept as rows of one quantity each (every numpy call on contiguous data).
    """

    def __init__(self, take: np.ndarray) -> None:
        """Work arrays for the angles ``source.flat[take]``, ``take`` (3, n): (φ, β, ψ) rows."""
        n = take.shape[1]
        self._take = np.concatenate([take.ravel(), take.ravel()])  # halves' slots, angles
        self._angles = np.empty(6 * n)
        self._halves = self._angles[: 3 * n]
        # sin²(a/2), sin a, cos a − 1, −sin a (rows of n for φ, β, ψ each), 0
        values = np.zeros(12 * n + 1)
        self._values, self._squares = values, values[: 3 * n]
        self._sines, self._signed = values[: 6 * n], values[6 * n : 12 * n]
        self._factors = np.repeat([-2.0, -1.0], 3 * n)
        # each entry of _AXIS_TAKE (value kind·3 + angle, 9 the zero) → its first slot's index
        kind, angle = np.divmod(np.minimum(_AXIS_TAKE, 8).reshape(3, 9), 3)
        start = np.array([6 * n, 3 * n, 9 * n])[kind] + angle * n  # cos − 1, sin, −sin
        at = np.where(_AXIS_TAKE.reshape(3, 9) == 9, 12 * n, start)
        slot = np.arange(n)[None, :, None]
        self._axes_take = (at[:, None, :] + np.where(at[:, None, :] == 12 * n, 0, slot)).ravel()
        self._axes = np.empty((3, n, 3, 3))
        self._axes_flat = self._axes.reshape(-1)
        self._z, self._y, self._x = self._axes
        self._zy = np.empty((n, 3, 3))
        self._product = np.empty((n, 3, 3))

    def rotations(self, source: np.ndarray, out: np.ndarray) -> np.ndarray:
        """R − I (n, 3, 3) of the angles in ``source`` into ``out``."""
        zy, product = self._zy, self._product
        source.take(self._take, None, self._angles, "clip")
        np.multiply(self._halves, 0.5, out=self._halves)
        np.sin(self._angles, out=self._sines)
        np.multiply(self._squares, self._squares, out=self._squares)
        np.multiply(self._sines, self._factors, out=self._signed)  # cos − 1, −sin
        self._values.take(self._axes_take, None, self._axes_flat, "clip")
        np.add(self._z, self._y, out=zy)
        zy += np.matmul(self._z, self._y, out=product)
        np.add(zy, self._x, out=out)
        out += np.matmul(zy, self._x, out=product)
        return out


class _BlockRows:
    """Spatial rows (δx, δy, δz, dψ, dβ, dφ) of n blocks (R − I, t), work arrays made once.

    ψ = atan2(E₂₁, 1 + E₂₂), β = atan2(−E₂₀, hypot(1 + E₀₀, E₁₀)), φ = atan2(E₁₀, 1 + E₀₀),
    E = R − I: the three at once from rows of one value each.

    Attributes:
        blocks: (n, 12) the blocks, R − I row-major and t (written by the caller).
    """

    def __init__(self, n: int) -> None:
        """Work arrays for n blocks."""
        # blocks (12·n), then rows of n: 1 + E₂₂, hypot, 1 + E₀₀, E₂₁, −E₂₀, E₁₀; ψ, β, φ
        work = np.empty(21 * n)
        self._work, self.blocks = work, work[: 12 * n].reshape(n, 12)
        slot = np.arange(n)[None, :] * 12
        self._take = (slot + np.array([8, 0, 0, 7, 6, 3])[:, None]).ravel()
        self._values = work[12 * n : 18 * n]
        self._ones, self._minus = work[12 * n : 15 * n], work[16 * n : 17 * n]
        self._hypot, self._c00, self._e10 = (work[i * n : (i + 1) * n] for i in (13, 14, 17))
        self._numerators, self._denominators = work[15 * n : 18 * n], work[12 * n : 15 * n]
        self._angles = work[18 * n :]
        rows = np.arange(n)[:, None]
        self._out = np.concatenate(
            [rows * 12 + np.arange(9, 12)[None, :], 18 * n + np.arange(3)[None, :] * n + rows],
            axis=1,
        ).ravel()
        self._shape = (n, 6)

    def rows(self) -> np.ndarray:
        """The rows of :attr:`blocks`, a new (n, 6) array."""
        self._work.take(self._take, None, self._values, "clip")
        np.add(self._ones, 1.0, out=self._ones)
        np.negative(self._minus, out=self._minus)
        np.hypot(self._c00, self._e10, out=self._hypot)
        np.arctan2(self._numerators, self._denominators, out=self._angles)
        return self._work.take(self._out, None, None, "clip").reshape(self._shape)


def _rows_of(E: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Spatial rows (δx, δy, δz, dψ, dβ, dφ) of blocks (R − I, t), shapes (..., 3, 3), (..., 3)."""
    lead = t.shape[:-1]
    work = _BlockRows(int(np.prod(lead, dtype=int)))
    work.blocks[:, :9] = E.reshape(-1, 9)
    work.blocks[:, 9:] = t.reshape(-1, 3)
    return work.rows().reshape(*lead, 6)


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
    """Rz(φ)·Ry(β)·Rx(ψ) − I (..., 3, 3) of angles (..., 3) = (φ, β, ψ) (:class:`_RotationWork`)."""
    lead = angles.shape[:-1]
    n = int(np.prod(lead, dtype=int))
    take = np.arange(n)[None, :] * 3 + np.arange(3)[:, None]
    out = np.empty((n, 3, 3))
    return _RotationWork(take).rotations(angles, out).reshape(*lead, 3, 3)
