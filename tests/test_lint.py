"""The code passes ruff's lint and format checks and keeps its layers (import-linter)."""

from __future__ import annotations

import ast
import os
import shutil
import subprocess
import sys
import tempfile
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
    assert "2 kept, 0 broken" in result.stdout  # the layers, and inside dynamics


#: Private names of other libraries that are their public API.
_FOREIGN = {("sys", "_getframe"), ("etree", "_Element"), ("etree", "_ElementTree")}


def _own_private_names(tree: ast.Module) -> set[str]:
    """The _names a module defines: functions, classes, attributes it assigns, variables."""
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
            names.add(node.name)
        elif isinstance(node, ast.Attribute) and isinstance(node.ctx, ast.Store):
            names.add(node.attr)
        elif isinstance(node, ast.Name) and isinstance(node.ctx, ast.Store):
            names.add(node.id)
        elif isinstance(node, ast.arg):
            names.add(node.arg)
    return {n for n in names if n.startswith("_")}


def private_reads(source: str) -> list[str]:
    """Where a module reads another module's private names.

    ``from .x import _y`` (any module), and ``<expr>._y`` where ``_y`` is not a name the
    module itself defines (its own classes' attributes and methods are its own to read):
    ``arm._theta_idx`` in ik.py, ``jacobians._kinematics``, a base class's ``self._check``.
    """
    tree = ast.parse(source)
    own = _own_private_names(tree)
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            found += [
                f"line {node.lineno}: from {'.' * node.level}{node.module or ''} import {a.name}"
                for a in node.names
                if a.name.startswith("_") and not a.name.startswith("__")
            ]
        elif isinstance(node, ast.Attribute) and isinstance(node.ctx, ast.Load):
            attr = node.attr
            if not attr.startswith("_") or attr.startswith("__") or attr in own:
                continue
            if isinstance(node.value, ast.Name) and (node.value.id, attr) in _FOREIGN:
                continue
            found.append(f"line {node.lineno}: {ast.unparse(node)}")
    return found


def test_the_scan_finds_private_reads():
    code = (
        "from .jacobians import _kinematics\n"
        "from . import batch\n"
        "def f(arm):\n"
        "    return arm._theta_idx, batch._chunk_size, arm.public\n"
        "class A:\n"
        "    def __init__(self):\n"
        "        self._mine = 1\n"
        "    def g(self, other):\n"
        "        return other._mine, self._mine, self._inherited\n"
    )
    assert private_reads(code) == [
        "line 1: from .jacobians import _kinematics",
        "line 4: arm._theta_idx",
        "line 4: batch._chunk_size",
        "line 9: self._inherited",
    ]


def test_no_module_reads_another_modules_private_names():
    found = {}
    for path in sorted((REPO / "semiflex_pin").rglob("*.py")):
        reads = private_reads(path.read_text())
        if reads:
            found[str(path.relative_to(REPO))] = reads
    assert found == {}


def test_mypy():
    """The package type-checks (settings in pyproject.toml: every module, typed defs)."""
    cache = Path(tempfile.gettempdir()) / "semiflex_pin-mypy-cache"  # not in the checkout
    result = subprocess.run(
        [_tool("mypy"), "--cache-dir", str(cache), "semiflex_pin"],
        cwd=REPO,
        capture_output=True,
        text=True,
    )
    assert result.returncode == 0, result.stdout + result.stderr


#: Modules that ``import semiflex_pin`` and the reference arm do not need: each costs
#: resident memory in every process (scipy.stats and the scipy.integrate and
#: scipy.interpolate it pulls in are 23 MB, the "tip_position_batch peak memory" figure).
_NOT_AT_IMPORT = ("scipy.stats", "scipy.integrate", "scipy.interpolate", "matplotlib")


def test_import_footprint():
    script = (
        "import sys; import semiflex_pin as sf; sf.load_reference_arm(); "
        f"print([m for m in {_NOT_AT_IMPORT!r} if m in sys.modules])"
    )
    result = subprocess.run(
        [sys.executable, "-c", script], cwd=REPO, capture_output=True, text=True, check=True
    )
    assert result.stdout.strip() == "[]"
