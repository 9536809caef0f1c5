"""Tests of semiflex_pin.deflection.linear_range: the linear model's range estimate, its warnings.

The estimate is checked against an elastica solved here (and its elliptic-integral form).
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from helpers import assert_close, one_link, raises_exactly
from scipy.integrate import solve_bvp
from scipy.optimize import brentq
from scipy.special import ellipe, ellipeinc, ellipk, ellipkinc
from test_beam import ALU, RIG, SECTION, G

import semiflex_pin as sf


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


def linear_and_true_error(beam, angle: float, alpha: float) -> tuple[float, float]:
    """geometric_error and the true relative error of the linear model (elastica).

    The one massless link of ``beam`` points ``angle`` above the horizontal; the payload
    makes α = P⊥·L²/(E·I) for the weight's component P⊥ across the link (the rest
    compresses it). Returns (estimate, |tip_elastica − tip_linear| / |δ⊥_linear|).
    """
    L, E = float(beam.arm.link_lengths[0]), ALU.youngs_modulus
    ei, ea = E * SECTION.iz, E * SECTION.area
    weight = alpha * ei / (L**2 * math.cos(angle))
    deflection = beam([angle], weight / G)
    x, y = elastica_tip(-weight * math.cos(angle), weight * math.sin(angle), L, ei, ea)
    dx, dy = deflection[0, :2]
    true = math.hypot(x - (L + dx), y - dy) / abs(dy)
    return float(beam.geometric_error(deflection)[0]), true


@pytest.mark.filterwarnings("ignore::semiflex_pin.BeamRangeWarning")  # loads beyond 1 %
@pytest.mark.parametrize("angle", [0.0, 0.6, 1.2])
def test_geometric_error_predicts_the_elastica(angle):
    # a tip-loaded cantilever (angle 0), and one also compressed by the load (0.6, 1.2 rad)
    arm = one_link([0.0, 0.0, 0.7, 0.0], gravity=[0.0, -G, 0.0])
    beam = sf.BeamModel(arm, SECTION, ALU)
    table = {a: linear_and_true_error(beam, angle, a) for a in (0.01, 0.05, 0.1, 0.5, 1.0)}
    for alpha, (estimate, true) in table.items():
        if true <= 0.2:  # up to 20 %: within 10 % of the true error
            assert 0.9 < estimate / true < 1.05, (alpha, estimate, true)
    if angle == 0.0:  # e = 0.2·α; the 1 % at α = 0.05, 10 % at α = 0.5
        assert [round(e / a, 12) for a, (e, _) in table.items()] == [0.2] * 5
        assert table[0.05][1] == pytest.approx(0.01, rel=1e-3)
        assert table[0.5][1] == pytest.approx(0.1, rel=0.01)
    # where the true error crosses 1 %, and where the estimate does (e ∝ load: no self-weight)
    for level in (0.01, 0.1) if angle == 0.0 else (0.01,):
        crossing = brentq(
            lambda a, level=level: linear_and_true_error(beam, angle, a)[1] - level, 1e-4, 2.0
        )
        predicted = 0.01 * level / table[0.01][0]
        assert predicted / crossing == pytest.approx(1.0, abs=0.01), (level, predicted, crossing)


@pytest.mark.filterwarnings("ignore::semiflex_pin.BeamRangeWarning")  # loads beyond 1 %
def test_geometric_error_by_hand_in_a_rotated_beam_frame():
    # spatial link along z of O^I: the axial term takes the smaller second moment
    L, P = 0.5, 40.0
    arm = one_link([0.0, L, 0.0, 0.0], gravity=[-G * 0.6, 0.0, -G * 0.8], dofs="spatial")
    beam = sf.BeamModel(arm, SECTION, ALU)
    d = beam([0.0], P)
    across = math.hypot(d[0, 0], d[0, 1])  # the beam axis is O^I's z
    axial = abs(d[0, 2])
    inertia = min(SECTION.iy, SECTION.iz)
    expected = math.hypot(0.6 * across / L, 0.4 * SECTION.area * L / inertia * axial)
    assert beam.geometric_error(d) == pytest.approx([expected], rel=1e-12)
    assert axial > 0 and across > 0


def test_geometric_error_of_a_planar_link_along_the_planes_normal_is_finite():
    # the link runs along O^I's z (DH d): no second moment about the plane's normal, the
    # estimate takes the weaker axis instead of dividing by zero (gravity in the plane: a
    # planar arm refuses it along its normal)
    L, P = 0.5, 1.0
    arm = one_link([0.0, L, 0.0, 0.0], gravity=[-G * 0.6, -G * 0.8, 0.0], dofs="planar")
    beam = sf.BeamModel(arm, SECTION, ALU)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # neither a RuntimeWarning nor a BeamRangeWarning
        d = beam([0.0], P)
        error = beam.geometric_error(d)
    # the planar rows (dx, dy) are all across the axis: the shortening term alone
    expected = 0.6 * math.hypot(d[0, 0], d[0, 1]) / L
    assert expected > 0
    assert error == pytest.approx([expected], rel=1e-12)


RIG_THETA = np.radians([20.0, 30.0])


ADVICE = (
    "use a stiffer section, a smaller load, or the geometrically nonlinear model "
    "(BeamModel(..., nonlinear=True))"
)


SINGLE_1E6 = (
    "link 'link1' bends beyond the range of the linear beam model: estimated error 4e+03 % of "
    "its bending deflection (limit 1 %) at theta = [0.349, 0.524] rad, payload 1e+06 kg; " + ADVICE
)


BATCH_1E6 = (
    "link 'link1' bends beyond the range of the linear beam model in 2 of 3 configurations: "
    "estimated error 4.3e+03 % of its bending deflection (limit 1 %), the worst at row 2: "
    "theta = [1.57, 0] rad, payload 1e+06 kg; " + ADVICE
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
    with pytest.warns(sf.BeamRangeWarning, match="estimated error 4.3e"):
        upright = beam(np.array([math.pi / 2, 0.0]), 1e6)
    assert abs(upright[:, 1]).max() < 1e-12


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
    # the rig's own loads (0-3 kg) never warn; the largest estimate is 3.6e-4 (spatial)
    arm = sf.load_reference_arm(dofs)
    beam = arm.deflection_model
    worst = 0.0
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
            worst = max(worst, float(beam.geometric_error(deflections).max()))
    assert 1e-4 < worst < 5e-4


@pytest.mark.parametrize("which", ["planar", "spatial", "ur5"])
def test_single_and_batch_warn_alike_at_the_limit(which, ref_planar, ref_spatial, ur5_beam):
    beam = {"planar": ref_planar, "spatial": ref_spatial}.get(which)
    beam = RIG.beam_model(beam) if beam is not None else ur5_beam
    n = len(beam.arm.joint_names)
    theta = np.random.default_rng(3).uniform(-1.5, 1.5, n)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", sf.BeamRangeWarning)
        limit = brentq(lambda p: beam.geometric_error(beam(theta, p)).max() - 0.01, 0.0, 1e5)
        assert_close(
            beam.geometric_error(beam.batch(np.array([theta, theta]), [limit, 2 * limit])),
            [beam.geometric_error(beam(theta, p)) for p in (limit, 2 * limit)],
            atol=0,
            rtol=1e-12,
        )
    with warnings.catch_warnings():
        warnings.simplefilter("error", sf.BeamRangeWarning)
        beam(theta, limit * (1 - 1e-6))
        beam.batch(np.array([theta]), [limit * (1 - 1e-6)])
    with pytest.warns(sf.BeamRangeWarning, match=r"estimated error 1 % .*\(limit 1 %\)") as one:
        beam(theta, limit * (1 + 1e-6))
    with pytest.warns(sf.BeamRangeWarning) as batch:  # a batch of one: the same text
        beam.batch(np.array([theta]), [limit * (1 + 1e-6)])
    assert one_warning(batch) == one_warning(one)


def test_geometric_error_shapes_and_bad_input(ref_planar):
    beam = ref_planar.deflection_model
    d = beam(RIG_THETA, 3.0)
    assert beam.geometric_error(d).shape == (2,)
    assert beam.geometric_error(np.stack([d, 2 * d])).shape == (2, 2)
    assert_close(beam.geometric_error(np.stack([d, 2 * d]))[1], 2 * beam.geometric_error(d))
    assert beam.geometric_error(np.zeros((0, 2, 3))).shape == (0, 2)
    with raises_exactly(
        sf.ShapeError,
        "deflection must have shape (2, 3) or (N, 2, 3) [m, rad], got shape (2, 6)",
    ):
        beam.geometric_error(np.zeros((2, 6)))
    with raises_exactly(
        sf.ShapeError, "deflection must have shape (2, 3) or (N, 2, 3) [m, rad], got 'x'"
    ):
        beam.geometric_error("x")
    with raises_exactly(
        sf.ShapeError,
        "deflection must have shape (2, 3) or (N, 2, 3) [m, rad], got shape (4, 1, 2, 3)",
    ):
        beam.geometric_error(np.zeros((4, 1, 2, 3)))
    bad = np.zeros((2, 3))
    bad[1, 2] = np.nan
    with raises_exactly(
        sf.NonFiniteError,
        "deflection must be finite, got nan at index (1, 2): [[0.0, 0.0, 0.0], [0.0, 0.0, nan]]",
    ):
        beam.geometric_error(bad)
