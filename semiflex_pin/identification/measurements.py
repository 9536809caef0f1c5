"""Measured tip positions under known loads: the data of an elastostatic calibration."""

from __future__ import annotations

import csv
import difflib
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from ..core import Payload, Wrench
from ..exceptions import MeasurementError, NonFiniteError, ShapeError
from ..files import atomic_write_text

__all__ = ["COLUMNS", "Measurements", "load_rows", "payload_rows"]

_AXES = ("x", "y", "z")
_INERTIA = ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")
_ROTATION = tuple(f"r{i}{j}" for i in (1, 2, 3) for j in (1, 2, 3))
_WRENCH = ("fx", "fy", "fz", "tx", "ty", "tz")

#: The fixed CSV columns (besides ``theta_<joint>`` and ``wrench_<frame>_<component>``).
COLUMNS = (
    ("x", "y", "z", "sigma")
    + tuple(f"sigma_{a}" for a in _AXES)
    + ("payload",)
    + tuple(f"payload_com_{a}" for a in _AXES)
    + tuple(f"payload_{c}" for c in _INERTIA)
    + _ROTATION
    + ("reference",)
)


class Measurements:
    """Tip positions measured at N configurations under known loads.

    **Modes.** Without ``reference`` the tips are absolute (a tracker's frame): the fit
    adds the tracker-to-base registration (6 parameters) and the tool offset in the tip
    frame (3; 2 on a planar arm) as nuisance parameters. With ``reference`` it is
    differential: row a with ``reference[a] = r`` is fitted as tip_a − tip_r, which
    cancels the geometric errors common to both (the tips are then in the arm's base
    frame O0 and of the tip frame's origin); rows that are only references (−1) enter
    through their loaded rows.

    **CSV columns** (:meth:`from_csv`, :meth:`to_csv`; one row per measurement, a header
    line of names; every column but the configuration and the tip is optional):

    * ``theta_<joint>``: the joint angles [rad, m prismatic], one column per actuated
      joint, named after it (``theta_joint1``);
    * ``x``, ``y``, ``z``: the measured tip [m];
    * ``sigma`` [m] (one σ per row, all axes), or ``sigma_x``, ``sigma_y``, ``sigma_z``;
      none: σ unknown (estimated from the residuals);
    * ``payload`` [kg] (default 0); ``payload_com_x``, ``_y``, ``_z`` [m] (tip frame) and
      ``payload_ixx``, ``_iyy``, ``_izz``, ``_ixy``, ``_ixz``, ``_iyz`` [kg·m²] (about the
      centre of mass): a payload body (:class:`~semiflex_pin.Payload`);
    * ``wrench_<frame>_fx``, ``_fy``, ``_fz`` [N] and ``_tx``, ``_ty``, ``_tz`` [N·m]: a
      wrench at a frame, in world axes; ``wrench_<frame>@local_fx`` ... in the frame's
      own axes (:class:`~semiflex_pin.Wrench`); a group needs its three force columns,
      the torques are optional;
    * ``r11`` ... ``r33``: the measured orientation of the tip (all nine or none);
    * ``reference``: the 0-based data row of this row's unloaded reference, −1 (or
      empty) for none.

    A missing, extra or misspelt column is refused, named with the closest valid one.

    Attributes:
        thetas: (N, n) joint angles [rad].
        tips: (N, 3) measured tips [m].
        payloads: N payloads, each a mass [kg] or a :class:`~semiflex_pin.Payload`.
        loads: The wrenches, each with (3,) or (N, 3) rows.
        sigma: (N, 3) σ [m], or None (unknown).
        orientations: (N, 3, 3) measured tip orientations, or None (not used by the fit).
        reference: (N,) index of each row's reference row, −1 for none; None: absolute.
        joint_names: The joints of the columns of ``thetas`` (from a CSV), or None (the
            arm's order).
    """

    def __init__(
        self,
        thetas: ArrayLike,
        tips: ArrayLike,
        payloads: object = 0.0,
        loads: Sequence[Wrench] = (),
        sigma: object = None,
        orientations: ArrayLike | None = None,
        reference: Sequence[int | None] | None = None,
        joint_names: Sequence[str] | None = None,
    ) -> None:
        """Check and store the measurements.

        Args:
            thetas: (N, n) joint angles [rad].
            tips: (N, 3) measured tip positions [m].
            payloads: One mass [kg] or Payload for every row, (N,) masses, or N masses
                and Payloads.
            loads: Wrenches, each (3,) (every row) or (N, 3) rows.
            sigma: σ [m]: one value > 0, or (N, 3); None: unknown.
            orientations: (N, 3, 3) tip orientations, or None.
            reference: (N,) row index of each row's unloaded reference (−1 or None:
                none), or None: absolute measurements.
            joint_names: Names of the columns of ``thetas``; None: the arm's order.

        Raises:
            ShapeError: Arrays whose shapes disagree.
            NonFiniteError: A NaN or inf.
            MeasurementError: σ <= 0, loads that are all zero, or a bad reference.
        """
        self.thetas = _finite(thetas, "thetas", "rad")
        if self.thetas.ndim != 2 or self.thetas.shape[0] == 0:
            raise ShapeError(f"thetas must have shape (N, n) [rad], got {self.thetas.shape}")
        count = self.thetas.shape[0]
        self.tips = _finite(tips, "tips", "m")
        if self.tips.shape != (count, 3):
            raise ShapeError(
                f"tips must have shape ({count}, 3) [m] (one row per row of thetas), "
                f"got {self.tips.shape}"
            )
        self.payloads = payload_rows(payloads, count)
        self.loads = load_rows(loads, count)
        self.sigma = _sigma(sigma, count)
        self.orientations = None
        if orientations is not None:
            rot = _finite(orientations, "orientations", "-")
            if rot.shape != (count, 3, 3):
                raise ShapeError(f"orientations must have shape ({count}, 3, 3), got {rot.shape}")
            self.orientations = rot
        self.reference = None if reference is None else _reference(reference, self.thetas)
        self.joint_names = None if joint_names is None else tuple(joint_names)
        if self.joint_names is not None and len(self.joint_names) != self.thetas.shape[1]:
            raise ShapeError(
                f"joint_names has {len(self.joint_names)} names for {self.thetas.shape[1]} "
                "columns of thetas"
            )
        if not any(self.load_at(a) for a in range(count)):
            raise MeasurementError(
                "the loads are all zero (no payload and no wrench in any row): the "
                "measurements must be taken under known loads"
            )

    @property
    def count(self) -> int:
        """N, the number of rows."""
        return int(self.thetas.shape[0])

    @property
    def differential(self) -> bool:
        """Whether the rows are fitted against their references."""
        return self.reference is not None

    def load_at(self, a: int) -> bool:
        """Whether row a carries a load (a payload mass or a nonzero wrench)."""
        payload = self.payloads[a]
        mass = payload.mass if isinstance(payload, Payload) else payload
        wrenches = any(
            bool(np.any(w.force[a] if w.count else w.force))
            or bool(np.any(w.torque[a] if w.count else w.torque))
            for w in self.loads
        )
        return mass > 0 or wrenches

    def take(self, rows: ArrayLike) -> Measurements:
        """The measurements of some rows (absolute: the reference is dropped)."""
        index = np.asarray(rows, dtype=int)
        return Measurements(
            self.thetas[index],
            self.tips[index],
            [self.payloads[a] for a in index],
            [_take(w, index) for w in self.loads],
            None if self.sigma is None else self.sigma[index],
            None if self.orientations is None else self.orientations[index],
            None,
            self.joint_names,
        )

    # ------------------------------------------------------------------ CSV
    @classmethod
    def from_csv(cls, path: str | Path, tips: bool = True) -> Measurements:
        """Read measurements from a CSV file of the columns in the class docstring.

        Args:
            path: The file.
            tips: Whether the tip columns ``x``, ``y``, ``z`` are required; False: a
                template of poses to measure (:func:`~semiflex_pin.design_experiment`'s
                candidates), without them: the tips are then 0 (placeholders).

        Raises:
            MeasurementError: A missing, extra or misspelt column (named, with the
                closest valid name), a cell that is not a number, no data row.
            NonFiniteError, ShapeError: As the constructor.
        """
        table = _Table.read(Path(path))
        columns = _check_columns(table.header, table.path, tips)
        joints = columns["joints"]
        thetas = table.stack([f"theta_{j}" for j in joints])
        measured = (
            table.stack(list(_AXES))
            if tips or "x" in table.header
            else np.zeros((len(table.data), 3))
        )
        sigma: object = None
        if "sigma" in table.header:
            sigma = np.repeat(table.column("sigma")[:, None], 3, axis=1)
        elif "sigma_x" in table.header:
            sigma = table.stack([f"sigma_{a}" for a in _AXES])
        payloads = table.payloads()
        loads = [table.wrench(frame) for frame in columns["wrenches"]]
        orientations = (
            np.stack([table.column(r) for r in _ROTATION], axis=1).reshape(-1, 3, 3)
            if "r11" in table.header
            else None
        )
        reference = table.reference() if "reference" in table.header else None
        return cls(thetas, measured, payloads, loads, sigma, orientations, reference, joints)

    def to_csv(
        self, path: str | Path, joint_names: Sequence[str] | None = None, tips: bool = True
    ) -> Path:
        """Write the measurements as a CSV file :meth:`from_csv` reads back.

        Args:
            path: The file.
            joint_names: Names of the θ columns; None: :attr:`joint_names` (required then).
            tips: Whether to write the tip columns ``x``, ``y``, ``z``; False: a template
                of the poses and loads to measure (read back with ``from_csv(path,
                tips=False)``).

        Raises:
            MeasurementError: No joint names known, or a number of names that is not n.
        """
        names = tuple(joint_names) if joint_names is not None else self.joint_names
        if names is None or len(names) != self.thetas.shape[1]:
            raise MeasurementError(
                f"to_csv needs the {self.thetas.shape[1]} joint names of the theta columns "
                f"(joint_names=arm.joint_names), got {names!r}"
            )
        header = [f"theta_{j}" for j in names]
        cols: list[np.ndarray] = [self.thetas[:, j] for j in range(len(names))]
        if tips:
            header += list(_AXES)
            cols += [self.tips[:, a] for a in range(3)]
        if self.sigma is not None:
            header += [f"sigma_{a}" for a in _AXES]
            cols += [self.sigma[:, a] for a in range(3)]
        bodies = [p if isinstance(p, Payload) else Payload(p) for p in self.payloads]
        header.append("payload")
        cols.append(np.array([b.mass for b in bodies]))
        if any(not b.is_point for b in bodies):
            header += [f"payload_com_{a}" for a in _AXES] + [f"payload_{c}" for c in _INERTIA]
            com = np.array([b.com for b in bodies])
            inertia = np.array([b.inertia for b in bodies])
            cols += [com[:, a] for a in range(3)]
            cols += [inertia[:, r, c] for r, c in ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))]
        for w in self.loads:
            frame = w.frame + ("@local" if w.expressed == "local" else "")
            force = np.broadcast_to(w.force, (self.count, 3))
            torque = np.broadcast_to(w.torque, (self.count, 3))
            header += [f"wrench_{frame}_{c}" for c in _WRENCH]
            cols += [force[:, a] for a in range(3)] + [torque[:, a] for a in range(3)]
        if self.orientations is not None:
            header += list(_ROTATION)
            cols += [self.orientations[:, i, j] for i in range(3) for j in range(3)]
        if self.reference is not None:
            header.append("reference")
            cols.append(self.reference.astype(float))
        table = np.column_stack(cols)
        lines = [",".join(header)]
        for row in table:
            cells = [repr(float(v)) for v in row]
            if self.reference is not None:
                cells[-1] = str(int(row[-1]))
            lines.append(",".join(cells))
        out = Path(path)
        atomic_write_text(out, "\n".join(lines) + "\n", "measurements to ")
        return out

    def __repr__(self) -> str:
        mode = "differential" if self.differential else "absolute"
        sigma = "given" if self.sigma is not None else "unknown"
        return f"Measurements({self.count} rows, {mode}, sigma {sigma})"


