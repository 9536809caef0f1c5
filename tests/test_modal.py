"""Tests of semiflex_pin.dynamics.modal: natural frequencies and mode shapes.

The references are computed here, independently of the implementation: the frequency
equation of the cantilever with a tip mass, its mode shape, the closed forms of torsion
and axial vibration, the lateral stiffness of a cantilever under an axial load and the
pendulum on a torsional spring.
"""

from __future__ import annotations

import copy
import gc
import math
import pickle
import re
import threading
import warnings
import weakref

import numpy as np
import pytest
from helpers import assert_close, raises_exactly
from vibration_cases import (
    BEAM_MASS,
    EI,
    MATERIAL,
    MUS,
    STRIP,
    THETA_REF,
    G,
    L,
    bending,
    box_inertia,
    cantilever,
    cantilever_frequencies,
    frequency_parameters,
    strain_shares,
)

import semiflex_pin as sf
from semiflex_pin.dynamics import (
    SegmentedDynamics,
    dynamics_of,
    modes,
)
from semiflex_pin.dynamics.modal import natural_modes
from semiflex_pin.dynamics.simulation import run_simulation


@pytest.fixture(scope="module")
def reference() -> sf.FlexibleArm:
    """A private reference arm with the rig's beam model."""
    return sf.load_reference_arm()


def test_the_frequency_equation_gives_the_classical_values():
    # Blevins, Formulas for natural frequency and mode shape, table 8-1: 1.87510, 4.69409,
    # 7.85476 (no tip mass); a tip mass of one beam mass gives 1.24792 (Laura et al. 1974)
    assert frequency_parameters(0.0) == pytest.approx([1.87510, 4.69409, 7.85476], abs=1e-5)
    assert frequency_parameters(1.0, 1) == pytest.approx([1.24792], abs=1e-5)


# ---------------------------------------------------------------------- modes
def bending_errors(k: int) -> np.ndarray:
    """(μ, mode) relative errors of the first three in-plane bending frequencies."""
    arm, beam = cantilever()
    dyn = SegmentedDynamics(beam, k)
    out = []
    for mu in MUS:
        result = natural_modes(dyn, np.zeros(1), mu * BEAM_MASS, count=12)
        out.append(bending(result, 3) / cantilever_frequencies(mu) - 1)
    return np.array(out)


@pytest.fixture(scope="module")
def cantilever_errors() -> dict[int, np.ndarray]:
    return {k: bending_errors(k) for k in (4, 8, 16)}


def test_cantilever_with_tip_mass_matches_the_frequency_equation(cantilever_errors):
    # horizontal cantilever, gravity off, at the default k = 8: the links' consistent mass
    # (dynamics.consistent). The strip's rotary inertia (h = 1 mm) shifts the frequencies
    # by about −1e-6 (Rayleigh beam), below the discretisation error. Measured (mu = 0,
    # 0.5, 1, 5): mode 1 +0.0002/+0.00002/0.0000/−0.00003 %, mode 2 +0.0079/+0.0041/
    # +0.0040/+0.0040 %, mode 3 +0.061/+0.041/+0.041/+0.041 % (the lumped masses of
    # 0.2.0 gave −0.42 % for mode 3 at k = 16)
    errors = cantilever_errors[8]
    assert (np.abs(errors[1:]) < 5e-4).all()  # with a tip mass: within 0.05 %
    assert (np.abs(errors[0]) < [5e-4, 5e-4, 7e-4]).all()  # none: mode 3 at 0.061 %
    assert (errors > -1e-5).all()  # from above (a Rayleigh–Ritz model), to the floor


