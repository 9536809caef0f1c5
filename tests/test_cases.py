"""Tests of semiflex_pin.paper.audit.cases: the verdict on each printed equation."""

from __future__ import annotations

import re
import sys

import pytest
from helpers import AUDIT_WRONG

from semiflex_pin.exceptions import MissingDependencyError
from semiflex_pin.paper.audit import cases
from semiflex_pin.paper.audit.cases import run_audit
from semiflex_pin.paper.audit.report import AuditEntry

# Verdicts of the derivation, per equation (an equation is wrong if any of its entries is).
RIGHT = {"3", "5", "10", "12", "14", "19", "27", "56", "57", "58"}
RIGHT |= {str(n) for n in range(32, 56)} - AUDIT_WRONG
REQUIRED = {"10", "12", "13", "14", "15", "18", "19", "27", "29"} | {str(n) for n in range(32, 59)}


def verdict(audit_entries: list[AuditEntry], equation: str) -> bool:
    selected = [e for e in audit_entries if e.equation == equation]
    assert selected, f"no entry for eq {equation}"
    return all(e.matches for e in selected)


def entry(audit_entries: list[AuditEntry], equation: str, quantity: str) -> AuditEntry:
    (found,) = [e for e in audit_entries if e.equation == equation and e.quantity == quantity]
    return found


def test_every_required_equation_has_an_entry(audit_entries):
    assert REQUIRED <= {e.equation for e in audit_entries}
    for n in range(32, 59):  # each of 32..58 its own entry
        assert any(e.equation == str(n) for e in audit_entries)


@pytest.mark.parametrize("equation", sorted(AUDIT_WRONG, key=int))
def test_errata_flagged(audit_entries, equation):
    assert not verdict(audit_entries, equation)


@pytest.mark.parametrize("equation", sorted(RIGHT, key=int))
def test_correct_equations_pass(audit_entries, equation):
    assert verdict(audit_entries, equation)


@pytest.mark.parametrize(
    ("equation", "quantity", "matches"),
    [
        ("15", "b22", False),
        ("15", "a31", True),
        ("15", "b12", True),
        ("15", "c23", True),
        ("15", "E_R vs eq 14·eq 13·eq 12 as printed", False),
        ("18", "B22", False),
        ("18", "C23", True),
        ("18", "matrix layout", False),
        ("29", "T11", True),
        ("29", "T13", True),
        ("29", "T31", False),
        ("29", "labels", False),
        ("35", "o_x", False),
        ("37", "o_z", False),
        ("45", "n_y", False),
        ("47", "o_x", False),
        ("48", "o_y", False),
        ("53", "p_x", True),
        ("54", "p_y", True),
    ],
)
def test_specific_quantities(audit_entries, equation, quantity, matches):
    assert entry(audit_entries, equation, quantity).matches is matches


def test_b22_note_says_what_is_wrong(audit_entries):
    e = entry(audit_entries, "15", "b22")
    assert "cos dφ·cos dβ" in e.note and "cos dφ·cos dψ" in e.note
    assert e.derived.endswith("cos dφ·cos dψ")


def test_mismatches_have_a_note_and_a_correction(audit_entries):
    for e in audit_entries:
        if not e.matches:
            assert e.note
            assert e.derived and e.derived != e.printed


def test_run_audit_is_cached(audit_entries, monkeypatch):
    # counted, not timed: once the session's audit has run, no call builds an Audit again
    built = []

    class Counted(cases.Audit):
        def __init__(self, sp) -> None:
            built.append(sp)
            super().__init__(sp)

    monkeypatch.setattr(cases, "Audit", Counted)
    again = run_audit()
    assert built == []
    assert again == audit_entries
    again.clear()  # a copy: the cache is not affected
    assert run_audit() == audit_entries


def test_missing_sympy_raises(monkeypatch):
    monkeypatch.setitem(sys.modules, "sympy", None)
    with pytest.raises(
        MissingDependencyError, match=re.escape("pip install 'semiflex_pin[audit]'")
    ):
        run_audit()
