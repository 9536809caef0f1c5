"""Atomic output: a text file, or a folder of result files, written all or nothing."""

from __future__ import annotations

import contextlib
import os
import re
import secrets
import shutil
import stat
import tempfile
from collections.abc import Iterable, Iterator
from pathlib import Path

from .exceptions import OutputError


def atomic_write_text(path: str | os.PathLike, text: str, what: str = "") -> Path:
    """Write a text file atomically: a temporary file next to it, then ``os.replace``.

    Args:
        path: File to write.
        text: Its content (UTF-8, newlines kept as given).
        what: Words before the path in an error message, e.g. ``"URDF to "``.

    Returns:
        The path written.

    Raises:
        OutputError: The file cannot be written (the target is left untouched).
    """
    path = Path(path)
    tmp: str | None = None
    try:
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
        with os.fdopen(fd, "w", encoding="utf-8", newline="") as fh:
            fh.write(text)
        os.chmod(tmp, 0o644)  # mkstemp makes 0600 files
        os.replace(tmp, path)
    except OSError as err:
        if tmp is not None:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
        raise OutputError(f"cannot write {what}{str(path)!r}: {err.strerror or err}") from err
    return path


class Staging:
    """The folder a result set is written into before it replaces the output folder.

    Attributes:
        tmp: The temporary folder, next to the output folder.
        names: File names claimed with :meth:`path`, in order.
        written: The files of the output folder, once the set replaced it.
    """

    def __init__(self, tmp: Path) -> None:
        self.tmp = tmp
        self.names: list[str] = []
        self.written: list[Path] = []

    def path(self, name: str) -> Path:
        """Where to write the file ``name`` of the result set."""
        self.names.append(name)
        return self.tmp / name


def _dir_error(out_dir: Path, reason: object) -> OutputError:
    return OutputError(f"cannot write to output directory {str(out_dir)!r}: {reason}")


def check_output_dir(out_dir: str | os.PathLike, names: Iterable[str] | None = None) -> Path:
    """Check that a result set may replace the output folder, before anything is written.

    A result set replaces the whole folder, so the folder may hold only files of the set
    (an earlier run's): anything else would be lost, and is refused. The folder may not
    exist yet. Nothing is created or changed.

    Args:
        out_dir: The output folder.
        names: File names of the result set; None skips the check of the folder's content.

    Returns:
        The folder's real path (symbolic links resolved): where the set will be placed.

    Raises:
        OutputError: ``out_dir`` is not a folder, is the working directory or one of its
            parents, cannot be listed, or holds something that is not in ``names``.
    """
    out_dir = Path(out_dir)
    real = Path(os.path.realpath(out_dir))
    try:
        cwd = Path.cwd().resolve()
    except OSError:  # a working directory that was removed has no path
        cwd = None
    if cwd is not None and (real == cwd or real in cwd.parents):
        raise _dir_error(out_dir, "it is the working directory or one of its parents")
    if os.path.lexists(real) and not real.is_dir():
        raise _dir_error(out_dir, "it is not a directory")
    if names is None or not real.is_dir():
        return real
    try:
        entries = os.listdir(real)
    except OSError as err:
        raise _dir_error(out_dir, err.strerror or err) from err
    other = sorted(set(entries) - set(names))
    if other:
        shown = ", ".join(other[:5]) + (f" and {len(other) - 5} more" if len(other) > 5 else "")
        raise _dir_error(
            out_dir,
            f"it holds {shown}, which the result set would not keep (it replaces the whole "
            "folder): move them away or choose another folder",
        )
    return real


#: Marker in the name of a staging folder: ``.<out>.semiflex-<pid>-<hex>`` next to ``<out>``.
STAGING_MARK = "semiflex"


def _staging_name(real: Path) -> re.Pattern[str]:
    """The names of the staging folders of ``real``: ``.<name>.semiflex-[<pid>-]<hex>``.

    The pid is that of the process writing it (absent in versions before it was added).
    A name ending in ``.old`` (a previous result set renamed aside) does not match.
    """
    return re.compile(rf"^\.{re.escape(real.name)}\.{STAGING_MARK}-(?:(\d+)-)?[0-9a-f]{{8}}$")


