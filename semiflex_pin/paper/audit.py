"""Symbolic audit of the paper's printed equations (Jweeg & Al-Khafaji 2012) against sympy.

Each printed matrix or closed form is transcribed as printed (errors included) and compared
with the product of elementary matrices that it claims to be. The verdict is symbolic: the
difference is passed through ``expand_trig`` and ``expand`` and then reduced modulo
``sin(x)**2 + cos(x)**2 - 1`` for every angle ``x`` (a Groebner-basis normal form, which is zero
exactly when the difference is an identity). A numeric evaluation at random points is only a
cross-check, and ``simplify`` only shortens the difference shown in the notes. sympy is an
optional dependency (``pip install 'semiflex_pin[audit]'``).

Notation of the printed and derived strings (the paper's): ``c1 = cos θ1``, ``s1 = sin θ1``,
``cd1 = cos dφ1``, ``sd1 = sin dφ1``, ``cα1 = cos α1``, ``sα1 = sin α1``,
``c12 = cos(θ1 + θ2)``, ``cd12 = cos(dφ1 + dφ2)``, ``cd₁₋₂ = cos(dφ1 - dφ2)`` (same for s).
Matrices are written row by row, rows separated by ``;``.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import random
import re
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from types import ModuleType
from typing import Any, NamedTuple

from semiflex_pin.exceptions import MissingDependencyError

__all__ = ["AuditEntry", "errata_markdown", "format_table", "run_audit", "to_json"]

_MISSING_SYMPY = "verify-paper needs sympy: pip install 'semiflex_pin[audit]'"
_TRANSPOSED = (
    "printed matrix is the transpose of the right-handed rotation about y (the signs of the "
    "sines are swapped)"
)


@dataclass(frozen=True)
class AuditEntry:
    """The verdict on one printed quantity of the paper.

    Attributes:
        equation: Equation number as printed, e.g. ``"35"``.
        quantity: What is checked, e.g. ``"o_x"``, ``"b22"`` or ``"Rot(y, dβ)"``.
        matches: Whether the printed form equals the derivation identically.
        printed: The printed form, transcribed as printed (errors included).
        derived: The derived form (a corrected expression where ``matches`` is False).
        note: In plain words, what is wrong (or a remark on how the print was read).
    """

    equation: str
    quantity: str
    matches: bool
    printed: str
    derived: str
    note: str


def _require_sympy() -> ModuleType:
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


def _pretty(text: str) -> str:
    """Render an ASCII (sympy-parsable) expression in the paper's notation.

    Args:
        text: Expression such as ``"cos(dphi)*cos(dbeta) - ca1*dx2"``.

    Returns:
        The same expression as ``"cos dφ·cos dβ - cα1·δx2"``.
    """
    text = text.replace("**2", "²").replace("**3", "³").replace("*", "·")
    text = _TOKEN.sub(lambda m: _PRETTY.get(m.group(0), m.group(0)), text)
    return re.sub(r"\b(cos|sin)\((\w+)\)", r"\1 \2", text)


def _matrix_text(rows: Sequence[Sequence[str]]) -> str:
    """Render a matrix given as rows of ASCII expressions.

    Args:
        rows: Rows of element expressions.

    Returns:
        ``"[a, b; c, d]"`` in the paper's notation.
    """
    return "[" + "; ".join(", ".join(_pretty(str(v)) for v in row) for row in rows) + "]"


# ---------------------------------------------------------------------------------------------
# Symbolic machinery.


class _Checker:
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
        return _pretty(text.replace("+ -", "- "))


# ---------------------------------------------------------------------------------------------
# Transcriptions, as printed (errors included), in sympy syntax. Abbreviations as in the module
# docstring: ca1 = cos α1, sd1 = sin dφ1, dx2 = δx2, cd1m2 = cos(dφ1 - dφ2), ...


class _Form(NamedTuple):
    """One printed scalar closed form of the two-link equations.

    Attributes:
        equation: Equation number.
        quantity: n_x, o_y, p_x, ...
        printed: Transcription of the print.
        corrected: Minimal correction of the print (verified), where it is wrong.
        compact: A compact correct form to show as the derivation (verified).
        note: What is wrong, in plain words.
    """

    equation: str
    quantity: str
    printed: str
    corrected: str | None = None
    compact: str | None = None
    note: str = ""


# eq (15) and (18): the elements of the rotation part, a11 ... c33 (A11 ... C33 in eq 18).
_EQ15 = {
    "11": "cos(dphi)*cos(dbeta)",
    "21": "sin(dphi)*cos(dbeta)",
    "31": "-sin(dbeta)",
    "12": "cos(dphi)*sin(dbeta)*sin(dpsi) - sin(dphi)*cos(dpsi)",
    "22": "sin(dphi)*sin(dbeta)*sin(dpsi) + cos(dphi)*cos(dbeta)",
    "32": "cos(dbeta)*sin(dpsi)",
    "13": "cos(dphi)*sin(dbeta)*cos(dpsi) + sin(dphi)*sin(dpsi)",
    "23": "sin(dphi)*sin(dbeta)*cos(dpsi) - cos(dphi)*sin(dpsi)",
    "33": "cos(dbeta)*cos(dpsi)",
}
_EQ15_B22 = "sin(dphi)*sin(dbeta)*sin(dpsi) + cos(dphi)*cos(dpsi)"

# eq (29): the printed list, in printed order, as (label of the element, printed label, form).
_EQ29 = [
    ("T11", "T11", "ci*cdi - cai*si*sdi"),
    ("T21", "T21", "si*cdi + sdi*cai*ci"),
    ("T12", "T12", "-ci*sdi - cai*si*cdi"),
    ("T22", "T22", "-si*sdi + ci*cdi*cai"),
    ("T32", "T32", "sai*cdi"),
    ("T13", "T33", "sai*si"),
    ("T23", "T23", "-sai*ci"),
    ("T33", "T33", "cai"),
    ("T14", "T14", "ci*(dxi + ai) - cai*si*dyi"),
    ("T24", "T24", "si*(dxi + ai) + dyi*cai*ci"),
    ("T34", "T34", "sai*dyi + di"),
]

_EQ32_43 = [
    _Form(
        "32",
        "n_x",
        "c1*c2*(cd1*cd2 - sd1*sd2*ca2) - c1*s2*(cd1*ca2*sd2 + sd1*cd2)"
        " + s1*s2*(ca1*ca2*sd1*sd2 - ca1*cd1*cd2) - c2*s1*(cd2*sd1*ca1 + ca1*cd1*ca2*sd2)"
        " + s1*sa1*sa2*sd2",
    ),
    _Form(
        "33",
        "n_y",
        "c1*c2*(cd2*sd1*ca1 + ca1*cd1*ca2*sd2) - s1*s2*(sd1*cd2 + cd1*ca2*sd2)"
        " + c2*s1*(cd1*cd2 - sd1*sd2*ca2) + c1*s2*(cd2*cd1*ca1 - sd1*ca1*sd2*ca2)"
        " - c1*(sa1*sd2*sa2)",
    ),
    _Form(
        "34",
        "n_z",
        "c2*(sa1*sd1*cd2 + sa1*cd1*ca2*sd2) + s2*(sa1*cd1*cd2 - sa1*sd1*sd2*ca2) + ca1*sd2*sa2",
    ),
    _Form(
        "35",
        "o_x",
        "s1*s2*(ca1*sd1*ca2*cd2 + ca1*cd1*sd2) - c1*c2*(cd1*sd2 + sd1*cd2*ca2)"
        " + c1*s2*(sd1*sd2 - cd1*ca2*cd2) + s1*c2*(ca1*cd1*cd2 - ca1*sd1*sd2*ca2)"
        " + s1*sa1*sa2*cd2",
        corrected="s1*s2*(ca1*sd1*ca2*cd2 + ca1*cd1*sd2) - c1*c2*(cd1*sd2 + sd1*cd2*ca2)"
        " + c1*s2*(sd1*sd2 - cd1*ca2*cd2) - s1*c2*(ca1*cd1*ca2*cd2 - ca1*sd1*sd2)"
        " + s1*sa1*sa2*cd2",
        note="the s1c2 bracket is wrong: printed + s1c2[cα1cd1cd2 - cα1sd1sd2cα2], derivation "
        "gives - s1c2[cα1cd1cα2cd2 - cα1sd1sd2] (opposite sign, and cα2 belongs to the cd1cd2 "
        "term); at α = 0 the print gives + s1c2·cd12 instead of - s1c2·cd12",
    ),
    _Form(
        "36",
        "o_y",
        "c1*c2*(cd1*ca1*cd2*ca2 - sd1*ca1*sd2) - s1*c2*(sd1*cd2*ca2 + cd1*sd2)"
        " - c1*s2*(cd1*ca1*sd2 + sd1*ca1*ca2*cd2) + s1*s2*(sd1*sd2 - cd1*ca2*cd2)"
        " - c1*(sa1*sa2*cd2)",
    ),
    _Form(
        "37",
        "o_z",
        "c2*(sa1*cd2*ca2 - sa1*sd1*sd2) + s2*(sa1*cd1*sd2 - sa1*sd1*ca2*cd2) + ca1*sa2*cd2",
        corrected="c2*(sa1*cd1*cd2*ca2 - sa1*sd1*sd2) - s2*(sa1*cd1*sd2 + sa1*sd1*ca2*cd2)"
        " + ca1*sa2*cd2",
        note="two errors: the first term of the c2 bracket lacks cd1 (printed sα1cd2cα2, "
        "derivation sα1cd1cd2cα2), and the first term of the s2 bracket has the wrong sign "
        "(printed + sα1cd1sd2, derivation - sα1cd1sd2)",
    ),
    _Form(
        "38",
        "t_x",
        "c1*s2*cd1*sa2 - s1*s2*ca1*sd1*sa2 + c1*c2*sd1*sa2 + s1*c2*ca1*cd1*sa2 + s1*sa1*ca2",
    ),
    _Form(
        "39",
        "t_y",
        "s1*s2*cd1*sa2 + c1*s2*sd1*ca1*sa2 + s1*c2*sd1*sa2 - c1*c2*cd1*ca1*sa2 - c1*sa1*ca2",
    ),
    _Form("40", "t_z", "s2*sa1*sd1*sa2 - c2*sa1*cd1*sa2 + ca1*ca2"),
    _Form(
        "41",
        "p_x",
        "c1*c2*(cd1*(dx2 + a2) - sd1*dy2*ca2) - c1*s2*(cd1*ca2*dy2 + sd1*(dx2 + a2))"
        " - s1*c2*(ca1*sd1*(dx2 + a2) + ca1*cd1*dy2*ca2)"
        " + s1*s2*(ca1*sd1*ca2*dy2 - ca1*cd1*(dx2 + a2))"
        " + sa1*s1*sa2*dy2 + sa1*s1*d2 + c1*(dx1 + a1) - ca1*s1*dy1",
    ),
    _Form(
        "42",
        "p_y",
        "s1*c2*(cd1*(dx2 + a2) - sd1*dy2*ca2) - s1*s2*(sd1*(dx2 + a2) + cd1*ca2*dy2)"
        " + c1*c2*(sd1*ca1*(dx2 + a2) + cd1*ca1*dy2*ca2)"
        " + c1*s2*(cd1*ca1*(dx2 + a2) - sd1*ca1*ca2*dy2)"
        " + c1*(ca1*dy1 - sa1*sa2*dy2 - sa1*d2) + s1*(dx1 + a1)",
        note="the print has 'ca1', 'ca2', 'sa1', 'sa2' for cα1, cα2, sα1, sα2 (read so)",
    ),
    _Form(
        "43",
        "p_z",
        "c2*(sa1*sd1*(dx2 + a2) + sa1*cd1*dy2*ca2) + s2*(sa1*cd1*(dx2 + a2) - sa1*sd1*ca2*dy2)"
        " + ca1*sa2*dy2 + ca1*d2 + sa1*dy1 + d1",
    ),
]

_MID = "theta1 + theta2 + dphi1"
_EQ44_55 = [
    _Form("44", "n_x", "c12*cd12 - s12*sd12"),
    _Form(
        "45",
        "n_y",
        "c1*c2*sd12 + s1*s2*sd1m2 + c2*s1*cd1m2 + c1*s2*cd12",
        corrected="c1*c2*sd12 - s1*s2*sd12 + c2*s1*cd12 + c1*s2*cd12",
        note="printed + s1s2·sd₁₋₂ and c2s1·cd₁₋₂; derivation gives - s1s2·sd12 and c2s1·cd12, "
        "i.e. n_y = sin(θ1 + θ2 + dφ1 + dφ2) = s12·cd12 + c12·sd12 (eq 33 at α = 0 is right; "
        "the reduction is wrong)",
    ),
    _Form("46", "n_z", "0"),
    _Form(
        "47",
        "o_x",
        "s1*s2*sd1m2 - c1*c2*sd12 - c1*s2*cd1m2 - s1*c2*cd12",
        corrected="s1*s2*sd12 - c1*c2*sd12 - c1*s2*cd12 - s1*c2*cd12",
        note="printed s1s2·sd₁₋₂ and c1s2·cd₁₋₂; derivation gives s1s2·sd12 and c1s2·cd12, "
        "i.e. o_x = -sin(θ1 + θ2 + dφ1 + dφ2)",
    ),
    _Form(
        "48",
        "o_y",
        "c12*cd12 - s12*sd1m2",
        corrected="c12*cd12 - s12*sd12",
        note="printed s12·sd₁₋₂; derivation gives s12·sd12, i.e. o_y = cos(θ1 + θ2 + dφ1 + dφ2) "
        "(the print also has a stray closing bracket)",
    ),
    _Form("49", "o_z", "0"),
    _Form("50", "t_x", "0"),
    _Form("51", "t_y", "0"),
    _Form("52", "t_z", "1"),
    _Form(
        "53",
        "p_x",
        "c1*c2*(cd1*(dx2 + a2) - sd1*dy2) - c1*s2*(cd1*dy2 + sd1*(dx2 + a2))"
        " - s1*c2*(sd1*(dx2 + a2) + cd1*dy2) + s1*s2*(sd1*dy2 - cd1*(dx2 + a2))"
        " + c1*(dx1 + a1) - s1*dy1",
        compact=f"c1*(a1 + dx1) - s1*dy1 + cos({_MID})*(a2 + dx2) - sin({_MID})*dy2",
    ),
    _Form(
        "54",
        "p_y",
        "s1*c2*(cd1*(dx2 + a2) - sd1*dy2) - s1*s2*(sd1*(dx2 + a2) + cd1*dy2)"
        " + c1*c2*(sd1*(dx2 + a2) + cd1*dy2) + c1*s2*(cd1*(dx2 + a2) - sd1*dy2)"
        " + c1*dy1 + s1*(dx1 + a1)",
        compact=f"s1*(a1 + dx1) + c1*dy1 + sin({_MID})*(a2 + dx2) + cos({_MID})*dy2",
    ),
    _Form("55", "p_z", "0"),
]

_EQ56 = (
    "c12 = cos(θ1 + θ2), s12 = sin(θ1 + θ2), cd12 = cos(dφ1 + dφ2), sd12 = sin(dφ1 + dφ2), "
    "cd₁₋₂ = cos(dφ1 - dφ2), sd₁₋₂ = sin(dφ1 - dφ2)"
)

_EQ57_58 = [
    _Form(
        "57",
        "p_x",
        "c1*c2*((dx2 + a2) - dphi1*dy2) - c1*s2*(dy2 + dphi1*(dx2 + a2))"
        " - s1*c2*(dphi1*(dx2 + a2) + dy2) + s1*s2*(dphi1*dy2 - (dx2 + a2))"
        " + c1*(dx1 + a1) - s1*dy1",
        compact="c1*(a1 + dx1) - s1*dy1 + (c12 - dphi1*s12)*(a2 + dx2) - (s12 + dphi1*c12)*dy2",
    ),
    _Form(
        "58",
        "p_y",
        "s1*c2*((dx2 + a2) - dphi1*dy2) - s1*s2*(dphi1*(dx2 + a2) + dy2)"
        " + c1*c2*(dphi1*(dx2 + a2) + dy2) + c1*s2*((dx2 + a2) - dphi1*dy2)"
        " + c1*dy1 + s1*(dx1 + a1)",
        compact="s1*(a1 + dx1) + c1*dy1 + (s12 + dphi1*c12)*(a2 + dx2) + (c12 - dphi1*s12)*dy2",
    ),
]


# ---------------------------------------------------------------------------------------------
# The audit.


class _Audit:
    """Collects the entries; one method per group of equations."""

    def __init__(self, sp: ModuleType) -> None:
        self.sp = sp
        self.k = _Checker(sp)
        self.entries: list[AuditEntry] = []

    # helpers -----------------------------------------------------------------------------
    def parse(self, text: str, names: dict[str, Any]) -> Any:
        """Parse an ASCII transcription with the given local names."""
        return self.sp.sympify(text, locals=names)

    def diff_text(self, printed: Any, derived: Any) -> str:
        """Short simplified form of ``printed - derived`` for the note (empty if long)."""
        sp = self.sp
        d = sp.simplify(sp.expand(sp.expand_trig(printed - derived)))
        text = _pretty(str(sp.factor(d)))
        return f"printed - derived = {text}" if len(text) <= 140 else ""

    def add_scalar(
        self,
        equation: str,
        quantity: str,
        printed_text: str,
        derived: Any,
        names: dict[str, Any],
        *,
        compact: str | None = None,
        corrected: str | None = None,
        note_bad: str = "",
        note_ok: str = "",
        render: Callable[[Any], str] | None = None,
    ) -> None:
        """Compare one printed scalar with its derivation and record the entry.

        Args:
            equation: Equation number.
            quantity: Quantity name.
            printed_text: Transcription of the printed form (sympy syntax).
            derived: The derived sympy expression.
            names: Local names for parsing the transcriptions.
            compact: Compact correct form, shown as the derivation (verified).
            corrected: Minimal correction of the print, shown as the derivation when the print
                does not match (verified).
            note_bad: What is wrong, if the print does not match.
            note_ok: Remark kept if the print matches.
            render: Renders ``derived`` when no hand-written form is given.

        Raises:
            RuntimeError: If a hand-written form does not equal the derivation (a bug).
        """
        printed = self.parse(printed_text, names)
        for text in (compact, corrected):
            if text is not None and not self.k.is_zero(self.parse(text, names) - derived):
                raise RuntimeError(f"eq {equation} {quantity}: hand-written form {text} is wrong")
        matches = self.k.is_zero(printed - derived)
        if not matches and corrected is not None:
            shown = _pretty(corrected)
        elif compact is not None:
            shown = _pretty(compact)
        else:
            shown = render(derived) if render else _pretty(str(derived))
        if matches:
            note = note_ok
        else:
            note = note_bad or "the printed form differs from the derivation"
            extra = self.diff_text(printed, derived)
            if extra:
                note = f"{note}; {extra}"
        self.entries.append(
            AuditEntry(equation, quantity, matches, _pretty(printed_text), shown, note)
        )

    def add_matrix(
        self,
        equation: str,
        quantity: str,
        printed_rows: Sequence[Sequence[str]],
        derived: Any,
        names: dict[str, Any],
        *,
        note_bad: str = "",
        note_ok: str = "",
    ) -> None:
        """Compare a printed matrix with its derivation element by element.

        Args:
            equation: Equation number.
            quantity: Quantity name.
            printed_rows: Transcription, row by row.
            derived: Derived sympy matrix.
            names: Local names for parsing.
            note_bad: What is wrong, if the print does not match.
            note_ok: Remark kept if the print matches.
        """
        sp = self.sp
        printed = sp.Matrix([[self.parse(v, names) for v in row] for row in printed_rows])
        wrong = [
            (i, j)
            for i in range(derived.rows)
            for j in range(derived.cols)
            if not self.k.is_zero(printed[i, j] - derived[i, j])
        ]
        note = note_ok
        if wrong:
            where = ", ".join(
                f"({i + 1},{j + 1}) printed {_pretty(str(printed_rows[i][j]))}, "
                f"derived {_pretty(str(derived[i, j]))}"
                for i, j in wrong
            )
            note = (f"{note_bad}; " if note_bad else "") + f"differing elements: {where}"
        derived_rows = [[str(v) for v in derived.row(i)] for i in range(derived.rows)]
        self.entries.append(
            AuditEntry(
                equation,
                quantity,
                not wrong,
                _matrix_text(printed_rows),
                _matrix_text(derived_rows),
                note,
            )
        )

    def add_fixed(
        self, equation: str, quantity: str, matches: bool, printed: str, derived: str, note: str
    ) -> None:
        """Record an entry decided by reading the print (layout, labels, definitions)."""
        self.entries.append(AuditEntry(equation, quantity, matches, printed, derived, note))

    # groups ------------------------------------------------------------------------------
    def rotations(self) -> None:
        """Eq (3)-(5): the elementary rotations of a rigid body."""
        k = self.k
        names = {"psi": k.psi, "phi": k.phi, "theta": k.theta}
        r3 = [["1", "0", "0"], ["0", "cos(psi)", "-sin(psi)"], ["0", "sin(psi)", "cos(psi)"]]
        r4 = [["cos(phi)", "0", "-sin(phi)"], ["0", "1", "0"], ["sin(phi)", "0", "cos(phi)"]]
        r5 = [
            ["cos(theta)", "-sin(theta)", "0"],
            ["sin(theta)", "cos(theta)", "0"],
            ["0", "0", "1"],
        ]
        self.add_matrix("3", "R(ψ) about x", r3, k.rot_x(k.psi)[:3, :3], names)
        self.add_matrix(
            "4", "R(φ) about y", r4, k.rot_y(k.phi)[:3, :3], names, note_bad=_TRANSPOSED
        )
        self.add_matrix("5", "R(θ) about z", r5, k.rot_z(k.theta)[:3, :3], names)

    def dh(self) -> None:
        """Eq (10): the DH matrix."""
        k = self.k
        names = {"theta": k.theta, "d": k.d, "a": k.a, "alpha": k.alpha}
        rows = [
            ["cos(theta)", "-sin(theta)*cos(alpha)", "sin(theta)*sin(alpha)", "a*cos(theta)"],
            ["sin(theta)", "cos(theta)*cos(alpha)", "-cos(theta)*sin(alpha)", "a*sin(theta)"],
            ["0", "sin(alpha)", "cos(alpha)", "d"],
            ["0", "0", "0", "1"],
        ]
        derived = k.dh(k.theta, k.d, k.a, k.alpha)
        self.add_matrix("10", "A = Rz(θ)·Tz(d)·Tx(a)·Rx(α)", rows, derived, names)

    def block_rotations(self) -> None:
        """Eq (12)-(14): the elementary rotations of the deflection block."""
        k = self.k
        names = {"dpsi": k.dpsi, "dbeta": k.dbeta, "dphi": k.dphi}
        last = ["0", "0", "0", "1"]
        r12 = [["1", "0", "0", "0"], ["0", "cos(dpsi)", "-sin(dpsi)", "0"]]
        r12 += [["0", "sin(dpsi)", "cos(dpsi)", "0"], last]
        r13 = [["cos(dbeta)", "0", "-sin(dbeta)", "0"], ["0", "1", "0", "0"]]
        r13 += [["sin(dbeta)", "0", "cos(dbeta)", "0"], last]
        r14 = [["cos(dphi)", "-sin(dphi)", "0", "0"], ["sin(dphi)", "cos(dphi)", "0", "0"]]
        r14 += [["0", "0", "1", "0"], last]
        self.add_matrix("12", "Rot(x, dψ)", r12, k.rot_x(k.dpsi), names)
        note13 = (
            f"{_TRANSPOSED}; the paper's own eq 15 (a31 = -sin dβ) and eq 19 use the standard one"
        )
        self.add_matrix("13", "Rot(y, dβ)", r13, k.rot_y(k.dbeta), names, note_bad=note13)
        self.add_matrix("14", "Rot(z, dφ)", r14, k.rot_z(k.dphi), names)

    def spatial_block(self) -> None:
        """Eq (15), (18), (19): the spatial deflection block, exact and linearised."""
        sp, k = self.sp, self.k
        params = [k.dx, k.dy, k.dz, k.dpsi, k.dbeta, k.dphi]
        names = {str(q): q for q in params}
        rot = k.rot_z(k.dphi) * k.rot_y(k.dbeta) * k.rot_x(k.dpsi)
        full = k.trans(k.dx, k.dy, k.dz) * rot
        letter = {"1": "a", "2": "b", "3": "c"}
        b22 = "printed b22 has cos dφ·cos dβ; derivation gives cos dφ·cos dψ"
        for ij, text in _EQ15.items():
            i, j = int(ij[0]) - 1, int(ij[1]) - 1
            self.add_scalar(
                "15",
                f"{letter[ij[1]]}{ij}",
                text,
                rot[i, j],
                names,
                corrected=_EQ15_B22 if ij == "22" else None,
                note_bad=b22 if ij == "22" else "",
                note_ok="vs Rz(dφ)·Ry(dβ)·Rx(dψ) with the standard Ry",
            )
        # eq 15 as a whole vs the product of the paper's own eq 14, eq 13 (transposed Ry), eq 12
        c, s = sp.cos(k.dbeta), sp.sin(k.dbeta)
        own_ry = sp.Matrix([[c, 0, -s, 0], [0, 1, 0, 0], [s, 0, c, 0], [0, 0, 0, 1]])
        own = k.rot_z(k.dphi) * own_ry * k.rot_x(k.dpsi)
        rows15 = [[_EQ15[f"{i}{j}"] for j in "123"] + ["0"] for i in "123"]
        rows15.append(["0", "0", "0", "1"])
        self.add_matrix(
            "15",
            "E_R vs eq 14·eq 13·eq 12 as printed",
            rows15,
            own,
            names,
            note_bad="printed eq 15 contradicts the paper's own eq 13 (transposed Ry) in every "
            "sin dβ term but follows the standard Ry, except for b22: the erratum is eq 13 (and "
            "b22), not eq 15's sign convention",
        )
        # eq 18: the elements vs eq 16·(Rz·Ry·Rx), then the typeset layout
        for ij, text in _EQ15.items():
            i, j = int(ij[0]) - 1, int(ij[1]) - 1
            self.add_scalar(
                "18",
                f"{letter[ij[1]].upper()}{ij}",
                text,
                full[i, j],
                names,
                corrected=_EQ15_B22 if ij == "22" else None,
                note_bad="printed B22 repeats the error of eq 15's b22: cos dφ·cos dβ where the "
                "derivation gives cos dφ·cos dψ"
                if ij == "22"
                else "",
            )
        layout_ok = k.is_zero(sp.Symbol("ox") - full[0, 3]) and k.is_zero(
            self.parse(_EQ15["33"], names) - full[1, 2]
        )
        self.add_fixed(
            "18",
            "matrix layout",
            layout_ok,
            "[A11, B12, C13, ox; A21, B22, C33, δy; A31, B32, C33, δz; 0, 0, 0, 1]",
            "[A11, B12, C13, δx; A21, B22, C23, δy; A31, B32, C33, δz; 0, 0, 0, 1]",
            "typesetting: element (1,4) is printed 'ox' (read δx) and element (2,3) is printed "
            "C33 where it must be C23",
        )
        # eq 19 vs the first-order Taylor expansion of the (derived) eq 18 at zero
        zero = dict.fromkeys(params, 0)

        def first_order(m: Any) -> Any:
            out = m.subs(zero)
            for q in params:
                out += m.diff(q).subs(zero) * q
            return out

        linear = first_order(full)
        # the printed eq 18 (wrong B22, C23 read in place of the misplaced C33) expands the same
        printed18 = sp.Matrix(
            [[self.parse(_EQ15[f"{i}{j}"], names) for j in "123"] for i in "123"]
        ).row_join(sp.Matrix([k.dx, k.dy, k.dz]))
        printed18 = printed18.col_join(sp.Matrix([[0, 0, 0, 1]]))
        same = all(k.is_zero(v) for v in first_order(printed18) - linear)
        rows19 = [["1", "-dphi", "dbeta", "dx"], ["dphi", "1", "-dpsi", "dy"]]
        rows19 += [["-dbeta", "dpsi", "1", "dz"], ["0", "0", "0", "1"]]
        self.add_matrix(
            "19",
            "E_defl = first-order expansion of eq 18",
            rows19,
            linear,
            names,
            note_ok="first-order Taylor expansion of Trans·Rz·Ry·Rx at zero (not a rigid "
            "transform)"
            + ("; the printed eq 18, wrong B22 included, has the same expansion" if same else ""),
        )

    def planar_block(self) -> None:
        """Eq (27) and (29): the planar block and the single-link transform A·E."""
        sp, k = self.sp, self.k
        names = {"dphi": k.dphi, "dx": k.dx, "dy": k.dy}
        e27 = k.trans(k.dx, k.dy, 0) * k.rot_z(k.dphi)
        rows27 = [["cos(dphi)", "-sin(dphi)", "0", "dx"], ["sin(dphi)", "cos(dphi)", "0", "dy"]]
        rows27 += [["0", "0", "1", "0"], ["0", "0", "0", "1"]]
        self.add_matrix("27", "E = Trans(δx, δy, 0)·Rz(dφ)", rows27, e27, names)

        values = {
            "ci": sp.cos(k.theta),
            "si": sp.sin(k.theta),
            "cdi": sp.cos(k.dphi),
            "sdi": sp.sin(k.dphi),
            "cai": sp.cos(k.alpha),
            "sai": sp.sin(k.alpha),
            "dxi": k.dx,
            "dyi": k.dy,
            "ai": k.a,
            "di": k.d,
        }
        abbr = {v: sp.Symbol(n) for n, v in values.items()}
        t29 = k.dh(k.theta, k.d, k.a, k.alpha) * e27

        def render(e: Any) -> str:
            return _pretty(str(sp.expand(e).xreplace(abbr)))

        seen: set[str] = set()
        for name, label, text in _EQ29:
            i, j = int(name[1]) - 1, int(name[2]) - 1
            remark = "vs eq 10·eq 27"
            if label != name:
                remark += f"; printed under the label {label}"
            if name == "T12":
                remark += "; printed twice"
            seen.add(name)
            self.add_scalar("29", name, text, t29[i, j], values, render=render, note_ok=remark)
        missing = [f"T{i}{j}" for i in "123" for j in "1234" if f"T{i}{j}" not in seen]
        for name in missing:
            self.add_fixed(
                "29",
                name,
                False,
                "(not printed)",
                render(t29[int(name[1]) - 1, int(name[2]) - 1]),
                f"{name} is missing from the printed list",
            )
        self.add_fixed(
            "29",
            "labels",
            False,
            "T11, T21, T12, T12, T22, T32, T33 = sαi·si, T23, T33 = cαi, T14, T24, T34",
            "T11, T21, T31, T12, T22, T32, T13 = sαi·si, T23, T33 = cαi, T14, T24, T34",
            "typesetting: T12 is printed twice and T13 = sαi·si is labelled T33 (so two "
            "different T33 appear); the matrix display also carries meaningless superscripts "
            "(T11^11, T23^12, ...)",
        )

    def two_link(self) -> None:
        """Eq (32)-(58): the two-link closed forms."""
        sp, k = self.sp, self.k
        c, s = sp.cos, sp.sin
        angles = {"1": k.th1, "2": k.th2, "d1": k.dphi1, "d2": k.dphi2, "a1": k.al1, "a2": k.al2}
        names: dict[str, Any] = {}
        for key, q in angles.items():
            names[f"c{key}"], names[f"s{key}"] = c(q), s(q)
        names.update(
            c12=c(k.th1 + k.th2),
            s12=s(k.th1 + k.th2),
            cd12=c(k.dphi1 + k.dphi2),
            sd12=s(k.dphi1 + k.dphi2),
            cd1m2=c(k.dphi1 - k.dphi2),
            sd1m2=s(k.dphi1 - k.dphi2),
        )
        for q in (k.th1, k.th2, k.dphi1, k.dphi2, k.a1, k.a2, k.d1, k.d2):
            names[str(q)] = q
        for q in (k.dx1, k.dy1, k.dx2, k.dy2):
            names[str(q)] = q
        links = ((k.dx1, k.dy1, k.dphi1), (k.dx2, k.dy2, k.dphi2))

        def block(i: int) -> Any:
            dx, dy, dphi = links[i]
            return k.trans(dx, dy, 0) * k.rot_z(dphi)

        def block19(i: int) -> Any:
            dx, dy, dphi = links[i]
            return sp.Matrix([[1, -dphi, 0, dx], [dphi, 1, 0, dy], [0, 0, 1, 0], [0, 0, 0, 1]])

        a1m = k.dh(k.th1, k.d1, k.a1, k.al1)
        a2m = k.dh(k.th2, k.d2, k.a2, k.al2)
        t_full = a1m * block(0) * a2m * block(1)
        planar = {k.al1: 0, k.al2: 0, k.d1: 0, k.d2: 0}
        t_planar = t_full.subs(planar)
        t_lin = a1m.subs(planar) * block19(0) * a2m.subs(planar) * block19(1)

        def elem(m: Any, q: str) -> Any:
            return m["xyz".index(q[2]), "notp".index(q[0])]

        groups = [
            (_EQ32_43, t_full, "vs entry of A1·E1·A2·E2 (eq 10, eq 27)"),
            (_EQ44_55, t_planar, "vs entry of A1·E1·A2·E2 with α = d = 0"),
        ]
        for forms, t, ok in groups:
            for f in forms:
                self.add_scalar(
                    f.equation,
                    f.quantity,
                    f.printed,
                    elem(t, f.quantity),
                    names,
                    compact=f.compact,
                    corrected=f.corrected,
                    note_bad=f.note,
                    note_ok=f"{ok}; {f.note}" if f.note else ok,
                    render=k.paper_form,
                )
            if forms is _EQ44_55:
                self.add_fixed(
                    "56",
                    "abbreviations",
                    True,
                    _EQ56,
                    "(definitions)",
                    "definitions only, consistent with the table of symbols; the correct eq "
                    "44-55 need only c12, s12, cd12, sd12 (cd₁₋₂ and sd₁₋₂ occur only in the "
                    "erroneous eq 45, 47, 48)",
                )
        for f in _EQ57_58:
            self.add_scalar(
                f.equation,
                f.quantity,
                f.printed,
                elem(t_lin, f.quantity),
                names,
                compact=f.compact,
                note_ok="vs position of A1·E19·A2·E19 (eq 19 blocks, α = d = 0); products "
                "such as dφ1·δy2 are kept, dφ2 does not enter",
            )


@functools.cache
def _audit_entries() -> tuple[AuditEntry, ...]:
    """Run the audit once (cached)."""
    audit = _Audit(_require_sympy())
    audit.rotations()
    audit.dh()
    audit.block_rotations()
    audit.spatial_block()
    audit.planar_block()
    audit.two_link()
    return tuple(audit.entries)


def run_audit() -> list[AuditEntry]:
    """Audit the paper's printed equations symbolically (the result is cached).

    Returns:
        One entry per checked quantity, in order of equation number.

    Raises:
        MissingDependencyError: If sympy is not installed.
    """
    _require_sympy()
    return list(_audit_entries())


def format_table(entries: Iterable[AuditEntry]) -> str:
    """Format entries as a fixed-width table.

    Args:
        entries: Audit entries, e.g. from :func:`run_audit`.

    Returns:
        Columns equation, quantity, matches (yes/NO) and, where the print does not match, the
        corrected (derived) expression.
    """
    rows = [
        (e.equation, e.quantity, "yes" if e.matches else "NO", "" if e.matches else e.derived)
        for e in entries
    ]
    header = ("eq", "quantity", "matches", "corrected expression (where not matching)")
    w0 = max([len(header[0])] + [len(r[0]) for r in rows])
    w1 = max([len(header[1])] + [len(r[1]) for r in rows])
    w2 = len(header[2])
    lines = [f"{header[0]:<{w0}}  {header[1]:<{w1}}  {header[2]:<{w2}}  {header[3]}"]
    lines.append(f"{'-' * w0}  {'-' * w1}  {'-' * w2}  {'-' * len(header[3])}")
    lines += [f"{r[0]:<{w0}}  {r[1]:<{w1}}  {r[2]:<{w2}}  {r[3]}".rstrip() for r in rows]
    return "\n".join(lines)


def to_json(entries: Iterable[AuditEntry]) -> str:
    """Serialise entries as a JSON list of objects.

    Args:
        entries: Audit entries.

    Returns:
        JSON text; each object has ``equation`` (str), ``quantity``, ``matches`` (bool),
        ``printed``, ``derived`` and ``note``.
    """
    return json.dumps([dataclasses.asdict(e) for e in entries], ensure_ascii=False, indent=2)


def errata_markdown(entries: Iterable[AuditEntry]) -> str:
    """Markdown table of the mismatches, for the README.

    Args:
        entries: Audit entries.

    Returns:
        A Markdown table with columns Eq., Quantity, Printed, Derivation, What is wrong.
    """

    def cell(text: str, code: bool = False) -> str:
        text = text.replace("|", "\\|")
        return f"`{text}`" if code and text else text

    lines = [
        "| Eq. | Quantity | Printed | Derivation | What is wrong |",
        "|---|---|---|---|---|",
    ]
    for e in entries:
        if not e.matches:
            lines.append(
                f"| {e.equation} | {cell(e.quantity)} | {cell(e.printed, True)} | "
                f"{cell(e.derived, True)} | {cell(e.note)} |"
            )
    return "\n".join(lines)
