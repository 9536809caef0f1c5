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

import functools
import math
import struct
from collections.abc import Callable
from typing import Any

import numpy as np

from ..core.chain.codegen import compile_source
from ..exceptions import NonFiniteError

__all__ = ["LinkEnds", "link_end_rows", "relative_rows", "relative_rows_jacobian"]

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
    """:func:`link_end_rows` for one set of offsets d: one configuration on Python floats.

    At these sizes (m·k of 8 to 16 segments) the cost of numpy is its call count, so the
    rows are straight-line Python on floats, generated once for the offsets
    (:func:`_planar_source`, :func:`_spatial_source`; :attr:`source` holds it):

    - planar (rotations about z commute, angles add up): C_s moves the link end by
      c_s = (δx, δy) + (Rz(dφ) − I)·d_s, cos − 1 as −2·sin²(dφ/2) (its −2 taken by the
      offsets: exact, a power of two); the link's end is Σ_s Rz(before_s)·c_s, before_s
      the angles of the segments before s (numpy's cumulative sum less the segment's own
      angle), and dφ = Σ_s dφ_s, the sums in numpy's order (:func:`_sum_source`): the
      rows are the bits of the array formula;
    - spatial: each C_s as (E, t) = (R − I, t), R − I of Rz(dφ)·Ry(dβ)·Rx(dψ) from the
      axes' R − I (:func:`_rotation_lines`), t = δ + E·d_s; the link's product taken left
      to right as (E_a, t_a)·(E_b, t_b) = (E_a + E_b + E_a·E_b, t_a + t_b + E_a·t_b), and
      its angles from E as :class:`_BlockRows` takes them. Within round-off of the array
      formula (numpy's 3 × 3 products go through BLAS, which sums in its own order).

    A call writes no state: threads share the object without a lock. The pickled state is
    the offsets and the block size (the code is generated anew).

    Attributes:
        d: The offsets d_s, (m, k, 3) [m].
        blocks: b, 3 (planar) or 6 (spatial).
        source: The generated Python source (print it to debug it).
    """

    def __init__(self, d: np.ndarray, blocks: int) -> None:
        """The rows of z (m, k, b) with the offsets ``d`` (m, k, 3) [m], b = ``blocks``."""
        self.d = np.array(d, dtype=float)
        self.blocks = blocks
        self._prepare()

    def __getstate__(self) -> dict[str, object]:
        """The offsets and the block size (the code is generated anew)."""
        return {"d": self.d, "blocks": self.blocks}

    def __setstate__(self, state: dict[str, object]) -> None:
        """Restore from :meth:`__getstate__`."""
        self.__init__(state["d"], state["blocks"])  # type: ignore[misc]

    def _prepare(self) -> None:
        d = np.ascontiguousarray(self.d)
        self.source, self._rows = _generated(self.blocks, d.shape, d.tobytes())
        # z's floats from its buffer (an ndarray is one; numpy's stubs do not say so)
        size = d.shape[0] * d.shape[1] * self.blocks
        self._unpack: Callable[[Any], tuple[float, ...]] = struct.Struct(f"={size}d").unpack

    def rows(self, z: np.ndarray) -> np.ndarray:
        """The rows of z (m, k, b) (:func:`link_end_rows`), a new (m, 3) or (m, 6) array.

        NaN in z, or an infinite translation, gives non-finite rows (as numpy did).

        Raises:
            NonFiniteError: z has an infinite angle, or angles whose sum overflows
                (``math.sin`` refuses ±inf).
        """
        z = np.ascontiguousarray(z, dtype=float)
        try:
            rows: np.ndarray = self._rows(self._unpack(z))
        except ValueError:  # math.sin or math.cos of ±inf, the one failing call of the code
            bad = np.argwhere(np.isinf(z))
            got = "angles whose sum overflows"
            if bad.size:
                at = tuple(int(i) for i in bad[0])
                got = f"z{list(at)} = {z[at]}"
            raise NonFiniteError(f"the block coordinates z must be finite, got {got}") from None
        return rows


