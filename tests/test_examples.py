"""Every example script runs to completion; those that take a folder write into it.

The scripts run as ``python examples/x.py [DIR]`` would, each in a child forked from one
interpreter that has imported the package (tests/example_runner.py, checked here too).
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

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


#: Options for the scripts whose study another test runs in full: the script itself (its
#: options, main and report) runs here at a smaller size. tests/test_validity.py runs the
#: validity study's measure and report with 40 configurations per family against k = 32.
OPTIONS = {"validity_study.py": ["--segments", "8"]}

#: A script that shows what the runner gives it (tests/example_runner.py), run with each
#: argument of PROBES: its argv, sys.path[0], __name__, folder, environment, exit code, and
#: stdout and stderr apart; a traceback gives exit code 1, a script past its timeout is killed.
PROBE = """\
import os, sys, time
print(sys.argv[1:], sys.path[0], __name__, os.getcwd(), os.environ["PROBE"])
print("to stderr", file=sys.stderr)
if sys.argv[1] == "fail":
    raise ValueError("failed on purpose")
if sys.argv[1] == "hang":
    sys.stdout.flush()
    time.sleep(600)
raise SystemExit(int(sys.argv[1]))
"""
PROBES = ("0", "3", "fail", "hang")


@dataclass(frozen=True)
class Run:
    """One script run: what it did, and its folders."""

    returncode: int
    stdout: str
    stderr: str
    cwd: Path
    out: Path | None  # the folder given as its argument (a script of TAKES_DIR)


def job(
    script: Path, args: list[str], folder: Path, env: dict[str, str], timeout: float = 300
) -> dict:
    """A job of tests/example_runner.py: ``python SCRIPT ARGS`` in ``folder``, ``timeout`` [s]."""
    return {
        "script": str(script),
        "args": args,
        "cwd": str(folder),
        "env": env,
        "stdout": str(folder / "stdout.txt"),
        "stderr": str(folder / "stderr.txt"),
        "timeout": timeout,
    }


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> dict[str, Run]:
    """Every example run as ``python examples/x.py [DIR]``, and the probes, by name.

    Each in a folder of its own, with ``$SEMIFLEX_OUT`` set (``SEMIFLEX_OUT/``) and, for the
    scripts that take one, a folder argument that does not exist yet (``missing/out``). One
    interpreter (tests/example_runner.py) imports the package once and forks a child per
    script.
    """
    root = tmp_path_factory.mktemp("examples")
    jobs, outs = [], {}
    for script in EXAMPLES:
        folder = root / script.stem
        (folder / "SEMIFLEX_OUT").mkdir(parents=True)
        args = []
        if script.name in TAKES_DIR:
            outs[script.name] = folder / "missing" / "out"
            args = [str(outs[script.name])]
        env = {"SEMIFLEX_OUT": str(folder / "SEMIFLEX_OUT")}
        jobs.append(job(script, [*args, *OPTIONS.get(script.name, [])], folder, env))
    probe = root / "bin" / "probe.py"
    probe.parent.mkdir()
    probe.write_text(PROBE)
    for arg in PROBES:
        (root / f"probe-{arg}").mkdir()
        timeout = 1 if arg == "hang" else 300
        jobs.append(job(probe, [arg], root / f"probe-{arg}", {"PROBE": f"probe {arg}"}, timeout))
    path = root / "jobs.json"
    path.write_text(json.dumps(jobs))
    done = subprocess.run(
        [sys.executable, str(REPO / "tests" / "example_runner.py"), str(path)],
        cwd=root,
        env=dict(os.environ, MPLBACKEND="Agg"),
        capture_output=True,
        text=True,
        timeout=300 * len(jobs),
    )
    assert done.returncode == 0, f"the example runner failed:\n{done.stdout}\n{done.stderr}"
    found = {}
    for ran in json.loads(path.read_text()):
        name = Path(ran["script"]).name if ran["script"] != str(probe) else ran["args"][0]
        found[name] = Run(
            ran["returncode"],
            Path(ran["stdout"]).read_text(),
            Path(ran["stderr"]).read_text(),
            Path(ran["cwd"]),
            outs.get(name),
        )
    return found


@pytest.mark.parametrize("script", EXAMPLES, ids=[p.name for p in EXAMPLES])
def test_example_runs(script, runs):
    result = runs[script.name]
    assert result.returncode == 0, f"{script.name} failed:\n{result.stdout}\n{result.stderr}"
    assert result.stdout.strip(), f"{script.name} printed nothing"
    if result.out is not None:  # the folder given is where the files go, not $SEMIFLEX_OUT
        files = [p for p in result.out.rglob("*") if p.is_file()]
        assert files, f"{script.name} wrote nothing to DIR"
        wrong = any((result.cwd / "SEMIFLEX_OUT").iterdir())
        assert not wrong, f"{script.name} wrote to $SEMIFLEX_OUT, not to DIR"


def test_the_runner_runs_a_script_as_python_does(runs):
    assert [runs[arg].returncode for arg in PROBES] == [0, 3, 1, -signal.SIGKILL]
    bin_dir = runs["0"].cwd.parent / "bin"
    for arg in PROBES:
        cwd = runs[arg].cwd
        assert runs[arg].stdout == f"['{arg}'] {bin_dir} __main__ {cwd} probe {arg}\n"
    assert runs["3"].stderr == "to stderr\n"
    assert runs["fail"].stderr.startswith("to stderr\nTraceback (most recent call last):\n")
    assert runs["fail"].stderr.endswith("\nValueError: failed on purpose\n")
