"""Tests of semiflex_pin.paper.sweep: the paper's sweep and the table of a sweep."""

from __future__ import annotations

import numpy as np
import pytest
from helpers import REPO, assert_close, raises_exactly

import semiflex_pin as sf
from semiflex_pin.paper import sweep as sw
from semiflex_pin.paper.rig import ReferenceRig


def test_paper_sweep_and_the_theta1_offset():
    sweep = sf.paper_sweep()
    assert len(sweep) == 480
    assert_close(np.unique(sweep.theta1_deg), np.arange(44, 70, 5))
    assert_close(np.unique(sweep.figure_theta1_deg), np.arange(4, 30, 5))
    assert_close(np.unique(sweep.theta2_deg), np.arange(-35, 61, 5))
    assert_close(np.unique(sweep.load_kg), [0, 1, 2, 3])
    # the rig's order: payload, then θ1, then θ2
    assert_close(sweep.theta2_deg[:3], [-35, -30, -25])
    assert (sweep.theta1_deg[0], sweep.theta1_deg[20], sweep.load_kg[120]) == (44, 49, 1)
    other = sf.paper_sweep(theta1_offset_deg=-40)
    assert_close(np.unique(other.theta1_deg), np.arange(-36, -10, 5))
    assert_close(sweep.theta, np.radians(np.stack([sweep.theta1_deg, sweep.theta2_deg], -1)))


def test_paper_sweep_grid():
    grid = sw.paper_sweep_grid()
    assert grid.shape == (6, 20, 2)
    assert_close(np.degrees(grid[:, 0, 0]), [44, 49, 54, 59, 64, 69], atol=1e-12)
    assert_close(np.degrees(grid[0, :, 1]), np.arange(-35, 61, 5), atol=1e-12)
    assert_close(np.degrees(sw.paper_sweep_grid(-40)[:, 0, 0]), np.arange(-36, -10, 5))


def test_run_sweep_with_another_model_and_errors(arm):
    model = sf.CallableDeflection(lambda th, p: np.full((2, 3), 1e-3 * (1 + p)))
    sweep = sw.Sweep(np.array([44.0]), np.array([10.0]), np.array([2.0]))
    result = sf.run_sweep(arm, sweep, model)
    assert result.columns["dy2"][0] == pytest.approx(3e-3)
    bare = sf.FlexibleArm.from_urdf(REPO / "urdf" / "semiflex_2dof.urdf")
    with raises_exactly(
        sf.ParameterError,
        "the arm has no deflection model attached: pass model=... or attach one",
    ):
        sf.run_sweep(bare, sweep)
    with raises_exactly(sf.ParameterError, "payloads must be >= 0 kg, got -1.0 at index 0"):
        sf.run_sweep(arm, sw.Sweep(np.array([44.0]), np.array([0.0]), np.array([-1.0])))


def test_run_sweep_passes_workers_to_the_model(arm):
    rig = ReferenceRig.from_json()
    nonlinear = rig.beam_model(arm, nonlinear=True, segments=2)
    sweep = sw.Sweep(np.array([44.0, 60.0, 69.0]), np.array([-35.0, 10.0, 60.0]), np.ones(3) * 3)
    one = sf.run_sweep(arm, sweep, nonlinear)
    two = sf.run_sweep(arm, sweep, nonlinear, workers=2)
    assert all(np.array_equal(one.columns[c], two.columns[c]) for c in sw.SWEEP_COLUMNS)
    eps = nonlinear.batch(sweep.theta, sweep.load_kg)  # the model's own rows, in the table
    assert np.array_equal(one.columns["dy2"], eps[:, 1, 1])
    model = sf.CallableDeflection(lambda th, p: np.full((2, 3), 1e-3 * (1 + p)))
    assert np.array_equal(
        sf.run_sweep(arm, sweep, model, workers=1).table(), sf.run_sweep(arm, sweep, model).table()
    )
    with raises_exactly(
        sf.InvalidOptionError,
        f"workers=2: deflection model {model!r} evaluates its batch in this process only; "
        "pass workers=None or 1 (BeamModel(..., nonlinear=True) runs over processes)",
    ):
        sf.run_sweep(arm, sweep, model, workers=2)
    with raises_exactly(
        sf.ParameterError,
        "workers must be None, an integer >= 1 or a concurrent.futures.Executor, got 0",
    ):
        sf.run_sweep(arm, sweep, nonlinear, workers=0)
