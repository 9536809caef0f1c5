"""The paper's experiment end to end: the sweep, the height calibration, the table and figures."""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ..core import ArmModel, DeflectionProvider
from ..exceptions import BeamRangeWarning, InvalidOptionError, OutputError, ParameterError
from ..files import atomic_output_dir, atomic_write_text, check_output_dir
from ..validation import check_payloads
from .measured import MeasuredDeflection

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from .rig import ReferenceRig

__all__ = [
    "DEFAULT_THETA1_OFFSET_DEG",
    "DEFLECTION_SOURCES",
    "FIGURES",
    "PAPER_MAX_DPX",
    "PAPER_MAX_DPY",
    "PAPER_PAYLOADS_KG",
    "PAPER_THETA1_DEG",
    "PAPER_THETA2_DEG",
    "SWEEP_COLUMNS",
    "Calibration",
    "Reproduction",
    "Sweep",
    "SweepResult",
    "arm_for_rig",
    "calibrate_height",
    "paper_sweep",
    "paper_sweep_grid",
    "reproduce",
    "run_sweep",
    "sweep_for_height",
    "write_figures",
    "write_rig_height",
]

#: The paper's maximum |px(eq 57) − px(eq 53)| over its sweep, figure 14 [m].
PAPER_MAX_DPX = 6.3e-8
#: The paper's maximum |py(eq 58) − py(eq 54)| over its sweep, figure 15 [m].
PAPER_MAX_DPY = 2.9e-8
#: First-link angles as printed in the paper's figures: 4, 9, …, 29 [deg].
PAPER_THETA1_DEG = tuple(float(v) for v in range(4, 30, 5))
#: Second-link angles, relative to link 1: −35, −30, …, 60 [deg].
PAPER_THETA2_DEG = tuple(float(v) for v in range(-35, 61, 5))
#: Payloads hanging at the tip of link 2 [kg].
PAPER_PAYLOADS_KG = (0.0, 1.0, 2.0, 3.0)
#: The paper's first-link angles are "the angle of joint with addition 40": we read it as
#: joint angle θ1 = printed angle + 40° (44° … 69°). ``theta1_offset_deg=-40`` is the other
#: reading (θ1 = printed − 40°), 0 takes the printed angles literally.
DEFAULT_THETA1_OFFSET_DEG = 40.0

#: Columns of ``sweep.csv``, in order; SI units (angles in deg as named, rest m, rad, kg).
SWEEP_COLUMNS: tuple[str, ...] = (
    "theta1_deg",
    "theta2_deg",
    "load_kg",
    "dx1",
    "dy1",
    "dphi1",
    "dx2",
    "dy2",
    "dphi2",
    "px_exact",
    "py_exact",
    "px_lin",
    "py_lin",
    "dpx",
    "dpy",
)

#: Figure files written by :func:`reproduce`.
FIGURES: tuple[str, ...] = (
    "fig10-12_link1_deflection.png",
    "fig13_link2_deflection.png",
    "fig14_dpx.png",
    "fig15_dpy.png",
)

#: Files of the result set that :func:`reproduce` writes.
RESULT_FILES: tuple[str, ...] = ("sweep.csv", "summary.json", *FIGURES)

#: Sources of deflection that ``semiflex reproduce --deflection`` knows.
DEFLECTION_SOURCES = ("beam", "measured")

#: Shipped synthetic raw readings used by ``--deflection measured``.
SYNTHETIC_READINGS = "semiflex_2dof_synthetic_readings.csv"


# ---------------------------------------------------------------------- the sweep
@dataclass(frozen=True)
class Sweep:
    """Configurations of a sweep, one entry per configuration.

    Attributes:
        theta1_deg: Joint angle θ1 used by the kinematics [deg].
        theta2_deg: Joint angle θ2, relative to link 1 [deg].
        load_kg: Payload hanging at the tip [kg].
        theta1_offset_deg: θ1 minus the angle printed in the paper's figures [deg].
    """

    theta1_deg: np.ndarray
    theta2_deg: np.ndarray
    load_kg: np.ndarray
    theta1_offset_deg: float = DEFAULT_THETA1_OFFSET_DEG

    def __len__(self) -> int:
        return len(self.load_kg)

    @property
    def theta(self) -> np.ndarray:
        """Joint angles, shape (N, 2) [rad]."""
        return np.radians(np.stack([self.theta1_deg, self.theta2_deg], axis=-1))

    @property
    def figure_theta1_deg(self) -> np.ndarray:
        """θ1 as the paper's figures print it, θ1 − offset [deg]."""
        return self.theta1_deg - self.theta1_offset_deg


