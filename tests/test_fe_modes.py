"""The modes against a finite-element frame written here (issue 20, item 2).

The reference is an independent planar beam finite-element model of the arm, built in this
file from the textbook element matrices: Hermite (Euler–Bernoulli) or interdependent-
interpolation (Timoshenko) stiffness, their closed-form consistent mass with the sections'
rotary inertia (Przemieniecki; Friedman & Kosmatka), the axial bar mass of the mean of the
consistent and lumped ones, a point payload at the tip. Under gravity the frame is
co-rotational (Crisfield's element: the static equilibrium by Newton, the tangent with the
initial-stress terms of the axial force and the end moments), which is geometrically exact
as the elements shrink; it is checked here against the frequency equation of the cantilever
with a tip mass. No part of it comes from semiflex_pin.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg
from helpers import assert_close
from vibration_cases import frequency_parameters

import semiflex_pin as sf
from semiflex_pin.dynamics import SegmentedDynamics
from semiflex_pin.dynamics.modal import natural_modes
from semiflex_pin.paper.rig import ReferenceRig

MATERIAL = sf.Material(youngs_modulus=70e9, density=2700.0, poissons_ratio=0.3)

RIG = ReferenceRig.from_json()
THETA = np.radians([20.0, 30.0])
PAYLOAD = 3.0
G = 9.81


def cowper(nu: float) -> float:
    """Cowper's shear coefficient of a rectangle (1966)."""
    return 10 * (1 + nu) / (12 + 11 * nu)


def element_matrices(
    h: float, E: float, Gs: float, A: float, Iz: float, rho: float, kappa: float, shear: bool
) -> tuple[np.ndarray, np.ndarray]:
    """Local (u1, w1, φ1, u2, w2, φ2) stiffness and consistent mass of one element."""
    p = 12 * E * Iz / (kappa * Gs * A * h * h) if shear else 0.0
    c = E * Iz / (h**3 * (1 + p))
    Kb = c * np.array(
        [
            [12, 6 * h, -12, 6 * h],
            [6 * h, (4 + p) * h * h, -6 * h, (2 - p) * h * h],
            [-12, -6 * h, 12, -6 * h],
            [6 * h, (2 - p) * h * h, -6 * h, (4 + p) * h * h],
        ]
    )
    d = (1 + p) ** 2
    a1, a2 = 13 / 35 + 7 / 10 * p + p * p / 3, (11 / 210 + 11 / 120 * p + p * p / 24) * h
    a3, a4 = 9 / 70 + 3 / 10 * p + p * p / 6, (13 / 420 + 3 / 40 * p + p * p / 24) * h
    a5, a6 = (1 / 105 + p / 60 + p * p / 120) * h * h, (1 / 140 + p / 60 + p * p / 120) * h * h
    Mt = (
        rho
        * A
        * h
        / d
        * np.array([[a1, a2, a3, -a4], [a2, a5, a4, -a6], [a3, a4, a1, -a2], [-a4, -a6, -a2, a5]])
    )
    b1, b2 = 6 / 5, (1 / 10 - p / 2) * h
    b3, b4 = (2 / 15 + p / 6 + p * p / 3) * h * h, (-1 / 30 - p / 6 + p * p / 6) * h * h
    Mr = (
        rho
        * Iz
        / (h * d)
        * np.array([[b1, b2, -b1, b2], [b2, b3, -b2, b4], [-b1, -b2, b1, -b2], [b2, b4, -b2, b3]])
    )
    K, M = np.zeros((6, 6)), np.zeros((6, 6))
    bend, axial = [1, 2, 4, 5], [0, 3]
    K[np.ix_(bend, bend)] = Kb
    M[np.ix_(bend, bend)] = Mt + Mr
    K[np.ix_(axial, axial)] = E * A / h * np.array([[1, -1], [-1, 1]])
    M[np.ix_(axial, axial)] = rho * A * h / 12 * np.array([[5, 1], [1, 5]])
    return K, M


