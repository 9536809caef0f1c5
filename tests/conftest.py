"""pytest fixtures shared by the test modules, and the whole suite's default of parallel workers."""

from __future__ import annotations

import contextlib
import fcntl
import io
import json
import os
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from helpers import flat_arm, skew_arm, ur5_arm

import semiflex_pin as sf
from semiflex_pin import cli
from semiflex_pin.core import ArmModel
from semiflex_pin.paper.audit import AuditEntry, run_audit
from semiflex_pin.paper.experiment import arm_for_rig
from semiflex_pin.paper.rig import ReferenceRig
from semiflex_pin.paper.sweep import paper_sweep

#: At most this many pytest-xdist workers for a run of the whole suite, one per core up to
#: it (a worker's peak memory is a few GB with the 32-segment models).
MAX_WORKERS = 4

#: The test files that take longest, longest first (on one core: docs ~100 s, examples
#: ~40 s, the bench's figures ~30 s, the validity study ~15-60 s, the others 10-25 s).
#: Workers take whole files in this order, then the others in their usual order, so that
#: the run does not end waiting on one long file; test_bench early, so that its bench run
#: is written for test_docs (once_per_run) long before test_docs asks. A stale list only
#: balances the workers less well.
LONGEST_FIRST = (
    "test_docs.py",
    "test_examples.py",
    "test_bench.py",
    "test_validity.py",
    "test_wheel.py",
    "test_identification.py",
    "test_threads.py",
    "test_viz.py",
    "test_cli.py",
    "test_lint.py",
    "test_workers.py",
    "test_arm.py",
    "test_clients.py",
    "test_cli_view.py",
    "test_memory.py",
    "test_experiment.py",
    "test_data.py",
    "test_engine.py",
    "test_fe_modes.py",
)


@pytest.hookimpl(tryfirst=True)
def pytest_cmdline_main(config: pytest.Config) -> None:
    """Run the whole suite on one pytest-xdist worker per core (2 on CI), at most MAX_WORKERS.

    Only a run of ``testpaths`` (``pytest`` without paths, ``-k`` and ``-m`` allowed) is
    spread, when pytest-xdist is loaded, the machine has two cores or more and neither
    ``-n`` nor ``--tx`` is given: ``pytest tests/test_x.py``, ``-n 0``, ``-p no:xdist``,
    ``--pdb`` and ``--trace`` run in one process. ``--dist loadfile`` (unless ``--dist``
    says otherwise): each file runs whole in one worker, so that its module fixtures are
    built once (the examples' run, the built wheel, the arms), the files in the order of
    :func:`pytest_collection_modifyitems`.
    """
    if not config.pluginmanager.hasplugin("xdist") or hasattr(config, "workerinput"):
        return
    if config.option.numprocesses is not None or config.getoption("tx"):
        return  # the command line chose
    if config.args_source is not pytest.Config.ArgsSource.TESTPATHS:
        return
    if config.getoption("usepdb", False) or config.getoption("trace", False):
        return
    workers = min(MAX_WORKERS, len(os.sched_getaffinity(0)))
    if workers < 2:
        return
    config.option.numprocesses = workers
    config.option.tx = ["popen"] * workers  # what xdist's own hook makes of -n, before or after
    if config.option.dist == "no":
        config.option.dist = "loadfile"
        config.option.loadscopereorder = False  # the order below, not by number of tests


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """In an xdist worker, the files of LONGEST_FIRST first (each file's tests in order).

    Every worker collects the same order (the controller checks it). In one process the
    order is pytest's own.
    """
    if not hasattr(config, "workerinput"):
        return
    rank = {name: i for i, name in enumerate(LONGEST_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))


@pytest.fixture(scope="session")
def arm() -> sf.FlexibleArm:
    """The planar reference arm."""
    return sf.load_reference_arm(dofs="planar")


@pytest.fixture(scope="session")
def spatial_arm() -> sf.FlexibleArm:
    """The reference arm with spatial deflection blocks."""
    return sf.load_reference_arm(dofs="spatial")


@pytest.fixture(scope="module")
def skew() -> sf.FlexibleArm:
    """A chain that is not planar in any coordinate axis (helpers.SKEW_URDF)."""
    return skew_arm()


@pytest.fixture(scope="module")
def flat() -> sf.FlexibleArm:
    """A planar chain with a -z axis and an in-plane prismatic joint (helpers.PLANAR_URDF)."""
    return flat_arm()


@pytest.fixture(scope="module")
def ref_planar() -> sf.FlexibleArm:
    """A private planar reference arm (the tests attach their own models)."""
    return sf.load_reference_arm("planar")


@pytest.fixture(scope="module")
def ref_spatial() -> sf.FlexibleArm:
    """A private spatial reference arm."""
    return sf.load_reference_arm("spatial")


@pytest.fixture(scope="module")
def ur5() -> sf.FlexibleArm:
    """ur5 from example-robot-data, its two long links flexible (helpers.ur5_arm)."""
    return ur5_arm()


@pytest.fixture(scope="module")
def ur5_beam(ur5) -> sf.BeamModel:
    """A beam model of :func:`ur5`: an 80 x 4 mm aluminium tube."""
    return sf.BeamModel(ur5, sf.TubeSection(0.08, 0.004), sf.Material.aluminium())


@pytest.fixture(scope="module")
def rig_arm() -> ArmModel:
    """The arm of the paper's reference rig (its beam model as the deflection model)."""
    return arm_for_rig(ReferenceRig.from_json())


@pytest.fixture(scope="module")
def sweep_theta():
    """The paper's sweep: joint angles, shape (480, 2) [deg], and payloads (480,) [kg]."""
    sweep = paper_sweep()
    return np.stack([sweep.theta1_deg, sweep.theta2_deg], axis=-1), sweep.load_kg


@pytest.fixture(scope="session")
def audit_entries() -> list[AuditEntry]:
    """The entries of the paper's equation audit (semiflex_pin.paper.audit.run_audit).

    Not timed (a busy machine is no defect): tests/test_cases.py checks that the audit is
    built once and cached.
    """
    return run_audit()


def once_per_run(tmp_path_factory: pytest.TempPathFactory, name: str, make: Callable[[], Any]):
    """``make()``, computed once per run however many xdist workers need it.

    In a worker, the first to ask computes it under a file lock and writes it as JSON in
    the run's temporary folder (shared by its workers); the others wait for it and read
    it. In one process, ``make()`` itself (the session fixture computes it once).
    """
    if not os.environ.get("PYTEST_XDIST_WORKER"):
        return make()
    root = tmp_path_factory.getbasetemp().parent  # popen-gwN's parent: the run's own
    path = root / f"{name}.json"
    with open(root / f"{name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # released when the file closes
        if path.exists():
            return json.loads(path.read_text())
        value = make()
        path.write_text(json.dumps(value))
        return value


def run_bench() -> dict:
    """``semiflex bench --json`` with a tiny size (N = 200, one repeat), parsed."""
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert cli.main(["bench", "--json", "--size", "200", "--repeats", "1"]) == 0
    return json.loads(out.getvalue())


@pytest.fixture(scope="session")
def bench_result(tmp_path_factory) -> dict:
    """:func:`run_bench`, once per run (test_bench and test_docs may run in two workers)."""
    return once_per_run(tmp_path_factory, "bench_result", run_bench)