def paper_sweep(theta1_offset_deg: float = DEFAULT_THETA1_OFFSET_DEG) -> Sweep:
    """The paper's sweep: printed θ1 = 4, 9, …, 29°; θ2 = −35, −30, …, 60°; 0 … 3 kg.

    The paper says its first-link angles are "the angle of joint with addition 40". We
    read it as: the joint angle is the printed angle plus 40°, θ1 = 44°, 49°, …, 69°, so
    link 1 points 44–69° above the horizontal (``theta1_offset_deg=40``). The other reading,
    printed = joint + 40° (θ1 = −36° … −11°), is ``theta1_offset_deg=-40``.

    Args:
        theta1_offset_deg: Joint angle θ1 minus the printed angle [deg].

    Returns:
        480 configurations, ordered as the rig ran them: payload, then θ1, then θ2.

    Raises:
        ParameterError: A non-finite offset.
    """
    if not math.isfinite(theta1_offset_deg):
        raise ParameterError(f"theta1_offset_deg must be finite, got {theta1_offset_deg!r}")
    load, t1, t2 = np.meshgrid(PAPER_PAYLOADS_KG, PAPER_THETA1_DEG, PAPER_THETA2_DEG, indexing="ij")
    return Sweep(
        theta1_deg=t1.ravel() + float(theta1_offset_deg),
        theta2_deg=t2.ravel().copy(),
        load_kg=load.ravel().copy(),
        theta1_offset_deg=float(theta1_offset_deg),
    )


def paper_sweep_grid(theta1_offset_deg: float = DEFAULT_THETA1_OFFSET_DEG) -> NDArray[np.float64]:
    """The joint angles of the paper's sweep as a grid, shape (6, 20, 2) [rad].

    Rows: θ1 (outer loop), columns: θ2 = −35…60° (inner loop), 5° steps, in the order the
    rig ran them; θ1 as :func:`paper_sweep` reads the paper. The sweep that
    ``FlexibleArm.show`` gives the viewer (:meth:`semiflex_pin.viz.ArmViewer.animate_sweep`).

    Args:
        theta1_offset_deg: Joint angle θ1 minus the printed angle [deg].

    Raises:
        ParameterError: A non-finite offset.
    """
    s = paper_sweep(theta1_offset_deg)
    first = s.load_kg == s.load_kg[0]
    return s.theta[first].reshape(len(PAPER_THETA1_DEG), len(PAPER_THETA2_DEG), 2)


@dataclass
class SweepResult:
    """The table of a sweep: the columns of :data:`SWEEP_COLUMNS`, one row per configuration.

    Attributes:
        columns: Each column of :data:`SWEEP_COLUMNS` by name, shape (N,), SI units.
        sweep: The configurations.
        meta: Where the numbers come from (deflection source, bar height, θ1 offset, …).
    """

    columns: dict[str, np.ndarray]
    sweep: Sweep
    meta: dict[str, object] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.sweep)

    @property
    def max_abs_dpx(self) -> float:
        """Largest |px_lin − px_exact| over the sweep [m]."""
        return float(np.max(np.abs(self.columns["dpx"])))

    @property
    def max_abs_dpy(self) -> float:
        """Largest |py_lin − py_exact| over the sweep [m]."""
        return float(np.max(np.abs(self.columns["dpy"])))

    def table(self) -> np.ndarray:
        """The table as an (N, 15) array, columns in :data:`SWEEP_COLUMNS` order."""
        return np.stack([self.columns[c] for c in SWEEP_COLUMNS], axis=-1)

    def to_csv_text(self) -> str:
        """The table as CSV text (header line, then full-precision numbers)."""
        lines = [",".join(SWEEP_COLUMNS)]
        lines += [",".join(repr(float(v)) for v in row) for row in self.table()]
        return "\n".join(lines) + "\n"

    def summary(self) -> dict[str, object]:
        """The maxima beside the paper's, and where they occur (``summary.json``)."""
        out: dict[str, object] = {}
        for key, paper in (("dpx", PAPER_MAX_DPX), ("dpy", PAPER_MAX_DPY)):
            i = int(np.argmax(np.abs(self.columns[key])))
            value = float(abs(self.columns[key][i]))
            out[f"max_abs_{key}_m"] = value
            out[f"paper_max_abs_{key}_m"] = paper
            out[f"ratio_{key}"] = value / paper
            out[f"argmax_{key}"] = {
                "theta1_deg": float(self.columns["theta1_deg"][i]),
                "theta2_deg": float(self.columns["theta2_deg"][i]),
                "load_kg": float(self.columns["load_kg"][i]),
            }
        out["configurations"] = len(self)
        out.update(self.meta)
        return out


