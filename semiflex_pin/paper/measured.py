"""Measured deflection, the paper's method: gauge readings to (δx, δy, dφ) by eq (59), (60)."""

from __future__ import annotations

import csv
import math
import os
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.polynomial import Polynomial

from ..deflection import DeflectionModel
from ..exceptions import MeasurementError, OutOfRangeError, ParameterError, ShapeError
from ..validation import check_workers

if TYPE_CHECKING:
    from ..core import ArmModel
    from ..deflection import BeamModel

__all__ = [
    "DEFAULT_DISPLACEMENT_NOISE",
    "DEFAULT_STRAIN_NOISE",
    "READING_COLUMNS",
    "MeasuredDeflection",
    "GaugeLayout",
    "Readings",
    "cantilever_readings",
    "deflection_from_readings",
    "read_readings",
    "readings_csv_text",
    "simulate_readings",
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

_NUMERIC = tuple(c for c in READING_COLUMNS if c != "link")
_THETA = re.compile(r"^theta(\d+)_deg$")

#: Strain-gauge noise assumed by default, one standard deviation per gauge [-] (2 µε).
DEFAULT_STRAIN_NOISE = 2.0e-6
#: Displacement-gauge noise assumed by default, one standard deviation per reading [m] (1 µm).
DEFAULT_DISPLACEMENT_NOISE = 1.0e-6
#: Quantities of a planar deflection row, in order.
_QUANTITIES = ("dx", "dy", "dphi")
#: Slack when checking a configuration against the measured grid [rad].
_GRID_SLACK = 1e-9


def _fmt(values: Sequence[float]) -> str:
    return "(" + ", ".join(f"{v:g}" for v in values) + ")"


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
        """Readings from arrays, e.g. the output of :func:`simulate_readings`.

        Args:
            theta_deg: Joint angles, shape (N, n) [deg].
            link: Link name per row, length N.
            columns: Every numeric column of :data:`READING_COLUMNS` (``load_kg`` included).
            source: Label of where the readings come from.
            name: Name used in messages.

        Raises:
            MeasurementError: A missing column.
        """
        for col in _NUMERIC:
            if col not in columns:
                raise MeasurementError(f"{name}: missing column {col!r}")
        cols = {c: np.asarray(columns[c], dtype=float) for c in _NUMERIC}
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
    thetas = sorted((int(m.group(1)), h) for h in header if (m := _THETA.match(h)))
    if not thetas:
        raise MeasurementError(f"{name}: missing column 'theta1_deg'")
    for expected, (index, _) in enumerate(thetas, start=1):
        if index != expected:
            raise MeasurementError(f"{name}: missing column 'theta{expected}_deg'")
    theta_cols = [h for _, h in thetas]
    for col in READING_COLUMNS:
        if col not in header:
            raise MeasurementError(f"{name}: missing column {col!r}")
    rows = list(csv.reader([ln for _, ln in body[1:]]))
    if not rows:
        raise MeasurementError(f"{name}: no data rows")
    pos = {h: i for i, h in enumerate(header)}
    numeric = [*theta_cols, *_NUMERIC]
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
            raw = row[pos[col]].strip()
            try:
                v = float(raw)
            except ValueError:
                raise MeasurementError(
                    f"{name}: data row {r + 1} (line {line}), column {col!r}: "
                    f"{raw!r} is not a number"
                ) from None
            if not math.isfinite(v):
                raise MeasurementError(
                    f"{name}: data row {r + 1} (line {line}), column {col!r}: "
                    f"{raw} is not a finite number"
                )
            values[r, c] = v
        links.append(row[pos["link"]].strip())
        if "source" in pos:
            sources.add(row[pos["source"]].strip())
    n = len(theta_cols)
    source = "; ".join(sorted(sources)) if sources else " ".join(comments)
    return Readings(
        theta_deg=values[:, :n].copy(),
        load=values[:, n].copy(),
        link=np.array(links),
        columns={col: values[:, n + i].copy() for i, col in enumerate(_NUMERIC)},
        lines=np.array([body[r + 1][0] for r in range(len(rows))]),
        source=source,
        name=name,
    )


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


def deflection_from_readings(readings: Readings) -> np.ndarray:
    """Deflection parameters (δx, δy, dφ) of each row, the paper's way.

    * dφ by eq (59): tan dφ = Δδy/Δx, the chord slope between gauge 3 and the tip.
    * δx by eq (60): δx = ε·L, with ε the axial strain, the mean of the upper and lower
      gauges at stations 1 and 2 (bending strains cancel in the mean; with the stations
      symmetric about mid-span it is also the mean axial strain of a linearly varying
      axial force, so ε·L is the elongation).
    * δy: the deflection read at the tip.

    Args:
        readings: Raw readings.

    Returns:
        Shape (N, 3): δx [m], δy [m], dφ [rad] per row.

    Raises:
        MeasurementError: A non-positive length, or gauge 3 not strictly between the joint
            and the tip.
    """
    c = readings.columns
    length, x3 = c["length_m"], c["x_gauge3_m"]
    for col, bad in (("length_m", ~(length > 0)), ("x_gauge3_m", ~((x3 > 0) & (x3 < length)))):
        if bad.any():
            r = int(np.argmax(bad))
            want = "> 0" if col == "length_m" else "strictly between 0 and length_m"
            raise MeasurementError(
                f"{readings.name}: data row {r + 1} (line {readings.lines[r]}), column "
                f"{col!r}: {float(c[col][r]):g} must be {want}"
            )
    strain = np.mean(
        [c["strain_upper_1"], c["strain_lower_1"], c["strain_upper_2"], c["strain_lower_2"]],
        axis=0,
    )
    dx = strain * length
    dy = c["defl_tip_m"]
    dphi = np.arctan((c["defl_tip_m"] - c["defl_gauge3_m"]) / (length - x3))
    return np.stack([dx, dy, dphi], axis=-1)


def cantilever_readings(
    tip_load: np.ndarray,
    distributed: np.ndarray,
    length: float,
    axial_stiffness: float,
    bending_stiffness: float,
    half_height: float,
    x_strain: Sequence[float],
    x_deflection: Sequence[float],
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """What the gauges of an Euler–Bernoulli cantilever read under a tip wrench and its weight.

    The link is clamped at x = 0 and loaded at its free end x = L by (Fx, Fy, Mz) and along
    its length by a uniform load (qx, qy), all in the link frame. Then the axial force is
    N(x) = Fx + qx·(L − x), the bending moment M(x) = Mz + Fy·(L − x) + qy·(L − x)²/2, the
    surface strains ε = N/EA ∓ M·c/EI (upper surface y = +c, lower y = −c), and the
    deflection curve (Timoshenko & Gere, cantilever tables)
    v(x) = Fy·x²(3L − x)/6EI + Mz·x²/2EI + qy·x²(6L² − 4Lx + x²)/24EI.

    Args:
        tip_load: (Fx [N], Fy [N], Mz [N·m]) at the free end, shape (..., 3).
        distributed: (qx, qy) [N/m], shape (..., 2).
        length: L [m].
        axial_stiffness: EA [N].
        bending_stiffness: EI [N·m²].
        half_height: c, distance from the neutral axis to the surface gauges [m].
        x_strain: Stations of the strain gauges [m].
        x_deflection: Stations where the deflection is read [m].

    Returns:
        Upper-surface strains, shape (..., len(x_strain)); lower-surface strains, same
        shape [-]; deflections v(x), shape (..., len(x_deflection)) [m].
    """
    tip_load = np.asarray(tip_load, dtype=float)
    distributed = np.asarray(distributed, dtype=float)
    fx, fy, mz = (tip_load[..., i, None] for i in range(3))
    qx, qy = (distributed[..., i, None] for i in range(2))
    L = length
    xs = np.asarray(x_strain, dtype=float)
    axial = (fx + qx * (L - xs)) / axial_stiffness
    moment = mz + fy * (L - xs) + qy * (L - xs) ** 2 / 2.0
    bending = moment * half_height / bending_stiffness
    x = np.asarray(x_deflection, dtype=float)
    v = (
        fy * x**2 * (3 * L - x) / 6.0
        + mz * x**2 / 2.0
        + qy * x**2 * (6 * L**2 - 4 * L * x + x**2) / 24.0
    ) / bending_stiffness
    return axial - bending, axial + bending, v


@dataclass(frozen=True)
class GaugeLayout:
    """Where the gauges sit on each link, as fractions of its length from the joint.

    Strain gauges 1 and 2 (one on the upper, one on the lower surface at each station) are
    symmetric about mid-span, so that their mean axial strain is the mean over the link of an
    axial force that varies linearly (the link's own weight) and eq (60) is exact; gauge 3,
    the first deflection station of eq (59), is near the tip.

    Attributes:
        gauge1: Station of strain gauges 1, x/L.
        gauge2: Station of strain gauges 2, x/L.
        gauge3: Station of deflection gauge 3, x/L (the second one is the tip, x/L = 1).
    """

    gauge1: float = 0.25
    gauge2: float = 0.75
    gauge3: float = 0.8

    def __post_init__(self) -> None:
        for what in ("gauge1", "gauge2", "gauge3"):
            v = getattr(self, what)
            if not 0.0 < v < 1.0:
                raise ParameterError(
                    f"{what} must be a fraction of the length in (0, 1), got {v!r}"
                )


def _half_height(section: object) -> float:
    for attr, scale in (("height", 0.5), ("diameter", 0.5), ("outer_diameter", 0.5)):
        if hasattr(section, attr):
            return float(getattr(section, attr)) * scale
    raise ParameterError(f"cannot place surface strain gauges on section {section!r}")


def simulate_readings(
    beam: BeamModel,
    theta_deg: np.ndarray,
    payloads: np.ndarray,
    layout: GaugeLayout = GaugeLayout(),
    strain_noise: float = 0.0,
    displacement_noise: float = 0.0,
    rng: np.random.Generator | None = None,
) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
    """The raw gauge readings a beam-model arm would give, optionally with Gaussian noise.

    Per configuration and link, the loads of the :class:`~semiflex_pin.deflection.BeamModel`
    (the tip wrench of :meth:`~semiflex_pin.deflection.BeamModel.wrenches` and the link's own
    weight as a uniform load) go through :func:`cantilever_readings`: surface strains at
    stations 1 and 2 from the axial force and the bending moment there, deflections at
    station 3 and at the tip from the Euler–Bernoulli deflection curve. Noise is added per
    reading: N(0, strain_noise²) to each strain, N(0, displacement_noise²) to each deflection.

    Args:
        beam: A planar Euler–Bernoulli beam model (no Timoshenko term) whose links lie along
            their frames' x axis, as on the reference arm.
        theta_deg: Joint angles, shape (N, n) [deg].
        payloads: Payload per configuration, shape (N,) [kg].
        layout: Gauge stations.
        strain_noise: Standard deviation of each strain reading [-].
        displacement_noise: Standard deviation of each deflection reading [m].
        rng: Random generator for the noise (needed when a noise level is > 0).

    Returns:
        ``(theta_deg, link, columns)`` for :func:`write_readings`: one row per configuration
        and link (configuration-major), the link names, and the numeric columns of
        :data:`READING_COLUMNS`.

    Raises:
        ParameterError: A Timoshenko, spatial or nonlinear beam model, a link not along its
            frame's x,
            a negative noise level, or noise without a random generator.
    """
    import pinocchio as pin

    arm = beam.arm
    assert arm is not None  # a BeamModel knows its arm
    if arm.dofs != "planar" or beam.timoshenko:
        raise ParameterError(
            "simulate_readings needs a planar Euler-Bernoulli beam model "
            f"(dofs={arm.dofs!r}, timoshenko={beam.timoshenko})"
        )
    if beam.nonlinear:  # its readings would be the linear model's
        raise ParameterError("simulate_readings needs a linear beam model, got nonlinear=True")
    if not np.allclose(beam.beam_rotations, np.eye(3), atol=1e-12):
        raise ParameterError("simulate_readings needs links along their frames' x axis")
    for what, level in (("strain_noise", strain_noise), ("displacement_noise", displacement_noise)):
        if not level >= 0:
            raise ParameterError(f"{what} must be >= 0, got {level!r}")
    if (strain_noise > 0 or displacement_noise > 0) and rng is None:
        raise ParameterError("noise needs a random generator: pass rng=np.random.default_rng(seed)")
    theta_deg = np.asarray(theta_deg, dtype=float)
    payloads = np.asarray(payloads, dtype=float)
    links = arm.flexible_links
    lengths = arm.link_lengths
    data = arm.model.createData()
    g = arm.model.gravity.linear
    ideal = [arm.frame_id(info.ideal_frame) for info in arm.extended.flexible]
    rows_theta, rows_link = [], []
    cols: dict[str, list[float]] = {c: [] for c in _NUMERIC}
    for theta_d, payload in zip(theta_deg, payloads):
        theta = np.radians(theta_d)
        wrench = beam.wrenches(theta, float(payload))
        pin.framesForwardKinematics(arm.model, data, arm.configuration(theta))
        for i, link in enumerate(links):
            L = float(lengths[i])
            section, material = beam.sections[link], beam.materials[link]
            E = material.youngs_modulus
            g_local = data.oMf[ideal[i]].rotation.T @ g
            weight = beam.link_masses[i] / L * g_local if beam.include_self_weight else 0.0 * g
            xs = (layout.gauge1 * L, layout.gauge2 * L)
            x3 = layout.gauge3 * L
            upper, lower, v = cantilever_readings(
                wrench[i, [0, 1, 5]],
                weight[:2],
                L,
                E * section.area,
                E * section.iz,
                _half_height(section),
                xs,
                (x3, L),
            )
            rows_theta.append(theta_d)
            rows_link.append(link)
            values = {
                "load_kg": payload,
                "length_m": L,
                "x_gauge1_m": xs[0],
                "x_gauge2_m": xs[1],
                "x_gauge3_m": x3,
                "strain_upper_1": upper[0],
                "strain_lower_1": lower[0],
                "strain_upper_2": upper[1],
                "strain_lower_2": lower[1],
                "defl_gauge3_m": v[0],
                "defl_tip_m": v[1],
            }
            for c, value in values.items():
                cols[c].append(float(value))
    out = {c: np.array(v) for c, v in cols.items()}
    count = len(rows_link)
    if strain_noise > 0:
        assert rng is not None
        for c in ("strain_upper_1", "strain_lower_1", "strain_upper_2", "strain_lower_2"):
            out[c] = out[c] + rng.normal(0.0, strain_noise, count)
    if displacement_noise > 0:
        assert rng is not None
        for c in ("defl_gauge3_m", "defl_tip_m"):
            out[c] = out[c] + rng.normal(0.0, displacement_noise, count)
    return np.array(rows_theta).reshape(count, -1), np.array(rows_link), out


def _noise(
    readings_length: float, chord: float, strain_noise: float, displacement_noise: float
) -> np.ndarray:
    """Standard deviation of (δx, δy, dφ) from one row's gauge noise."""
    return np.array(
        [
            readings_length * strain_noise / 2.0,  # mean of four gauges: σ/√4, times L
            displacement_noise,
            math.sqrt(2.0) * displacement_noise / chord,  # difference of two readings / Δx
        ]
    )


def _fit(
    load: np.ndarray, value: np.ndarray, sigma: float, max_degree: int, threshold: float
) -> tuple[np.ndarray, int]:
    """Power-basis coefficients of the chosen load–deflection fit, and its degree.

    The degree is the lowest of 1 … max_degree (at most the number of distinct loads − 1)
    whose residual standard deviation sqrt(SSR / (n − degree − 1)) is within ``threshold``
    times the noise σ; a fit with no residual degree of freedom is accepted as is.
    """
    top = min(max_degree, len(np.unique(load)) - 1)
    for degree in range(1, top + 1):
        poly = Polynomial.fit(load, value, degree)
        dof = len(load) - degree - 1
        if dof <= 0 or degree == top:
            break
        ssr = float(np.sum((poly(load) - value) ** 2))
        if math.sqrt(ssr / dof) <= threshold * sigma:
            break
    coef = poly.convert().coef
    out = np.zeros(max_degree + 1)
    out[: len(coef)] = coef
    return out, degree


class MeasuredDeflection(DeflectionModel):
    """Deflection from measured readings: eq (59), (60), load fits and grid interpolation.

    Per configuration (a point of the θ1×θ2×… grid), link and quantity (δx, δy, dφ), a
    polynomial in the payload is fitted to the values of :func:`deflection_from_readings`
    (``numpy.polynomial.Polynomial.fit``). The degree is the lowest one, from 1 up to
    ``max_degree``, whose residual standard deviation is within ``threshold`` × the noise
    expected from the gauges (σ_δx = L·σ_ε/2, σ_δy = σ_d, σ_dφ = √2·σ_d/Δx); the chosen
    degrees are in :attr:`degrees`. Between configurations the fitted coefficients are
    interpolated linearly (``scipy.interpolate.RegularGridInterpolator``), so between
    grid points the model is piecewise linear in θ. Configurations outside the grid and
    payloads outside the measured loads raise :class:`OutOfRangeError`: no extrapolation.

    Attributes:
        links: Link names, in the row order of the output.
        grid_deg: Measured values of each joint angle, one sorted array per joint [deg].
        load_range: Payloads covered by every configuration, (min, max) [kg].
        coefficients: Power-basis coefficients per grid point, link and quantity, shape
            (*grid, m, 3, max_degree + 1), in [m/kg^j] or [rad/kg^j].
        degrees: Chosen fit degree per grid point, link and quantity, shape (*grid, m, 3).
        raw: Per-row (δx, δy, dφ) of the readings, shape (N, 3).
        readings: The raw readings.
        source: Label of where the readings come from.
    """

    def __init__(
        self,
        readings: Readings,
        strain_noise: float = DEFAULT_STRAIN_NOISE,
        displacement_noise: float = DEFAULT_DISPLACEMENT_NOISE,
        max_degree: int = 2,
        threshold: float = 3.0,
        arm: ArmModel | None = None,
    ) -> None:
        """Fit and interpolate readings (see :meth:`from_csv` for the arguments)."""
        for what, v in (("strain_noise", strain_noise), ("displacement_noise", displacement_noise)):
            if not v > 0:
                raise ParameterError(f"{what} must be > 0, got {v!r}")
        if not (isinstance(max_degree, int) and 1 <= max_degree <= 3):
            raise ParameterError(f"max_degree must be 1, 2 or 3, got {max_degree!r}")
        if not threshold > 0:
            raise ParameterError(f"threshold must be > 0, got {threshold!r}")
        self.readings = readings
        self.source = readings.source
        self.raw = deflection_from_readings(readings)
        name = readings.name
        if (readings.load < 0).any():
            r = int(np.argmax(readings.load < 0))
            raise MeasurementError(
                f"{name}: data row {r + 1} (line {readings.lines[r]}), column 'load_kg': "
                f"{readings.load[r]:g} must be >= 0"
            )
        self.links: tuple[str, ...] = tuple(dict.fromkeys(readings.link.tolist()))
        n = readings.theta_deg.shape[1]
        self.grid_deg: tuple[np.ndarray, ...] = tuple(
            np.unique(readings.theta_deg[:, j]) for j in range(n)
        )
        index = np.stack(
            [np.searchsorted(g, readings.theta_deg[:, j]) for j, g in enumerate(self.grid_deg)],
            axis=-1,
        )
        shape = tuple(len(g) for g in self.grid_deg)
        m = len(self.links)
        self.coefficients = np.zeros((*shape, m, 3, max_degree + 1))
        self.degrees = np.zeros((*shape, m, 3), dtype=int)
        lo, hi = -math.inf, math.inf
        link_index = {name_: i for i, name_ in enumerate(self.links)}
        groups: dict[tuple[int, ...], list[int]] = {}
        for r, key in enumerate(map(tuple, index)):
            groups.setdefault((*key, link_index[readings.link[r]]), []).append(r)
        for cell in np.ndindex(shape):
            theta = tuple(float(self.grid_deg[j][cell[j]]) for j in range(n))
            for i, link in enumerate(self.links):
                rows = groups.get((*cell, i))
                if rows is None:
                    raise MeasurementError(
                        f"{name}: configuration theta = {_fmt(theta)} deg has no readings "
                        f"for link {link!r}: the configurations must fill the grid "
                        f"{self._grid_text()} for every link"
                    )
                load = readings.load[rows]
                distinct = np.unique(load)
                if len(distinct) < 2:
                    raise MeasurementError(
                        f"{name}: configuration theta = {_fmt(theta)} deg, link {link!r} has "
                        f"readings at {len(distinct)} payload ({distinct[0]:g} kg); at least "
                        "two payloads are needed to fit the load-deflection relation"
                    )
                lo, hi = max(lo, float(distinct[0])), min(hi, float(distinct[-1]))
                r0 = rows[0]
                sigma = _noise(
                    float(readings.columns["length_m"][r0]),
                    float(readings.columns["length_m"][r0] - readings.columns["x_gauge3_m"][r0]),
                    strain_noise,
                    displacement_noise,
                )
                for q in range(3):
                    coef, degree = _fit(load, self.raw[rows, q], sigma[q], max_degree, threshold)
                    self.coefficients[(*cell, i, q)] = coef
                    self.degrees[(*cell, i, q)] = degree
        self.load_range = (lo, hi)
        self._axes = [j for j, g in enumerate(self.grid_deg) if len(g) > 1]
        self._grid_rad = tuple(np.radians(g) for g in self.grid_deg)
        if self._axes:
            from scipy.interpolate import RegularGridInterpolator

            squeeze = tuple(0 if len(g) == 1 else slice(None) for g in self.grid_deg)
            self._interp = RegularGridInterpolator(
                tuple(self._grid_rad[j] for j in self._axes),
                self.coefficients[squeeze],
                method="linear",
                bounds_error=False,
                fill_value=None,
            )
        else:
            self._interp = None
        self.arm = None
        if arm is not None:
            if tuple(arm.flexible_links) != self.links or len(arm.joint_names) != n:
                raise MeasurementError(
                    f"{name}: readings for links {list(self.links)} and {n} joints do not "
                    f"match the arm's flexible links {list(arm.flexible_links)} and joints "
                    f"{list(arm.joint_names)}"
                )
            if arm.deflection_shape != (m, 3):
                raise MeasurementError(
                    f"{name}: measured deflection is planar (dx, dy, dphi per link); the arm "
                    f"has dofs={arm.dofs!r}"
                )
            self.arm = arm

    @classmethod
    def from_csv(
        cls,
        path: str | os.PathLike,
        strain_noise: float = DEFAULT_STRAIN_NOISE,
        displacement_noise: float = DEFAULT_DISPLACEMENT_NOISE,
        max_degree: int = 2,
        threshold: float = 3.0,
        arm: ArmModel | None = None,
    ) -> MeasuredDeflection:
        """Read a raw-readings CSV and build the model.

        Args:
            path: CSV with the columns of :data:`READING_COLUMNS` (see the README).
            strain_noise: Noise of one strain gauge, one standard deviation [-].
            displacement_noise: Noise of one deflection reading, one standard deviation [m].
            max_degree: Highest degree of the load–deflection fits (1 to 3).
            threshold: A fit is good enough when its residual standard deviation is within
                this many noise standard deviations.
            arm: The arm the readings were taken on; if given, its joints and flexible links
                must match the file's (and ``theta`` is checked against it).

        Returns:
            The measured deflection model.

        Raises:
            MeasurementError: A missing column, a NaN (row and column named), fewer than two
                payloads for a configuration, or configurations that do not fill a grid.
            ParameterError: A non-positive noise level or threshold, or a bad max_degree.
        """
        return cls(
            read_readings(path),
            strain_noise=strain_noise,
            displacement_noise=displacement_noise,
            max_degree=max_degree,
            threshold=threshold,
            arm=arm,
        )

    # ------------------------------------------------------------------ description
    @property
    def deflection_shape(self) -> tuple[int, int]:
        """Shape (m, 3) of one output: one planar row (δx, δy, dφ) per link."""
        return (len(self.links), 3)

    @property
    def degree_counts(self) -> dict[str, dict[int, int]]:
        """How many fits chose each degree, per quantity (``dx``, ``dy``, ``dphi``)."""
        out = {}
        for q, name in enumerate(_QUANTITIES):
            values, counts = np.unique(self.degrees[..., q], return_counts=True)
            out[name] = {int(v): int(c) for v, c in zip(values, counts)}
        return out

    def _grid_text(self) -> str:
        return ", ".join(
            f"theta{j + 1} in [{g[0]:g}, {g[-1]:g}] deg" for j, g in enumerate(self.grid_deg)
        )

    def __repr__(self) -> str:
        return (
            f"MeasuredDeflection(links={list(self.links)}, {self._grid_text()}, "
            f"loads in [{self.load_range[0]:g}, {self.load_range[1]:g}] kg)"
        )

    # ------------------------------------------------------------------ evaluation
    def _check_range(self, thetas: np.ndarray, payloads: np.ndarray) -> None:
        n = len(self.grid_deg)
        if thetas.shape[1] != n:
            raise ShapeError(
                f"theta must have {n} joint angles [rad] for the measured grid, "
                f"got {thetas.shape[1]}"
            )
        lo, hi = self.load_range
        outside = (payloads < lo - 1e-12) | (payloads > hi + 1e-12)
        if outside.any():
            bad = float(payloads[np.argmax(outside)])
            raise OutOfRangeError(
                f"payload {bad:g} kg is outside the measured loads [{lo:g}, {hi:g}] kg "
                "(no extrapolation)"
            )
        for j, g in enumerate(self._grid_rad):
            off = (thetas[:, j] < g[0] - _GRID_SLACK) | (thetas[:, j] > g[-1] + _GRID_SLACK)
            if off.any():
                theta = np.degrees(thetas[np.argmax(off)])
                raise OutOfRangeError(
                    f"configuration theta = {_fmt(np.round(theta, 9))} deg is outside the "
                    f"measured grid {self._grid_text()} (no extrapolation)"
                )

    def _evaluate(self, thetas: np.ndarray, payloads: np.ndarray) -> np.ndarray:
        self._check_range(thetas, payloads)
        if self._interp is None:
            coef = np.broadcast_to(
                self.coefficients.reshape(self.coefficients.shape[-3:]),
                (len(thetas), *self.coefficients.shape[-3:]),
            )
        else:
            pts = np.stack(
                [
                    np.clip(thetas[:, j], self._grid_rad[j][0], self._grid_rad[j][-1])
                    for j in self._axes
                ],
                axis=-1,
            )
            coef = self._interp(pts)
        powers = payloads[:, None] ** np.arange(coef.shape[-1])
        return np.einsum("nmqd,nd->nmq", coef, powers)

    def batch(
        self, thetas: np.ndarray, payloads: np.ndarray, workers: int | None = None
    ) -> np.ndarray:
        """Deflection for many configurations at once (vectorised).

        Args:
            thetas: Joint angles, shape (N, n) [rad].
            payloads: Payload per configuration, shape (N,) [kg].
            workers: Accepted and ignored, as by the linear :class:`BeamModel`: the
                interpolation is vectorised and runs in this process.

        Returns:
            Shape (N, m, 3): (δx [m], δy [m], dφ [rad]) per configuration and link.

        Raises:
            ShapeError: Inputs of the wrong shape.
            NonFiniteError: A NaN or inf.
            ParameterError: A negative payload.
            OutOfRangeError: A configuration outside the grid or a payload outside the
                measured loads (no extrapolation).
            ParameterError: ``workers`` not None or an integer >= 1.
        """
        check_workers(workers)
        thetas, payloads = self.check_batch_inputs(thetas, payloads)
        return self._evaluate(thetas, payloads)

    def __call__(self, theta: np.ndarray, payload: float = 0.0) -> np.ndarray:
        """Deflection at one configuration.

        Args:
            theta: Joint angles, shape (n,) [rad].
            payload: Payload hanging at the tip [kg].

        Returns:
            Shape (m, 3): (δx [m], δy [m], dφ [rad]) per link.

        Raises:
            ShapeError: ``theta`` of the wrong shape.
            NonFiniteError: A NaN or inf.
            ParameterError: A negative payload.
            OutOfRangeError: Outside the measured grid or loads (no extrapolation).
        """
        theta, payload = self.check_inputs(theta, payload)
        return self._evaluate(theta[None, :], np.array([payload]))[0]
