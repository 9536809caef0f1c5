"""The symbolic equation audit of semiflex_pin.audit."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import time

import numpy as np
import pytest
import sympy as sp

from semiflex_pin.exceptions import MissingDependencyError
from semiflex_pin.paper import audit
from semiflex_pin.paper import closed_forms as cf

# Verdicts of the derivation, per equation (an equation is wrong if any of its entries is).
WRONG = {"4", "13", "15", "18", "29", "35", "37", "45", "47", "48"}
RIGHT = {"3", "5", "10", "12", "14", "19", "27", "56", "57", "58"}
RIGHT |= {str(n) for n in range(32, 56)} - WRONG
REQUIRED = {"10", "12", "13", "14", "15", "18", "19", "27", "29"} | {str(n) for n in range(32, 59)}


@pytest.fixture(scope="module")
def entries() -> list[audit.AuditEntry]:
    start = time.perf_counter()
    result = audit.run_audit()
    elapsed = time.perf_counter() - start
    assert elapsed < 60, f"audit took {elapsed:.1f} s"
    return result


def verdict(entries: list[audit.AuditEntry], equation: str) -> bool:
    selected = [e for e in entries if e.equation == equation]
    assert selected, f"no entry for eq {equation}"
    return all(e.matches for e in selected)


def entry(entries: list[audit.AuditEntry], equation: str, quantity: str) -> audit.AuditEntry:
    (found,) = [e for e in entries if e.equation == equation and e.quantity == quantity]
    return found


def test_every_required_equation_has_an_entry(entries):
    assert REQUIRED <= {e.equation for e in entries}
    for n in range(32, 59):  # each of 32..58 its own entry
        assert any(e.equation == str(n) for e in entries)


@pytest.mark.parametrize("equation", sorted(WRONG, key=int))
def test_errata_flagged(entries, equation):
    assert not verdict(entries, equation)


@pytest.mark.parametrize("equation", sorted(RIGHT, key=int))
def test_correct_equations_pass(entries, equation):
    assert verdict(entries, equation)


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
def test_specific_quantities(entries, equation, quantity, matches):
    assert entry(entries, equation, quantity).matches is matches


def test_b22_note_says_what_is_wrong(entries):
    e = entry(entries, "15", "b22")
    assert "cos dφ·cos dβ" in e.note and "cos dφ·cos dψ" in e.note
    assert e.derived.endswith("cos dφ·cos dψ")


def test_mismatches_have_a_note_and_a_correction(entries):
    for e in entries:
        if not e.matches:
            assert e.note
            assert e.derived and e.derived != e.printed


# Independent numeric cross-check of the two-link verdicts: evaluate the transcription of
# the print and compare it with the numpy closed forms (themselves tested against products).

_NAMES = {
    "theta1": 0.7,
    "theta2": -1.1,
    "dphi1": 0.3,
    "dphi2": -0.45,
    "alpha1": 0.9,
    "alpha2": -0.6,
    "a1": 0.8,
    "a2": 0.55,
    "d1": 0.12,
    "d2": -0.07,
    "dx1": 0.01,
    "dy1": -0.03,
    "dx2": 0.02,
    "dy2": 0.04,
}


def _numeric_locals(planar: bool) -> dict[str, float]:
    v = dict(_NAMES)
    if planar:
        v.update(alpha1=0.0, alpha2=0.0, d1=0.0, d2=0.0)
    out = dict(v)
    for key, name in [
        ("1", "theta1"),
        ("2", "theta2"),
        ("d1", "dphi1"),
        ("d2", "dphi2"),
        ("a1", "alpha1"),
        ("a2", "alpha2"),
    ]:
        out[f"c{key}"], out[f"s{key}"] = np.cos(v[name]), np.sin(v[name])
    out["c12"], out["s12"] = np.cos(v["theta1"] + v["theta2"]), np.sin(v["theta1"] + v["theta2"])
    out["cd12"], out["sd12"] = np.cos(v["dphi1"] + v["dphi2"]), np.sin(v["dphi1"] + v["dphi2"])
    out["cd1m2"], out["sd1m2"] = np.cos(v["dphi1"] - v["dphi2"]), np.sin(v["dphi1"] - v["dphi2"])
    return out


@pytest.mark.parametrize("form", audit._EQ32_43 + audit._EQ44_55, ids=lambda f: f.equation)
def test_printed_two_link_forms_numerically(form):
    planar = int(form.equation) >= 44
    values = _numeric_locals(planar)
    v = {k: sp.Float(x) for k, x in values.items()}
    printed = float(sp.sympify(form.printed, locals=v))
    theta = (values["theta1"], values["theta2"])
    defl = (
        (values["dx1"], values["dy1"], values["dphi1"]),
        (values["dx2"], values["dy2"], values["dphi2"]),
    )
    a = (values["a1"], values["a2"])
    if planar:
        pose = cf.planar_two_link_pose(theta, defl, a)
    else:
        pose = cf.two_link_pose(
            theta, defl, a, (values["d1"], values["d2"]), (values["alpha1"], values["alpha2"])
        )
    q = form.quantity
    value = pose["xyz".index(q[2]), "notp".index(q[0])]
    assert bool(abs(printed - value) < 1e-12) is (form.equation not in WRONG)
    if form.corrected is not None:
        assert float(sp.sympify(form.corrected, locals=v)) == pytest.approx(value, abs=1e-12)


@pytest.mark.parametrize("form", audit._EQ57_58, ids=lambda f: f.equation)
def test_printed_linearized_forms_numerically(form):
    values = _numeric_locals(planar=True)
    v = {k: sp.Float(x) for k, x in values.items()}
    printed = float(sp.sympify(form.printed, locals=v))
    theta = (values["theta1"], values["theta2"])
    defl = (
        (values["dx1"], values["dy1"], values["dphi1"]),
        (values["dx2"], values["dy2"], values["dphi2"]),
    )
    pos = cf.planar_two_link_position_linearized(theta, defl, (values["a1"], values["a2"]))
    assert printed == pytest.approx(pos["xy".index(form.quantity[2])], abs=1e-12)


# --- output formats --------------------------------------------------------------------------


def test_json_has_required_keys(entries):
    data = json.loads(audit.to_json(entries))
    assert isinstance(data, list) and len(data) == len(entries)
    for obj, e in zip(data, entries, strict=True):
        assert set(obj) >= {"equation", "quantity", "matches", "printed", "derived", "note"}
        assert isinstance(obj["equation"], str)
        assert isinstance(obj["matches"], bool)
        assert obj["equation"] == e.equation and obj["matches"] == e.matches


def test_table_contains_each_equation(entries):
    table = audit.format_table(entries)
    lines = table.splitlines()
    for eq in {e.equation for e in entries}:
        assert any(re.match(rf"{eq}\s", line) for line in lines), eq
    for e in entries:
        if not e.matches:
            row = [
                line
                for line in lines
                if re.match(rf"{e.equation}\s+{re.escape(e.quantity)}\s+NO\s", line)
            ]
            assert row and e.derived in row[0]
    assert len(lines) == len(entries) + 2


def test_errata_markdown_lists_only_mismatches(entries):
    md = audit.errata_markdown(entries)
    rows = [line for line in md.splitlines() if line.startswith("| ")]
    bad = [e for e in entries if not e.matches]
    assert rows[0].startswith("| Eq. |")
    assert len(rows) - 1 == len(bad)
    assert {r.split("|")[1].strip() for r in rows[1:]} == WRONG


def test_run_audit_is_cached(entries):
    start = time.perf_counter()
    again = audit.run_audit()
    assert time.perf_counter() - start < 0.1
    assert again == entries
    again.clear()  # a copy: the cache is not affected
    assert audit.run_audit() == entries


def test_entry_is_frozen(entries):
    with pytest.raises(AttributeError):
        entries[0].matches = True  # type: ignore[misc]


def test_missing_sympy_raises(monkeypatch):
    monkeypatch.setitem(sys.modules, "sympy", None)
    with pytest.raises(
        MissingDependencyError, match=re.escape("pip install 'semiflex_pin[audit]'")
    ):
        audit.run_audit()


def test_module_imports_without_sympy():
    code = (
        "import sys; sys.modules['sympy'] = None\n"
        "from semiflex_pin.paper import audit\n"
        "from semiflex_pin.exceptions import MissingDependencyError\n"
        "try:\n"
        "    audit.run_audit()\n"
        "except MissingDependencyError as exc:\n"
        "    print(exc)\n"
    )
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    env = dict(os.environ, PYTHONPATH=root)
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True
    )
    assert out.stdout.strip() == "verify-paper needs sympy: pip install 'semiflex_pin[audit]'"