def frame_frequencies(
    lengths,
    angles,
    payload: float,
    elements: int,
    shear: bool = False,
    gravity: float = G,
    count: int = 3,
    section: tuple[float, float] = (RIG.width, RIG.height),
    material: tuple[float, float, float] = (RIG.youngs_modulus, RIG.density, RIG.poissons_ratio),
) -> np.ndarray:
    """The lowest frequencies [Hz] of a clamped serial frame of straight bars.

    Args:
        lengths: Bar lengths [m], base to tip (joints locked: one continuous frame).
        angles: Their absolute angles in the vertical plane [rad]; gravity along −y.
        payload: Point mass at the tip [kg].
        elements: Elements per bar.
        shear: Timoshenko's beam (Cowper's κ) instead of Euler–Bernoulli's.
        gravity: g [m/s²]: the weight of the bars and payload as dead loads at the nodes.
        count: Number of frequencies.
        section: (width, height) of the rectangular bars, height in the plane [m].
        material: (E [Pa], ρ [kg/m³], ν).
    """
    width, height = section
    E, rho, nu = material
    Gs, A, Iz = E / (2 * (1 + nu)), width * height, width * height**3 / 12
    kappa = cowper(nu)
    nodes = [np.zeros(2)]
    b0, h0 = [], []
    for L, a in zip(lengths, angles):
        for _ in range(elements):
            nodes.append(nodes[-1] + L / elements * np.array([math.cos(a), math.sin(a)]))
            b0.append(a)
            h0.append(L / elements)
    X, b0, h0 = np.array(nodes), np.array(b0), np.array(h0)
    ne, ndof = len(h0), 3 * len(X)
    dofs = 3 * np.arange(ne)[:, None] + np.arange(6)
    local = [element_matrices(h, E, Gs, A, Iz, rho, kappa, shear) for h in h0]
    k_axial = np.array([K[0, 0] for K, _ in local])
    k_bend = np.array([K[np.ix_([2, 5], [2, 5])] for K, _ in local])

    def internal(q: np.ndarray, tangent: bool):
        """Co-rotational internal force (and tangent) of the frame at the displacements q."""
        xy = X + q.reshape(-1, 3)[:, :2]
        d = xy[1:] - xy[:-1]
        length = np.linalg.norm(d, axis=1)
        c, s = d[:, 0] / length, d[:, 1] / length
        turn = np.arctan2(d[:, 1], d[:, 0]) - b0
        t = np.stack([q[dofs[:, 2]] - turn, q[dofs[:, 5]] - turn], axis=1)
        N = k_axial * (length - h0)
        moments = np.einsum("eij,ej->ei", k_bend, t)
        zero = np.zeros(ne)
        r = np.stack([-c, -s, zero, c, s, zero], 1)  # ∂length/∂q
        z = np.stack([s, -c, zero, -s, c, zero], 1) / length[:, None]  # ∂turn/∂q
        B1 = -z.copy()
        B1[:, 2] += 1
        B2 = -z.copy()
        B2[:, 5] += 1
        f = np.zeros(ndof)
        np.add.at(f, dofs, N[:, None] * r + moments[:, :1] * B1 + moments[:, 1:] * B2)
        if not tangent:
            return f
        B = np.stack([B1, B2], axis=1)  # (e, 2, 6)
        Ke = (
            k_axial[:, None, None] * r[:, :, None] * r[:, None, :]
            + np.einsum("eai,eab,ebj->eij", B, k_bend, B)
            + (N * length)[:, None, None] * z[:, :, None] * z[:, None, :]
            + (moments.sum(axis=1) / length)[:, None, None]
            * (r[:, :, None] * z[:, None, :] + z[:, :, None] * r[:, None, :])
        )
        K = np.zeros((ndof, ndof))
        np.add.at(K, (dofs[:, :, None], dofs[:, None, :]), Ke)
        return f, K, turn + b0

    F = np.zeros(ndof)
    np.add.at(F, dofs[:, 1], -rho * A * h0 * gravity / 2)
    np.add.at(F, dofs[:, 4], -rho * A * h0 * gravity / 2)
    F[-2] -= payload * gravity
    free = np.arange(3, ndof)
    q = np.zeros(ndof)
    for _ in range(30):
        f, K, chord = internal(q, True)
        residual = (F - f)[free]
        if np.abs(residual).max() <= 1e-12 * max(np.abs(F).max(), 1.0):
            break
        q[free] += np.linalg.solve(K[np.ix_(free, free)], residual)
    f, K, chord = internal(q, True)
    M = np.zeros((ndof, ndof))
    for e, (_, Me) in enumerate(local):
        c, s = math.cos(chord[e]), math.sin(chord[e])
        T3 = np.array([[c, s, 0], [-s, c, 0], [0, 0, 1]])
        T = np.kron(np.eye(2), T3)
        M[np.ix_(dofs[e], dofs[e])] += T.T @ Me @ T
    M[-3, -3] += payload
    M[-2, -2] += payload
    sub = np.ix_(free, free)
    w2 = scipy.linalg.eigh(
        0.5 * (K[sub] + K[sub].T), M[sub], eigvals_only=True, subset_by_index=[0, count - 1]
    )
    return np.sqrt(w2) / (2 * math.pi)