def test_cantilever_frequencies_converge_as_the_fourth_power_of_the_segment_length(
    cantilever_errors,
):
    # the Hermite element's consistent mass: measured orders 3.7-4.4 (k = 4 → 8 → 16)
    e4, e8, e16 = (np.abs(cantilever_errors[k]) for k in (4, 8, 16))
    orders = np.log2(np.stack([e4 / e8, e8 / e16]))
    # errors below 1e-6 (mode 1 with a tip mass) meet the rotary inertia's own shift and
    # the eigensolver's rounding, and are left out
    mask = np.stack([e8, e16]) > 1e-6
    assert ((orders[mask] > 3.6) & (orders[mask] < 4.5)).all(), orders


def test_first_mode_shape_is_the_cantilevers():
    arm, beam = cantilever()
    result = modes(arm, np.zeros(1), count=3, segments=16)
    lam = frequency_parameters(0.0, 3)
    x = result.centreline["link1"][:, 0]
    assert_close(x, np.linspace(0.0, L, 17), atol=1e-15, what="centreline")
    for c, lam_c in enumerate(lam):
        b = lam_c / L
        sigma = (math.sinh(lam_c) - math.sin(lam_c)) / (math.cosh(lam_c) + math.cos(lam_c))
        phi = np.cosh(b * x) - np.cos(b * x) - sigma * (np.sinh(b * x) - np.sin(b * x))
        shape = result.shapes["link1"][c]
        assert np.abs(shape).max() == pytest.approx(1.0)
        phi = phi / phi[np.argmax(np.abs(phi))]
        assert_close(shape[:, 1], phi, atol=0.01, what=f"mode {c + 1}")
        assert np.abs(shape[:, 2]).max() < 1e-12  # in the plane
        slope = np.gradient(phi, x)  # the rotation follows the slope
        rot = result.rotations["link1"][c][:, 2]
        assert np.abs(rot[1:-1] - slope[1:-1]).max() < 0.1 * np.abs(slope).max()


def axial_load_stiffness(force: float, tension: bool) -> float:
    """Lateral tip stiffness [N/m] of a massless cantilever under an axial tip force.

    With β = √(P/EI): tension δ = F/P·(L − tanh(βL)/β), compression δ = F/P·(tan(βL)/β − L).
    """
    beta = math.sqrt(force / EI)
    if tension:
        return force / (L - math.tanh(beta * L) / beta)
    return force / (math.tan(beta * L) / beta - L)


@pytest.mark.parametrize("tension", [True, False], ids=["hanging", "upright"])
def test_gravity_geometric_stiffness_of_a_vertical_cantilever(tension):
    # a vertical strip of a very light material under a tip mass 470 times its own: the
    # weight P = M·g stretches (hanging) or compresses (upright) it, P·L²/EI = 0.8, and
    # moves the frequency by +15 % / −18 %; measured at k = 16: −0.04 % / −0.01 %
    light = sf.Material(youngs_modulus=MATERIAL.youngs_modulus, density=1.0)
    arm, beam = cantilever(gravity=True, material=light)
    M = 0.8 * EI / L**2 / G
    m = light.density * STRIP.area * L
    theta = np.array([-math.pi / 2 if tension else math.pi / 2])
    f = modes(arm, theta, payload=M, count=1, segments=16).frequencies[0]
    P = (M + m / 2) * G  # the beam's own weight as half of it at the tip
    expected = math.sqrt(axial_load_stiffness(P, tension) / M) / (2 * math.pi)
    unloaded = math.sqrt(3 * EI / L**3 / M) / (2 * math.pi)
    assert abs(expected / unloaded - 1) > 0.1
    assert f == pytest.approx(expected, rel=2e-3)