# ---------------------------------------------------------------------- checks
def _finite(value: object, name: str, unit: str) -> np.ndarray:
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ShapeError(f"{name} must be an array of numbers [{unit}], got {value!r}") from None
    if not np.isfinite(arr).all():
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise NonFiniteError(
            f"{name} has {arr[tuple(bad)]} at index {tuple(int(b) for b in bad)}: a measurement "
            "must be finite"
        )
    return arr


def payload_rows(payloads: object, count: int) -> tuple[float | Payload, ...]:
    """The payload of each of ``count`` rows (a mass [kg] or a Payload), checked."""
    if isinstance(payloads, Payload):
        return (payloads,) * count
    if isinstance(payloads, (int, float, np.number)) and not isinstance(payloads, bool):
        items: list[object] = [payloads] * count
    elif isinstance(payloads, (Sequence, np.ndarray)):
        items = list(payloads)
        if len(items) != count:
            raise ShapeError(
                f"payloads must be one mass or Payload, or {count} of them (one per row), "
                f"got {len(items)}"
            )
    else:
        raise ShapeError(f"payloads must be masses [kg] or Payloads, got {payloads!r}")
    out: list[float | Payload] = []
    for a, item in enumerate(items):
        if isinstance(item, Payload):
            out.append(item)
            continue
        if isinstance(item, (bool, np.bool_)) or not isinstance(item, (int, float, np.number)):
            raise ShapeError(f"payloads[{a}] must be a mass [kg] or a Payload, got {item!r}")
        mass = float(item)
        if not math.isfinite(mass):
            raise NonFiniteError(f"payloads[{a}] is {mass}: a payload mass must be finite [kg]")
        if mass < 0:
            raise MeasurementError(f"payloads[{a}] is {mass!r} kg: a payload mass must be >= 0")
        out.append(mass)
    return tuple(out)


