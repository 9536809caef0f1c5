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

Modules: :mod:`.checker` is the symbolic machinery, :mod:`.printed` the transcriptions of
the print, :mod:`.cases` the comparisons (:func:`run_audit`), :mod:`.report` the verdicts
and their formats.
"""

from .cases import run_audit
from .report import AuditEntry, errata_markdown, format_table, to_json

__all__ = ["AuditEntry", "errata_markdown", "format_table", "run_audit", "to_json"]
