"""The suite's default of parallel workers (tests/conftest.py's pytest_cmdline_main)."""

from __future__ import annotations

import json
import os
import threading
import time
from types import SimpleNamespace

import pytest
from conftest import (
    LONGEST_FIRST,
    MAX_WORKERS,
    once_per_run,
    pytest_cmdline_main,
    pytest_collection_modifyitems,
)
from helpers import REPO

TESTPATHS = pytest.Config.ArgsSource.TESTPATHS
ARGS = pytest.Config.ArgsSource.ARGS


def config(source=TESTPATHS, xdist=True, worker=False, **options) -> SimpleNamespace:
    """A stand-in for pytest's Config after parsing: its options, plugins and arguments."""
    values = {"numprocesses": None, "dist": "no", "tx": [], "usepdb": False, "trace": False}
    values["loadscopereorder"] = True
    values.update(options)
    found = SimpleNamespace(
        option=SimpleNamespace(**values),
        pluginmanager=SimpleNamespace(hasplugin=lambda name: xdist and name == "xdist"),
        getoption=lambda name, default=None: values.get(name, default),
        args_source=source,
    )
    if worker:
        found.workerinput = {"workerid": "gw0"}
    return found


def chosen(cfg: SimpleNamespace) -> tuple:
    given = cfg.option.numprocesses, list(cfg.option.tx)
    pytest_cmdline_main(cfg)
    if cfg.option.numprocesses != given[0]:  # the hook chose: one local process per worker
        assert cfg.option.tx == ["popen"] * cfg.option.numprocesses
    else:
        assert cfg.option.tx == given[1]
    if cfg.option.dist == "loadfile" and given[0] is None:  # the hook's file order, kept
        assert cfg.option.loadscopereorder is False
    return cfg.option.numprocesses, cfg.option.dist


@pytest.fixture
def cores(monkeypatch):
    def set_cores(n: int) -> None:
        monkeypatch.setattr(os, "sched_getaffinity", lambda pid: set(range(n)))

    return set_cores


def test_the_whole_suite_runs_on_one_worker_per_core(cores):
    cores(2)  # the CI machine
    assert chosen(config()) == (2, "loadfile")
    cores(3)
    assert chosen(config(dist="worksteal")) == (3, "worksteal")  # --dist alone keeps its mode
    cores(64)
    assert chosen(config()) == (MAX_WORKERS, "loadfile")


def test_one_process_unless_the_whole_suite_runs_on_two_cores_or_more(cores):
    cores(8)
    assert chosen(config(source=ARGS)) == (None, "no")  # pytest tests/test_x.py
    assert chosen(config(xdist=False)) == (None, "no")  # -p no:xdist, or not installed
    assert chosen(config(numprocesses=0)) == (0, "no")  # -n 0
    assert chosen(config(numprocesses=3, dist="load")) == (3, "load")  # -n 3
    assert chosen(config(tx=["popen"])) == (None, "no")
    assert chosen(config(usepdb=True)) == (None, "no")
    assert chosen(config(trace=True)) == (None, "no")
    assert chosen(config(worker=True)) == (None, "no")  # a worker runs what it is sent
    cores(1)
    assert chosen(config()) == (None, "no")


def test_workers_take_the_longest_files_first():
    assert all((REPO / "tests" / name).is_file() for name in LONGEST_FIRST)
    assert len(set(LONGEST_FIRST)) == len(LONGEST_FIRST)

    def item(nodeid: str) -> SimpleNamespace:
        return SimpleNamespace(nodeid=nodeid, path=REPO / "tests" / nodeid.split("::")[0])

    names = ["test_arm.py::a", "test_ik.py::b", "test_docs.py::c", "test_arm.py::d"]
    names += ["test_docs.py::e", "test_zeta.py::f"]
    for worker, expected in (
        (True, ["c", "e", "a", "d", "b", "f"]),  # docs, arm, then the others in their order
        (False, ["a", "b", "c", "d", "e", "f"]),  # one process: pytest's order
    ):
        items = [item(n) for n in names]
        pytest_collection_modifyitems(config(worker=worker), items)
        assert [i.nodeid.split("::")[1] for i in items] == expected


def test_a_value_for_every_worker_is_computed_once(tmp_path, monkeypatch):
    made = []

    def make() -> dict:
        made.append(1)
        time.sleep(0.2)  # the other worker asks meanwhile and waits for it
        return {"figures": [1.5, "x"]}

    def factory(worker: str) -> SimpleNamespace:  # the run's folder: tmp_path
        return SimpleNamespace(getbasetemp=lambda: tmp_path / f"popen-{worker}")

    monkeypatch.setenv("PYTEST_XDIST_WORKER", "gw0")
    found: list = []
    threads = [
        threading.Thread(target=lambda w=w: found.append(once_per_run(factory(w), "v", make)))
        for w in ("gw0", "gw1")
    ]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert made == [1] and found == [{"figures": [1.5, "x"]}] * 2
    assert json.loads((tmp_path / "v.json").read_text()) == found[0]
    monkeypatch.delenv("PYTEST_XDIST_WORKER")  # one process: computed by each call
    assert once_per_run(factory("gw0"), "v", make) == found[0] and made == [1, 1]
