"""Raw-readings files of the paper's gauges: the :class:`Readings` of a CSV, and the CSV text.

One row per configuration, load and link, with the joint angles, the gauge stations and
what the strain and deflection gauges read (columns :data:`READING_COLUMNS`, SI units).
:mod:`.gauges` makes synthetic readings, :mod:`.measured` turns them into deflections.
"""

from __future__ import annotations

import csv
import math
import os
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..exceptions import MeasurementError

__all__ = [
    "NUMERIC_COLUMNS",
    "READING_COLUMNS",
    "Readings",
    "read_readings",
    "readings_csv_text",
    "write_readings",
]

#: Columns of a raw-readings CSV, after the joint-angle columns ``theta1_deg, theta2_deg, …``.
#: One row per configuration, load and link; SI units (strain is dimensionless).
READING_COLUMNS: tuple[str, ...] = (
    "load_kg",  # payload hanging at the tip [kg]
    "link",  # name of the flexible link the row belongs to
    "length_m",  # link length L, joint to distal frame [m]
    "x_gauge1_m",  # station of strain gauges 1 (upper and lower surface), from the joint [m]
    "x_gauge2_m",  # station of strain gauges 2 [m]
    "x_gauge3_m",  # station of gauge 3, where the first deflection is read [m]
    "strain_upper_1",  # strain at station 1, upper (+y) surface, tension positive [-]
    "strain_lower_1",  # strain at station 1, lower (−y) surface [-]
    "strain_upper_2",  # strain at station 2, upper surface [-]
    "strain_lower_2",  # strain at station 2, lower surface [-]
    "defl_gauge3_m",  # deflection along the link's y at station 3 [m]
    "defl_tip_m",  # deflection along the link's y at the link's distal end [m]
)

#: The numeric columns of :data:`READING_COLUMNS` (all but ``link``), in order.
NUMERIC_COLUMNS: tuple[str, ...] = tuple(c for c in READING_COLUMNS if c != "link")
_THETA = re.compile(r"^theta(\d+)_deg$")


@dataclass(frozen=True)
class Readings:
    """Raw readings of a measurement campaign, one entry per CSV row.

    Attributes:
        theta_deg: Joint angles of each row, shape (N, n) [deg].
        load: Payload hanging at the tip, shape (N,) [kg].
        link: Link name of each row, shape (N,).
        columns: Every numeric column of :data:`READING_COLUMNS` by name, each shape (N,).
        lines: Line number of each row in the file (1-based, comments and header counted).
        source: Free-text label of where the readings come from (the ``source`` column or
            the file's ``#`` comment lines), e.g. ``"SYNTHETIC …"``.
        name: Where the readings were read from, for messages.
    """

    theta_deg: np.ndarray
    load: np.ndarray
    link: np.ndarray
    columns: dict[str, np.ndarray]
    lines: np.ndarray
    source: str
    name: str

    def __len__(self) -> int:
        return len(self.load)

    @classmethod
    def from_columns(
        cls,
        theta_deg: np.ndarray,
        link: Sequence[str],
        columns: dict[str, np.ndarray],
        source: str = "",
        name: str = "<readings>",
    ) -> Readings:
        """Readings from arrays, e.g. the output of :func:`~.gauges.simulate_readings`.

        Args:
            theta_deg: Joint angles, shape (N, n) [deg].
            link: Link name per row, length N.
            columns: Every numeric column of :data:`READING_COLUMNS` (``load_kg`` included).
            source: Label of where the readings come from.
            name: Name used in messages.

        Raises:
            MeasurementError: A missing column.
        """
        for col in NUMERIC_COLUMNS:
            if col not in columns:
                raise MeasurementError(f"{name}: missing column {col!r}")
        cols = {c: np.asarray(columns[c], dtype=float) for c in NUMERIC_COLUMNS}
        return cls(
            theta_deg=np.asarray(theta_deg, dtype=float),
            load=cols["load_kg"],
            link=np.asarray(link),
            columns=cols,
            lines=np.arange(len(link)) + 2,
            source=source,
            name=name,
        )


