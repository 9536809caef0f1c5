"""Measured deflection, the paper's method: gauge readings to (δx, δy, dφ) by eq (59), (60).

The readings (:class:`~.readings.Readings`, read by :func:`~.readings.read_readings`) go
through eq (59), (60) (:func:`deflection_from_readings`); :class:`MeasuredDeflection` fits
the results against the payload and interpolates them between the measured configurations.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.polynomial import Polynomial

from ..core import Payload, Wrench
from ..deflection import DeflectionModel
from ..exceptions import MeasurementError, OutOfRangeError, ParameterError, ShapeError
from ..validation import Workers, check_workers
from .readings import Readings, read_readings

if TYPE_CHECKING:
    from ..core import ArmModel

__all__ = [
    "DEFAULT_DISPLACEMENT_NOISE",
    "DEFAULT_STRAIN_NOISE",
    "MeasuredDeflection",
    "deflection_from_readings",
]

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


def _check_fit_options(
    strain_noise: float, displacement_noise: float, max_degree: int, threshold: float
) -> None:
    """Refuse noises or a threshold that are not > 0, a degree that is not 1, 2 or 3."""
    for what, v in (("strain_noise", strain_noise), ("displacement_noise", displacement_noise)):
        if not v > 0:
            raise ParameterError(f"{what} must be > 0, got {v!r}")
    if not (isinstance(max_degree, int) and 1 <= max_degree <= 3):
        raise ParameterError(f"max_degree must be 1, 2 or 3, got {max_degree!r}")
    if not threshold > 0:
        raise ParameterError(f"threshold must be > 0, got {threshold!r}")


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
        _check_fit_options(strain_noise, displacement_noise, max_degree, threshold)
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
        shape = tuple(len(g) for g in self.grid_deg)
        m = len(self.links)
        self.coefficients = np.zeros((*shape, m, 3, max_degree + 1))
        self.degrees = np.zeros((*shape, m, 3), dtype=int)
        lo, hi = -math.inf, math.inf
        groups = self._groups()
        for cell in np.ndindex(shape):
            for i in range(m):
                distinct = self._fit_cell(
                    cell, i, groups, (strain_noise, displacement_noise), max_degree, threshold
                )
                lo, hi = max(lo, float(distinct[0])), min(hi, float(distinct[-1]))
        self.load_range = (lo, hi)
        self._axes = [j for j, g in enumerate(self.grid_deg) if len(g) > 1]
        self._grid_rad = tuple(np.radians(g) for g in self.grid_deg)
        self._interp = self._interpolator()
        self.arm = None
        if arm is not None:
            self._check_arm(arm)
            self.arm = arm

    def _groups(self) -> dict[tuple[int, ...], list[int]]:
        """The rows of the readings by grid point and link: (*cell, link) → rows."""
        readings = self.readings
        index = np.stack(
            [np.searchsorted(g, readings.theta_deg[:, j]) for j, g in enumerate(self.grid_deg)],
            axis=-1,
        )
        link_index = {name_: i for i, name_ in enumerate(self.links)}
        groups: dict[tuple[int, ...], list[int]] = {}
        for r, key in enumerate(map(tuple, index)):
            groups.setdefault((*key, link_index[readings.link[r]]), []).append(r)
        return groups

    def _fit_cell(
        self,
        cell: tuple[int, ...],
        i: int,
        groups: dict[tuple[int, ...], list[int]],
        noise: tuple[float, float],
        max_degree: int,
        threshold: float,
    ) -> np.ndarray:
        """Fit link i's quantities at grid point ``cell``; → its distinct payloads [kg].

        Args:
            cell: The grid point (an index per joint).
            i: The link.
            groups: The rows by grid point and link (:meth:`_groups`).
            noise: The strain noise [-] and the displacement noise [m].
            max_degree: Highest degree of the fits.
            threshold: Residual standard deviation accepted, in noise standard deviations.

        Raises:
            MeasurementError: No readings there, or readings at one payload only.
        """
        readings, name, link = self.readings, self.readings.name, self.links[i]
        theta = tuple(float(self.grid_deg[j][cell[j]]) for j in range(len(cell)))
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
        r0 = rows[0]
        sigma = _noise(
            float(readings.columns["length_m"][r0]),
            float(readings.columns["length_m"][r0] - readings.columns["x_gauge3_m"][r0]),
            *noise,
        )
        for q in range(3):
            coef, degree = _fit(load, self.raw[rows, q], sigma[q], max_degree, threshold)
            self.coefficients[(*cell, i, q)] = coef
            self.degrees[(*cell, i, q)] = degree
        return distinct

    def _interpolator(self) -> Any:
        """The linear interpolator of the coefficients over the grid's axes (None: one point)."""
        if not self._axes:
            return None
        from scipy.interpolate import RegularGridInterpolator

        squeeze = tuple(0 if len(g) == 1 else slice(None) for g in self.grid_deg)
        return RegularGridInterpolator(
            tuple(self._grid_rad[j] for j in self._axes),
            self.coefficients[squeeze],
            method="linear",
            bounds_error=False,
            fill_value=None,
        )

    def _check_arm(self, arm: ArmModel) -> None:
        """Refuse an arm whose links, joints or deflection shape the readings do not match."""
        name, n, m = self.readings.name, len(self.grid_deg), len(self.links)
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
        self,
        thetas: np.ndarray,
        payloads: object,
        workers: Workers = None,
        loads: Sequence[Wrench] = (),
    ) -> np.ndarray:
        """Deflection for many configurations at once (vectorised).

        Args:
            thetas: Joint angles, shape (N, n) [rad].
            payloads: Payload per configuration, shape (N,) [kg], or one mass for every row.
            workers: Accepted and ignored, as by the linear :class:`BeamModel`: the
                interpolation is vectorised and runs in this process.
            loads: Refused unless empty: the readings were taken under payloads only.

        Returns:
            Shape (N, m, 3): (δx [m], δy [m], dφ [rad]) per configuration and link.

        Raises:
            ShapeError: Inputs of the wrong shape.
            NonFiniteError: A NaN or inf.
            ParameterError: A negative payload.
            OutOfRangeError: A configuration outside the grid or a payload outside the
                measured loads (no extrapolation).
            ParameterError: ``workers`` not None or an integer >= 1.
            InvalidOptionError: Non-empty ``loads``, or a Payload with a centre of mass or
                an inertia.
        """
        check_workers(workers)
        self.refuse_loads(loads)
        thetas, payloads = self.check_batch_inputs(thetas, payloads)
        return self._evaluate(thetas, payloads)

    def __call__(
        self, theta: np.ndarray, payload: float | Payload = 0.0, loads: Sequence[Wrench] = ()
    ) -> np.ndarray:
        """Deflection at one configuration.

        Args:
            theta: Joint angles, shape (n,) [rad].
            payload: Payload hanging at the tip [kg] (a point Payload counts as its mass).
            loads: Refused unless empty: the readings were taken under payloads only.

        Returns:
            Shape (m, 3): (δx [m], δy [m], dφ [rad]) per link.

        Raises:
            ShapeError: ``theta`` of the wrong shape.
            NonFiniteError: A NaN or inf.
            ParameterError: A negative payload.
            OutOfRangeError: Outside the measured grid or loads (no extrapolation).
            InvalidOptionError: Non-empty ``loads``, or a Payload with a centre of mass or
                an inertia.
        """
        self.refuse_loads(loads)
        theta, payload = self.check_inputs(theta, payload)
        return self._evaluate(theta[None, :], np.array([payload]))[0]
