"""Tests of semiflex_pin.files: atomic output of a file and of a folder of files."""

from __future__ import annotations

import os
import stat

import pytest
from helpers import raises_exactly

import semiflex_pin as sf
from semiflex_pin.files import atomic_output_dir, atomic_write_text, check_output_dir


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
    assert list(tmp_path.iterdir()) == []


def test_output_dir_that_cannot_be_made(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    with raises_exactly(
        sf.OutputError, f"cannot write to output directory '{blocker / 'out'}': Not a directory"
    ):
        with atomic_output_dir(blocker / "out"):
            pass


# ---------------------------------------------------------------------- a result set, whole
OLD_SET = {"table.csv": "old table\n", "summary.json": '{"old": true}\n'}
NEW_SET = {"table.csv": "new table\n", "summary.json": '{"new": true}\n'}


def _write_set(out, files, names=None):
    with atomic_output_dir(out, names) as staging:
        for name, text in files.items():
            staging.path(name).write_text(text)
    return staging


def _content(folder):
    return {p.name: p.read_text() for p in folder.iterdir()}


class FailingRenames:
    """os.rename and os.replace, counted together; the calls numbered in ``fail`` raise."""

    def __init__(self, monkeypatch, fail=()):
        self.calls = 0
        self.fail = set(fail)
        for name in ("rename", "replace"):
            monkeypatch.setattr(os, name, self._wrap(getattr(os, name)))

    def _wrap(self, real):
        def move(src, dst, *args, **kwargs):
            self.calls += 1
            if self.calls in self.fail:
                raise OSError(28, "No space left on device")
            return real(src, dst, *args, **kwargs)

        return move


def test_output_dir_replaces_the_previous_set_whole(tmp_path):
    out = tmp_path / "results"
    _write_set(out, OLD_SET)
    os.chmod(out, 0o750)
    staging = _write_set(out, NEW_SET, names=NEW_SET)
    assert _content(out) == NEW_SET
    assert staging.written == [out / "table.csv", out / "summary.json"]
    assert stat.S_IMODE(out.stat().st_mode) == 0o750  # the folder keeps its permissions
    assert [p.name for p in tmp_path.iterdir()] == ["results"]  # no temporary folder left


def test_a_failure_while_moving_into_place_keeps_the_previous_set(tmp_path, monkeypatch):
    out = tmp_path / "results"
    _write_set(out, OLD_SET)
    counting = FailingRenames(monkeypatch)
    _write_set(tmp_path / "dry", NEW_SET)
    _write_set(tmp_path / "dry", NEW_SET)  # replacing a set: every rename it takes
    moves = counting.calls - 1  # the first run renamed once (nothing to replace)
    assert moves >= 2
    for k in range(1, moves + 1):
        FailingRenames(monkeypatch, fail={k})
        with raises_exactly(
            sf.OutputError, f"cannot write to output directory '{out}': No space left on device"
        ):
            _write_set(out, NEW_SET)
        assert _content(out) == OLD_SET, f"rename {k} failed"  # not a mix of old and new
        assert sorted(p.name for p in tmp_path.iterdir()) == ["dry", "results"]


def test_when_the_previous_set_cannot_be_put_back_the_message_says_where_it_is(
    tmp_path, monkeypatch
):
    out = tmp_path / "results"
    _write_set(out, OLD_SET)
    FailingRenames(monkeypatch, fail={2, 3})  # the new set's rename, then the way back
    with pytest.raises(sf.OutputError) as err:
        _write_set(out, NEW_SET)
    (aside,) = [p for p in tmp_path.iterdir() if p.name != "results"]
    assert str(err.value) == (
        f"cannot write to output directory '{out}': No space left on device; the previous "
        f"results could not be put back and are in '{aside}'"
    )
    assert not out.exists() and _content(aside) == OLD_SET


def test_a_folder_with_other_files_is_refused_before_and_after(tmp_path):
    out = tmp_path / "results"
    _write_set(out, OLD_SET)
    (out / "notes.txt").write_text("mine")
    message = (
        f"cannot write to output directory '{out}': it holds notes.txt, which the result set "
        "would not keep (it replaces the whole folder): move them away or choose another folder"
    )
    with raises_exactly(sf.OutputError, message):
        check_output_dir(out, NEW_SET)
    ran = []
    with raises_exactly(sf.OutputError, message):  # names given: refused before the block
        with atomic_output_dir(out, NEW_SET):
            ran.append(True)
    assert ran == []
    with raises_exactly(sf.OutputError, message):  # no names: refused before the swap
        _write_set(out, NEW_SET)
    assert _content(out) == {**OLD_SET, "notes.txt": "mine"}
    assert [p.name for p in tmp_path.iterdir()] == ["results"]


def test_output_dir_refuses_the_working_directory_and_a_file(tmp_path, monkeypatch):
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    for out in (work, tmp_path, "."):
        with raises_exactly(
            sf.OutputError,
            f"cannot write to output directory '{out}': it is the working directory or one "
            "of its parents",
        ):
            _write_set(out, NEW_SET)
    (tmp_path / "f").write_text("")
    with raises_exactly(
        sf.OutputError,
        f"cannot write to output directory '{tmp_path / 'f'}': it is not a directory",
    ):
        _write_set(tmp_path / "f", NEW_SET)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f", "work"]


def test_output_dir_follows_a_link_and_makes_missing_parents(tmp_path):
    real = tmp_path / "real"
    _write_set(real, OLD_SET)
    (tmp_path / "link").symlink_to(real)
    _write_set(tmp_path / "link", NEW_SET)
    assert (tmp_path / "link").is_symlink() and _content(real) == NEW_SET
    _write_set(tmp_path / "a" / "b" / "c", NEW_SET)
    assert _content(tmp_path / "a" / "b" / "c") == NEW_SET


def test_a_claimed_file_that_was_not_written(tmp_path):
    with raises_exactly(
        sf.OutputError,
        f"cannot write to output directory '{tmp_path / 'o'}': 'x.csv' was not written",
    ):
        with atomic_output_dir(tmp_path / "o") as staging:
            staging.path("x.csv")
    assert list(tmp_path.iterdir()) == []