def read_readings(path: str | os.PathLike) -> Readings:
    """Read a raw-readings CSV (columns :data:`READING_COLUMNS`, see the README).

    Lines starting with ``#`` are comments (kept as :attr:`Readings.source`). The joint-angle
    columns are ``theta1_deg``, ``theta2_deg``, … (at least ``theta1_deg``); an optional
    ``source`` column is a free-text label. Other extra columns are ignored.

    Args:
        path: The CSV file.

    Returns:
        The readings.

    Raises:
        MeasurementError: Unreadable file, a missing column, an empty file, a value that is
            not a number, or a NaN (the message names the row and the column).
    """
    path = Path(path)
    name = str(path)
    try:
        text = path.read_text()
    except OSError as err:
        raise MeasurementError(f"cannot read the measurement file {name!r}: {err}") from err
    lines = text.splitlines()
    comments = [ln.lstrip("#").strip() for ln in lines if ln.startswith("#")]
    body = [(i + 1, ln) for i, ln in enumerate(lines) if ln.strip() and not ln.startswith("#")]
    if not body:
        raise MeasurementError(f"{name}: no header line")
    header = [h.strip() for h in next(csv.reader([body[0][1]]))]
    theta_cols = _theta_columns(name, header)
    rows = list(csv.reader([ln for _, ln in body[1:]]))
    if not rows:
        raise MeasurementError(f"{name}: no data rows")
    pos = {h: i for i, h in enumerate(header)}
    numeric = [*theta_cols, *NUMERIC_COLUMNS]
    values = np.empty((len(rows), len(numeric)))
    links = []
    sources = set()
    for r, row in enumerate(rows):
        line = body[r + 1][0]
        if len(row) != len(header):
            raise MeasurementError(
                f"{name}: data row {r + 1} (line {line}) has {len(row)} fields, "
                f"the header has {len(header)}"
            )
        for c, col in enumerate(numeric):
            values[r, c] = _number(
                row[pos[col]].strip(), f"{name}: data row {r + 1} (line {line}), column {col!r}"
            )
        links.append(row[pos["link"]].strip())
        if "source" in pos:
            sources.add(row[pos["source"]].strip())
    n = len(theta_cols)
    source = "; ".join(sorted(sources)) if sources else " ".join(comments)
    return Readings(
        theta_deg=values[:, :n].copy(),
        load=values[:, n].copy(),
        link=np.array(links),
        columns={col: values[:, n + i].copy() for i, col in enumerate(NUMERIC_COLUMNS)},
        lines=np.array([body[r + 1][0] for r in range(len(rows))]),
        source=source,
        name=name,
    )


def _theta_columns(name: str, header: list[str]) -> list[str]:
    """The joint-angle columns ``theta1_deg``, ``theta2_deg``, … of the header, checked.

    Raises:
        MeasurementError: A joint-angle column or a column of :data:`READING_COLUMNS` missing.
    """
    thetas = sorted((int(m.group(1)), h) for h in header if (m := _THETA.match(h)))
    if not thetas:
        raise MeasurementError(f"{name}: missing column 'theta1_deg'")
    for expected, (index, _) in enumerate(thetas, start=1):
        if index != expected:
            raise MeasurementError(f"{name}: missing column 'theta{expected}_deg'")
    for col in READING_COLUMNS:
        if col not in header:
            raise MeasurementError(f"{name}: missing column {col!r}")
    return [h for _, h in thetas]


def _number(raw: str, where: str) -> float:
    """The finite number of field ``raw``; ``where`` names its file, row and column.

    Raises:
        MeasurementError: Not a number, or not finite.
    """
    try:
        v = float(raw)
    except ValueError:
        raise MeasurementError(f"{where}: {raw!r} is not a number") from None
    if not math.isfinite(v):
        raise MeasurementError(f"{where}: {raw} is not a finite number")
    return v


def readings_csv_text(
    theta_deg: np.ndarray,
    link: Sequence[str],
    columns: dict[str, np.ndarray],
    comment: str = "",
    source: str | None = None,
    digits: int = 7,
) -> str:
    """Raw readings as CSV text that :func:`read_readings` reads.

    Args:
        theta_deg: Joint angles, shape (N, n) [deg].
        link: Link name per row, length N.
        columns: Every numeric column of :data:`READING_COLUMNS` (``load_kg`` included).
        comment: Text written as ``#`` comment lines above the header.
        source: If given, a ``source`` column with this value on every row.
        digits: Significant digits of the readings.

    Returns:
        The CSV text.
    """
    theta_deg = np.asarray(theta_deg, dtype=float)
    n = theta_deg.shape[1]
    header = [f"theta{i + 1}_deg" for i in range(n)] + list(READING_COLUMNS)
    if source is not None:
        header.append("source")
    out = [f"# {ln}".rstrip() for ln in comment.splitlines()]
    out.append(",".join(header))
    for r in range(len(link)):
        fields = [f"{v:g}" for v in theta_deg[r]]
        for col in READING_COLUMNS:
            fields.append(link[r] if col == "link" else f"{columns[col][r]:.{digits}g}")
        if source is not None:
            fields.append(source)
        out.append(",".join(fields))
    return "\n".join(out) + "\n"


def write_readings(path: str | os.PathLike, text: str) -> Path:
    """Write CSV text (e.g. of :func:`readings_csv_text`) atomically.

    Args:
        path: File to write.
        text: The CSV text.

    Returns:
        The path written.

    Raises:
        OutputError: The file cannot be written.
    """
    from ..files import atomic_write_text

    return atomic_write_text(Path(path), text)
