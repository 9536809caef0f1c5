"""Tests of semiflex_pin.paper.figures: the figure grids of the reproduced experiment."""

from __future__ import annotations

import numpy as np
import pytest

from semiflex_pin.paper import figures
from semiflex_pin.paper import sweep as sw


def _panels_without_one_below(fig):
    """The axes of a figure that have no axes directly below them in their grid."""
    cells = {}
    for ax in fig.axes:
        spec = ax.get_subplotspec()
        cells[spec.rowspan.start, spec.colspan.start] = ax
    return [ax for (r, c), ax in cells.items() if (r + 1, c) not in cells]


def _shown_x_tick_labels(ax):
    return [t.get_text() for t in ax.get_xticklabels() if t.get_visible() and t.get_text()]


@pytest.mark.parametrize("loads", [[1.0, 2.0, 3.0], [0.0, 1.0, 2.0, 3.0], [0.5, 1, 1.5, 2, 3]])
def test_figure_grids_have_no_empty_panel_and_label_every_bottom_one(arm, loads):
    """reproduce with three payloads: three panels (no empty fourth), each with θ2 ticks."""
    full = sw.paper_sweep()
    t1, t2 = np.meshgrid(np.unique(full.theta1_deg)[:2], np.unique(full.theta2_deg)[::4])
    load, t1 = np.meshgrid(loads, t1.ravel(), indexing="ij")
    _, t2 = np.meshgrid(loads, t2.ravel(), indexing="ij")
    sweep = sw.Sweep(t1.ravel(), t2.ravel(), load.ravel(), full.theta1_offset_deg)
    result = sw.run_sweep(arm, sweep)
    one = [("dpx", "Δpx", "m")]
    three = [("dy1", "δy1", "m"), ("dx1", "δx1", "m"), ("dphi1", "dφ1", "rad")]
    for rows in (one, three):
        fig = figures._panel_figure(result, rows, "title", paper_line=1e-8)
        fig.draw_without_rendering()
        assert len(fig.axes) == len(loads) * len(rows)
        for ax in fig.axes:
            assert ax.get_visible() and len(ax.lines) >= 2  # one line per θ1 at least
        bottom = _panels_without_one_below(fig)
        if rows is three:  # a column per payload
            assert len(bottom) == len(loads)
        for ax in bottom:
            assert _shown_x_tick_labels(ax), ax.get_title()
            assert ax.get_xlabel() == "θ2, link 2 relative to link 1 [deg]"
        for ax in set(fig.axes) - set(bottom):
            assert not _shown_x_tick_labels(ax) and ax.get_xlabel() == ""
    if len(loads) == 3:  # one row of three, as wide as the three-quantity figures' grid
        spec = figures._panel_figure(result, one, "title").axes[2].get_subplotspec()
        assert spec.get_gridspec().get_geometry() == (1, 3)