def load_rows(loads: object, count: int) -> tuple[Wrench, ...]:
    """The wrenches of ``count`` rows, checked ((3,) or (count, 3) rows each)."""
    if isinstance(loads, Wrench):
        loads = (loads,)
    if not isinstance(loads, Sequence) or not all(isinstance(w, Wrench) for w in loads):
        raise ShapeError(f"loads must be a list of sf.Wrench, got {loads!r}")
    for w in loads:
        if w.count is not None and w.count != count:
            raise ShapeError(
                f"wrench at {w.frame!r} has {w.count} rows for {count} measurements; give "
                f"(3,) for every row or ({count}, 3)"
            )
    return tuple(loads)


def _sigma(sigma: object, count: int) -> np.ndarray | None:
    if sigma is None:
        return None
    arr = _finite(sigma, "sigma", "m")
    if arr.ndim == 0:
        arr = np.full((count, 3), float(arr))
    if arr.shape != (count, 3):
        raise ShapeError(f"sigma must be one value or shape ({count}, 3) [m], got {arr.shape}")
    if not (arr > 0).all():
        bad = np.argwhere(~(arr > 0))[0]
        raise MeasurementError(
            f"sigma must be > 0 [m], got {float(arr[tuple(bad)])!r} at row {int(bad[0])}, axis "
            f"{_AXES[int(bad[1])]}"
        )
    return arr