def test_joint_springs_make_a_pendulum():
    # a very stiff bar hanging from a joint on a torsional spring (the beam model's joint
    # stiffness): the first mode is the pendulum,
    # ω² = (k_j + (m·L/2 + M·L)·g) / (I_c + m·L²/4 + M·L²) (the lumping adds
    # m·L²/(36·k²) to I_c, 2e-4 of the inertia at k = 16)
    section = sf.RectangularSection(width=0.05, height=0.05)
    m = MATERIAL.density * section.area * L
    M, kj = 2.0, 50.0
    arm, beam = cantilever(section, gravity=True, joint_stiffness=kj)
    result = modes(arm, [-math.pi / 2], payload=M, count=2, segments=16)
    inertia = box_inertia(m, section)[2] + m * L * L / 4 + M * L * L
    expected = math.sqrt((kj + (m * L / 2 + M * L) * G) / inertia) / (2 * math.pi)
    assert result.frequencies[0] == pytest.approx(expected, rel=2e-4)
    assert result.coordinates[0] == "joint1"
    assert abs(result.vectors[0, 0]) > 0  # the joint moves in it
    rigid, _ = cantilever(section, gravity=True)
    locked = modes(rigid, [-math.pi / 2], payload=M, count=1, segments=16)
    assert locked.frequencies[0] > 20 * result.frequencies[0]


def spatial_modes(section, count: int, k: int = 16):
    arm, beam = cantilever(section, dofs="spatial")
    dyn = SegmentedDynamics(beam, k)
    result = natural_modes(dyn, np.zeros(1), count=count)
    return dyn, result, strain_shares(dyn, result)


def test_spatial_cantilever_bends_in_both_planes():
    # a 2:1 rectangle: bending in x-y (Iz) and in x-z (Iy), each against the equation
    section = sf.RectangularSection(width=0.004, height=0.008)
    dyn, result, shares = spatial_modes(section, 8)
    m = MATERIAL.density * section.area * L
    for kind, inertia, pair in (("dy", section.iz, "dphi"), ("dz", section.iy, "dbeta")):
        mask = shares[kind] + shares[pair] > 0.99
        found = result.frequencies[mask][:3]
        lam = np.array(frequency_parameters(0.0, 3))
        expected = (
            lam**2 / (2 * math.pi) * math.sqrt(MATERIAL.youngs_modulus * inertia / (m * L**3))
        )
        # the sections' rotary inertia (Rayleigh beam, r/L = 2e-3) is part of the model here
        assert_close(found / expected - 1, np.zeros(3), atol=0.01, what=kind)


def test_spatial_cantilever_twists_and_stretches_at_the_rod_frequencies():
    section = sf.CircularSection(diameter=0.02)
    dyn, result, shares = spatial_modes(section, 24)
    n = np.arange(1, 3)
    G_mod = MATERIAL.shear_modulus
    polar = math.pi * section.diameter**4 / 32  # ρ·I_p per length: the cylinder's m r²/2
    torsion = (
        (2 * n - 1)
        / (4 * L)
        * math.sqrt(G_mod * section.torsion_constant / (MATERIAL.density * polar))
    )
    axial = (2 * n - 1) / (4 * L) * math.sqrt(MATERIAL.youngs_modulus / MATERIAL.density)
    # the discrete rod of k = 16 elements with the mean of the consistent and the lumped
    # bar mass: ω² = 12·(1 − cos ϑ)/(5 + cos ϑ)·c²/h², ϑ = (2n − 1)π/(2k): 2e-7 and 1.6e-5
    # below the continuous rod (the lumped rod of 0.2.0: −0.1 % and −1 %)
    k = dyn.segmented.segments
    angle = (2 * n - 1) * math.pi / (2 * k)
    discrete = np.sqrt(12 * (1 - np.cos(angle)) / (5 + np.cos(angle))) / angle
    for kind, expected in (("dpsi", torsion), ("dx", axial)):
        found = result.frequencies[shares[kind] > 0.99][:2]
        assert_close(found / expected - 1, np.zeros(2), atol=2e-5, what=kind)
        assert_close(found / (expected * discrete), np.ones(2), atol=1e-9, what=kind)
    twist = np.argmax(shares["dpsi"] > 0.99)
    assert np.abs(result.shapes["link1"][twist]).max() < 1e-9  # the centreline stays put
    assert np.abs(result.rotations["link1"][twist][:, 0]).max() == pytest.approx(1.0)