def rig_reference(shear: bool) -> np.ndarray:
    """The rig's first three frequencies from the frame, converged [Hz].

    Euler–Bernoulli: 48 elements per link (1e-7 from 32). Timoshenko's interdependent
    element converges as 1/n² on these thick bars: Richardson's extrapolation from 24 and
    48 elements.
    """
    angles = np.cumsum(THETA)
    fine = frame_frequencies(RIG.lengths, angles, PAYLOAD, 48, shear)
    if not shear:
        return fine
    coarse = frame_frequencies(RIG.lengths, angles, PAYLOAD, 24, shear)
    return fine + (fine - coarse) / 3


@pytest.fixture(scope="module")
def references() -> dict[bool, np.ndarray]:
    return {shear: rig_reference(shear) for shear in (False, True)}


def rig_modes(shear: bool, segments: int | None = None, gravity: bool = True) -> np.ndarray:
    arm = sf.load_reference_arm()
    if not gravity:
        arm.model.gravity.linear = np.zeros(3)
    arm.set_deflection_model(RIG.beam_model(arm, timoshenko=shear))
    count = 3 if gravity else 6
    return arm.modes(THETA, payload=PAYLOAD, count=count, segments=segments).frequencies


# ---------------------------------------------------------------------- the reference
@pytest.mark.parametrize("mu", [0.0, 1.0])
def test_the_frame_meets_the_frequency_equation(mu):
    # one horizontal strip, no gravity, no shear: the frame is a Rayleigh beam, its
    # sections' rotary inertia (r/L = 3e-4) 1e-6 below the equation's Euler–Bernoulli
    # value at most; 32 elements
    L, width, height = 1.0, 0.02, 0.001
    E, rho = 70e9, 2700.0
    mass = rho * width * height * L
    found = frame_frequencies(
        [L], [0.0], mu * mass, 32, gravity=0.0, section=(width, height), material=(E, rho, 0.3)
    )
    lam = np.array(frequency_parameters(mu, 3))
    expected = lam**2 / (2 * math.pi) * math.sqrt(E * width * height**3 / 12 / (mass * L**3))
    assert_close(found / expected - 1, np.zeros(3), atol=2e-6, what="frame vs equation")


def test_the_co_rotational_frame_converges():
    # the reference itself: 32 and 48 elements per link agree to 1e-7 (Euler–Bernoulli)
    angles = np.cumsum(THETA)
    a = frame_frequencies(RIG.lengths, angles, PAYLOAD, 32)
    b = frame_frequencies(RIG.lengths, angles, PAYLOAD, 48)
    assert_close(a / b - 1, np.zeros(3), atol=3e-7, what="32 vs 48 elements")


