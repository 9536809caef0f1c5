"""The paper's printed equations, transcribed as printed (errors included), in sympy syntax.

Abbreviations as in :mod:`semiflex_pin.paper.audit`: ``ca1 = cos α1``, ``sd1 = sin dφ1``,
``dx2 = δx2``, ``cd1m2 = cos(dφ1 - dφ2)``, ... Where a print is wrong, its :class:`Form`
carries the minimal correction and what is wrong in plain words.
"""

from __future__ import annotations

from typing import NamedTuple

__all__ = [
    "EQ15",
    "EQ15_B22",
    "EQ29",
    "EQ32_43",
    "EQ44_55",
    "EQ56",
    "EQ57_58",
    "TRANSPOSED_RY",
    "Form",
]

#: What is wrong with the printed eq (4) and (13).
TRANSPOSED_RY = (
    "printed matrix is the transpose of the right-handed rotation about y (the signs of the "
    "sines are swapped)"
)


class Form(NamedTuple):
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


#: eq (15) and (18): the elements of the rotation part, a11 ... c33 (A11 ... C33 in eq 18).
EQ15 = {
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
#: b22 of eq (15) corrected: cos dφ·cos dψ in place of the printed cos dφ·cos dβ.
EQ15_B22 = "sin(dphi)*sin(dbeta)*sin(dpsi) + cos(dphi)*cos(dpsi)"

#: eq (29): the printed list, in printed order, as (label of the element, printed label, form).
EQ29 = [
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

#: eq (32)-(43): the two-link closed forms (n, o, t, p of A1·E1·A2·E2).
EQ32_43 = [
    Form(
        "32",
        "n_x",
        "c1*c2*(cd1*cd2 - sd1*sd2*ca2) - c1*s2*(cd1*ca2*sd2 + sd1*cd2)"
        " + s1*s2*(ca1*ca2*sd1*sd2 - ca1*cd1*cd2) - c2*s1*(cd2*sd1*ca1 + ca1*cd1*ca2*sd2)"
        " + s1*sa1*sa2*sd2",
    ),
    Form(
        "33",
        "n_y",
        "c1*c2*(cd2*sd1*ca1 + ca1*cd1*ca2*sd2) - s1*s2*(sd1*cd2 + cd1*ca2*sd2)"
        " + c2*s1*(cd1*cd2 - sd1*sd2*ca2) + c1*s2*(cd2*cd1*ca1 - sd1*ca1*sd2*ca2)"
        " - c1*(sa1*sd2*sa2)",
    ),
    Form(
        "34",
        "n_z",
        "c2*(sa1*sd1*cd2 + sa1*cd1*ca2*sd2) + s2*(sa1*cd1*cd2 - sa1*sd1*sd2*ca2) + ca1*sd2*sa2",
    ),
    Form(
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
    Form(
        "36",
        "o_y",
        "c1*c2*(cd1*ca1*cd2*ca2 - sd1*ca1*sd2) - s1*c2*(sd1*cd2*ca2 + cd1*sd2)"
        " - c1*s2*(cd1*ca1*sd2 + sd1*ca1*ca2*cd2) + s1*s2*(sd1*sd2 - cd1*ca2*cd2)"
        " - c1*(sa1*sa2*cd2)",
    ),
    Form(
        "37",
        "o_z",
        "c2*(sa1*cd2*ca2 - sa1*sd1*sd2) + s2*(sa1*cd1*sd2 - sa1*sd1*ca2*cd2) + ca1*sa2*cd2",
        corrected="c2*(sa1*cd1*cd2*ca2 - sa1*sd1*sd2) - s2*(sa1*cd1*sd2 + sa1*sd1*ca2*cd2)"
        " + ca1*sa2*cd2",
        note="two errors: the first term of the c2 bracket lacks cd1 (printed sα1cd2cα2, "
        "derivation sα1cd1cd2cα2), and the first term of the s2 bracket has the wrong sign "
        "(printed + sα1cd1sd2, derivation - sα1cd1sd2)",
    ),
    Form(
        "38",
        "t_x",
        "c1*s2*cd1*sa2 - s1*s2*ca1*sd1*sa2 + c1*c2*sd1*sa2 + s1*c2*ca1*cd1*sa2 + s1*sa1*ca2",
    ),
    Form(
        "39",
        "t_y",
        "s1*s2*cd1*sa2 + c1*s2*sd1*ca1*sa2 + s1*c2*sd1*sa2 - c1*c2*cd1*ca1*sa2 - c1*sa1*ca2",
    ),
    Form("40", "t_z", "s2*sa1*sd1*sa2 - c2*sa1*cd1*sa2 + ca1*ca2"),
    Form(
        "41",
        "p_x",
        "c1*c2*(cd1*(dx2 + a2) - sd1*dy2*ca2) - c1*s2*(cd1*ca2*dy2 + sd1*(dx2 + a2))"
        " - s1*c2*(ca1*sd1*(dx2 + a2) + ca1*cd1*dy2*ca2)"
        " + s1*s2*(ca1*sd1*ca2*dy2 - ca1*cd1*(dx2 + a2))"
        " + sa1*s1*sa2*dy2 + sa1*s1*d2 + c1*(dx1 + a1) - ca1*s1*dy1",
    ),
    Form(
        "42",
        "p_y",
        "s1*c2*(cd1*(dx2 + a2) - sd1*dy2*ca2) - s1*s2*(sd1*(dx2 + a2) + cd1*ca2*dy2)"
        " + c1*c2*(sd1*ca1*(dx2 + a2) + cd1*ca1*dy2*ca2)"
        " + c1*s2*(cd1*ca1*(dx2 + a2) - sd1*ca1*ca2*dy2)"
        " + c1*(ca1*dy1 - sa1*sa2*dy2 - sa1*d2) + s1*(dx1 + a1)",
        note="the print has 'ca1', 'ca2', 'sa1', 'sa2' for cα1, cα2, sα1, sα2 (read so)",
    ),
    Form(
        "43",
        "p_z",
        "c2*(sa1*sd1*(dx2 + a2) + sa1*cd1*dy2*ca2) + s2*(sa1*cd1*(dx2 + a2) - sa1*sd1*ca2*dy2)"
        " + ca1*sa2*dy2 + ca1*d2 + sa1*dy1 + d1",
    ),
]

#: θ1 + θ2 + dφ1, in the compact forms of eq (53), (54).
_MID = "theta1 + theta2 + dphi1"
#: eq (44)-(55): the planar two-link closed forms (α = d = 0).
EQ44_55 = [
    Form("44", "n_x", "c12*cd12 - s12*sd12"),
    Form(
        "45",
        "n_y",
        "c1*c2*sd12 + s1*s2*sd1m2 + c2*s1*cd1m2 + c1*s2*cd12",
        corrected="c1*c2*sd12 - s1*s2*sd12 + c2*s1*cd12 + c1*s2*cd12",
        note="printed + s1s2·sd₁₋₂ and c2s1·cd₁₋₂; derivation gives - s1s2·sd12 and c2s1·cd12, "
        "i.e. n_y = sin(θ1 + θ2 + dφ1 + dφ2) = s12·cd12 + c12·sd12 (eq 33 at α = 0 is right; "
        "the reduction is wrong)",
    ),
    Form("46", "n_z", "0"),
    Form(
        "47",
        "o_x",
        "s1*s2*sd1m2 - c1*c2*sd12 - c1*s2*cd1m2 - s1*c2*cd12",
        corrected="s1*s2*sd12 - c1*c2*sd12 - c1*s2*cd12 - s1*c2*cd12",
        note="printed s1s2·sd₁₋₂ and c1s2·cd₁₋₂; derivation gives s1s2·sd12 and c1s2·cd12, "
        "i.e. o_x = -sin(θ1 + θ2 + dφ1 + dφ2)",
    ),
    Form(
        "48",
        "o_y",
        "c12*cd12 - s12*sd1m2",
        corrected="c12*cd12 - s12*sd12",
        note="printed s12·sd₁₋₂; derivation gives s12·sd12, i.e. o_y = cos(θ1 + θ2 + dφ1 + dφ2) "
        "(the print also has a stray closing bracket)",
    ),
    Form("49", "o_z", "0"),
    Form("50", "t_x", "0"),
    Form("51", "t_y", "0"),
    Form("52", "t_z", "1"),
    Form(
        "53",
        "p_x",
        "c1*c2*(cd1*(dx2 + a2) - sd1*dy2) - c1*s2*(cd1*dy2 + sd1*(dx2 + a2))"
        " - s1*c2*(sd1*(dx2 + a2) + cd1*dy2) + s1*s2*(sd1*dy2 - cd1*(dx2 + a2))"
        " + c1*(dx1 + a1) - s1*dy1",
        compact=f"c1*(a1 + dx1) - s1*dy1 + cos({_MID})*(a2 + dx2) - sin({_MID})*dy2",
    ),
    Form(
        "54",
        "p_y",
        "s1*c2*(cd1*(dx2 + a2) - sd1*dy2) - s1*s2*(sd1*(dx2 + a2) + cd1*dy2)"
        " + c1*c2*(sd1*(dx2 + a2) + cd1*dy2) + c1*s2*(cd1*(dx2 + a2) - sd1*dy2)"
        " + c1*dy1 + s1*(dx1 + a1)",
        compact=f"s1*(a1 + dx1) + c1*dy1 + sin({_MID})*(a2 + dx2) + cos({_MID})*dy2",
    ),
    Form("55", "p_z", "0"),
]

#: eq (56): the abbreviations of eq (44)-(55), as printed.
EQ56 = (
    "c12 = cos(θ1 + θ2), s12 = sin(θ1 + θ2), cd12 = cos(dφ1 + dφ2), sd12 = sin(dφ1 + dφ2), "
    "cd₁₋₂ = cos(dφ1 - dφ2), sd₁₋₂ = sin(dφ1 - dφ2)"
)

#: eq (57), (58): the position with the linearised blocks of eq (19).
EQ57_58 = [
    Form(
        "57",
        "p_x",
        "c1*c2*((dx2 + a2) - dphi1*dy2) - c1*s2*(dy2 + dphi1*(dx2 + a2))"
        " - s1*c2*(dphi1*(dx2 + a2) + dy2) + s1*s2*(dphi1*dy2 - (dx2 + a2))"
        " + c1*(dx1 + a1) - s1*dy1",
        compact="c1*(a1 + dx1) - s1*dy1 + (c12 - dphi1*s12)*(a2 + dx2) - (s12 + dphi1*c12)*dy2",
    ),
    Form(
        "58",
        "p_y",
        "s1*c2*((dx2 + a2) - dphi1*dy2) - s1*s2*(dphi1*(dx2 + a2) + dy2)"
        " + c1*c2*(dphi1*(dx2 + a2) + dy2) + c1*s2*((dx2 + a2) - dphi1*dy2)"
        " + c1*dy1 + s1*(dx1 + a1)",
        compact="s1*(a1 + dx1) + c1*dy1 + (s12 + dphi1*c12)*(a2 + dx2) + (c12 - dphi1*s12)*dy2",
    ),
]
