"""Tests of semiflex_pin.cli.paper: ``verify-paper`` (``reproduce``: test_experiment.py)."""

from __future__ import annotations

from semiflex_pin.cli import main


def test_verify_paper_json(capsys):
    import json

    assert main(["verify-paper", "--json"]) == 0
    entries = json.loads(capsys.readouterr().out)
    verdict = {}
    for e in entries:
        verdict.setdefault(e["equation"], []).append(e["matches"])
    assert all(verdict["53"]) and all(verdict["57"]) and not all(verdict["45"])


def test_verify_paper_table(capsys):
    assert main(["verify-paper"]) == 0
    out = capsys.readouterr().out
    assert "45" in out and "NO" in out
