"""The audit cases: each printed quantity compared with its derivation, and :func:`run_audit`.

One method of :class:`Audit` per group of equations (rotations, the DH matrix, the
deflection blocks, the single-link transform, the two-link closed forms) records an
:class:`~.report.AuditEntry` per printed quantity.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence
from types import ModuleType
from typing import Any

from .checker import Checker, matrix_text, pretty, require_sympy
from .printed import (
    EQ15,
    EQ15_B22,
    EQ29,
    EQ32_43,
    EQ44_55,
    EQ56,
    EQ57_58,
    TRANSPOSED_RY,
)
from .report import AuditEntry

__all__ = ["Audit", "run_audit"]


class Audit:
    """Collects the entries; one method per group of equations."""

    def __init__(self, sp: ModuleType) -> None:
        self.sp = sp
        self.k = Checker(sp)
        self.entries: list[AuditEntry] = []

    # helpers -----------------------------------------------------------------------------
    def parse(self, text: str, names: dict[str, Any]) -> Any:
        """Parse an ASCII transcription with the given local names."""
        return self.sp.sympify(text, locals=names)

    def diff_text(self, printed: Any, derived: Any) -> str:
        """Short simplified form of ``printed - derived`` for the note (empty if long)."""
        sp = self.sp
        d = sp.simplify(sp.expand(sp.expand_trig(printed - derived)))
        text = pretty(str(sp.factor(d)))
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
            shown = pretty(corrected)
        elif compact is not None:
            shown = pretty(compact)
        else:
            shown = render(derived) if render else pretty(str(derived))
        if matches:
            note = note_ok
        else:
            note = note_bad or "the printed form differs from the derivation"
            extra = self.diff_text(printed, derived)
            if extra:
                note = f"{note}; {extra}"
        self.entries.append(
            AuditEntry(equation, quantity, matches, pretty(printed_text), shown, note)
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
                f"({i + 1},{j + 1}) printed {pretty(str(printed_rows[i][j]))}, "
                f"derived {pretty(str(derived[i, j]))}"
                for i, j in wrong
            )
            note = (f"{note_bad}; " if note_bad else "") + f"differing elements: {where}"
        derived_rows = [[str(v) for v in derived.row(i)] for i in range(derived.rows)]
        self.entries.append(
            AuditEntry(
                equation,
                quantity,
                not wrong,
                matrix_text(printed_rows),
                matrix_text(derived_rows),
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
            "4", "R(φ) about y", r4, k.rot_y(k.phi)[:3, :3], names, note_bad=TRANSPOSED_RY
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
            f"{TRANSPOSED_RY}; the paper's own eq 15 (a31 = -sin dβ) and eq 19 use the standard one"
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
        for ij, text in EQ15.items():
            i, j = int(ij[0]) - 1, int(ij[1]) - 1
            self.add_scalar(
                "15",
                f"{letter[ij[1]]}{ij}",
                text,
                rot[i, j],
                names,
                corrected=EQ15_B22 if ij == "22" else None,
                note_bad=b22 if ij == "22" else "",
                note_ok="vs Rz(dφ)·Ry(dβ)·Rx(dψ) with the standard Ry",
            )
        # eq 15 as a whole vs the product of the paper's own eq 14, eq 13 (transposed Ry), eq 12
        c, s = sp.cos(k.dbeta), sp.sin(k.dbeta)
        own_ry = sp.Matrix([[c, 0, -s, 0], [0, 1, 0, 0], [s, 0, c, 0], [0, 0, 0, 1]])
        own = k.rot_z(k.dphi) * own_ry * k.rot_x(k.dpsi)
        rows15 = [[EQ15[f"{i}{j}"] for j in "123"] + ["0"] for i in "123"]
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
        for ij, text in EQ15.items():
            i, j = int(ij[0]) - 1, int(ij[1]) - 1
            self.add_scalar(
                "18",
                f"{letter[ij[1]].upper()}{ij}",
                text,
                full[i, j],
                names,
                corrected=EQ15_B22 if ij == "22" else None,
                note_bad="printed B22 repeats the error of eq 15's b22: cos dφ·cos dβ where the "
                "derivation gives cos dφ·cos dψ"
                if ij == "22"
                else "",
            )
        layout_ok = k.is_zero(sp.Symbol("ox") - full[0, 3]) and k.is_zero(
            self.parse(EQ15["33"], names) - full[1, 2]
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
            [[self.parse(EQ15[f"{i}{j}"], names) for j in "123"] for i in "123"]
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
            return pretty(str(sp.expand(e).xreplace(abbr)))

        seen: set[str] = set()
        for name, label, text in EQ29:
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
            (EQ32_43, t_full, "vs entry of A1·E1·A2·E2 (eq 10, eq 27)"),
            (EQ44_55, t_planar, "vs entry of A1·E1·A2·E2 with α = d = 0"),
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
            if forms is EQ44_55:
                self.add_fixed(
                    "56",
                    "abbreviations",
                    True,
                    EQ56,
                    "(definitions)",
                    "definitions only, consistent with the table of symbols; the correct eq "
                    "44-55 need only c12, s12, cd12, sd12 (cd₁₋₂ and sd₁₋₂ occur only in the "
                    "erroneous eq 45, 47, 48)",
                )
        for f in EQ57_58:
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
    audit = Audit(require_sympy())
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
    require_sympy()
    return list(_audit_entries())