def _reference(reference: Sequence[int | None], thetas: np.ndarray) -> np.ndarray:
    count = thetas.shape[0]
    items = list(reference)
    if len(items) != count:
        raise ShapeError(f"reference must have {count} entries (one per row), got {len(items)}")
    out = np.full(count, -1)
    for a, r in enumerate(items):
        if r is None or r == -1:
            continue
        if isinstance(r, (bool, np.bool_)) or not isinstance(r, (int, np.integer)):
            raise MeasurementError(f"reference[{a}] must be a row index or -1, got {r!r}")
        if not 0 <= r < count or r == a:
            raise MeasurementError(
                f"reference[{a}] = {r} is not another row (0 to {count - 1}, -1 for none)"
            )
        out[a] = int(r)
    for a in np.flatnonzero(out >= 0).tolist():
        r = int(out[a])
        if out[r] >= 0:
            raise MeasurementError(
                f"row {a}'s reference row {r} has a reference of its own (row {out[r]}); a "
                "reference row is an unloaded measurement (reference -1)"
            )
        if not np.allclose(thetas[a], thetas[r], rtol=0.0, atol=1e-9):
            raise MeasurementError(
                f"row {a} and its reference row {r} are at different poses "
                f"({thetas[a].tolist()} and {thetas[r].tolist()} rad): a reference is "
                "measured at the same configuration"
            )
    if not (out >= 0).any():
        raise MeasurementError("reference names no row: give at least one loaded row's reference")
    return out


