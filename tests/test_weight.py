"""Tests of semiflex_pin.deflection.weight: a link's own weight where its mass is."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from helpers import (
    ALU,
    RIG,
    SECTION,
    G,
    assert_close,
    numerical_jacobian,
    one_link_urdf,
    raises_exactly,
    rel_err,
)

import semiflex_pin as sf
from semiflex_pin.deflection.weight import link_weight

RNG = np.random.default_rng(7)


def heavy_link(com, gravity, dofs="planar", length=0.6, mass=3.0, **options):
    """(arm, beam) of a one-link arm with its mass at ``com`` and its own gravity."""
    arm = sf.FlexibleArm.from_urdf(
        one_link_urdf(length, mass, com, (1e-3,) * 3, upright=False, name="heavy"), dofs=dofs
    )
    arm.model.gravity = pin.Motion(np.array(gravity, dtype=float), np.zeros(3))
    return arm, sf.BeamModel(arm, SECTION, ALU, **options)


def continuum_tip(L, loads, points, EA, EIy, EIz, GJ, n=4001):
    """Tip (δ, r) of a linear cantilever along x by integrating its section loads.

    Independent of the beam formulas: the section at x carries the force F(x) and moment
    M(x) of everything beyond it (distributed force q and moment μ per length, constant
    over [0, L], and point forces F_j at p_j); the strains are F_x/EA and the curvatures
    (M_x/GJ, M_y/EIy, M_z/EIz); r(x) = ∫κ, δ(L) = ∫(ε x̂ + r × x̂) dx (Simpson's rule,
    exact for these polynomials).
    """
    from scipy.integrate import cumulative_simpson, simpson

    q, mu = loads
    x = np.linspace(0.0, L, n)
    ex = np.array([1.0, 0.0, 0.0])
    F = np.outer(L - x, q)
    M = np.outer(L - x, mu) + np.cross(np.outer((L - x) ** 2 / 2, ex), q)
    for force, where in points:
        beyond = (where[0] >= x)[:, None]  # a tip load acts on every section
        F += beyond * force
        M += beyond * np.cross(where[None, :] - np.outer(x, ex), force)
    kappa = M / np.array([GJ, EIy, EIz])
    r = cumulative_simpson(kappa, x=x, axis=0, initial=0.0)
    slope = np.outer(F[:, 0] / EA, ex) + np.cross(r, ex)
    return np.concatenate([simpson(slope, x=x, axis=0), r[-1]])


def _stiffness():
    E, G_ = ALU.youngs_modulus, ALU.shear_modulus
    return E * SECTION.area, E * SECTION.iy, E * SECTION.iz, G_ * SECTION.torsion_constant


def test_a_link_with_its_mass_nearer_the_tip_by_superposition():
    # mass at 0.7 L on the axis: f = 2 (L - a)/L = 0.6 of it uniform, 0.4 at the tip
    L, m, angle = 0.6, 3.0, 0.35
    arm, beam = heavy_link((0.7 * L, 0.0, 0.0), [0.0, -G, 0.0], length=L, mass=m)
    E, A, Iz = ALU.youngs_modulus, SECTION.area, SECTION.iz
    gx, gy = -G * math.sin(angle), -G * math.cos(angle)
    wx, wy, Px, Py = 0.6 * m * gx / L, 0.6 * m * gy / L, 0.4 * m * gx, 0.4 * m * gy
    expected = [
        wx * L**2 / (2 * E * A) + Px * L / (E * A),
        wy * L**4 / (8 * E * Iz) + Py * L**3 / (3 * E * Iz),
        wy * L**3 / (6 * E * Iz) + Py * L**2 / (2 * E * Iz),
    ]
    assert_close(beam([angle], 0.0)[0], expected, atol=0, rtol=1e-12)
    weight = beam.link_weights[0]
    assert (weight.uniform, weight.point) == (pytest.approx(0.6, rel=1e-14), L)
    # the same mass nearer the base: the rest (0.4 m) sits on the clamp
    _, near_base = heavy_link((0.3 * L, 0.0, 0.0), [0.0, -G, 0.0], length=L, mass=m)
    uniform_only = [wx * L**2 / (2 * E * A), wy * L**4 / (8 * E * Iz), wy * L**3 / (6 * E * Iz)]
    assert_close(near_base([angle], 0.0)[0], uniform_only, atol=0, rtol=1e-12)
    # the uniform bar, whatever the centre of mass: w = m g / L
    _, bar = heavy_link(
        (0.7 * L, 0.0, 0.0), [0.0, -G, 0.0], length=L, mass=m, weight_placement="uniform"
    )
    w = [m * gx / L, m * gy / L]
    bar_expected = [
        w[0] * L**2 / (2 * E * A),
        w[1] * L**4 / (8 * E * Iz),
        w[1] * L**3 / (6 * E * Iz),
    ]
    assert_close(bar([angle], 0.0)[0], bar_expected, atol=0, rtol=1e-12)


def test_a_centre_of_mass_beyond_the_end_is_a_rigid_tip_load():
    L, m = 0.6, 3.0
    c = np.array([1.25 * L, 0.04, 0.0])
    arm, beam = heavy_link(c, [0.0, -G, 0.0], length=L, mass=m)
    E, A, Iz = ALU.youngs_modulus, SECTION.area, SECTION.iz
    angle = -0.5
    gx, gy = -G * math.sin(angle), -G * math.cos(angle)
    F = m * np.array([gx, gy])
    Mz = (c[0] - L) * F[1] - c[1] * F[0]  # about the link's end
    expected = [
        F[0] * L / (E * A),
        F[1] * L**3 / (3 * E * Iz) + Mz * L**2 / (2 * E * Iz),
        F[1] * L**2 / (2 * E * Iz) + Mz * L / (E * Iz),
    ]
    assert_close(beam([angle], 0.0)[0], expected, atol=0, rtol=1e-12)
    # before the start: the clamp carries it all
    _, before = heavy_link((-0.1, 0.03, 0.0), [0.0, -G, 0.0], length=L, mass=m)
    assert_close(before([angle], 0.0), np.zeros((1, 3)), atol=0)


@pytest.mark.parametrize(
    "com",
    [(0.61, -0.076, 0.02), (0.18, 0.05, -0.03), (0.3, 0.0, 0.04), (0.9, 0.0, 0.0)],
    ids=["ur5_like", "near_base", "offset_mid_span", "near_tip_on_axis"],
)
def test_the_link_weight_matches_its_integrated_section_loads(com):
    # spatial, an oblique gravity: axial, both bending planes and torsion at once
    L, m = 1.0, 0.3
    theta = np.array([0.4])
    gravity = np.array([2.0, -7.0, 5.0])
    arm, beam = heavy_link(com, gravity, dofs="spatial", length=L, mass=m)
    c, s = math.cos(theta[0]), math.sin(theta[0])
    g = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]]) @ gravity  # in O_1^I
    a, e = com[0], np.array([0.0, com[1], com[2]])
    f = 2 * min(a, L - a) / L
    q = f * m * g / L
    points = [(m * (1 - f) * g, np.array([L, 0.0, 0.0]) + e)] if a > L / 2 else []
    tip = continuum_tip(L, (q, np.cross(e, q)), points, *_stiffness())
    assert_close(beam(theta, 0.0)[0], tip, atol=1e-18, rtol=1e-9)
    # with the shear terms: Timoshenko adds only the shear of the forces
    _, shear = heavy_link(com, gravity, dofs="spatial", length=L, mass=m, timoshenko=True)
    kGA = SECTION.shear_factor(ALU.poissons_ratio) * ALU.shear_modulus * SECTION.area
    sheared = q * L**2 / (2 * kGA) + sum((force * L / kGA for force, _ in points), np.zeros(3))
    added = shear(theta, 0.0)[0] - beam(theta, 0.0)[0]
    assert_close(added, [0.0, *sheared[1:], 0.0, 0.0, 0.0], atol=1e-18, rtol=1e-9)
    # batch is the single call, the analytic jacobian the finite differences
    thetas = RNG.uniform(-3, 3, (6, 1))
    payloads = RNG.uniform(0, 0.3, 6)
    single = np.stack([beam(t, p) for t, p in zip(thetas, payloads)])
    assert rel_err(beam.batch(thetas, payloads), single) < 1e-14
    J = numerical_jacobian(lambda t: beam(t, 0.2), theta)
    assert rel_err(beam.jacobian(theta, 0.2), J) < 1e-8


def test_ur5_weight_at_the_centre_of_mass_differs_from_the_uniform_bar(ur5):
    com = sf.BeamModel(ur5, sf.TubeSection(0.06, 0.003), ALU)
    bar = sf.BeamModel(ur5, sf.TubeSection(0.06, 0.003), ALU, weight_placement="uniform")
    upper = com.link_weights[0]
    assert upper.axial / upper.length == pytest.approx(0.61, abs=0.01)
    assert np.linalg.norm(upper.offset) == pytest.approx(0.076, abs=0.001)
    assert bar.link_weights[0].uniform == 1.0 and not bar.link_weights[0].offset.any()
    theta = np.array([0.3, -0.8, 1.2, -0.4, 0.7, 0.2])
    assert 0.03 < rel_err(bar(theta, 2.0), com(theta, 2.0)) < 0.2
    assert_close(bar.wrenches(theta, 2.0), com.wrenches(theta, 2.0), atol=0)  # same loads
    assert repr(bar).endswith("weight_placement='uniform')")


def test_the_rig_bars_are_uniform_bars_bit_for_bit(ref_planar, ref_spatial):
    for arm in (ref_planar, ref_spatial):
        com = RIG.beam_model(arm)
        bar = RIG.beam_model(arm, weight_placement="uniform")
        assert [w.uniform for w in com.link_weights] == [1.0, 1.0]
        assert not np.array([w.offset for w in com.link_weights]).any()
        assert np.array_equal(com.self_weight_compliance, bar.self_weight_compliance)


def test_bad_weight_placement(ref_planar):
    with raises_exactly(
        sf.InvalidOptionError, "weight_placement must be one of 'com', 'uniform', got 'middle'"
    ):
        RIG.beam_model(ref_planar, weight_placement="middle")
    with raises_exactly(
        sf.InvalidOptionError,
        "weight_placement='uniform' is a linear-model approximation; nonlinear=True places "
        "each link's weight at its centre of mass (weight_placement='com')",
    ):
        RIG.beam_model(ref_planar, weight_placement="uniform", nonlinear=True)


@pytest.mark.parametrize(
    "com", [(0.5, 0.0, 0.0), (0.3, 0.02, -0.01), (0.8, 0.0, 0.0), (1.2, 0.0, 0.0)]
)
def test_the_link_weight_inertia_is_its_distribution_about_the_centre_of_mass(com):
    # a uniform part f·m on [0, L] and a point mass (1 − f)·m at an end, all on the line
    # through the centre of mass along u: the transverse inertia by quadrature
    L, m = 1.0, 0.4
    weight = link_weight(m, np.array(com), L, np.array([2.0, 0.0, 0.0]))
    a = com[0]
    f = weight.uniform
    rod = f * m / L * (((L - a) ** 3 - (0 - a) ** 3) / 3)  # ∫ (x − a)² dx · f·m/L
    point = 0.0 if weight.point is None else (1 - f) * m * (weight.point - a) ** 2
    expected = (rod + point) * np.diag([0.0, 1.0, 1.0]) if f > 0 else np.zeros((3, 3))
    assert_close(weight.inertia(), expected, atol=1e-15, what="inertia")