def run_sweep(
    arm: ArmModel,
    sweep: Sweep | None = None,
    model: DeflectionProvider | None = None,
    progress: bool = False,
) -> SweepResult:
    """Deflection and tip position, exact (eq 53, 54) and linearised (eq 57, 58), per configuration.

    The deflection comes from ``model`` (default: the arm's attached
    ``arm.deflection_model``), evaluated in one batch; the tip positions from
    :meth:`ArmModel.forward_kinematics` with that deflection, exact and
    ``linearized=True``. ``dpx = px_lin − px_exact`` and ``dpy = py_lin − py_exact``.

    Args:
        arm: A planar two-joint flexible arm with two flexible links.
        sweep: The configurations (default: :func:`paper_sweep`).
        model: A deflection model, ``model.batch(thetas, payloads) -> (N, 2, 3)``.
        progress: Show a tqdm progress bar when the sweep takes more than a second.

    Returns:
        The table.

    Raises:
        ParameterError: No deflection model given and none attached, or a negative payload.
        InvalidOptionError: An arm that is not planar with two joints and two flexible links.
    """
    sweep = paper_sweep() if sweep is None else sweep
    if model is None:
        model = getattr(arm, "deflection_model", None)
        if model is None:
            raise ParameterError(
                "the arm has no deflection model attached: pass model=... or attach one"
            )
    if arm.dofs != "planar" or arm.deflection_shape != (2, 3) or len(arm.joint_names) != 2:
        raise InvalidOptionError(
            f"run_sweep needs a planar arm with two joints and two flexible links, got {arm!r}"
        )
    check_payloads(sweep.load_kg, len(sweep))
    thetas = sweep.theta
    defl = np.asarray(model.batch(thetas, sweep.load_kg), dtype=float)
    n = len(sweep)
    exact = np.empty((n, 2))
    lin = np.empty((n, 2))
    from tqdm import tqdm

    rows = tqdm(range(n), desc="sweep", unit="config", delay=1.0, disable=not progress, leave=False)
    for i in rows:
        exact[i] = arm.forward_kinematics(thetas[i], defl[i])[:2, 3]
        lin[i] = arm.forward_kinematics(thetas[i], defl[i], linearized=True)[:2, 3]
    cols = {
        "theta1_deg": sweep.theta1_deg.astype(float),
        "theta2_deg": sweep.theta2_deg.astype(float),
        "load_kg": sweep.load_kg.astype(float),
    }
    for i, link in enumerate(("1", "2")):
        for q, name in enumerate(("dx", "dy", "dphi")):
            cols[f"{name}{link}"] = defl[:, i, q]
    cols.update(
        px_exact=exact[:, 0],
        py_exact=exact[:, 1],
        px_lin=lin[:, 0],
        py_lin=lin[:, 1],
        dpx=lin[:, 0] - exact[:, 0],
        dpy=lin[:, 1] - exact[:, 1],
    )
    return SweepResult(
        columns=cols, sweep=sweep, meta={"theta1_offset_deg": sweep.theta1_offset_deg}
    )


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


# ---------------------------------------------------------------------- figures
_UNITS = {
    "m": ((1.0, "m"), (1e-3, "mm"), (1e-6, "µm"), (1e-9, "nm")),
    "rad": ((1.0, "rad"), (1e-3, "mrad"), (1e-6, "µrad"), (1e-9, "nrad")),
}


def _scale(values: np.ndarray, unit: str) -> tuple[float, str]:
    """A display unit in which the largest |value| is at least 1."""
    peak = float(np.max(np.abs(values))) if values.size else 0.0
    for factor, name in _UNITS[unit]:
        if peak >= factor:
            return factor, name
    return _UNITS[unit][-1]


def _theta1_label(result: SweepResult, t1: float) -> str:
    off = result.sweep.theta1_offset_deg
    if off == 0:
        return f"θ1 = {t1:g}°"
    return f"θ1 = {t1:g}° (paper: {t1 - off:g}°)"


