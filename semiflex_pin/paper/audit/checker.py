"""The symbolic machinery of the audit: symbols, elementary matrices, the identity test.

:class:`Checker` builds the symbols and the elementary homogeneous matrices on a given sympy
module and decides whether an expression is identically zero (a Groebner-basis normal form
modulo ``sin(x)**2 + cos(x)**2 - 1``, cross-checked numerically); :func:`pretty` and
:func:`matrix_text` render ASCII transcriptions in the paper's notation.
"""

from __future__ import annotations

import functools
import random
import re
from collections.abc import Sequence
from types import ModuleType
from typing import Any

from semiflex_pin.exceptions import MissingDependencyError

__all__ = ["Checker", "matrix_text", "pretty", "require_sympy"]

_MISSING_SYMPY = "verify-paper needs sympy: pip install 'semiflex_pin[audit]'"


def require_sympy() -> ModuleType:
    """Import sympy.

    Returns:
        The sympy module.

    Raises:
        MissingDependencyError: If sympy is not installed.
    """
    try:
        import sympy
    except ImportError as exc:
        raise MissingDependencyError(_MISSING_SYMPY) from exc
    return sympy


# ---------------------------------------------------------------------------------------------
# Pretty printing of the ASCII transcriptions in the paper's notation.

_PRETTY: dict[str, str] = {
    "dz": "δz",
    "dpsi": "dψ",
    "dbeta": "dβ",
    "psi": "ψ",
    "phi": "φ",
    "cd1m2": "cd₁₋₂",
    "sd1m2": "sd₁₋₂",
}
for _s in ("", "1", "2", "i"):
    _PRETTY.update(
        {
            f"ca{_s}": f"cα{_s}",
            f"sa{_s}": f"sα{_s}",
            f"dx{_s}": f"δx{_s}",
            f"dy{_s}": f"δy{_s}",
            f"theta{_s}": f"θ{_s}",
            f"alpha{_s}": f"α{_s}",
            f"dphi{_s}": f"dφ{_s}",
        }
    )
_TOKEN = re.compile(r"[A-Za-z_][A-Za-z_0-9]*")


def pretty(text: str) -> str:
    """Render an ASCII (sympy-parsable) expression in the paper's notation.

    Args:
        text: Expression such as ``"cos(dphi)*cos(dbeta) - ca1*dx2"``.

    Returns:
        The same expression as ``"cos dφ·cos dβ - cα1·δx2"``.
    """
    text = text.replace("**2", "²").replace("**3", "³").replace("*", "·")
    text = _TOKEN.sub(lambda m: _PRETTY.get(m.group(0), m.group(0)), text)
    return re.sub(r"\b(cos|sin)\((\w+)\)", r"\1 \2", text)


def matrix_text(rows: Sequence[Sequence[str]]) -> str:
    """Render a matrix given as rows of ASCII expressions.

    Args:
        rows: Rows of element expressions.

    Returns:
        ``"[a, b; c, d]"`` in the paper's notation.
    """
    return "[" + "; ".join(", ".join(pretty(str(v)) for v in row) for row in rows) + "]"


# ---------------------------------------------------------------------------------------------
# Symbolic machinery.