def _take(w: Wrench, index: np.ndarray) -> Wrench:
    """A wrench restricted to some rows (itself when it is one for every row)."""
    if w.count is None:
        return w
    return Wrench(w.frame, w.force[index], w.torque[index], w.expressed)


@dataclass(frozen=True)
class _Table:
    """The cells of a measurements CSV file (:meth:`Measurements.from_csv`).

    Attributes:
        path: The file (named in the messages).
        header: The column names, stripped.
        data: The data rows (the non-blank lines below the header).
    """

    path: Path
    header: list[str]
    data: list[list[str]]

    @classmethod
    def read(cls, path: Path) -> _Table:
        """The table of ``path``, blank lines dropped.

        Raises:
            MeasurementError: An empty file, or no data row below the header.
        """
        with path.open(newline="") as handle:
            rows = list(csv.reader(handle))
        rows = [row for row in rows if any(cell.strip() for cell in row)]
        if not rows:
            raise MeasurementError(f"{path}: empty file, expected a header line of columns")
        header = [name.strip() for name in rows[0]]
        data = rows[1:]
        if not data:
            raise MeasurementError(f"{path}: no data row below the header")
        return cls(path, header, data)

    def column(self, name: str) -> np.ndarray:
        """Column ``name`` as numbers (an empty ``reference`` cell: -1).

        Raises:
            MeasurementError: A cell that is not a number (its row and column named).
        """
        k = self.header.index(name)
        out = np.empty(len(self.data))
        for a, row in enumerate(self.data):
            text = row[k].strip() if k < len(row) else ""
            if name == "reference" and text == "":
                out[a] = -1
                continue
            try:
                out[a] = float(text)
            except ValueError:
                raise MeasurementError(
                    f"{self.path}: row {a + 1}, column {name!r}: {text!r} is not a number"
                ) from None
        return out

    def stack(self, names: Sequence[str]) -> np.ndarray:
        """Columns ``names`` side by side (N, len(names))."""
        return np.column_stack([self.column(name) for name in names])

    def payloads(self) -> list[float | Payload]:
        """Each row's payload: a mass [kg], or a Payload when there are body columns."""
        header = self.header
        masses = self.column("payload") if "payload" in header else np.zeros(len(self.data))
        com = self.stack([f"payload_com_{a}" for a in _AXES]) if "payload_com_x" in header else None
        inertia = (
            self.stack([f"payload_{c}" for c in _INERTIA]) if "payload_ixx" in header else None
        )
        payloads: list[float | Payload] = []
        for a, mass in enumerate(masses):
            if com is None and inertia is None:
                payloads.append(float(mass))
                continue
            body_inertia = None
            if inertia is not None:
                xx, yy, zz, xy, xz, yz = inertia[a]
                body_inertia = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
            payloads.append(
                Payload(float(mass), (0, 0, 0) if com is None else com[a], body_inertia)
            )
        return payloads

    def wrench(self, frame: str) -> Wrench:
        """The wrench columns of ``frame`` (``name`` or ``name@local``), one row each."""
        name, _, local = frame.partition("@")
        force = self.stack([f"wrench_{frame}_f{a}" for a in _AXES])
        torque = (
            self.stack([f"wrench_{frame}_t{a}" for a in _AXES])
            if f"wrench_{frame}_tx" in self.header
            else np.zeros_like(force)
        )
        return Wrench(name, force, torque, "local" if local else "world")

    def reference(self) -> list[int]:
        """The ``reference`` column as row indices (-1: none).

        Raises:
            MeasurementError: A value that is not an integer.
        """
        ref = self.column("reference")
        if np.any(ref != np.round(ref)):
            bad = int(np.flatnonzero(ref != np.round(ref))[0])
            raise MeasurementError(
                f"{self.path}: row {bad + 1}, column 'reference': {ref[bad]!r} is not a row "
                "index (an integer, -1 or empty for none)"
            )
        return [int(r) for r in ref]