@functools.lru_cache(maxsize=32)
def _generated(
    blocks: int, shape: tuple[int, ...], offsets: bytes
) -> tuple[str, Callable[..., Any]]:
    """The source and the function of :meth:`LinkEnds.rows` for offsets d (their bytes).

    Cached: the models of one arm (other sections, materials, payloads, a pickled copy)
    share the offsets, and so the code (compiling takes 2-3 ms at m·k = 16, 70 ms at
    m·k = 128 spatial).
    """
    m, k = shape[0], shape[1]
    d: list[list[list[float]]] = np.frombuffer(offsets).reshape(shape).tolist()
    body = _planar_source(d) if blocks == 3 else _spatial_source(d)
    names = ", ".join(f"v{i}" for i in range(m * k * blocks))
    source = "\n".join(
        [
            "def rows(values, sin=sin, cos=cos, atan2=atan2, hypot=hypot):",
            *([f"    {names}, = values"] if names else []),  # no flexible link: no values
            *(f"    {line}" for line in body[:-1]),
            f"    return _ndarray({(m, blocks)}, _float, _bytearray(_pack({body[-1]})))",
        ]
    )
    namespace = {
        "_ndarray": np.ndarray,
        "_float": np.float64,
        "_bytearray": bytearray,
        "_pack": struct.Struct(f"={m * blocks}d").pack,
        "atan2": math.atan2,
        "hypot": math.hypot,
    }
    return source, compile_source("rows", source, namespace)


def _products(pairs: list[tuple[str, float]]) -> list[str]:
    """``name * constant`` as Python source for each pair, those of a zero constant left out.

    The constants are written bit for bit (repr round-trips). A term left out is a signed
    zero for finite values (x + ±0 is x unless x is a zero itself): the planar rows keep
    their bits (their sums start from 0.0), the spatial translations at most a zero's sign.
    """
    return [f"{name} * ({value!r})" for name, value in pairs if value != 0.0]


def _sum_of(first: str, terms: list[str]) -> str:
    """``first + terms[0] + …`` (left to right) as Python source."""
    return " + ".join([first, *terms])


def _planar_source(offsets: list[list[list[float]]]) -> list[str]:
    """The lines of the planar rows of :class:`LinkEnds`; the last is the rows, comma-separated.

    The inputs are v0, v1, … (z in C order); each segment's lines name its values by
    link i and segment s.
    """
    lines: list[str] = []
    rows: list[str] = []
    v = 0
    for i, link in enumerate(offsets):
        xs, ys, angles = [], [], []
        for s, (d0, d1, _) in enumerate(link):
            dx, dy, phi = f"v{v}", f"v{v + 1}", f"v{v + 2}"
            v += 3
            turned = phi if s == 0 else f"t{i}_{s - 1} + {phi}"  # −0.0 + a is a
            n = f"{i}_{s}"
            lines += [
                f"sa = sin({phi})",
                f"q = sin({phi} * 0.5)",
                "q = q * q",  # (1 − cos)/2
                f"cy = {_sum_of(dy, _products([('sa', d0), ('q', -2.0 * d1)]))}",
                f"cx = {_sum_of(dx, _products([('q', -2.0 * d0), ('sa', -d1)]))}",
                f"t{n} = {turned}",
                f"b = t{n} - {phi}",
                "sb = sin(b)",
                "cb = cos(b)",
                f"x{n} = cb * cx - sb * cy",
                f"y{n} = sb * cx + cb * cy",
            ]
            xs.append(f"x{n}")
            ys.append(f"y{n}")
            angles.append(phi)
        rows += [_sum_source(xs), _sum_source(ys), _sum_source(angles)]
    return [*lines, ", ".join(rows)]


def _sum_source(terms: list[str]) -> str:
    """Σ terms as Python source, in the order of numpy's ``np.add.reduce`` of an array.

    numpy adds 0.0 to the pairwise sum: below 8 terms one after the other (from 0.0);
    up to 128, eight running sums (every 8th term each) combined as ((r0 + r1) + (r2 +
    r3)) + ((r4 + r5) + (r6 + r7)), then the remainder one after the other; above 128,
    the two halves (the first a multiple of 8 long) summed so. Kept so that the planar
    rows keep the bits of the array formula (the numbers of earlier releases).
    """
    if len(terms) < 8:  # the pairwise sum starts from 0.0 already: it is not −0.0
        return _pairwise_source(terms)
    return f"(0.0 + {_pairwise_source(terms)})"


def _pairwise_source(terms: list[str]) -> str:
    """The pairwise sum of numpy over ``terms``, as Python source (:func:`_sum_source`)."""
    n = len(terms)
    if n < 8:
        return "(" + " + ".join(["0.0", *terms]) + ")"
    if n <= 128:
        end = n - n % 8
        r = ["(" + " + ".join(terms[j:end:8]) + ")" for j in range(8)]
        pairs = f"(({r[0]} + {r[1]}) + ({r[2]} + {r[3]})) + (({r[4]} + {r[5]}) + ({r[6]} + {r[7]}))"
        return "(" + " + ".join([f"({pairs})", *terms[end:]]) + ")"
    half = n // 2
    half -= half % 8
    return f"({_pairwise_source(terms[:half])} + {_pairwise_source(terms[half:])})"


