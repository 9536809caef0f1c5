"""The program of a spatial chain: 3×3 rotations and 3-vectors, lowered to generated code."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .codegen import Block, Expr, In, fill_expr, sum_of
from .steps import Const, Prismatic, Revolute, Step

__all__ = ["Shift3", "SpatialOp", "lower_spatial", "spatial_ops"]


# ---------------------------------------------------------------------- spatial programs
# Spatial ops act on a rotation R (its columns r0, r1, r2) and a position p.
_AXIS_COLUMNS = {0: (1, 2), 1: (2, 0), 2: (0, 1)}


@dataclass(frozen=True, slots=True, eq=False)
class _AxisTurn:
    """Rotation about a coordinate axis by the input column ``src``: columns a, b of R turn."""

    a: int
    b: int
    src: int
    sign: float


@dataclass(frozen=True, slots=True, eq=False)
class _UnitTurn:
    """Rotation about a general unit axis by the input column ``src`` (Rodrigues).

    ``K`` is the axis's skew matrix (3, 3), ``K2`` = K·K: the rotation is I + K s + K2 (1 − c).
    """

    K: NDArray[np.float64]
    K2: NDArray[np.float64]
    src: int


@dataclass(frozen=True, slots=True, eq=False)
class _FixedRotation:
    """A fixed rotation: R ← R·R0, R0 a constant (3, 3) matrix."""

    R: NDArray[np.float64]


@dataclass(frozen=True, slots=True, eq=False)
class Shift3:
    """A translation p ← p + R·(t + Σ u·q), terms (u (3,), input column)."""

    t: NDArray[np.float64]
    terms: tuple[tuple[NDArray[np.float64], int], ...]


@dataclass(frozen=True, slots=True, eq=False)
class _LinearRotation:
    """The eq (19) rotation R ← R·(I + [[0, −dφ, dβ], [dφ, 0, −dψ], [−dβ, dψ, 0]]).

    ``srcs``: input columns of (dψ, dβ, dφ), -1 when absent.
    """

    srcs: tuple[int, int, int]


SpatialOp = _AxisTurn | _UnitTurn | _FixedRotation | Shift3 | _LinearRotation


def spatial_ops(
    steps: list[Step],
) -> tuple[NDArray[np.float64], NDArray[np.float64], list[SpatialOp]]:
    """Initial (R0, t0) and the remaining steps as spatial ops."""
    R0, t0 = np.eye(3), np.zeros(3)
    if steps and isinstance(steps[0], Const):
        R0, t0 = steps[0].R, steps[0].t
        steps = steps[1:]
    ops: list[SpatialOp] = []

    def shift(t: NDArray[np.float64], terms: tuple = ()) -> None:
        last = ops[-1] if ops else None
        if isinstance(last, Shift3):  # neighbouring shifts add up
            ops[-1] = Shift3(last.t + t, last.terms + terms)
        else:
            ops.append(Shift3(t, terms))

    for s in steps:
        if isinstance(s, Const):
            if (s.t != 0.0).any():
                shift(s.t.copy())
            if not (s.R == np.eye(3)).all():
                ops.append(_FixedRotation(s.R.copy()))
        elif isinstance(s, Revolute):
            hit = [a for a in range(3) if abs(abs(s.axis[a]) - 1.0) == 0.0]
            if hit:
                a, b = _AXIS_COLUMNS[hit[0]]
                ops.append(_AxisTurn(a, b, s.src, 1.0 if s.axis[hit[0]] > 0 else -1.0))
            else:
                u = s.axis
                K = np.array([[0.0, -u[2], u[1]], [u[2], 0.0, -u[0]], [-u[1], u[0], 0.0]])
                ops.append(_UnitTurn(K, K @ K, s.src))
        elif isinstance(s, Prismatic):
            shift(np.zeros(3), ((s.axis.copy(), s.src),))
        else:
            dx, dy, dz, dpsi, dbeta, dphi = s.srcs
            terms = tuple((np.eye(3)[c], src) for c, src in enumerate((dx, dy, dz)) if src >= 0)
            shift(np.zeros(3), terms)
            ops.append(_LinearRotation((dpsi, dbeta, dphi)))
    return R0, t0, ops


def _turn(op: _AxisTurn) -> list[Block]:
    """Columns a, b of R turn: x c + y s, y c − x s (s = −sin q about a negative axis)."""
    q = In(op.src)
    sine: Expr = ("sin", q)
    x, y = f"r{op.a}", f"r{op.b}"
    return [
        Block(("c", "s"), (("cos", q), ("neg", sine) if op.sign < 0 else sine)),
        Block(
            (x, y),
            (
                ("+", ("*", x, "c"), ("*", y, "s")),
                ("-", ("*", y, "c"), ("*", x, "s")),
            ),
        ),
    ]


def _first_turn(op: _AxisTurn, R0: NDArray[np.float64]) -> list[Block]:
    """:func:`_turn` of the start R0, by components: its zero entries left out, its ±1 kept.

    Columns a, b of R0 are constants: x·c + y·s and y·c − x·s per component, a term of a
    zero entry left out (the first joint of a chain on the identity makes the columns
    c, s, 0 and −s, c, 0: one negation, where the products and sums of every entry took
    14 operations), which changes only the sign of zeros (0·s is ±0 by the sign of s).
    Both variants read the ``vec`` node: a single call and a chunk still agree to the bit.
    """
    turn, columns = _turn(op)
    x, y = R0[:, op.a].tolist(), R0[:, op.b].tolist()

    def term(coef: float, name: str) -> Expr | None:
        return None if coef == 0.0 else name if coef == 1.0 else ("*", name, coef)

    def combine(first: Expr | None, second: Expr | None, op_: str) -> Expr:
        if first is None:
            return 0.0 if second is None else second if op_ == "+" else ("neg", second)
        return first if second is None else (op_, first, second)

    new_a = ("vec", *(combine(term(x[i], "c"), term(y[i], "s"), "+") for i in range(3)))
    new_b = ("vec", *(combine(term(y[i], "c"), term(x[i], "s"), "-") for i in range(3)))
    return [turn, Block(columns.targets, (new_a, new_b))]


def _unit_turn(op: _UnitTurn) -> list[Block]:
    """Rodrigues: R ← R·Q, Q_kj = (k = j) + K_kj s + K2_kj (1 − c), every term kept."""
    q = In(op.src)
    K, K2 = op.K.tolist(), op.K2.tolist()
    Q = {
        f"q{k}{j}": ("+", ("+", float(k == j), ("*", K[k][j], "s")), ("*", K2[k][j], "omc"))
        for k in range(3)
        for j in range(3)
    }
    columns = tuple(sum_of([("*", f"r{k}", f"q{k}{j}") for k in range(3)]) for j in range(3))
    return [
        Block(("c", "s"), (("cos", q), ("sin", q))),
        Block(("omc",), (("-", 1.0, "c"),)),
        Block(tuple(Q), tuple(Q.values())),
        Block(("r0", "r1", "r2"), columns),
    ]


def _fixed(op: _FixedRotation) -> list[Block]:
    """R ← R·R0: column j is Σ_k R_k·R0_kj over the non-zero entries, x·1 written x."""
    R0 = op.R.tolist()
    columns = [
        sum_of(
            [
                f"r{k}" if R0[k][j] == 1.0 else ("*", f"r{k}", R0[k][j])
                for k in range(3)
                if R0[k][j] != 0.0
            ]
        )
        for j in range(3)
    ]
    changed = [(f"r{j}", e) for j, e in enumerate(columns) if e != f"r{j}"]
    return [Block(tuple(t for t, _ in changed), tuple(e for _, e in changed))] if changed else []


def _shift(op: Shift3) -> list[Block]:
    """The shift p += R[:, comp]·(t + Σ u·q) per component of t and of u, zeros left out."""
    blocks: list[Block] = []
    for comp in range(3):
        t = float(op.t[comp])
        parts = tuple((float(u[comp]), src) for u, src in op.terms if u[comp] != 0.0)
        if parts:
            blocks.append(Block(("f",), (fill_expr(t, parts),)))
            blocks.append(Block(("p",), (("+", "p", ("*", f"r{comp}", "f")),)))
        elif t != 0.0:
            blocks.append(Block(("p",), (("+", "p", ("*", f"r{comp}", t)),)))
    return blocks


def _linear(op: _LinearRotation) -> list[Block]:
    """Eq (19): R ← R·(I + [[0, −dφ, dβ], [dφ, 0, −dψ], [−dβ, dψ, 0]]), absent terms left out."""
    spsi, sbeta, sphi = op.srcs
    new: list[Expr] = ["r0", "r1", "r2"]
    if sphi >= 0:
        new[0] = ("+", new[0], ("*", "r1", In(sphi)))
        new[1] = ("-", new[1], ("*", "r0", In(sphi)))
    if sbeta >= 0:
        new[0] = ("-", new[0], ("*", "r2", In(sbeta)))
        new[2] = ("+", new[2], ("*", "r0", In(sbeta)))
    if spsi >= 0:
        new[1] = ("+", new[1], ("*", "r2", In(spsi)))
        new[2] = ("-", new[2], ("*", "r1", In(spsi)))
    changed = [(f"r{j}", e) for j, e in enumerate(new) if e != f"r{j}"]
    return [Block(tuple(t for t, _ in changed), tuple(e for _, e in changed))] if changed else []


def lower_spatial(
    R0: NDArray[np.float64], t0: NDArray[np.float64], ops: Sequence[SpatialOp]
) -> tuple[dict[str, Any], list[Block]]:
    """The spatial program as blocks of :mod:`.codegen`: the one table of its arithmetic.

    Returns:
        The start values (the columns ``r0, r1, r2`` of R0 and ``p`` = t0, as float
        triples) and the blocks, which leave the pose in ``r0, r1, r2, p``.
    """
    start: dict[str, Any] = {f"r{j}": tuple(R0[:, j].tolist()) for j in range(3)}
    start["p"] = tuple(t0.tolist())
    blocks: list[Block] = []
    fresh = True  # R is still R0: known, entry by entry
    for op in ops:
        blocks += _lower_op(op, R0, fresh)
        fresh = fresh and isinstance(op, Shift3)
    return start, blocks


def _lower_op(op: SpatialOp, R0: NDArray[np.float64], fresh: bool) -> list[Block]:
    """The blocks of one op; ``fresh`` when R is still R0 (a first turn reads its entries)."""
    if isinstance(op, _AxisTurn):
        return _first_turn(op, R0) if fresh else _turn(op)
    if isinstance(op, _UnitTurn):
        return _unit_turn(op)
    if isinstance(op, _FixedRotation):
        return _fixed(op)
    if isinstance(op, Shift3):
        return _shift(op)
    return _linear(op)