def _alive(pid: int) -> bool:
    """Whether a process of this id runs (or may: one of another user counts as running)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError, OSError):
        return True
    return True


def remove_stale_staging(out_dir: str | os.PathLike) -> list[Path]:
    """Remove the staging folders that runs killed before they finished left next to a folder.

    A run that is killed (SIGKILL, a power cut; the CLI cleans up on SIGINT and SIGTERM)
    leaves its hidden staging folder ``.<out>.semiflex-<pid>-<hex>`` behind. The next
    result set written to the same ``out_dir`` removes those whose process no longer runs
    (and those of versions that did not write the pid), never a running one's, and never a
    ``.old`` folder (a previous result set renamed aside, which may be the only copy).

    Args:
        out_dir: The output folder.

    Returns:
        The folders removed.
    """
    real = Path(os.path.realpath(out_dir))
    pattern = _staging_name(real)
    try:
        entries = os.listdir(real.parent)
    except OSError:
        return []
    removed = []
    for entry in entries:
        match = pattern.match(entry)
        if match is None or (match.group(1) is not None and _alive(int(match.group(1)))):
            continue
        path = real.parent / entry
        if path.is_dir() and not path.is_symlink():
            shutil.rmtree(path, ignore_errors=True)
            removed.append(path)
    return removed


def _sibling(real: Path) -> Path:
    """A new empty hidden folder next to ``real`` (the parent folders created if missing)."""
    for _ in range(100):
        path = real.parent / f".{real.name}.{STAGING_MARK}-{os.getpid()}-{secrets.token_hex(4)}"
        try:
            os.mkdir(path)  # honours the umask, unlike mkdtemp's 0700
        except FileNotFoundError:
            real.parent.mkdir(parents=True, exist_ok=True)
            os.mkdir(path)
        except FileExistsError:
            continue
        return path
    raise FileExistsError(f"no free temporary name next to {str(real)!r}")


def _replace(out_dir: Path, real: Path, tmp: Path) -> None:
    """Put the folder ``tmp`` in the place of ``real`` by renames; on failure keep ``real``."""
    if not real.is_dir():
        os.rename(tmp, real)
        return
    os.chmod(tmp, stat.S_IMODE(os.stat(real).st_mode))  # the folder keeps its permissions
    old = tmp.with_name(tmp.name + ".old")
    os.rename(real, old)
    try:
        os.rename(tmp, real)
    except OSError as err:
        try:
            os.rename(old, real)  # the previous set goes back, untouched
        except OSError:
            raise _dir_error(
                out_dir,
                f"{err.strerror or err}; the previous results could not be put back and are "
                f"in {str(old)!r}",
            ) from err
        raise
    shutil.rmtree(old, ignore_errors=True)


@contextlib.contextmanager
def atomic_output_dir(
    out_dir: str | os.PathLike, names: Iterable[str] | None = None
) -> Iterator[Staging]:
    """Write a result set that replaces the output folder whole, or not at all.

    The files are written into a temporary folder next to ``out_dir``; when the ``with``
    block succeeds, that folder takes the place of ``out_dir`` by renames (the previous
    folder is renamed aside, the new one into place, the previous one removed). If
    anything fails, the previous folder is left exactly as it was and the temporary one
    removed::

        with atomic_output_dir("results", names=["table.csv"]) as staging:
            staging.path("table.csv").write_text(text)
        staging.written  # [Path("results/table.csv")]

    The folder may hold only files of the result set (see :func:`check_output_dir`):
    checked against ``names`` before the block (if given) and against the files written
    after it. A symbolic link to a folder is followed: the set replaces the folder it
    points to. Staging folders of the same output left by killed runs are removed first
    (:func:`remove_stale_staging`).

    Args:
        out_dir: The output folder (created if missing, with its parents).
        names: File names of the result set, to refuse an unsuitable folder up front.

    Raises:
        OutputError: The folder or a file cannot be written, a claimed file was not
            written, or the folder holds files that are not part of the set.
    """
    out_dir = Path(out_dir)
    real = check_output_dir(out_dir, names)
    remove_stale_staging(out_dir)
    try:
        tmp = _sibling(real)
    except OSError as err:
        raise _dir_error(out_dir, err.strerror or err) from err
    staging = Staging(tmp)
    try:
        yield staging
        for name in staging.names:
            if not os.path.lexists(tmp / name):
                raise _dir_error(out_dir, f"{name!r} was not written")
        check_output_dir(out_dir, os.listdir(tmp))
        _replace(out_dir, real, tmp)
        staging.written = [out_dir / name for name in staging.names]
    except OutputError:
        raise
    except OSError as err:
        raise _dir_error(out_dir, err.strerror or err) from err
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