# ---------------------------------------------------------------------- the modes
@pytest.mark.parametrize("shear", [False, True], ids=["euler-bernoulli", "timoshenko"])
@pytest.mark.parametrize("segments", [2, 4, 8])
def test_the_modes_are_the_finite_element_frame_at_every_k(shear, segments):
    # without gravity (no static deflection, no geometric stiffness) the segmented model
    # with its consistent mass is the frame with k elements per link: the segments'
    # springs are the elements' exact stiffness, the mass their consistent mass. Six
    # frequencies, measured within 3e-10.
    found = rig_modes(shear, segments, gravity=False)
    expected = frame_frequencies(
        RIG.lengths, np.cumsum(THETA), PAYLOAD, segments, shear, gravity=0.0, count=6
    )
    assert_close(found / expected - 1, np.zeros(6), atol=1e-8, what=f"k = {segments}")


@pytest.mark.parametrize("shear", [False, True], ids=["euler-bernoulli", "timoshenko"])
def test_the_rig_is_within_0_05_percent_at_the_default_segments(references, shear):
    # the target, at the beam model's default k = 8 (2 × 8 elements). Measured
    # (Euler–Bernoulli) +0.0000, +0.0002, +0.0029 %; (Timoshenko) +0.0000, +0.0011,
    # +0.029 %; the lumped masses of 0.2.0 gave −0.007, −0.044, −0.25 % (Euler–Bernoulli)
    found = rig_modes(shear)
    errors = found / references[shear] - 1
    assert (np.abs(errors) < 5e-4).all(), errors
    # from above, as a Rayleigh–Ritz model's (down to the gravity terms' 1e-7)
    assert (errors > -1e-6).all(), errors


def test_the_rig_converges_as_the_fourth_power_of_the_element_length(references):
    # Euler–Bernoulli, k = 4 → 8: measured orders 3.55 (mode 2, whose error at k = 8 is
    # 2e-6, near the gravity terms' own) and 3.98 (mode 3); mode 1 is at 1e-7 already
    e4, e8 = (np.abs(rig_modes(False, k) / references[False] - 1) for k in (4, 8))
    orders = np.log2(e4[1:] / e8[1:])
    assert ((orders > 3.4) & (orders < 4.3)).all(), orders


def test_gravity_is_the_frame_at_the_same_element_count():
    # with gravity, k = 4: the segmented model's weight (its lumps at h/6 of each segment)
    # and the frame's (at the nodes) differ, and so do their initial stresses: measured
    # within 2e-6
    found = rig_modes(False, 4)
    expected = frame_frequencies(RIG.lengths, np.cumsum(THETA), PAYLOAD, 4)
    assert_close(found / expected - 1, np.zeros(3), atol=5e-6, what="k = 4, gravity")


def test_the_shear_of_the_rig_moves_its_frequencies(references):
    # when shear matters: the rig's bars are thick (h/L = 0.09 to 0.12); Timoshenko's
    # beam lowers its frequencies by 0.11, 0.92 and 2.3 % (measured here), far more than
    # the discretisation error of either theory at k = 8
    shift = references[True] / references[False] - 1
    assert_close(shift, [-1.13e-3, -9.18e-3, -2.30e-2], rtol=0.01, what="shear shift")


