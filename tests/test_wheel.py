"""The built wheel, installed in a fresh virtual environment, runs the README's first command.

``pip wheel --no-deps`` builds the wheel from a copy of the checkout (so that no
``build/`` is left in it, nor read from it), without build isolation (setuptools and wheel
come from the test environment, no index needed). The fresh environment installs that
wheel alone (``--no-deps``) and reaches the dependencies through a ``.pth`` file naming the
test environment's site-packages (``site.addsitedir``, after the fresh environment's own
site-packages, so that the wheel's copy of semiflex_pin is found before the test
environment's editable install: checked). Installing the dependencies
from PyPI instead would take minutes and the network. Then ``semiflex fk`` and ``semiflex
reproduce`` run from an empty folder: the URDF, the rig file and the readings come from the
wheel.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import sysconfig
import venv
import zipfile
from pathlib import Path

import pytest
from helpers import REPO

import semiflex_pin as sf

#: Left out of the copy: not sources, and some are written while the suite runs (another
#: worker's hypothesis database, caches).
NOT_SOURCES = (
    ".git",
    ".venv",
    "build",
    "dist",
    "site",
    "*.egg-info",
    "__pycache__",
    ".*_cache",
    ".hypothesis",
    "semiflex-results",
)
DATA = ("semiflex_2dof.urdf", "semiflex_2dof_rig.json", "semiflex_2dof_synthetic_readings.csv")


def run(cmd: list[str], **kwargs) -> subprocess.CompletedProcess:
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=600, **kwargs)
    assert done.returncode == 0, f"{' '.join(cmd)} failed:\n{done.stdout}\n{done.stderr}"
    return done


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("wheel")
    build = tmp_path_factory.mktemp("build")
    # a copy of the checkout's sources: setuptools writes its build/ beside pyproject.toml,
    # and a stale build/lib there (a module since moved) would end up in the wheel
    source = build / "source"
    shutil.copytree(REPO, source, ignore=shutil.ignore_patterns(*NOT_SOURCES))
    env = dict(os.environ, PIP_NO_INDEX="1", TMPDIR=str(build))
    cmd = [sys.executable, "-m", "pip", "wheel", str(source), "--no-deps", "--no-build-isolation"]
    run([*cmd, "-q", "-w", str(out)], env=env, cwd=build)
    (path,) = out.glob("semiflex_pin-*.whl")
    return path


@pytest.fixture(scope="module")
def fresh_env(wheel, tmp_path_factory) -> Path:
    home = tmp_path_factory.mktemp("venv")
    venv.EnvBuilder(with_pip=False).create(home)
    python = home / "bin" / "python"
    purelib = run([str(python), "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"])
    site = Path(purelib.stdout.strip())
    # addsitedir, so that the .pth files there that place Pinocchio (cmeel) take effect too
    line = f"import site; site.addsitedir({sysconfig.get_path('purelib')!r})\n"
    (site / "zz_test_env.pth").write_text(line)
    pip = [sys.executable, "-m", "pip", "--python", str(python), "install", "-q", "--no-deps"]
    run([*pip, "--no-index", str(wheel)], env=dict(os.environ, PIP_NO_INDEX="1"))
    return home


def test_the_wheel_holds_the_package_and_its_data(wheel):
    names = zipfile.ZipFile(wheel).namelist()
    assert wheel.name.startswith(f"semiflex_pin-{sf.__version__}-")
    for name in DATA:
        assert f"semiflex_pin/models/{name}" in names
    assert "semiflex_pin/py.typed" in names
    sources = {p.relative_to(REPO).as_posix() for p in (REPO / "semiflex_pin").rglob("*.py")}
    assert sorted(sources - set(names)) == []  # every module, subpackages included
    meta = next(n for n in names if n.endswith(".dist-info/METADATA"))
    text = zipfile.ZipFile(wheel).read(meta).decode()
    assert f"Version: {sf.__version__}" in text and "Project-URL: Paper," in text
    assert not [n for n in names if n.startswith(("tests/", "docs/", "examples/"))]


def test_the_installed_wheel_runs_fk_and_reproduce(fresh_env, tmp_path, capsys):
    python = fresh_env / "bin" / "python"
    where = run(
        [str(python), "-c", "import semiflex_pin; print(semiflex_pin.__file__)"], cwd=tmp_path
    )
    assert Path(where.stdout.strip()).is_relative_to(fresh_env), where.stdout

    semiflex = str(fresh_env / "bin" / "semiflex")
    fk = run([semiflex, "fk"], cwd=tmp_path)
    from semiflex_pin.cli import main

    assert main(["fk"]) == 0
    assert fk.stdout == capsys.readouterr().out

    reproduce = run([semiflex, "reproduce", "--quiet"], cwd=tmp_path)
    assert reproduce.stdout == ""
    written = sorted(p.name for p in (tmp_path / "semiflex-results").iterdir())
    assert written == [
        "fig10-12_link1_deflection.png",
        "fig13_link2_deflection.png",
        "fig14_dpx.png",
        "fig15_dpy.png",
        "summary.json",
        "sweep.csv",
    ]
    measured = run([semiflex, "reproduce", "--deflection", "measured", "--out", "m"], cwd=tmp_path)
    assert "max |dpx| = 5.7" in measured.stdout
