"""Tests of semiflex_pin.paper.budget: the error budget of the tip position.

The references are computed here configuration by configuration with the arm's own forward
kinematics (``arm.forward_kinematics``, not the batch code the budget uses), with
``run_sweep``'s dpx, dpy for the kinematic linearisation, and with the beam models built
here.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import raises_exactly, ur5_arm

import semiflex_pin as sf
from semiflex_pin.paper.budget import SEGMENT_TOLERANCE, SOURCES, error_budget, paper_budget
from semiflex_pin.paper.experiment import arm_for_rig
from semiflex_pin.paper.rig import ReferenceRig
from semiflex_pin.paper.sweep import paper_sweep, run_sweep

RIG = ReferenceRig.from_json()


@pytest.fixture(scope="module")
def paper():
    return paper_budget()


def _tip(arm, theta, eps, linearized=False):
    return arm.forward_kinematics(theta, eps, linearized=linearized)[:3, 3]


def test_the_kinematic_source_is_the_papers_dpx_dpy(paper):
    arm = arm_for_rig()
    result = run_sweep(arm, paper_sweep())
    expected = np.hypot(result.columns["dpx"], result.columns["dpy"])
    source = paper.source("kinematic linearisation")
    assert source.errors == pytest.approx(expected, abs=2e-15)  # rounding of ~1 m tips
    assert source.max == pytest.approx(6.4e-8, rel=0.02)  # max |dpx| alone is 6.3e-8
    assert source.max >= result.max_abs_dpx


def test_every_source_is_the_tip_distance_of_its_two_models(paper):
    arm = arm_for_rig()
    sweep = paper_sweep()
    rows = [0, 77, 203, 479]
    variants = {
        "static linearisation": RIG.beam_model(arm, nonlinear=True, segments=paper.segments),
        "shear": RIG.beam_model(arm, timoshenko=True),
        "weight placement": RIG.beam_model(arm, weight_placement="uniform"),
    }
    linear = RIG.beam_model(arm)
    for row in rows:
        theta, payload = sweep.theta[row], float(sweep.load_kg[row])
        base = _tip(arm, theta, linear(theta, payload))
        for name, model in variants.items():
            expected = np.linalg.norm(_tip(arm, theta, model(theta, payload)) - base)
            assert paper.source(name).errors[row] == pytest.approx(expected, abs=2e-15)
        rigid = _tip(arm, theta, np.zeros((2, 3)))
        deflected = np.linalg.norm(base - rigid)
        assert paper.deflection.errors[row] == pytest.approx(deflected, rel=1e-12)


def test_the_paper_budget_on_the_rig(paper):
    assert paper.configurations == 480 and paper.case == "paper sweep"
    assert [s.name for s in paper.sources] == list(SOURCES)
    # the rig's bars are uniform with their centre of mass at mid-span: nothing to place
    assert paper.source("weight placement").max == 0.0
    # k doubled from 4 until the tips settled
    assert paper.segments == 8
    assert paper.segment_change <= SEGMENT_TOLERANCE * paper.source("static linearisation").max
    # the deflection model's own errors exceed the paper's exact-minus-linearised difference
    kinematic = paper.source("kinematic linearisation").max
    assert paper.source("static linearisation").max > 2 * kinematic
    assert paper.dominant.name == "shear"
    for s in paper.sources:
        assert 0.0 <= s.median <= s.max


def test_the_median_and_maximum_of_a_source(paper):
    source = paper.source("shear")
    assert source.max == float(np.max(source.errors))
    assert source.median == float(np.median(source.errors))


def test_ur5_budget_is_dominated_by_where_the_weight_is():
    arm = ur5_arm(beam=True)
    rng = np.random.default_rng(1)
    thetas = rng.uniform(-math.pi, math.pi, (12, 6))
    payloads = rng.uniform(0.0, 3.0, 12)
    budget = error_budget(arm.deflection_model, thetas, payloads, case="ur5", segments=4)
    assert budget.segments == 4 and math.isnan(budget.segment_change)
    assert budget.dominant.name == "weight placement"
    assert budget.source("weight placement").max > 0.03 * budget.deflection.max
    row = 5
    theta, payload = thetas[row], float(payloads[row])
    beam = arm.deflection_model
    nonlinear = sf.NonlinearBeamModel(arm, beam.sections, beam.materials, segments=4)
    expected = np.linalg.norm(
        _tip(arm, theta, nonlinear(theta, payload)) - _tip(arm, theta, beam(theta, payload))
    )
    assert budget.source("static linearisation").errors[row] == pytest.approx(expected, abs=2e-15)


def test_the_table(paper):
    table = paper.to_markdown().splitlines()
    assert table[0] == "| source | compared | max [m] | median [m] |"
    assert len(table) == 2 + len(SOURCES) + 1
    shear = paper.source("shear")
    assert table[4] == (
        f"| shear | Timoshenko − Euler–Bernoulli | {shear.max:.2g} | {shear.median:.2g} |"
    )
    rows = paper.rows()
    assert [r["source"] for r in rows] == [*SOURCES, "deflection"]
    assert rows[0]["max_m"] == paper.source(SOURCES[0]).max


def test_a_convergence_check_that_cannot_settle_raises():
    with raises_exactly(
        sf.ConvergenceError,
        "the nonlinear tips did not settle up to max_segments=2: doubling k from 1 to 2 "
        "moved a tip by 1.24e-08 m, more than 0.01 of the static-linearisation error "
        "1.5e-07 m",
    ):
        paper_budget(first_segments=1, max_segments=2)


def test_bad_input(paper):
    arm = arm_for_rig()
    with raises_exactly(sf.ParameterError, "beam must be a BeamModel, got None"):
        error_budget(None, np.zeros((1, 2)), np.zeros(1))
    with raises_exactly(
        sf.ParameterError, "max_segments must be at least 2 * first_segments = 8, got 6"
    ):
        error_budget(arm.deflection_model, np.zeros((1, 2)), np.zeros(1), max_segments=6)
    with raises_exactly(sf.ParameterError, "segments must be an integer >= 1, got 0"):
        error_budget(arm.deflection_model, np.zeros((1, 2)), np.zeros(1), segments=0)
    with raises_exactly(sf.ParameterError, "payloads must be >= 0 kg, got -1.0 at index 0"):
        error_budget(arm.deflection_model, np.zeros((1, 2)), [-1.0])
    with raises_exactly(
        sf.ParameterError,
        "no error source 'friction'; the sources are: 'kinematic linearisation', "
        "'static linearisation', 'shear', 'weight placement'",
    ):
        paper.source("friction")


def test_joint_compliance_is_the_tip_shift_of_the_joints_giving():
    """Δθ = −K⁻¹·g(θ) from Pinocchio's generalised gravity of the rig URDF with the payload
    added to the body of the tip frame (computed here), the tip at θ + Δθ against θ."""
    import pinocchio as pin

    from semiflex_pin.paper.budget import JOINT_COMPLIANCE
    from semiflex_pin.paper.rig import REFERENCE_URDF, data_path

    arm = arm_for_rig()
    sweep = paper_sweep()
    rows = [0, 77, 203, 479]
    stiffness = {"joint1": 2e4, "joint2": 1e4}
    budget = error_budget(
        arm.deflection_model,
        sweep.theta[rows],
        sweep.load_kg[rows],
        segments=4,
        joint_stiffness=stiffness,
    )
    assert [s.name for s in budget.sources] == [*SOURCES, JOINT_COMPLIANCE]
    k = np.array([stiffness["joint1"], stiffness["joint2"]])
    linear = RIG.beam_model(arm)
    for i, row in enumerate(rows):
        theta, payload = sweep.theta[row], float(sweep.load_kg[row])
        rigid = pin.buildModelFromUrdf(str(data_path(REFERENCE_URDF)))
        tip = rigid.frames[rigid.getFrameId("tip")]
        rigid.inertias[tip.parentJoint] += pin.Inertia(
            payload, tip.placement.translation, np.zeros((3, 3))
        )
        g = pin.computeGeneralizedGravity(rigid, rigid.createData(), theta)
        eps = linear(theta, payload)
        expected = np.linalg.norm(_tip(arm, theta - g / k, eps) - _tip(arm, theta, eps))
        assert budget.source(JOINT_COMPLIANCE).errors[i] == pytest.approx(expected, rel=1e-10)
        assert expected > 1e-5  # harmonic drives move the tip more than the beams' shear
    assert "joint compliance | joints at θ + K⁻¹·τ − rigid joints" in budget.to_markdown()
    with raises_exactly(
        sf.ParameterError,
        "no error source 'x'; the sources are: "
        "'kinematic linearisation', 'static linearisation', 'shear', "
        "'weight placement', 'joint compliance'",
    ):
        budget.source("x")
    with pytest.raises(sf.UnknownNameError) as lib:
        sf.BeamModel(arm, linear.sections, linear.materials, joint_stiffness={"joint3": 1.0})
    with raises_exactly(sf.UnknownNameError, str(lib.value)):
        error_budget(
            arm.deflection_model, np.zeros((1, 2)), np.zeros(1), joint_stiffness={"joint3": 1.0}
        )
