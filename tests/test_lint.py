"""The code passes ruff's lint and format checks and keeps its layers (import-linter)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from helpers import REPO


def _ruff() -> str | None:
    beside = Path(sys.executable).with_name("ruff")
    return str(beside) if beside.exists() else shutil.which("ruff")


@pytest.mark.parametrize("args", [["check", "."], ["format", "--check", "."]])
def test_ruff(args):
    ruff = _ruff()
    if ruff is None:
        if os.environ.get("CI") == "true":
            pytest.fail("ruff is missing under CI: it comes with the test extra")
        pytest.skip("ruff is not installed (pip install -e '.[test]')")
    result = subprocess.run([ruff, *args], cwd=REPO, capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr


def _tool(name: str) -> str:
    """A command-line tool of the test extra, beside this Python or on the PATH."""
    beside = Path(sys.executable).with_name(name)
    found = str(beside) if beside.exists() else shutil.which(name)
    if found is None:
        if os.environ.get("CI") == "true":
            pytest.fail(f"{name} is missing under CI: it comes with the test extra")
        pytest.skip(f"{name} is not installed (pip install -e '.[test]')")
    return found


def test_layers():
    """The import contract of pyproject.toml: each layer imports only from those below it.

    Function-level imports count, imports under ``TYPE_CHECKING`` do not.
    """
    result = subprocess.run(
        [_tool("lint-imports"), "--no-cache"], cwd=REPO, capture_output=True, text=True
    )
    assert result.returncode == 0, result.stdout + result.stderr
    assert "1 kept, 0 broken" in result.stdout