@pytest.mark.parametrize(
    "options, message",
    [
        ({"count": 0}, "count must be an integer from 1 to 24, got 0"),
        ({"count": 2.0}, "count must be an integer from 1 to 24, got 2.0"),
        ({"count": 25}, "count must be an integer from 1 to 24, got 25"),
        (
            {"joint_stiffness": -1.0},
            "joint_stiffness must be one number or 2 numbers, each finite and > 0 [N·m/rad], "
            "got -1.0",
        ),
        (
            {"joint_stiffness": [1.0, 2.0, 3.0]},
            "joint_stiffness must be one number or 2 numbers, each finite and > 0 [N·m/rad], "
            "got [1.0, 2.0, 3.0]",
        ),
        ({"payload": -1.0}, "payload must be >= 0 kg, got -1.0"),
    ],
)
def test_bad_mode_parameters_are_refused(reference, options, message):
    # the deprecated joint_stiffness argument is still checked
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        with raises_exactly(sf.ParameterError, message):
            modes(reference, THETA_REF, segments=4, **options)


def test_joints_too_soft_to_hold_the_arm_are_refused():
    # an upright stiff bar on a weak joint spring topples: no stable equilibrium, with the
    # deprecated argument (springs about theta) or the beam model's stiffness (its statics)
    section = sf.RectangularSection(width=0.05, height=0.05)
    arm, beam = cantilever(section, gravity=True)
    with (
        pytest.raises(
            sf.SingularityError, match=re.escape("is unstable with joint stiffness [1.0]")
        ),
        pytest.warns(DeprecationWarning),
    ):
        modes(arm, [math.pi / 2], count=1, segments=4, joint_stiffness=1.0)
    soft, _ = cantilever(section, gravity=True, joint_stiffness=1.0)
    with pytest.raises(sf.ConvergenceError, match=re.escape("in a mode mostly of joint 'joint1'")):
        modes(soft, [math.pi / 2], count=1, segments=4)


def test_the_spatial_reference_arm_vibrates_in_its_plane_as_the_planar_one():
    planar = dynamics_of(sf.load_reference_arm("planar"), 4)
    spatial_arm = sf.load_reference_arm("spatial")
    spatial = dynamics_of(spatial_arm, 4)
    inplane = natural_modes(planar, THETA_REF, 3.0, count=3).frequencies
    result = natural_modes(spatial, THETA_REF, 3.0, count=8)
    shares = strain_shares(spatial, result)
    found = result.frequencies[shares["dy"] + shares["dphi"] + shares["dx"] > 0.99][:3]
    assert_close(found, inplane, atol=1e-9 * inplane.max())
    # out of the plane the bars are 40 mm wide against 46.31 mm high: lower frequencies
    out = result.frequencies[shares["dz"] + shares["dbeta"] + shares["dpsi"] > 0.99][:2]
    assert (out < inplane[:2]).all()
    # and the spatial springs conserve the energy too (30 periods from the undeformed arm)
    sim = run_simulation(spatial, THETA_REF, 30 / inplane[0], 3.0)
    energy = sim.energy()
    eq = spatial.equilibrium(THETA_REF, 3.0)
    rest = spatial.energy(THETA_REF, eq.z.ravel(), np.zeros(2), np.zeros(eq.z.size))
    assert np.abs(energy - energy[0]).max() < 2e-6 * (energy[0] - rest)  # measured 9e-7


def test_the_modes_of_a_planar_arm_refuse_loads_out_of_its_plane():
    from helpers import OUT_OF_PLANE, THETA

    arm = sf.load_reference_arm()
    for payload, loads, message in OUT_OF_PLANE.values():
        with pytest.raises(sf.OutOfPlaneError) as info:
            arm.modes(THETA, payload, segments=2, loads=loads)
        assert str(info.value) == message
    arm.model.gravity.linear = np.array([0.0, -9.81, 0.0])
    with pytest.raises(sf.OutOfPlaneError, match="it has 9.81 m/s² along the normal"):
        arm.modes(THETA, 1.0, segments=2)


