"""Straight-line Python generated from a chain's ops: one table, for floats and for arrays.

The planar and the spatial programs (:mod:`.planar`, :mod:`.spatial`) lower their ops into
:class:`Block` s, assignments of small expression trees. Two emitters print the blocks as
Python source, compiled once per program with :func:`compile_source`:

- :func:`scalar_source`: one configuration on Python floats, every op unrolled, every
  3-vector split into its three components, every value in a local, constants inlined
  (with only the simplifications that keep the bits);
- :func:`chunk_source`: a chunk of configurations on numpy arrays, one ufunc call per node
  of a tree, written into work buffers (``out=``).

Both evaluate each tree in the same order with the same real operations (no fused
multiply-add: numpy's ``multiply`` and ``add`` round like Python's ``*`` and ``+``), so a
single call and a chunk agree to the bit. A fix to an op lands in its lowering, once.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = [
    "VECTORS",
    "Block",
    "Expr",
    "Generated",
    "In",
    "chunk_source",
    "chunk_constants",
    "compile_source",
    "fill_expr",
    "scalar_source",
    "sum_of",
]


@dataclass(frozen=True, slots=True)
class In:
    """The input column ``src`` of the configuration(s): θ then the flattened deflection."""

    src: int


#: An expression: a value's name (str), an input column (:class:`In`), a constant (float),
#: or a node ``(op, *operands)`` with op one of ``+ - * neg sin cos``; or, as the whole
#: expression of a block's 3-vector, ``("vec", e0, e1, e2)``: its three components.
Expr = str | In | float | tuple[Any, ...]

#: Names of 3-vectors (the columns of a spatial rotation R and the position p); every other
#: name is one number per configuration.
VECTORS = frozenset({"r0", "r1", "r2", "p"})


@dataclass(frozen=True, slots=True)
class Block:
    """Assignments made together: every expression reads the values from before the block."""

    targets: tuple[str, ...]
    exprs: tuple[Expr, ...]


@dataclass(frozen=True)
class Generated:
    """A generated function and its source (print ``source`` to debug it).

    Attributes:
        name: The function's name.
        source: Its Python source.
        function: The compiled function.
        vectors: Work buffers of 3-vectors it needs (chunks only).
        numbers: Work buffers of numbers it needs (chunks only).
    """

    name: str
    source: str
    function: Callable[..., Any]
    vectors: int = 0
    numbers: int = 0


_BINARY = {"+": "add", "-": "subtract", "*": "multiply"}
_UNARY = {"neg": "negative", "sin": "sin", "cos": "cos"}


def _is_vector(e: Expr) -> bool:
    """Whether ``e`` is a 3-vector (reads a vector name)."""
    if isinstance(e, str):
        return e in VECTORS
    if isinstance(e, tuple):
        return e[0] == "vec" or any(_is_vector(a) for a in e[1:])
    return False


def _literal(x: float) -> str:
    """``x`` as Python source that reads back to the same bits (1e999 is inf)."""
    if math.isnan(x):
        return "(1e999 - 1e999)"
    text = repr(x) if math.isfinite(x) else repr(x).replace("inf", "1e999")
    return f"({text})" if math.copysign(1.0, x) < 0 else text


def _inputs(blocks: Iterable[Block]) -> list[int]:
    """The input columns the blocks read, sorted."""
    found: set[int] = set()

    def walk(e: Expr) -> None:
        if isinstance(e, In):
            found.add(e.src)
        elif isinstance(e, tuple):
            for a in e[1:]:
                walk(a)

    for block in blocks:
        for e in block.exprs:
            walk(e)
    return sorted(found)


def sum_of(terms: list[Expr]) -> Expr:
    """t0 + t1 + … from the left; 0.0 when there are none."""
    if not terms:
        return 0.0
    acc = terms[0]
    for t in terms[1:]:
        acc = ("+", acc, t)
    return acc


def fill_expr(c0: float, terms: Sequence[tuple[float, int]]) -> Expr:
    """c0 + Σ coef·q: the first term q + c0 (q·coef + c0), then + q (+ coef·q).

    A zero c0 is left out: q + 0.0 is q but for q = −0.0 (then +0.0), and a deflection
    column along a link's axis has no constant (the link length is on another axis).
    """
    acc: Expr = c0
    for i, (coef, src) in enumerate(terms):
        q = In(src)
        term: Expr = q if coef == 1.0 else ("*", q, coef)
        if i == 0:
            acc = term if c0 == 0.0 else ("+", term, c0)
        else:
            acc = ("+", acc, q if coef == 1.0 else ("*", coef, q))
    return acc


# ---------------------------------------------------------------------- Python floats
def scalar_source(
    name: str,
    blocks: Sequence[Block],
    start: Mapping[str, float | tuple[float, float, float]],
    outputs: Sequence[tuple[str, int] | float],
    qmap: Sequence[int] | None,
    length: int,
    template: str = "({})",
    guard: Sequence[int] | None = None,
    bound: float = 0.0,
) -> str:
    """Source of ``name(v)``: the blocks on one configuration of Python floats.

    Args:
        name: The function's name.
        blocks: The program.
        start: The constant values the names hold before the first block.
        outputs: What is returned: (name, component) pairs (component -1 for a number)
            and constants.
        qmap: Index in ``v`` of each input column; None: the column itself.
        length: ``len(v)``.
        template: The return expression, ``{}`` standing for the outputs separated by
            commas, four to a line (a pose's rows).
        guard: Input columns checked first: with any of them NaN or beyond ±``bound``, the
            function returns None, unless called with ``checked=False`` (an argument it
            takes whenever a guard is given, even an empty one). None: no guard.
        bound: The guard's bound.

    Returns:
        The source: ``v`` unpacked into locals ``v0, v1, …``, the guard, then one line per
        value.
    """
    # (name, component) -> a local's name, or a constant known when the code is generated
    cur: dict[tuple[str, int], str | float] = {}
    for key, value in start.items():
        if key in VECTORS:
            assert isinstance(value, tuple)
            for i in range(3):
                cur[key, i] = float(value[i])
        else:
            assert isinstance(value, float)
            cur[key, -1] = value
    where = list(range(length)) if qmap is None else list(qmap)
    local = {where[src]: f"v{where[src]}" for src in {*_inputs(blocks), *(guard or ())}}

    def render(e: Expr, comp: int) -> tuple[str, bool] | float:
        """Code of ``e`` and whether it is an operation; or its value, if known now."""
        if isinstance(e, str):
            value = cur[e, comp if e in VECTORS else -1]
            return value if isinstance(value, float) else (value, False)
        if isinstance(e, In):
            return local[where[e.src]], False
        if isinstance(e, float):
            return e
        if e[0] == "vec":
            return render(e[1 + comp], -1)
        e = _negated_term(e)
        args = [render(a, comp) for a in e[1:]]
        return _fold(e[0], args)

    lines = [f"def {name}(v):" if guard is None else f"def {name}(v, checked=True):"]
    names = [local.get(i, "_") for i in range(length)]
    if length:
        lines.append(f"    {', '.join(names)}{',' if length == 1 else ''} = v")
    if guard:  # chained float compares: no call, and False for NaN
        b = _literal(bound)
        tests = [f"-{b} <= {local[where[src]]} <= {b}" for src in guard]
        lines.append("    if checked and not (")
        lines += [f"        {t}{' and' if i < len(tests) - 1 else ''}" for i, t in enumerate(tests)]
        lines += ["    ):", "        return None"]
    for block in blocks:
        new: dict[tuple[str, int], str | float] = {}
        for target, e in zip(block.targets, block.exprs):
            for comp in (0, 1, 2) if target in VECTORS else (-1,):
                code = render(e, comp)
                if isinstance(code, float) or not code[1]:  # a constant, or another name
                    new[target, comp] = code if isinstance(code, float) else code[0]
                    continue
                stem = f"{target}{comp}" if comp >= 0 else target
                var = _free_name(stem, {*cur.values(), *new.values()})
                text = code[0][1:-1] if code[0].startswith("(") else code[0]
                lines.append(f"    {var} = {text}")
                new[target, comp] = var
        cur.update(new)
    flat = [_text(o if isinstance(o, float) else cur[o]) for o in outputs]
    rows = [", ".join(flat[i : i + 4]) for i in range(0, len(flat), 4)]
    items = "\n        " + ",\n        ".join(rows) + ",\n    " if len(rows) > 1 else rows[0]
    lines.append(f"    return {template.format(items)}")
    return "\n".join(lines) + "\n"


def _free_name(stem: str, taken: set[str | float]) -> str:
    """``stem_1``, ``stem_2``, …: the first not holding a value still to be read.

    Few locals (a small frame to set up and clear), each value assigned once per line.
    """
    k = 1
    while f"{stem}_{k}" in taken:
        k += 1
    return f"{stem}_{k}"


def _text(x: str | float) -> str:
    """A local's name, or a constant as a literal."""
    return _literal(x) if isinstance(x, float) else x


def _operand(x: tuple[str, bool] | float) -> str:
    return _literal(x) if isinstance(x, float) else x[0]


_PYTHON: dict[str, Callable[..., float]] = {
    "+": lambda a, b: a + b,
    "-": lambda a, b: a - b,
    "*": lambda a, b: a * b,
    "neg": lambda a: -a,
    "sin": math.sin,
    "cos": math.cos,
}


def _negated_term(e: tuple[Any, ...]) -> tuple[Any, ...]:
    """The sum a + y·(−1) as a − y, a − y·(−1) as a + y: the same bits (y·(−1) = −y)."""
    if e[0] in ("+", "-") and isinstance(e[2], tuple) and e[2][0] == "*":
        _, x, y = e[2]
        other = (
            y
            if isinstance(x, float) and x == -1.0
            else x
            if isinstance(y, float) and y == -1.0
            else None
        )
        if other is not None:
            return ("-" if e[0] == "+" else "+", e[1], other)
    return e


def _fold(op: str, args: list[tuple[str, bool] | float]) -> tuple[str, bool] | float:
    """The operation ``op`` on rendered operands, with only the exact simplifications.

    Constants are computed now, by the same Python arithmetic that would run later; 1·x and
    x·1 are x, x − 0 and x + (−0) are x, bit for bit (−0.0 included). Nothing else is
    simplified: 0·x is ±0 by the sign of x, and 0 + x turns a −0.0 into 0.0.
    """
    if all(isinstance(a, float) for a in args):
        return float(_PYTHON[op](*args))
    if op == "*":
        a, b = args
        if a == 1.0 and isinstance(a, float):
            return b
        if b == 1.0 and isinstance(b, float):
            return a
    elif op in "+-":
        a, b = args
        if (
            isinstance(b, float)
            and b == 0.0
            and math.copysign(1.0, b) == (1.0 if op == "-" else -1.0)
        ):
            return a
        if op == "+" and isinstance(a, float) and a == 0.0 and math.copysign(1.0, a) < 0:
            return b
    if op in _BINARY:
        return f"({_operand(args[0])} {op} {_operand(args[1])})", True
    if op == "neg":
        return f"(-{_operand(args[0])})", True
    return f"{op}({_operand(args[0])})", True


# ---------------------------------------------------------------------- numpy arrays
def chunk_source(
    name: str,
    blocks: Sequence[Block],
    start: Mapping[str, float | tuple[float, float, float]],
    outputs: Sequence[str],
) -> tuple[str, int, int]:
    """Source of ``name(col, V, S)``: the blocks on a chunk, in work buffers.

    ``col(src)`` gives an input column, shape (C,); ``V`` are (3, C) buffers for the
    3-vectors, ``S`` (C,) buffers for the numbers. Constants of ``start`` come from the
    namespace as ``K0, K1, …`` (see :func:`chunk_constants`). Every node writes into a
    buffer no value still to be read holds; a value that is another's (a name, an input
    column, a constant) is read where it is. A returned value may be a constant or an
    input column: the caller copies the values out before the next call.

    Returns:
        The source, and how many buffers of ``V`` and of ``S`` it uses.
    """
    writer = _ChunkWriter({key: f"K{i}" for i, key in enumerate(start)})  # until first set
    for block in blocks:
        writer.block(block)
    source = writer.source(name, _inputs(blocks), outputs)
    return source, writer.counts["V"], writer.counts["S"]


@dataclass(slots=True)
class _ChunkWriter:
    """The body of a :func:`chunk_source` function so far, and which buffer holds what."""

    owner: dict[str, str]  # name -> its buffer
    busy: set[str] = field(default_factory=set)  # temporaries and a block's new values
    counts: dict[str, int] = field(default_factory=lambda: {"V": 0, "S": 0})
    body: list[str] = field(default_factory=list)

    def take(self, kind: str) -> str:
        """A free buffer of ``kind`` (``V`` or ``S``), marked busy."""
        live = set(self.owner.values()) | self.busy
        i = 0
        while f"{kind}{i}" in live:
            i += 1
        self.counts[kind] = max(self.counts[kind], i + 1)
        buf = f"{kind}{i}"
        self.busy.add(buf)
        return buf

    def operand(self, e: Expr) -> tuple[str, str | None]:
        """The source of an operand, and the temporary buffer it holds (to free after use)."""
        if isinstance(e, str):
            return self.owner[e], None
        if isinstance(e, In):
            return f"q{e.src}", None
        if isinstance(e, float):
            return _literal(e), None
        buf = self.evaluate(e, None)
        return buf, buf

    def evaluate(self, e: tuple[Any, ...], out: str | None) -> str:
        """The ufunc call of node ``e`` into ``out`` (a new buffer if None); its buffer."""
        args = [self.operand(a) for a in e[1:]]
        for _, temp in args:
            if temp is not None:
                self.busy.discard(temp)  # its value is read by this call: the output may reuse it
        dest = out or self.take("V" if _is_vector(e) else "S")
        ufunc = _BINARY.get(e[0]) or _UNARY[e[0]]
        self.body.append(f"    _np.{ufunc}({', '.join(a for a, _ in args)}, out={dest})")
        return dest

    def components(self, e: tuple[Any, ...]) -> str:
        """A ``vec`` node: each component written into its row of a new vector buffer."""
        dest = self.take("V")
        for i, part in enumerate(e[1:]):
            if isinstance(part, tuple):
                self.evaluate(part, f"{dest}[{i}]")
            else:
                self.body.append(f"    _np.copyto({dest}[{i}], {self.operand(part)[0]})")
        return dest

    def block(self, block: Block) -> None:
        """The lines of one block: its values computed, then its targets rebound to them."""
        new: dict[str, str] = {}
        for target, e in zip(block.targets, block.exprs):
            kind = "V" if target in VECTORS else "S"
            if isinstance(e, tuple) and e[0] == "vec":
                new[target] = self.components(e)
            elif isinstance(e, tuple):
                new[target] = self.evaluate(e, self.take(kind))
            else:  # a name, an input or a constant: read where it is (never written)
                new[target] = self.operand(e)[0]
        self.owner.update(new)
        self.busy.clear()

    def source(self, name: str, inputs: Iterable[int], outputs: Sequence[str]) -> str:
        """The whole function: buffers unpacked, input columns read, the body, the return."""
        lines = [f"def {name}(col, V, S):"]
        for kind in ("V", "S"):
            if self.counts[kind]:
                names = ", ".join(f"{kind}{i}" for i in range(self.counts[kind]))
                lines.append(f"    {names}, *_ = {kind}")  # the work may hold more
        lines += [f"    q{src} = col({src})" for src in inputs]
        lines += self.body
        lines.append(f"    return ({', '.join(self.owner[o] for o in outputs)},)")
        return "\n".join(lines) + "\n"


def chunk_constants(
    start: Mapping[str, float | tuple[float, float, float]],
) -> dict[str, Any]:
    """The namespace constants ``K0, K1, …`` of :func:`chunk_source`: vectors as (3, 1)."""
    out: dict[str, Any] = {}
    for i, (key, value) in enumerate(start.items()):
        out[f"K{i}"] = np.array(value, dtype=float)[:, None] if key in VECTORS else value
    return out


def compile_source(name: str, source: str, namespace: Mapping[str, Any]) -> Callable[..., Any]:
    """Compile generated ``source`` and return its function ``name``.

    The code object's file name is ``<semiflex chain: name>``: a traceback through generated
    code names it, and :attr:`Generated.source` holds the lines.
    """
    scope: dict[str, Any] = {"__builtins__": {}, "_np": np, "sin": math.sin, "cos": math.cos}
    scope.update(namespace)
    exec(compile(source, f"<semiflex chain: {name}>", "exec"), scope)  # noqa: S102
    function: Callable[..., Any] = scope[name]
    return function