def _spatial_source(offsets: list[list[list[float]]]) -> list[str]:
    """The lines of the spatial rows of :class:`LinkEnds`; the last is the rows, comma-separated.

    Per segment its (E, t) = (R − I, δ + E·d_s) in e00 … e22, tx, ty, tz; per link the
    product so far in p00 … p22, px, py, pz (the last product only the entries the rows
    read).
    """
    lines: list[str] = []
    rows: list[str] = []
    v = 0
    E = [f"e{r}{c}" for r in range(3) for c in range(3)]
    P = [f"p{r}{c}" for r in range(3) for c in range(3)]
    for link in offsets:
        for s, d in enumerate(link):
            dx, dy, dz, phi, beta, psi = (f"v{v + j}" for j in range(6))
            v += 6
            # the first segment's block is the product so far
            names, t = (P, "p") if s == 0 else (E, "t")
            lines += _rotation_lines(phi, beta, psi, names)
            for r, delta in enumerate((dx, dy, dz)):  # t = δ + E·d_s
                terms = _products([(names[3 * r + c], d[c]) for c in range(3)])
                moved = f" + ({' + '.join(terms)})" if terms else ""
                lines.append(f"{t}{'xyz'[r]} = {delta}{moved}")
            if s == 0:
                continue
            # (P + E + P·E, p + t + P·t), the last product only E00, E10, E20, E21, E22
            entries = [(r, c) for r in range(3) for c in range(3)]
            if s == len(link) - 1:
                entries = [(0, 0), (1, 0), (2, 0), (2, 1), (2, 2)]
            products = [
                f"p{r}{c} + e{r}{c} + ({' + '.join(f'p{r}{j} * e{j}{c}' for j in range(3))})"
                for r, c in entries
            ]
            translations = [
                f"p{x} + t{x} + ({' + '.join(f'p{r}{j} * t{a}' for j, a in enumerate('xyz'))})"
                for r, x in enumerate("xyz")
            ]
            targets = [f"p{r}{c}" for r, c in entries] + ["px", "py", "pz"]
            lines.append(f"{', '.join(targets)} = {', '.join(products + translations)}")
        rows.append(
            "px, py, pz, atan2(p21, 1.0 + p22), atan2(-p20, hypot(1.0 + p00, p10)), "
            "atan2(p10, 1.0 + p00)"
        )
        # the names are reused by the next link: its rows are read at once
        lines.append(f"r{len(rows) - 1} = {rows[-1]}")
        rows[-1] = f"*r{len(rows) - 1}"
    return [*lines, ", ".join(rows)]


def _rotation_lines(phi: str, beta: str, psi: str, E: list[str]) -> list[str]:
    """Lines setting E (9 names, row-major) to Rz(φ)·Ry(β)·Rx(ψ) − I.

    From the axes' R − I, cos − 1 = −2·sin²(a/2) on the diagonal and ±sin a off it:
    A = (Rz − I) + (Ry − I) + (Rz − I)·(Ry − I), then A + (Rx − I) + A·(Rx − I), each
    product written out without its zero terms, so that small angles keep their relative
    precision. A's rows are (cp + cb + cp·cb, −sp, sb + cp·sb), (sp + sp·cb, cp, sp·sb),
    (−sb, 0, cb).
    """
    return [
        f"sp = sin({phi})",
        f"sb = sin({beta})",
        f"ss = sin({psi})",
        f"cp = sin({phi} * 0.5)",
        f"cb = sin({beta} * 0.5)",
        f"cs = sin({psi} * 0.5)",
        "cp = cp * cp * -2.0",  # cos − 1
        "cb = cb * cb * -2.0",
        "cs = cs * cs * -2.0",
        "a01 = -sp",
        "a02 = sb + cp * sb",
        "a12 = sp * sb",
        f"{E[0]} = cp + cb + cp * cb",
        f"{E[1]} = a01 + (a01 * cs + a02 * ss)",
        f"{E[2]} = a02 + (a02 * cs - a01 * ss)",
        f"{E[3]} = sp + sp * cb",
        f"{E[4]} = cp + cs + (cp * cs + a12 * ss)",
        f"{E[5]} = a12 - ss + (a12 * cs - cp * ss)",
        f"{E[6]} = -sb",
        f"{E[7]} = ss + cb * ss",
        f"{E[8]} = cb + cs + cb * cs",
    ]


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
