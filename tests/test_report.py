"""Tests of semiflex_pin.paper.audit.report: the audit's entries as a table, JSON, Markdown."""

from __future__ import annotations

import json
import re

import pytest
from helpers import AUDIT_WRONG

from semiflex_pin.paper.audit.report import errata_markdown, format_table, to_json


def test_json_has_required_keys(audit_entries):
    data = json.loads(to_json(audit_entries))
    assert isinstance(data, list) and len(data) == len(audit_entries)
    for obj, e in zip(data, audit_entries, strict=True):
        assert set(obj) >= {"equation", "quantity", "matches", "printed", "derived", "note"}
        assert isinstance(obj["equation"], str)
        assert isinstance(obj["matches"], bool)
        assert obj["equation"] == e.equation and obj["matches"] == e.matches


def test_table_contains_each_equation(audit_entries):
    table = format_table(audit_entries)
    lines = table.splitlines()
    for eq in {e.equation for e in audit_entries}:
        assert any(re.match(rf"{eq}\s", line) for line in lines), eq
    for e in audit_entries:
        if not e.matches:
            row = [
                line
                for line in lines
                if re.match(rf"{e.equation}\s+{re.escape(e.quantity)}\s+NO\s", line)
            ]
            assert row and e.derived in row[0]
    assert len(lines) == len(audit_entries) + 2


def test_errata_markdown_lists_only_mismatches(audit_entries):
    md = errata_markdown(audit_entries)
    rows = [line for line in md.splitlines() if line.startswith("| ")]
    bad = [e for e in audit_entries if not e.matches]
    assert rows[0].startswith("| Eq. |")
    assert len(rows) - 1 == len(bad)
    assert {r.split("|")[1].strip() for r in rows[1:]} == AUDIT_WRONG


def test_entry_is_frozen(audit_entries):
    with pytest.raises(AttributeError):
        audit_entries[0].matches = True  # type: ignore[misc]
