"""Every example script runs to completion; those that take a folder write into it."""

from __future__ import annotations

import os
import re
import subprocess
import sys

import pytest
from helpers import REPO

EXAMPLES = sorted((REPO / "examples").glob("*.py"))

#: Scripts the examples page's table shows with a folder argument, ``examples/x.py [DIR]``.
TAKES_DIR = set(
    re.findall(
        r"^\| `examples/(\w+\.py) \[DIR\]` \|", (REPO / "docs" / "examples.md").read_text(), re.M
    )
)


def test_there_are_examples():
    assert len(EXAMPLES) >= 2
    assert {"extend_ur5.py", "view_reference.py", "view_ur5.py"} <= TAKES_DIR
    assert TAKES_DIR <= {p.name for p in EXAMPLES}


@pytest.mark.parametrize("script", EXAMPLES, ids=[p.name for p in EXAMPLES])
def test_example_runs(script, tmp_path):
    env_out = tmp_path / "env"
    env_out.mkdir()
    env = dict(os.environ, SEMIFLEX_OUT=str(env_out), MPLBACKEND="Agg")
    out = tmp_path / "missing" / "out"  # a folder that does not exist yet
    args = [str(out)] if script.name in TAKES_DIR else []
    result = subprocess.run(
        [sys.executable, str(script), *args],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 0, f"{script.name} failed:\n{result.stdout}\n{result.stderr}"
    assert result.stdout.strip(), f"{script.name} printed nothing"
    if args:  # the folder given is where the files go, not $SEMIFLEX_OUT
        assert [p for p in out.rglob("*") if p.is_file()], f"{script.name} wrote nothing to DIR"
        assert not any(env_out.iterdir()), f"{script.name} wrote to $SEMIFLEX_OUT, not to DIR"