def test_planar_modes_see_only_the_payload_inertia_about_the_normal():
    # the products of inertia with the normal (the tip's z) and the moments about axes in
    # the plane do not enter a planar arm's modes: only the mass and I_zz
    from helpers import THETA

    arm = sf.load_reference_arm()
    base = np.diag([1e-3, 2e-3, 3e-3])
    tilted = base + np.array([[5e-3, 0, 4e-4], [0, 5e-3, -3e-4], [4e-4, -3e-4, 0]])
    one = arm.modes(THETA, sf.Payload(1.0, com=(0.05, 0.0, 0.0), inertia=base), segments=2)
    two = arm.modes(THETA, sf.Payload(1.0, com=(0.05, 0.0, 0.0), inertia=tilted), segments=2)
    assert_close(two.frequencies, one.frequencies, atol=0, rtol=1e-12)
    turned = sf.Payload(1.0, com=(0.05, 0.0, 0.0), inertia=np.diag([2e-3, 3e-3, 4e-3]))
    assert np.abs(arm.modes(THETA, turned, segments=2).frequencies - one.frequencies).max() > 0


# ---------------------------------------------------------------------- shapes on first use
def test_the_shapes_are_made_once_on_first_use_from_any_thread(reference):
    theta = np.radians([20.0, 30.0])
    first = reference.modes(theta, payload=3.0, count=3, segments=8)
    expected = reference.modes(theta, payload=3.0, count=3, segments=8)
    eager = (expected.vectors, expected.shapes, expected.rotations, expected.centreline)
    # later calls run the engine at other configurations: the shapes of ``first`` keep
    # what its call saw
    reference.modes(np.radians([-40.0, 80.0]), payload=0.5, count=2, segments=8)
    seen: list[tuple] = []
    barrier = threading.Barrier(6)

    def read() -> None:
        barrier.wait()
        seen.append((first.vectors, first.shapes, first.rotations, first.centreline))

    workers = [threading.Thread(target=read) for _ in range(6)]
    for worker in workers:
        worker.start()
    for worker in workers:
        worker.join()
    assert len(seen) == 6
    for found in seen:  # one making, the same objects for every reader
        assert all(a is b for a, b in zip(found, seen[0]))
    vectors, shapes, rotations, centreline = seen[0]
    assert np.array_equal(vectors, eager[0])
    for link in shapes:
        assert np.array_equal(shapes[link], eager[1][link])
        assert np.array_equal(rotations[link], eager[2][link])
        assert np.array_equal(centreline[link], eager[3][link])


@pytest.mark.parametrize("read_first", [False, True])
def test_modes_pickle_and_copy_with_their_shapes(reference, read_first):
    m = reference.modes(np.radians([20.0, 30.0]), payload=3.0, count=3, segments=8)
    if read_first:
        assert m.vectors.shape == (len(m.coordinates), 3)
    for copied in (pickle.loads(pickle.dumps(m)), copy.deepcopy(m)):
        assert np.array_equal(copied.frequencies, m.frequencies)
        assert np.array_equal(copied.vectors, m.vectors)
        assert copied.shapes.keys() == m.shapes.keys()
        for link in m.shapes:
            assert np.array_equal(copied.shapes[link], m.shapes[link])
            assert np.array_equal(copied.centreline[link], m.centreline[link])


def test_modes_do_not_keep_their_model_alive(reference):
    # a sweep may keep many Modes without reading their shapes: the model (its Pinocchio
    # Data is O(nv³)) must not live as long as they do
    dyn = SegmentedDynamics(reference.deflection_model, 4)
    held = weakref.ref(dyn)
    m = natural_modes(dyn, np.radians([20.0, 30.0]), 3.0, count=2)
    del dyn
    gc.collect()
    assert held() is None
    assert m.vectors.shape == (len(m.coordinates), 2)