class Checker:
    """Symbols, elementary matrices and the identity test, built on a given sympy module."""

    def __init__(self, sp: ModuleType) -> None:
        self.sp = sp
        sym = functools.partial(sp.symbols, real=True)
        # single link / single block
        self.theta, self.d, self.a, self.alpha = sym("theta d a alpha")
        self.psi, self.phi = sym("psi phi")
        self.dx, self.dy, self.dz = sym("dx dy dz")
        self.dpsi, self.dbeta, self.dphi = sym("dpsi dbeta dphi")
        # two links
        (self.th1, self.th2, self.dphi1, self.dphi2, self.al1, self.al2) = sym(
            "theta1 theta2 dphi1 dphi2 alpha1 alpha2"
        )
        self.a1, self.a2, self.d1, self.d2 = sym("a1 a2 d1 d2")
        self.dx1, self.dy1, self.dx2, self.dy2 = sym("dx1 dy1 dx2 dy2")
        self._rng = random.Random(20120202)

    # elementary matrices -----------------------------------------------------------------
    def rot_x(self, q: Any) -> Any:
        """Homogeneous right-handed rotation about x."""
        c, s = self.sp.cos(q), self.sp.sin(q)
        return self.sp.Matrix([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1]])

    def rot_y(self, q: Any) -> Any:
        """Homogeneous right-handed rotation about y (the standard one)."""
        c, s = self.sp.cos(q), self.sp.sin(q)
        return self.sp.Matrix([[c, 0, s, 0], [0, 1, 0, 0], [-s, 0, c, 0], [0, 0, 0, 1]])

    def rot_z(self, q: Any) -> Any:
        """Homogeneous right-handed rotation about z."""
        c, s = self.sp.cos(q), self.sp.sin(q)
        return self.sp.Matrix([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])

    def trans(self, x: Any, y: Any, z: Any) -> Any:
        """Homogeneous translation."""
        m = self.sp.eye(4)
        m[0, 3], m[1, 3], m[2, 3] = x, y, z
        return m

    def dh(self, theta: Any, d: Any, a: Any, alpha: Any) -> Any:
        """Standard DH matrix ``Rz(θ)·Tz(d)·Tx(a)·Rx(α)``."""
        return self.rot_z(theta) * self.trans(0, 0, d) * self.trans(a, 0, 0) * self.rot_x(alpha)

    # identity test -----------------------------------------------------------------------
    def is_zero(self, expr: Any) -> bool:
        """Decide symbolically whether ``expr`` is identically zero.

        After ``expand_trig`` and ``expand`` the expression is a polynomial in ``sin x``,
        ``cos x`` (x a symbol) and the other symbols; it is reduced modulo the Groebner basis
        ``{sin(x)**2 + cos(x)**2 - 1}``, whose normal form is zero iff ``expr`` is an identity.
        A numeric evaluation at random points must agree (internal cross-check).

        Args:
            expr: A sympy expression.

        Returns:
            True if ``expr`` is identically zero.

        Raises:
            RuntimeError: If the symbolic and numeric verdicts disagree (a bug).
        """
        sp = self.sp
        e = sp.expand(sp.expand_trig(sp.sympify(expr)))
        if e == 0:
            symbolic = True
        else:
            trig = e.atoms(sp.sin, sp.cos)
            args = sorted({f.args[0] for f in trig}, key=str)
            if not all(isinstance(x, sp.Symbol) for x in args):
                symbolic = sp.simplify(e) == 0
            else:
                s_vars = [sp.Dummy(f"S_{x}") for x in args]
                c_vars = [sp.Dummy(f"C_{x}") for x in args]
                repl = {}
                for x, s_, c_ in zip(args, s_vars, c_vars, strict=True):
                    repl[sp.sin(x)] = s_
                    repl[sp.cos(x)] = c_
                poly = e.xreplace(repl)
                others = sorted(poly.free_symbols - set(s_vars) - set(c_vars), key=str)
                basis = [s_**2 + c_**2 - 1 for s_, c_ in zip(s_vars, c_vars, strict=True)]
                _, rem = sp.reduced(poly, basis, *s_vars, *c_vars, *others, order="lex")
                symbolic = sp.expand(rem) == 0
        numeric = self._numerically_zero(e)
        if symbolic != numeric:
            raise RuntimeError(f"symbolic and numeric verdicts disagree on {expr}")
        return symbolic

    def _numerically_zero(self, e: Any) -> bool:
        """Evaluate ``e`` at three random points (60 digits) and test for zero."""
        syms = sorted(e.free_symbols, key=str)
        for _ in range(3):
            point = {s: self.sp.Rational(self._rng.randint(-3000, 3000), 1000) for s in syms}
            if abs(complex(e.xreplace(point).evalf(60))) > 1e-30:
                return False
        return True

    # derived-form rendering --------------------------------------------------------------
    def paper_form(self, expr: Any) -> str:
        """Render a two-link expression in the paper's abbreviations, grouped by c1c2, c1s2, ...

        Args:
            expr: Expression in θ1, θ2, dφ1, dφ2, α1, α2 and the lengths.

        Returns:
            The expression as a string in the paper's notation.
        """
        sp = self.sp
        names = {
            self.th1: ("c1", "s1"),
            self.th2: ("c2", "s2"),
            self.dphi1: ("cd1", "sd1"),
            self.dphi2: ("cd2", "sd2"),
            self.al1: ("ca1", "sa1"),
            self.al2: ("ca2", "sa2"),
        }
        abbr: dict[Any, Any] = {}
        for q, (cn, sn) in names.items():
            abbr[sp.cos(q)] = sp.Symbol(cn)
            abbr[sp.sin(q)] = sp.Symbol(sn)
        e = sp.expand(sp.expand_trig(expr)).xreplace(abbr)
        gens = [sp.Symbol(n) for n in ("c1", "s1", "c2", "s2")]
        poly = sp.Poly(e, *gens)
        order = [(1, 0, 1, 0), (1, 0, 0, 1), (0, 1, 1, 0), (0, 1, 0, 1)]
        order += [(1, 0, 0, 0), (0, 1, 0, 0), (0, 0, 1, 0), (0, 0, 0, 1), (0, 0, 0, 0)]
        terms = dict(poly.terms())
        parts: list[str] = []
        for monom in sorted(terms, key=lambda m: order.index(m) if m in order else 99):
            coeff = terms[monom]
            head = "*".join(str(g) for g, k in zip(gens, monom, strict=True) if k)
            if isinstance(coeff, sp.Add) and head:
                parts.append(f"{head}*({coeff})")
            else:
                parts.append(str(coeff * sp.Mul(*[g**k for g, k in zip(gens, monom, strict=True)])))
        text = " + ".join(parts) if parts else "0"
        return pretty(text.replace("+ -", "- "))
