"""Tests of semiflex_pin.paper.audit: the package's names, and its import without sympy."""

from __future__ import annotations

import os
import subprocess
import sys

from semiflex_pin.paper import audit
from semiflex_pin.paper.audit import cases, report


def test_the_package_names_are_its_modules():
    assert audit.__all__ == [
        "AuditEntry",
        "errata_markdown",
        "format_table",
        "run_audit",
        "to_json",
    ]
    assert audit.run_audit is cases.run_audit
    for name in ("AuditEntry", "errata_markdown", "format_table", "to_json"):
        assert getattr(audit, name) is getattr(report, name)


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
