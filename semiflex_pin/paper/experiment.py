"""The paper's experiment end to end: the height calibration and the reproduced result set.

The sweep and its table are :mod:`.sweep`, the figures :mod:`.figures`.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..core import ArmModel, DeflectionProvider
from ..deflection.lumping import check_segments
from ..exceptions import BeamRangeWarning, InvalidOptionError, OutputError, ParameterError
from ..files import atomic_output_dir, atomic_write_text, check_output_dir
from ..validation import Workers, check_payloads, check_workers
from .figures import FIGURES, write_figures
from .measured import MeasuredDeflection
from .sweep import (
    DEFAULT_THETA1_OFFSET_DEG,
    PAPER_MAX_DPX,
    PAPER_MAX_DPY,
    PAPER_PAYLOADS_KG,
    Sweep,
    SweepResult,
    paper_sweep,
    run_sweep,
)

if TYPE_CHECKING:
    from .rig import ReferenceRig

__all__ = [
    "DEFLECTION_SOURCES",
    "RESULT_FILES",
    "SYNTHETIC_READINGS",
    "Calibration",
    "Reproduction",
    "arm_for_rig",
    "calibrate_height",
    "reproduce",
    "sweep_for_height",
    "write_rig_height",
]

#: Files of the result set that :func:`reproduce` writes.
RESULT_FILES: tuple[str, ...] = ("sweep.csv", "summary.json", *FIGURES)

#: Sources of deflection that ``semiflex reproduce --deflection`` knows.
DEFLECTION_SOURCES = ("beam", "nonlinear", "measured")

#: Segments per link of ``deflection="nonlinear"`` when none are given.
DEFAULT_SEGMENTS = 8

#: Shipped synthetic raw readings used by ``--deflection measured``.
SYNTHETIC_READINGS = "semiflex_2dof_synthetic_readings.csv"


# ---------------------------------------------------------------------- the rig and its height
def arm_for_rig(rig: ReferenceRig | None = None) -> ArmModel:
    """The planar reference arm built from a rig, its URDF inertias and beam model consistent.

    The URDF is generated from ``rig`` (:func:`semiflex_pin.paper.rig.reference_urdf`), so the link
    masses follow the bar height; the rig's beam model is attached.

    Args:
        rig: The rig (default: the bundled ``urdf/semiflex_2dof_rig.json``).

    Returns:
        The arm's core model (:class:`~semiflex_pin.core.ArmModel`), with its
        ``deflection_model`` set.
    """
    from .rig import ReferenceRig, reference_urdf

    rig = ReferenceRig.from_json() if rig is None else rig
    arm = ArmModel.from_urdf(reference_urdf(rig), dofs="planar", tip_frame=rig.payload_frame)
    arm.set_deflection_model(rig.beam_model(arm))
    return arm


@dataclass(frozen=True)
class Calibration:
    """Result of :func:`calibrate_height`.

    Attributes:
        height: Bar height that reproduces the target [m].
        max_abs_dpx: max |dpx| over the sweep at that height [m].
        max_abs_dpy: max |dpy| over the sweep at that height [m] (a prediction).
        target: The reproduced figure, max |dpx| [m].
        evaluations: Sweeps run by the root finder.
        theta1_offset_deg: θ1 offset of the sweep [deg].
    """

    height: float
    max_abs_dpx: float
    max_abs_dpy: float
    target: float
    evaluations: int
    theta1_offset_deg: float


def sweep_for_height(
    height: float,
    rig: ReferenceRig | None = None,
    theta1_offset_deg: float = DEFAULT_THETA1_OFFSET_DEG,
) -> SweepResult:
    """The paper's sweep on the rig with another bar height (masses and stiffness both follow).

    Args:
        height: Bar height, in the plane of motion [m].
        rig: The rig whose other dimensions are kept (default: the bundled one).
        theta1_offset_deg: θ1 offset of the sweep [deg].

    Returns:
        The sweep table.

    Raises:
        ParameterError: A height that is not > 0.
    """
    from dataclasses import replace

    from .rig import ReferenceRig

    rig = ReferenceRig.from_json() if rig is None else rig
    rig = replace(rig, height=float(height))
    return run_sweep(arm_for_rig(rig), paper_sweep(theta1_offset_deg))


def calibrate_height(
    target: float = PAPER_MAX_DPX,
    rig: ReferenceRig | None = None,
    theta1_offset_deg: float = DEFAULT_THETA1_OFFSET_DEG,
    bracket: tuple[float, float] = (0.01, 0.2),
    xtol: float = 1e-7,
) -> Calibration:
    """The bar height whose reproduced max |dpx| over the paper's sweep equals ``target``.

    One unknown scale calibrated to one reported figure. Each trial height rebuilds the URDF
    (link masses ρ·w·h·L and inertias) and the beam model (EA, EI ∝ h, h³), so the
    calibration stays consistent with the arm it describes. The stiffer the bar, the smaller
    the deflection and the smaller the second-order dpx, so the root of
    log(max |dpx|(h) / target) is bracketed and found by ``scipy.optimize.brentq``.

    Args:
        target: The figure to reproduce, max |dpx| [m] (the paper's 6.3e-8 m).
        rig: The rig whose other dimensions are kept (default: the bundled one).
        theta1_offset_deg: θ1 offset of the sweep [deg].
        bracket: Heights (low, high) that bracket the root [m].
        xtol: Absolute tolerance on the height [m].

    Returns:
        The calibration.

    Raises:
        ParameterError: A non-positive target or bracket, or a bracket without the root.
    """
    from scipy.optimize import brentq

    if not target > 0:
        raise ParameterError(f"target must be > 0 [m], got {target!r}")
    lo, hi = bracket
    if not 0 < lo < hi:
        raise ParameterError(f"bracket must be 0 < low < high [m], got {bracket!r}")
    count = 0

    def f(h: float) -> float:
        nonlocal count
        count += 1
        with warnings.catch_warnings():  # a trial bar (10 mm) may bend beyond the linear range;
            warnings.simplefilter("ignore", BeamRangeWarning)  # the result's sweep still warns
            return math.log(sweep_for_height(h, rig, theta1_offset_deg).max_abs_dpx / target)

    f_lo, f_hi = f(lo), f(hi)
    if f_lo * f_hi > 0:
        raise ParameterError(
            f"no bar height in [{lo:g}, {hi:g}] m gives max |dpx| = {target:g} m "
            f"(log ratios {f_lo:.3g}, {f_hi:.3g})"
        )
    height = float(brentq(f, lo, hi, xtol=xtol))
    result = sweep_for_height(height, rig, theta1_offset_deg)
    return Calibration(
        height=height,
        max_abs_dpx=result.max_abs_dpx,
        max_abs_dpy=result.max_abs_dpy,
        target=target,
        evaluations=count + 1,
        theta1_offset_deg=theta1_offset_deg,
    )


def write_rig_height(height: float, path: str | os.PathLike | None = None) -> Path:
    """Set the bar height in a rig JSON file, leaving the rest of the file as it is.

    Args:
        height: New bar height [m].
        path: Rig file (default: the bundled ``urdf/semiflex_2dof_rig.json``).

    Returns:
        The path written.

    Raises:
        ParameterError: A height that is not > 0.
        ModelLoadError: A rig file without a section height.
        OutputError: The file cannot be written.
    """
    from ..exceptions import ModelLoadError
    from .rig import REFERENCE_RIG, ReferenceRig, data_path

    if not height > 0:
        raise ParameterError(f"height must be > 0 [m], got {height!r}")
    path = Path(path) if path is not None else data_path(REFERENCE_RIG)
    text = path.read_text()
    new, count = re.subn(r'("height"\s*:\s*)[-+0-9.eE]+', rf"\g<1>{height!r}", text, count=1)
    if count != 1:
        raise ModelLoadError(f"rig file {str(path)!r} has no section height")
    atomic_write_text(path, new)
    ReferenceRig.from_json(path)  # still a valid rig
    return path


# ---------------------------------------------------------------------- reproduce
@dataclass(frozen=True)
class Reproduction:
    """What :func:`reproduce` wrote.

    Attributes:
        out_dir: The output folder.
        files: Every file written (``sweep.csv``, ``summary.json``, the figures).
        summary: The content of ``summary.json``.
        result: The sweep table.
    """

    out_dir: Path
    files: tuple[Path, ...]
    summary: dict[str, object]
    result: SweepResult


def _deflection_model(
    source: str,
    arm: ArmModel,
    readings: str | os.PathLike[str] | None,
    rig: ReferenceRig,
    segments: int,
) -> tuple[DeflectionProvider | None, Path | None]:
    if source == "beam":
        return arm.deflection_model, None
    if source == "nonlinear":
        return rig.beam_model(arm, nonlinear=True, segments=segments), None
    from .rig import data_path

    path = Path(readings) if readings is not None else data_path(SYNTHETIC_READINGS)
    return MeasuredDeflection.from_csv(path, arm=arm), path


def reproduce(
    out_dir: str | os.PathLike = "semiflex-results",
    deflection: str = "beam",
    theta1_offset_deg: float = DEFAULT_THETA1_OFFSET_DEG,
    rig: ReferenceRig | str | os.PathLike | None = None,
    payloads: Sequence[float] = PAPER_PAYLOADS_KG,
    readings: str | os.PathLike | None = None,
    progress: bool = False,
    segments: int | None = None,
    workers: Workers = None,
) -> Reproduction:
    """Run the paper's experiment and write ``sweep.csv``, ``summary.json`` and the figures.

    The result set replaces ``out_dir`` whole or not at all: the files are written into a
    temporary folder next to it, which then takes its place by renames; a failed run
    leaves the previous results exactly as they were. ``out_dir`` may therefore hold only
    an earlier result set (:data:`RESULT_FILES`); anything else is refused before the
    sweep runs (see :func:`semiflex_pin.files.atomic_output_dir`).

    Args:
        out_dir: Output folder (created if missing).
        deflection: ``"beam"`` (the rig's linear beam model), ``"nonlinear"`` (the rig's
            beam model with ``nonlinear=True``: the equilibrium of the deformed arm; the
            summary adds the linear model's maxima as ``linear_max_abs_dpx_m`` and
            ``linear_max_abs_dpy_m``) or ``"measured"`` (the paper's method on the raw
            readings, by default the shipped SYNTHETIC readings).
        theta1_offset_deg: Joint angle θ1 minus the paper's printed angle [deg].
        rig: Rig, or rig JSON file (default: the bundled one).
        payloads: Payloads of the sweep [kg] (default: 0, 1, 2, 3).
        readings: Raw-readings CSV for ``deflection="measured"``.
        progress: Show a progress bar on sweeps that take more than a second.
        segments: Segments per link of ``deflection="nonlinear"`` (default
            :data:`DEFAULT_SEGMENTS`, 8); only with that source.
        workers: Processes of the deflection model's batch (:func:`run_sweep`); the
            nonlinear model spreads its equilibria over them, the linear and measured ones
            ignore it.

    Returns:
        What was written.

    Raises:
        InvalidOptionError: An unknown deflection source, or ``segments`` with a source
            other than ``"nonlinear"``.
        ParameterError: A negative payload, a rig with a dimension or E ≤ 0, ``segments``
            not an integer >= 1, or ``workers`` not None or an integer >= 1.
        ConvergenceError: No equilibrium of the nonlinear model for a configuration.
        MeasurementError: A measurement file that cannot be used.
        OutOfRangeError: A sweep outside the measured grid.
        OutputError: The output folder cannot be written, or holds other files.
    """
    from .rig import ReferenceRig

    _check_source(deflection, segments)
    workers = check_workers(workers)
    segments = check_segments(DEFAULT_SEGMENTS if segments is None else segments)
    count = len(payloads) if isinstance(payloads, Sequence | np.ndarray) else -1
    loads = check_payloads(payloads, count)
    if not loads.size:
        raise ParameterError("payloads must hold at least one mass [kg], got none")
    if rig is None or isinstance(rig, (str, os.PathLike)):
        rig = ReferenceRig.from_json(rig)
    out_dir = Path(out_dir)
    check_output_dir(out_dir, RESULT_FILES)  # before the sweep, not after it
    arm = arm_for_rig(rig)
    model, readings_path = _deflection_model(deflection, arm, readings, rig, segments)
    sweep = _payload_sweep(theta1_offset_deg, loads)
    result = run_sweep(arm, sweep, model, progress=progress, workers=workers)
    if deflection == "nonlinear":
        linear = run_sweep(arm, sweep, arm.deflection_model)
        result.meta.update(
            segments=segments,
            linear_max_abs_dpx_m=linear.max_abs_dpx,
            linear_max_abs_dpy_m=linear.max_abs_dpy,
        )
    result.meta.update(
        deflection_source=deflection,
        bar_height_m=rig.height,
        bar_width_m=rig.width,
        youngs_modulus_pa=rig.youngs_modulus,
        link_lengths_m=list(rig.lengths),
    )
    if readings_path is not None:
        assert isinstance(model, MeasuredDeflection)
        result.meta.update(
            readings_file=str(readings_path),
            readings_source=model.source,
            fit_degrees=model.degree_counts,
        )
    summary = result.summary()
    files = _write_results(out_dir, result, summary)
    return Reproduction(out_dir=out_dir, files=tuple(files), summary=summary, result=result)


def _check_source(deflection: str, segments: int | None) -> None:
    """Refuse an unknown deflection source, or ``segments`` for a source without them."""
    if deflection not in DEFLECTION_SOURCES:
        raise InvalidOptionError(
            f"unknown deflection source {deflection!r}; choose one of "
            f"{', '.join(DEFLECTION_SOURCES)}"
        )
    if segments is not None and deflection != "nonlinear":
        raise InvalidOptionError(
            f"segments={segments!r} is for deflection='nonlinear', got deflection={deflection!r}"
        )


def _payload_sweep(theta1_offset_deg: float, loads: np.ndarray) -> Sweep:
    """The paper's configurations (those of its first payload) at each of ``loads`` [kg]."""
    base = paper_sweep(theta1_offset_deg)
    sel = np.isin(base.load_kg, PAPER_PAYLOADS_KG[:1])
    n_geom = int(sel.sum())
    return Sweep(
        theta1_deg=np.tile(base.theta1_deg[sel], len(loads)),
        theta2_deg=np.tile(base.theta2_deg[sel], len(loads)),
        load_kg=np.repeat(loads, n_geom),
        theta1_offset_deg=base.theta1_offset_deg,
    )


def _write_results(out_dir: Path, result: SweepResult, summary: dict[str, object]) -> list[Path]:
    """Write the result set into ``out_dir`` whole or not at all; → the files written.

    Raises:
        OutputError: The folder cannot be written, or the figures cannot be drawn.
    """
    with atomic_output_dir(out_dir, RESULT_FILES) as staging:
        staging.path("sweep.csv").write_text(result.to_csv_text())
        staging.path("summary.json").write_text(
            json.dumps(summary, indent=2, ensure_ascii=False) + "\n"
        )
        try:
            figures = write_figures(result, staging.tmp)
        except (OSError, MemoryError):
            raise
        except Exception as err:  # matplotlib failures become one clear error
            raise OutputError(f"cannot draw the figures: {err!r}") from err
        for figure in figures:
            staging.path(figure.name)
    return list(staging.written)


# ---------------------------------------------------------------------- python -m
def main(argv: Sequence[str] | None = None) -> int:
    """Calibrate the bar height to the paper's max |dpx|.

    ``python -m semiflex_pin.paper.experiment [--theta1-offset DEG] [--write]``.
    """
    from .rig import REFERENCE_URDF, ReferenceRig, data_path, reference_urdf

    parser = argparse.ArgumentParser(description=main.__doc__)
    parser.add_argument("--theta1-offset", type=float, default=DEFAULT_THETA1_OFFSET_DEG)
    parser.add_argument(
        "--write",
        action="store_true",
        help="write the height (rounded to 0.01 mm) into the rig JSON and regenerate the URDF",
    )
    args = parser.parse_args(argv)
    cal = calibrate_height(theta1_offset_deg=args.theta1_offset)
    print(
        f"height {cal.height * 1e3:.4f} mm: max |dpx| = {cal.max_abs_dpx:.4g} m "
        f"(target {cal.target:.3g}), max |dpy| = {cal.max_abs_dpy:.4g} m "
        f"(paper {PAPER_MAX_DPY:.3g}); {cal.evaluations} sweeps"
    )
    if args.write:
        height = round(cal.height, 5)
        path = write_rig_height(height)
        urdf = atomic_write_text(
            data_path(REFERENCE_URDF), reference_urdf(ReferenceRig.from_json())
        )
        check = sweep_for_height(height, theta1_offset_deg=args.theta1_offset)
        print(
            f"wrote height {height!r} m into {path} and regenerated {urdf}: "
            f"max |dpx| = {check.max_abs_dpx:.4g} m ({check.max_abs_dpx / cal.target:.4f} × target)"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
