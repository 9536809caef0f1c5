"""The figures of the reproduced experiment (figures 10–15 of the paper)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .sweep import PAPER_MAX_DPX, PAPER_MAX_DPY, SweepResult

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = ["FIGURES", "write_figures"]

#: Figure files written by :func:`reproduce`.
FIGURES: tuple[str, ...] = (
    "fig10-12_link1_deflection.png",
    "fig13_link2_deflection.png",
    "fig14_dpx.png",
    "fig15_dpy.png",
)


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


#: A panel: its row and column, its quantity (column, symbol, unit) and its payload [kg].
_Cell = tuple[int, int, tuple[str, str, str], float]


def _panel_cells(
    rows: Sequence[tuple[str, str, str]], loads: np.ndarray
) -> tuple[int, int, tuple[float, float], list[_Cell]]:
    """The grid of a panel figure: rows, columns, figure size [in] and the panels drawn.

    Three quantities: a row each, a column per payload; one quantity: :func:`_grid_shape`.
    """
    if len(rows) == 1:
        n_rows, n_cols = _grid_shape(len(loads))
        size = (5.2 * n_cols + 2.4, 3.3 * n_rows + 1.0)
        cells = [(c // n_cols, c % n_cols, rows[0], load) for c, load in enumerate(loads)]
    else:
        n_rows, n_cols = len(rows), len(loads)
        size = (3.5 * n_cols + 2.4, 2.6 * n_rows + 1.0)
        cells = [(r, c, row, load) for r, row in enumerate(rows) for c, load in enumerate(loads)]
    return n_rows, n_cols, size, cells


def _draw_panel(
    ax: Axes, result: SweepResult, key: str, load: float, factor: float, paper_line: float | None
) -> None:
    """Column ``key`` at payload ``load`` against θ2 on ``ax``: a line per θ1 (over ``factor``).

    With ``paper_line``, the paper's maximum as dashed lines on the signs the values take.
    """
    cols = result.columns
    for k, t1 in enumerate(np.unique(cols["theta1_deg"])):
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
    single = len(rows) == 1
    n_rows, n_cols, size, cells = _panel_cells(rows, loads)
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
        _draw_panel(ax, result, key, load, factor, paper_line)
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
