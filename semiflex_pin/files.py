"""Atomic output: a text file, or a folder of result files, written all or nothing."""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from collections.abc import Iterator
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
    """A temporary folder inside the output folder; its files move into place at the end.

    Attributes:
        tmp: The temporary folder.
        names: File names claimed with :meth:`path`, in order.
        written: The files moved into the output folder, once the block succeeded.
    """

    def __init__(self, tmp: Path) -> None:
        self.tmp = tmp
        self.names: list[str] = []
        self.written: list[Path] = []

    def path(self, name: str) -> Path:
        """Where to write the file ``name`` (moved into the output folder on success)."""
        self.names.append(name)
        return self.tmp / name


@contextlib.contextmanager
def atomic_output_dir(out_dir: str | os.PathLike) -> Iterator[Staging]:
    """Write result files so that a failed run leaves no half-written file.

    Files are written into a temporary folder inside ``out_dir`` (created if missing) and
    moved into place with ``os.replace`` only when the ``with`` block succeeds::

        with atomic_output_dir("results") as staging:
            staging.path("table.csv").write_text(text)
        staging.written  # [Path("results/table.csv")]

    Raises:
        OutputError: The folder or a file cannot be written.
    """
    out_dir = Path(out_dir)
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=".semiflex-tmp-", dir=out_dir))
    except OSError as err:
        raise OutputError(
            f"cannot write to output directory {str(out_dir)!r}: {err.strerror or err}"
        ) from err
    staging = Staging(tmp)
    try:
        yield staging
        for name in staging.names:
            os.replace(tmp / name, out_dir / name)
            staging.written.append(out_dir / name)
    except OutputError:
        raise
    except OSError as err:
        raise OutputError(
            f"cannot write to output directory {str(out_dir)!r}: {err.strerror or err}"
        ) from err
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