def _grid_shape(panels: int) -> tuple[int, int]:
    """Rows and columns of the panels of one quantity, one panel per payload.

    One row for up to three panels; more go in rows of the width (2 or 3) that leaves the
    fewest cells empty, 2 on a tie (four panels make a 2×2).
    """
    if panels <= 3:
        return 1, max(panels, 1)
    cols = min((2, 3), key=lambda c: (-panels % c, c))
    return -(-panels // cols), cols


def _panel_figure(
    result: SweepResult,
    rows: Sequence[tuple[str, str, str]],
    title: str,
    paper_line: float | None = None,
) -> Figure:
    """One figure against θ2: a panel per quantity and payload, a line per θ1.

    Three quantities: a row each, a column per payload. One quantity: a panel per payload,
    in one row for up to three payloads, else in rows of two or three (see
    :func:`_grid_shape`). Only the panels drawn get axes; the x axis is shared, and each
    panel with no panel below it shows the θ2 ticks and label.
    """
    from matplotlib.figure import Figure

    cols = result.columns
    loads = np.unique(cols["load_kg"])
    t1_values = np.unique(cols["theta1_deg"])
    single = len(rows) == 1
    if single:
        n_rows, n_cols = _grid_shape(len(loads))
        size = (5.2 * n_cols + 2.4, 3.3 * n_rows + 1.0)
        cells = [(c // n_cols, c % n_cols, rows[0], load) for c, load in enumerate(loads)]
    else:
        n_rows, n_cols = len(rows), len(loads)
        size = (3.5 * n_cols + 2.4, 2.6 * n_rows + 1.0)
        cells = [(r, c, row, load) for r, row in enumerate(rows) for c, load in enumerate(loads)]
    fig = Figure(figsize=size)
    legend_w = 2.3 / size[0]
    grid = fig.add_gridspec(
        n_rows,
        n_cols,
        left=0.75 / size[0],
        right=1 - legend_w,
        bottom=0.6 / size[1],
        top=1 - 0.75 / size[1],
        wspace=0.12 if single else 0.08,
        hspace=0.3 if single else 0.12,
    )
    axes: dict[tuple[int, int], Axes] = {}
    for r, c, _, _ in cells:
        first = axes.get((0, 0))
        row_first = axes.get((r, 0))
        share_y = first if single else row_first
        axes[r, c] = fig.add_subplot(grid[r, c], sharex=first, sharey=share_y)
    for r, c, (key, symbol, unit), load in cells:
        ax = axes[r, c]
        factor, unit_name = _scale(cols[key], unit)
        for k, t1 in enumerate(t1_values):
            sel = (cols["load_kg"] == load) & (cols["theta1_deg"] == t1)
            order = np.argsort(cols["theta2_deg"][sel])
            ax.plot(
                cols["theta2_deg"][sel][order],
                cols[key][sel][order] / factor,
                marker="o",
                markersize=2.5,
                linewidth=1.3,
                color=f"C{k}",
                label=_theta1_label(result, t1),
            )
        if paper_line is not None:
            signs = [sg for sg in (1, -1) if (np.sign(cols[key]) == sg).any()] or [1]
            for sg in signs:
                ax.axhline(
                    sg * paper_line / factor,
                    color="0.25",
                    linestyle="--",
                    linewidth=1.0,
                    label="paper's maximum" if sg == signs[0] else None,
                )
        ax.axhline(0.0, color="0.6", linewidth=0.7, zorder=0)
        ax.grid(True, linewidth=0.4, alpha=0.5)
        if single or r == 0:
            ax.set_title(f"payload {load:g} kg", fontsize="medium")
        if c == 0:
            ax.set_ylabel(f"{symbol} [{unit_name}]")
        else:
            ax.tick_params(labelleft=False)
        if (r + 1, c) in axes:  # the panel below shows the shared θ2 axis
            ax.tick_params(labelbottom=False)
        else:
            ax.set_xlabel("θ2, link 2 relative to link 1 [deg]")
            ax.set_xticks(np.arange(-30, 61, 15))
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(
        handles,
        labels,
        loc="center left",
        bbox_to_anchor=(1 - legend_w + 0.1 / size[0], 0.5),
        fontsize="small",
        title="link 1 joint angle",
        title_fontsize="small",
        frameon=False,
    )
    fig.suptitle(title, fontsize="large")
    return fig


def _panel_grid(
    result: SweepResult,
    rows: Sequence[tuple[str, str, str]],
    title: str,
    path: Path,
    paper_line: float | None = None,
) -> None:
    """Write :func:`_panel_figure` of the quantities to ``path`` (PNG, 100 dpi)."""
    _panel_figure(result, rows, title, paper_line).savefig(path, dpi=100)


def write_figures(result: SweepResult, out_dir: Path) -> list[Path]:
    """The figures of the paper's spirit: 10–13 (deflection) and 14–15 (dpx, dpy) vs θ2.

    Uses matplotlib's object-oriented API (Agg canvas; pyplot is not imported).

    Args:
        result: The sweep table.
        out_dir: Folder to write the PNG files into.

    Returns:
        The paths written, named as :data:`FIGURES`.
    """
    source = result.meta.get("deflection_source", "")
    note = {"beam": " (beam model)", "measured": " (measured, SYNTHETIC readings)"}.get(
        str(source), ""
    )
    paths = [out_dir / name for name in FIGURES]
    for link, path, fig_no in (("1", paths[0], "Figures 10–12"), ("2", paths[1], "Figure 13")):
        _panel_grid(
            result,
            [
                (f"dy{link}", f"δy{link}, deflection", "m"),
                (f"dx{link}", f"δx{link}, elongation", "m"),
                (f"dphi{link}", f"dφ{link}, tip rotation", "rad"),
            ],
            f"{fig_no}: tip deflection of link {link}, in its distal frame{note}",
            path,
        )
    _panel_grid(
        result,
        [("dpx", "Δpx = px(eq 57) − px(eq 53)", "m")],
        f"Figure 14: tip x, linearised minus exact{note}",
        paths[2],
        paper_line=PAPER_MAX_DPX,
    )
    _panel_grid(
        result,
        [("dpy", "Δpy = py(eq 58) − py(eq 54)", "m")],
        f"Figure 15: tip y, linearised minus exact{note}",
        paths[3],
        paper_line=PAPER_MAX_DPY,
    )
    return paths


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
    source: str, arm: ArmModel, readings: str | os.PathLike[str] | None
) -> tuple[DeflectionProvider | None, Path | None]:
    if source == "beam":
        return arm.deflection_model, None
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
) -> Reproduction:
    """Run the paper's experiment and write ``sweep.csv``, ``summary.json`` and the figures.

    The result set replaces ``out_dir`` whole or not at all: the files are written into a
    temporary folder next to it, which then takes its place by renames; a failed run
    leaves the previous results exactly as they were. ``out_dir`` may therefore hold only
    an earlier result set (:data:`RESULT_FILES`); anything else is refused before the
    sweep runs (see :func:`semiflex_pin.files.atomic_output_dir`).

    Args:
        out_dir: Output folder (created if missing).
        deflection: ``"beam"`` (the rig's beam model) or ``"measured"`` (the paper's method
            on the raw readings, by default the shipped SYNTHETIC readings).
        theta1_offset_deg: Joint angle θ1 minus the paper's printed angle [deg].
        rig: Rig, or rig JSON file (default: the bundled one).
        payloads: Payloads of the sweep [kg] (default: 0, 1, 2, 3).
        readings: Raw-readings CSV for ``deflection="measured"``.
        progress: Show a progress bar on sweeps that take more than a second.

    Returns:
        What was written.

    Raises:
        InvalidOptionError: An unknown deflection source.
        ParameterError: A negative payload, or a rig with a dimension or E ≤ 0.
        MeasurementError: A measurement file that cannot be used.
        OutOfRangeError: A sweep outside the measured grid.
        OutputError: The output folder cannot be written, or holds other files.
    """
    from .rig import ReferenceRig

    if deflection not in DEFLECTION_SOURCES:
        raise InvalidOptionError(
            f"unknown deflection source {deflection!r}; choose one of "
            f"{', '.join(DEFLECTION_SOURCES)}"
        )
    count = len(payloads) if isinstance(payloads, Sequence | np.ndarray) else -1
    loads = check_payloads(payloads, count)
    if not loads.size:
        raise ParameterError("payloads must hold at least one mass [kg], got none")
    if rig is None or isinstance(rig, (str, os.PathLike)):
        rig = ReferenceRig.from_json(rig)
    out_dir = Path(out_dir)
    check_output_dir(out_dir, RESULT_FILES)  # before the sweep, not after it
    arm = arm_for_rig(rig)
    model, readings_path = _deflection_model(deflection, arm, readings)
    base = paper_sweep(theta1_offset_deg)
    sel = np.isin(base.load_kg, PAPER_PAYLOADS_KG[:1])
    n_geom = int(sel.sum())
    sweep = Sweep(
        theta1_deg=np.tile(base.theta1_deg[sel], len(loads)),
        theta2_deg=np.tile(base.theta2_deg[sel], len(loads)),
        load_kg=np.repeat(loads, n_geom),
        theta1_offset_deg=base.theta1_offset_deg,
    )
    result = run_sweep(arm, sweep, model, progress=progress)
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
    files = staging.written
    return Reproduction(out_dir=out_dir, files=tuple(files), summary=summary, result=result)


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