def _check_columns(header: list[str], path: Path, tips: bool = True) -> dict[str, list[str]]:
    """The θ joints and wrench frames of a CSV header, or a MeasurementError naming a column."""
    seen: set[str] = set()
    for name in header:
        if name in seen:
            raise MeasurementError(f"{path}: column {name!r} appears twice")
        seen.add(name)
    joints: list[str] = []
    wrenches: list[str] = []
    for name in header:
        if name.startswith("theta_") and len(name) > 6:
            joints.append(name[6:])
        elif name.startswith("wrench_") and name[-3:-2] == "_" and name[-2:] in _WRENCH:
            frame = name[7:-3]
            if frame and frame not in wrenches:
                wrenches.append(frame)
        elif name not in COLUMNS:
            close = difflib.get_close_matches(name, [*COLUMNS, "theta_<joint>"], n=1, cutoff=0.5)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise MeasurementError(
                f"{path}: unknown column {name!r}{hint}; columns are theta_<joint>, "
                f"{', '.join(COLUMNS)} and wrench_<frame>_<{'|'.join(_WRENCH)}>"
            )
    need = [*_AXES] if tips else []
    if not joints:
        need.append("theta_<joint>")
    groups = [
        tuple(f"sigma_{a}" for a in _AXES),
        tuple(f"payload_com_{a}" for a in _AXES),
        tuple(f"payload_{c}" for c in _INERTIA),
        _ROTATION,
    ]
    for frame in wrenches:
        groups.append(tuple(f"wrench_{frame}_f{a}" for a in _AXES))
        if any(f"wrench_{frame}_t{a}" in seen for a in _AXES):
            groups.append(tuple(f"wrench_{frame}_t{a}" for a in _AXES))
    for group in groups:
        if any(name in seen for name in group):
            need += [name for name in group if name not in seen]
    missing = [name for name in need if name not in seen]
    if missing:
        raise MeasurementError(f"{path}: missing column(s) {', '.join(map(repr, missing))}")
    if "sigma" in seen and "sigma_x" in seen:
        raise MeasurementError(f"{path}: give either 'sigma' or 'sigma_x', 'sigma_y', 'sigma_z'")
    if ("payload_com_x" in seen or "payload_ixx" in seen) and "payload" not in seen:
        raise MeasurementError(f"{path}: missing column 'payload' (the payload body's mass)")
    return {"joints": joints, "wrenches": wrenches}
