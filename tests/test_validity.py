"""Tests of semiflex_pin.deflection.validity: the linear beam model's error, measured, and
its BeamRangeWarning.

The estimate (the nonlinear model at 3 segments per link) is checked against an elastica
solved here (one link, its elliptic-integral form too) and against the same beams solved at
k = 32 segments on random spatial arms that carry torsion, payload bodies and wrenches
(the study of examples/validity_study.py, which prints its distribution).
"""

from __future__ import annotations

import importlib.util
import math
import threading
import warnings

import numpy as np
import pytest
from helpers import ALU, REPO, RIG, SECTION, G, assert_close, one_link
from scipy.integrate import solve_bvp
from scipy.optimize import brentq
from scipy.special import ellipe, ellipeinc, ellipk, ellipkinc

import semiflex_pin as sf
from semiflex_pin.deflection.linear_range import BOUND_FACTOR
from semiflex_pin.deflection.validity import (
    MAX_CHECKS,
    LinearValidity,
    deferred_check,
    fallback,
    tip_error,
)


def study_module():
    """examples/validity_study.py as a module."""
    spec = importlib.util.spec_from_file_location(
        "validity_study", REPO / "examples" / "validity_study.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


# ---------------------------------------------------------------- the study (k = 32)
@pytest.mark.slow
def test_the_estimate_lands_within_1_3_of_a_32_segment_solve_and_is_silent_below_1_percent():
    # >= 100 random spatial configurations (reference arm with torsion, upright; ur5),
    # under payload bodies off the tip frame and random dead and follower tip wrenches
    study = study_module()
    result = study.measure(40, 32, seed=2017)
    true, estimate, warned = result["true"], result["estimate"], result["warned"]
    assert true.size >= 100
    above = true >= 0.01
    assert above.sum() >= 0.3 * true.size and (~above).sum() >= 0.1 * true.size
    ratio = estimate[above] / true[above]
    assert 1 / 1.3 <= ratio.min() and ratio.max() <= 1.3, np.percentile(ratio, [0, 50, 100])
    assert 0.97 <= ratio.min() and ratio.max() <= 1.03  # as measured (docs)
    for family in range(3):  # every family has cases on both sides of 1 %
        mine = result["family"] == family
        assert (mine & above).sum() >= 5
    assert not warned[~above].any()  # silent below 1 %
    assert warned[above].all()
    # the cheap bound is above the estimate wherever it decides (it gates the solve)
    assert (result["bound"] >= np.minimum(estimate, 0.01)).all()
    print("\n" + study.report(result))


# ---------------------------------------------------------------- against the elastica
def elastica_tip(transverse: float, compression: float, length: float, ei: float, ea: float):
    """Tip (x, y) of a clamped extensible elastica under dead tip loads, by solve_bvp.

    The beam starts along +x at the origin; the tip load is ``transverse`` along +y and
    ``compression`` along −x [N]. State (θ, θ', x, y) over the arc length s of the
    unstretched beam: E·I·θ' is the moment of the tip load about the point at s, so
    θ'' = (Fx sin θ − Fy cos θ)·λ/(E·I), x' = λ cos θ, y' = λ sin θ with the stretch
    λ = 1 + (axial force)/(E·A); θ(0) = 0, θ'(L) = 0, x(0) = y(0) = 0.
    """
    fx, fy = -compression, transverse

    def rhs(s, y):
        th = y[0]
        stretch = 1.0 + (fx * np.cos(th) + fy * np.sin(th)) / ea
        return np.vstack(
            [
                y[1],
                (fx * np.sin(th) - fy * np.cos(th)) * stretch / ei,
                stretch * np.cos(th),
                stretch * np.sin(th),
            ]
        )

    def bc(a, b):
        return np.array([a[0], b[1], a[2], a[3]])

    s = np.linspace(0.0, length, 101)
    guess = np.zeros((4, s.size))
    guess[2] = s
    sol = solve_bvp(rhs, bc, s, guess, tol=1e-10, max_nodes=100_000)
    assert sol.success, sol.message
    return float(sol.y[2, -1]), float(sol.y[3, -1])


def elliptic_tip(alpha: float):
    """Tip (x, y)/L of the inextensible elastica with a transverse tip load, α = P·L²/(E·I).

    Classical solution (e.g. Bisshopp & Drucker 1945): with the tip angle φ0,
    m = (1 + sin φ0)/2 and sin φ1 = 1/√(2m): √α = K(m) − F(φ1, m),
    x/L = √(2 sin φ0 / α), y/L = 1 − (2/√α)·(E(m) − E(φ1, m)).
    """

    def amplitude(phi0):
        m = (1.0 + math.sin(phi0)) / 2.0
        return math.asin(1.0 / math.sqrt(2.0 * m)), m

    def residual(phi0):
        phi1, m = amplitude(phi0)
        return ellipk(m) - ellipkinc(phi1, m) - math.sqrt(alpha)

    phi0 = brentq(residual, 1e-12, math.pi / 2 - 1e-12, xtol=1e-15)
    phi1, m = amplitude(phi0)
    x = math.sqrt(2.0 * math.sin(phi0) / alpha)
    y = 1.0 - 2.0 / math.sqrt(alpha) * (ellipe(m) - ellipeinc(phi1, m))
    return x, y


@pytest.mark.parametrize("alpha", [0.05, 1.0, 5.0])
def test_the_elastica_reference_equals_the_elliptic_integral_solution(alpha):
    x, y = elastica_tip(alpha, 0.0, 1.0, 1.0, math.inf)
    assert_close([x, y], elliptic_tip(alpha), atol=1e-11, what=f"alpha={alpha}")


def estimate_and_true_error(beam, angle: float, alpha: float) -> tuple[float, float]:
    """geometric_error and the true error of the linear model (the elastica, solved here).

    The one massless link of ``beam`` points ``angle`` above the horizontal; the payload
    makes α = P⊥·L²/(E·I) for the weight's component P⊥ across the link (the rest
    compresses it). The true error is |tip_elastica − tip_linear| / |tip_elastica − tip_0|.
    """
    L, E = float(beam.arm.link_lengths[0]), ALU.youngs_modulus
    ei, ea = E * SECTION.iz, E * SECTION.area
    weight = alpha * ei / (L**2 * math.cos(angle))
    deflection = beam([angle], weight / G)
    x, y = elastica_tip(-weight * math.cos(angle), weight * math.sin(angle), L, ei, ea)
    dx, dy = deflection[0, :2]
    true = math.hypot(x - (L + dx), y - dy) / math.hypot(x - L, y)
    return float(beam.geometric_error([angle], weight / G)), true


@pytest.mark.filterwarnings("ignore::semiflex_pin.BeamRangeWarning")  # loads beyond 1 %
@pytest.mark.parametrize("angle", [0.0, 0.6, 1.2])
def test_geometric_error_predicts_the_elastica(angle):
    # a tip-loaded cantilever (angle 0), and one also compressed by the load (0.6, 1.2 rad)
    arm = one_link([0.0, 0.0, 0.7, 0.0], gravity=[0.0, -G, 0.0])
    beam = sf.BeamModel(arm, SECTION, ALU)
    for alpha in (0.01, 0.05, 0.1, 0.5, 1.0):
        estimate, true = estimate_and_true_error(beam, angle, alpha)
        if true <= 0.2:  # up to 20 %: within 5 % of the true error
            assert estimate / true == pytest.approx(1.0, abs=0.05), (alpha, estimate, true)
    if angle == 0.0:  # the 1 % at α = 0.05, 10 % at α = 0.5
        assert estimate_and_true_error(beam, angle, 0.05)[1] == pytest.approx(0.01, rel=0.02)
        assert estimate_and_true_error(beam, angle, 0.5)[1] == pytest.approx(0.1, rel=0.03)


# ---------------------------------------------------------------- the warning
RIG_THETA = np.radians([20.0, 30.0])

ADVICE = (
    "use a stiffer section, a smaller load, or the geometrically nonlinear model "
    "(BeamModel(..., nonlinear=True))"
)

SINGLE_1E6 = (
    "link 'link1' bends beyond the range of the linear beam model: the bent arm has no stable "
    "equilibrium near it (buckling, or a load too large) at theta = [0.349, 0.524] rad, "
    "payload 1e+06 kg; " + ADVICE
)

BATCH_1E6 = (
    "link 'link1' bends beyond the range of the linear beam model in 2 of 3 configurations: "
    "the bent arm has no stable equilibrium near it (buckling, or a load too large), the "
    "worst at row 1: theta = [0.349, 0.524] rad, payload 1e+06 kg; " + ADVICE
)


def one_warning(record) -> str:
    """The text of the only BeamRangeWarning in ``record``, raised at this test file."""
    found = [w for w in record if issubclass(w.category, sf.BeamRangeWarning)]
    assert len(found) == 1, [str(w.message) for w in found]
    assert found[0].filename == __file__  # stacklevel: the caller's line
    return str(found[0].message)


def test_absurd_loads_warn_in_every_path(ref_planar):
    # issue 9: 1e6 kg gave dy = -30 m on the 0.5 m link without a word
    beam = RIG.beam_model(ref_planar)
    thetas = np.array([RIG_THETA, RIG_THETA, [math.pi / 2, 0.0]])
    payloads = np.array([3.0, 1e6, 1e6])  # the last: arm straight up, only compressed
    with pytest.warns(sf.BeamRangeWarning) as record:
        beam(RIG_THETA, 1e6)
    assert one_warning(record) == SINGLE_1E6
    with pytest.warns(sf.BeamRangeWarning) as record:
        beam.jacobian(RIG_THETA, 1e6)
    assert one_warning(record) == SINGLE_1E6
    with pytest.warns(sf.BeamRangeWarning) as record:
        beam.batch(thetas, payloads)
    assert one_warning(record) == BATCH_1E6
    with pytest.warns(sf.BeamRangeWarning) as record:
        beam.batch_jacobian(thetas, payloads)
    assert one_warning(record) == BATCH_1E6
    # straight up there is no bending, only compression far beyond buckling (N L²/EI ≈ 107)
    with pytest.warns(sf.BeamRangeWarning, match="no stable equilibrium"):
        upright = beam(np.array([math.pi / 2, 0.0]), 1e6)
    assert abs(upright[:, 1]).max() < 1e-12


def test_an_upright_arm_below_buckling_is_silent(ref_planar):
    # the old per-link estimate warned "8 %" here, where the tip error is about zero
    beam = RIG.beam_model(ref_planar)
    upright = np.array([math.pi / 2, 0.0])
    with warnings.catch_warnings():
        warnings.simplefilter("error", sf.BeamRangeWarning)
        for payload in (10.0, 100.0, 1000.0):
            rows = beam(upright, payload)
            if payload > 100.0:  # the bound flags it: the solve clears it
                assert beam.error_bound(rows) > 0.01
            assert beam.geometric_error(upright, payload) < 1e-12


@pytest.mark.filterwarnings("ignore::semiflex_pin.LinearizationWarning")  # 106 rad at 1e6 kg
def test_absurd_loads_warn_through_the_arm_ik_and_jacobians():
    arm = sf.load_reference_arm()
    target = arm.tip_position(RIG_THETA)[:2]
    calls = [
        lambda p: arm.deflection(RIG_THETA, p),
        lambda p: arm.tip_position(RIG_THETA, p),
        lambda p: arm.deflection_batch(np.array([RIG_THETA]), [p]),
        lambda p: arm.tip_position_batch(np.array([RIG_THETA]), [p]),
        lambda p: sf.total_jacobian(arm, RIG_THETA, p),
        lambda p: sf.solve_ik(arm, target, payload=p, raise_on_failure=False),
    ]
    for call in calls:
        with pytest.warns(sf.BeamRangeWarning, match="payload 1e\\+06 kg") as record:
            call(1e6)
        # each names the caller's line, here, not a line inside semiflex_pin
        assert {w.filename for w in record if w.category is sf.BeamRangeWarning} == {__file__}
    with warnings.catch_warnings():
        warnings.simplefilter("error", sf.BeamRangeWarning)
        for call in calls:
            call(3.0)


@pytest.mark.parametrize("dofs", ["planar", "spatial"])
def test_the_rig_loads_stay_in_range_over_the_paper_sweep(dofs):
    # the rig's own loads (0-3 kg) never warn, and the bound never asks for a solve
    arm = sf.load_reference_arm(dofs)
    beam = arm.deflection_model
    with warnings.catch_warnings():
        warnings.simplefilter("error", sf.BeamRangeWarning)
        for offset in (40.0, -40.0):
            sweep = sf.paper_sweep(offset)
            if dofs == "planar":
                sf.run_sweep(arm, sweep)
            deflections = beam.batch(sweep.theta, sweep.load_kg)
            for theta, payload in zip(sweep.theta[::37], sweep.load_kg[::37]):
                beam(theta, float(payload))
                beam.jacobian(theta, float(payload))
            assert beam.error_bound(deflections).max() < 0.01
    assert beam._validity._solver is None  # never built


def spatial_beam():
    """The spatial reference arm on a soft 20 × 10 mm bar (link 1 twists under tilted g)."""
    arm = sf.load_reference_arm("spatial")
    return sf.BeamModel(arm, sf.RectangularSection(0.02, 0.01), ALU)


def test_payload_bodies_and_wrenches_enter_the_estimate():
    beam = spatial_beam()
    arm, tip = beam.arm, beam.arm.tip_frame
    theta = np.array([0.3, 0.5])
    body = sf.Payload(0.1, com=(0.0, 0.2, 0.0))
    push = [sf.Wrench(tip, (0.0, 0.0, -50.0))]
    twist = [sf.Wrench(tip, torque=(2.0, 0.0, 0.0), expressed="local")]
    reference = sf.NonlinearBeamModel(arm, beam.sections, ALU, segments=16)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", sf.BeamRangeWarning)
        for payload, loads in [(0.1, []), (body, []), (0.1, push), (body, twist)]:
            rows = beam(theta, payload, loads)
            true = tip_error(arm, theta, rows, reference(theta, payload, loads))[0]
            estimate = beam.geometric_error(theta, payload, loads)
            assert estimate / true == pytest.approx(1.0, abs=0.03), (payload, loads)
            assert true > 0.01
    # the push raises the error from about 2 % to about 9 %, and the warning names it
    assert beam.geometric_error(theta, 0.1, push) > 4 * beam.geometric_error(theta, 0.1)
    with pytest.warns(sf.BeamRangeWarning) as record:
        beam(theta, body, push)
    assert one_warning(record) == (
        "link 'link1' bends beyond the range of the linear beam model: estimated tip error "
        "9.1 % of the tip deflection (limit 1 %) at theta = [0.3, 0.5] rad, payload "
        "Payload(0.1, com=(0.0, 0.2, 0.0)), loads [Wrench('tip', force=(0.0, 0.0, -50.0), "
        "expressed='world')]; " + ADVICE
    )


def test_a_batch_checks_each_row_with_its_own_wrench():
    beam = spatial_beam()
    tip = beam.arm.tip_frame
    thetas = np.array([[0.3, 0.5]] * 3)
    forces = np.array([[0.0, 0.0, -0.01], [0.0, 0.0, -50.0], [0.0, 0.0, -0.01]])
    loads = [sf.Wrench(tip, forces)]
    with pytest.warns(sf.BeamRangeWarning) as record:
        batch = beam.batch(thetas, 0.01, loads=loads)
    text = one_warning(record)
    assert " in 1 of 3 configurations" in text or " in 3 of 3 configurations" in text
    assert "the worst at row 1:" in text and "force=(0.0, 0.0, -50.0)" in text
    each = beam.geometric_error_batch(thetas, 0.01, loads)
    expected = [beam.geometric_error(t, 0.01, [loads[0].row(a)]) for a, t in enumerate(thetas)]
    assert_close(each, expected, atol=0, rtol=1e-12)
    assert each[1] > 0.05
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", sf.BeamRangeWarning)
        assert_close(batch[1], beam(thetas[1], 0.01, [loads[0].row(1)]), atol=0, rtol=1e-12)


def test_compliant_joints_enter_the_tip_error():
    # with soft joints the tip deflection grows and the beams' error shares less of it
    arm = sf.load_reference_arm("spatial")
    section = sf.RectangularSection(0.02, 0.01)
    theta = np.array([0.3, 0.5])
    rigid = sf.BeamModel(arm, section, ALU)
    soft = sf.BeamModel(arm, section, ALU, joint_stiffness=2e3)
    reference = sf.NonlinearBeamModel(arm, section, ALU, segments=16, joint_stiffness=2e3)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", sf.BeamRangeWarning)
        rows, joints = soft(theta, 2.0), soft.joint_deflection(theta, 2.0)
        eq = reference.segmented.equilibrium(theta, 2.0)
        true = tip_error(arm, theta, rows, reference.segmented.rows(eq.z), joints,
                         eq.joint_deflection)[0]  # fmt: skip
        estimate = soft.geometric_error(theta, 2.0)
        assert estimate / true == pytest.approx(1.0, abs=0.03)
        # the joints turn the links and their loads: not the rigid-joint estimate
        assert abs(estimate / rigid.geometric_error(theta, 2.0) - 1.0) > 0.05


@pytest.mark.parametrize("which", ["planar", "spatial", "ur5"])
def test_single_and_batch_warn_alike_at_the_limit(which, ref_planar, ref_spatial, ur5_beam):
    beam = {"planar": ref_planar, "spatial": ref_spatial}.get(which)
    beam = RIG.beam_model(beam) if beam is not None else ur5_beam
    n = len(beam.arm.joint_names)
    theta = np.random.default_rng(3).uniform(-1.5, 1.5, n)
    limit = brentq(lambda p: beam.geometric_error(theta, p) - 0.01, 0.0, 1e5, xtol=1e-9)
    assert_close(
        beam.geometric_error_batch(np.array([theta, theta]), [limit, 2 * limit]),
        [beam.geometric_error(theta, p) for p in (limit, 2 * limit)],
        atol=0,
        rtol=1e-12,
    )
    with warnings.catch_warnings():
        warnings.simplefilter("error", sf.BeamRangeWarning)
        beam(theta, limit * (1 - 1e-4))
        beam.batch(np.array([theta]), [limit * (1 - 1e-4)])
    with pytest.warns(sf.BeamRangeWarning, match=r"estimated tip error 1 % .*\(limit 1 %\)") as one:
        beam(theta, limit * (1 + 1e-4))
    with pytest.warns(sf.BeamRangeWarning) as batch:  # a batch of one: the same text
        beam.batch(np.array([theta]), [limit * (1 + 1e-4)])
    assert one_warning(batch) == one_warning(one)


def test_a_large_batch_solves_at_most_max_checks_and_says_so(ref_planar):
    beam = RIG.beam_model(ref_planar)
    count = MAX_CHECKS + 4
    thetas = np.tile(RIG_THETA, (count, 1))
    payloads = np.linspace(400.0, 500.0, count)  # all far beyond 1 %, all solvable
    with pytest.warns(sf.BeamRangeWarning) as record:
        beam.batch(thetas, payloads)
    text = one_warning(record)
    assert f"in {MAX_CHECKS} of {count} configurations (and 4 more that the bound flags, " in text
    assert f"the worst at row {count - 1}:" in text


def test_the_estimate_pickles_without_its_solver_and_runs_in_threads():
    beam = spatial_beam()
    theta = np.array([0.3, 0.5])
    expected = beam.geometric_error(theta, 1.0)
    assert beam._validity._solver is not None
    state = beam._validity.__getstate__()
    assert set(state) == {"beam", "segments"}  # no solver, no lock
    copy = LinearValidity(spatial_beam())
    copy.__setstate__({"beam": spatial_beam(), "segments": 3})
    assert copy._solver is None
    assert copy.beam.geometric_error(theta, 1.0) == pytest.approx(expected, rel=1e-12)
    results: dict[int, float] = {}

    def run(i: int) -> None:
        results[i] = beam.geometric_error(theta, 1.0 + 0.5 * (i % 2))

    threads = [threading.Thread(target=run, args=(i,)) for i in range(6)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    alone = {p: beam.geometric_error(theta, p) for p in (1.0, 1.5)}
    for i, value in results.items():
        assert value == pytest.approx(alone[1.0 + 0.5 * (i % 2)], rel=1e-12)


def test_a_deferred_check_flags_by_the_bound_and_ik_measures_once_at_its_solution():
    beam = spatial_beam()
    arm = beam.arm
    arm.set_deflection_model(beam)
    theta = np.array([0.3, 0.5])
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # recorded, not warned
        with deferred_check() as deferred:
            beam(theta, 0.1)
            with deferred_check() as inner:  # nests: the inner one records its own
                beam(theta, 0.1)
        assert beam._validity._solver is None  # no solve
    expected = (
        "link 'link1' may bend beyond the range of the linear beam model: its bound 0.14 "
        "passes the limit 0.01 (not measured: deferred_check)"
    )
    assert deferred.flagged == inner.flagged == [expected]
    # solve_ik defers its iterates and measures at its solution: one measured warning
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", sf.BeamRangeWarning)
        target = arm.tip_position(theta, 0.1)
    calls = []
    original = beam._validity.estimate

    def counted(*args, **kwargs):
        calls.append(args[0])
        return original(*args, **kwargs)

    beam._validity.estimate = counted
    with pytest.warns(sf.BeamRangeWarning) as record:
        result = sf.solve_ik(arm, target, payload=0.1, theta0=theta + 0.2)
    assert "estimated tip error 1.9 % of the tip deflection" in one_warning(record)
    assert len(calls) == 1 and np.array_equal(calls[0], result.theta)


def test_without_a_solve_the_estimate_is_the_largest_term_of_the_bound_over_its_factor():
    # a wrench at link1's undeformed end O_1^I, which the segmented model does not carry
    beam = spatial_beam()
    theta = np.array([0.3, 0.5])
    loads = [sf.Wrench("link1_ideal", (0.0, 0.0, -20.0))]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", sf.BeamRangeWarning)
        rows = beam(theta, 0.1, loads)
    terms = []
    for i in range(rows.shape[0]):
        one = np.zeros_like(rows)
        one[i] = rows[i]
        terms.append(beam.error_bound(one))
    expected = max(terms) / BOUND_FACTOR
    assert beam.geometric_error(theta, 0.1, loads) == pytest.approx(expected, rel=1e-12)
    assert fallback(np.array(terms)) == pytest.approx(expected, rel=1e-12)
    with pytest.warns(sf.BeamRangeWarning, match="estimated tip error 2.8 % "):
        beam(theta, 0.1, loads)
