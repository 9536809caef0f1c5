"""Tests of semiflex_pin.files: atomic output of a file and of a folder of files."""

from __future__ import annotations

import stat

import pytest
from helpers import raises_exactly

import semiflex_pin as sf
from semiflex_pin.files import atomic_output_dir, atomic_write_text


def test_atomic_write_text_replaces_and_keeps_readable_mode(tmp_path):
    path = tmp_path / "a.txt"
    path.write_text("old")
    assert atomic_write_text(path, "new\r\n") == path
    assert path.read_bytes() == b"new\r\n"
    assert stat.S_IMODE(path.stat().st_mode) == 0o644
    assert [p.name for p in tmp_path.iterdir()] == ["a.txt"]


def test_atomic_write_text_error_names_the_path(tmp_path):
    target = tmp_path / "missing" / "a.txt"
    with raises_exactly(
        sf.OutputError, f"cannot write the page '{target}': No such file or directory"
    ):
        atomic_write_text(target, "x", what="the page ")


def test_output_dir_moves_files_in_order_on_success(tmp_path):
    out = tmp_path / "results"
    with atomic_output_dir(out) as staging:
        staging.path("b.csv").write_text("b")
        staging.path("a.json").write_text("a")
        assert not (out / "b.csv").exists()
    assert staging.written == [out / "b.csv", out / "a.json"]
    assert sorted(p.name for p in out.iterdir()) == ["a.json", "b.csv"]


def test_output_dir_leaves_nothing_on_failure(tmp_path):
    out = tmp_path / "results"
    with pytest.raises(RuntimeError, match="figure failed"):
        with atomic_output_dir(out) as staging:
            staging.path("table.csv").write_text("half")
            raise RuntimeError("figure failed")
    assert list(out.iterdir()) == []


def test_output_dir_that_cannot_be_made(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    with raises_exactly(
        sf.OutputError, f"cannot write to output directory '{blocker / 'out'}': Not a directory"
    ):
        with atomic_output_dir(blocker / "out"):
            pass