@pytest.mark.parametrize("robot", ["rig", "offset"])
def test_the_rigid_arm_has_the_urdf_inertia(robot):
    # moved rigidly (the joints turning, the links straight), the consistent mass is the
    # links' continuous mass line (at the centre of mass's offset, a point part at the end
    # nearer to it) plus their sections' rotary inertia I_c − I_w: exactly each link's
    # URDF inertia. The lumps alone add f·m·h²/36 across the axis and O(e²/k) from an
    # offset. References: the CRBA of the rig's own URDF model; the one-link bar's
    # izz + m·(x² + y²) about its joint.
    import pinocchio as pin
    from helpers import one_link_urdf

    from semiflex_pin.dynamics.consistent import consistent_inertia

    if robot == "rig":
        arm, theta = sf.load_reference_arm(), THETA
        src = arm.model  # its deflection joints at zero: the rigid arm
        qa = pin.neutral(src)
        qa[arm.layout.theta_q_indices] = theta
        full = pin.crba(src, src.createData(), qa)
        v = [src.joints[src.getJointId(j)].idx_v for j in arm.joint_names]
        expected = (np.triu(full) + np.triu(full, 1).T)[np.ix_(v, v)]
    else:  # centre of mass at 0.6 L, 50 mm and 20 mm off the axis: f = 0.8, a point part
        mass, com, inertia = 1.2, (0.6, 0.05, 0.02), (0.01, 0.15, 0.16)
        arm = sf.FlexibleArm.from_urdf(one_link_urdf(1.0, mass, com, inertia), dofs="spatial")
        arm.set_deflection_model(sf.BeamModel(arm, sf.TubeSection(0.03, 0.002), MATERIAL))
        theta = np.array([0.4])
        expected = np.array([[inertia[2] + mass * (com[0] ** 2 + com[1] ** 2)]])
    dyn = SegmentedDynamics(arm.deflection_model, 4)
    n = theta.size
    q = dyn.segmented.configuration(theta)
    dyn.set_load(0.0)
    found = consistent_inertia(dyn, q, True)[:n, :n]
    lumped = dyn.inertia(q, True)[:n, :n]
    scale = float(np.abs(expected).max())
    assert_close(found, expected, atol=1e-12 * scale, what="consistent")
    assert np.abs(lumped - expected).max() > 1e-4 * scale  # the lumps' excess


def test_modes_of_a_loaded_equilibrium_use_the_mass_at_the_equilibrium():
    # the modes are those of M(q*) at the deformed equilibrium: a heavier payload moves
    # it; the frequencies match the frame's at the same load (k = 8, Euler–Bernoulli)
    arm = sf.load_reference_arm()
    found = arm.modes(THETA, payload=10.0, count=3).frequencies
    expected = frame_frequencies(RIG.lengths, np.cumsum(THETA), 10.0, 48)
    assert_close(found / expected - 1, np.zeros(3), atol=2e-4, what="10 kg")


def test_a_natural_modes_call_on_the_dynamics_gives_the_same(references):
    dyn = SegmentedDynamics(RIG.beam_model(sf.load_reference_arm()), 8)
    found = natural_modes(dyn, THETA, PAYLOAD, 3).frequencies
    assert_close(found / references[False] - 1, np.zeros(3), atol=5e-5, what="k = 8")


def test_the_consistent_mass_on_the_engine_without_a_data(monkeypatch):
    # large models run on the project's own recursions (core.engine.WorldEngine): the
    # nodes' Jacobians and placements come from it, the modes are the same frame's
    from semiflex_pin import memory
    from semiflex_pin.core.engine import WorldEngine

    monkeypatch.setattr(memory, "PINOCCHIO_DATA_LIMIT", 0.0)
    arm = sf.load_reference_arm()
    arm.model.gravity.linear = np.zeros(3)
    arm.set_deflection_model(RIG.beam_model(arm))
    dyn = SegmentedDynamics(arm.deflection_model, 4)
    assert isinstance(dyn.engine, WorldEngine)
    found = natural_modes(dyn, THETA, PAYLOAD, 6).frequencies
    expected = frame_frequencies(RIG.lengths, np.cumsum(THETA), PAYLOAD, 4, gravity=0.0, count=6)
    assert_close(found / expected - 1, np.zeros(6), atol=1e-8, what="world engine, k = 4")
