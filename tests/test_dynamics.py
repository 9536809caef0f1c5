"""Tests of semiflex_pin.dynamics: natural frequencies, mode shapes and time simulation.

The references are computed here, independently of the implementation: the frequency
equation of the cantilever with a tip mass (scipy's brentq), its mode shape, the closed
forms of torsion and axial vibration, the lateral stiffness of a cantilever under an
axial load, the pendulum on a torsional spring, and finite differences for derivatives.
"""

from __future__ import annotations

import math
import re
import warnings

import numpy as np
import pinocchio as pin
import pytest
from helpers import assert_close, numerical_jacobian, raises_exactly
from scipy.optimize import brentq

import semiflex_pin as sf
from semiflex_pin.deflection.nonlinear import SegmentedBeams, moment_weights
from semiflex_pin.dynamics import (
    SegmentedDynamics,
    Simulation,
    dynamics_of,
    modes,
    simulate,
)
from semiflex_pin.exceptions import DynamicsWarning
from semiflex_pin.paper.rig import ReferenceRig

G = 9.81
L = 1.0
STRIP = sf.RectangularSection(width=0.02, height=1e-3)
MATERIAL = sf.Material(youngs_modulus=70e9, density=2700.0, poissons_ratio=0.3)
EI = MATERIAL.youngs_modulus * STRIP.iz
BEAM_MASS = MATERIAL.density * STRIP.area * L
MUS = [0.0, 0.5, 1.0, 5.0]
THETA_REF = np.radians([20.0, 30.0])


# ---------------------------------------------------------------------- references
def frequency_parameters(mu: float, count: int = 3) -> list[float]:
    """The first roots λ of 1 + cos λ cosh λ + μλ(cos λ sinh λ − sin λ cosh λ) = 0.

    The cantilever with a tip point mass μ·(beam mass): f = λ²/(2π)·√(EI/(m L³)).
    """

    def equation(lam: float) -> float:
        c, ch, s, sh = math.cos(lam), math.cosh(lam), math.sin(lam), math.sinh(lam)
        return (1 + c * ch + mu * lam * (c * sh - s * ch)) / ch  # scaled: cosh grows fast

    grid = np.linspace(0.1, 4 * count + 4, 4000)
    values = [equation(x) for x in grid]
    roots = [
        brentq(equation, a, b, xtol=1e-14)
        for a, b, fa, fb in zip(grid[:-1], grid[1:], values[:-1], values[1:])
        if fa * fb < 0
    ]
    return roots[:count]


def cantilever_frequencies(mu: float, ei: float = EI, count: int = 3) -> np.ndarray:
    lams = np.array(frequency_parameters(mu, count))
    return lams**2 / (2 * math.pi) * math.sqrt(ei / (BEAM_MASS * L**3))


def test_the_frequency_equation_gives_the_classical_values():
    # Blevins, Formulas for natural frequency and mode shape, table 8-1: 1.87510, 4.69409,
    # 7.85476 (no tip mass); a tip mass of one beam mass gives 1.24792 (Laura et al. 1974)
    assert frequency_parameters(0.0) == pytest.approx([1.87510, 4.69409, 7.85476], abs=1e-5)
    assert frequency_parameters(1.0, 1) == pytest.approx([1.24792], abs=1e-5)


# ---------------------------------------------------------------------- test arms
def link_urdf(
    mass: float,
    inertia: tuple[float, float, float],
    com: tuple[float, float, float] = (L / 2, 0.0, 0.0),
    inertial: bool = True,
) -> str:
    """A one-link arm along x of O0 (base_link rotated +90° about x as in the rig)."""
    ixx, iyy, izz = inertia
    body = (
        f'<inertial><origin xyz="{com[0]!r} {com[1]!r} {com[2]!r}" rpy="0 0 0"/>'
        f'<mass value="{mass!r}"/><inertia ixx="{ixx!r}" ixy="0" ixz="0" iyy="{iyy!r}" '
        f'iyz="0" izz="{izz!r}"/></inertial>'
        if inertial
        else ""
    )
    return f"""<?xml version="1.0"?>
<robot name="cantilever">
  <link name="world"/>
  <joint name="world_to_base" type="fixed"><parent link="world"/><child link="base_link"/>
    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/></joint>
  <link name="base_link"/>
  <joint name="joint1" type="revolute"><parent link="base_link"/><child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.2" upper="3.2" effort="1" velocity="1"/></joint>
  <link name="link1">{body}</link>
  <joint name="tip_joint" type="fixed"><parent link="link1"/><child link="tip"/>
    <origin xyz="{L!r} 0 0" rpy="0 0 0"/></joint>
  <link name="tip"/>
</robot>
"""


def box_inertia(mass: float, section: sf.RectangularSection) -> tuple[float, float, float]:
    """URDF inertia of a bar along x: height along y, width along z."""
    h, w = section.height, section.width
    return (mass / 12 * (h * h + w * w), mass / 12 * (L * L + w * w), mass / 12 * (L * L + h * h))


def cantilever(
    section=STRIP,
    dofs: str = "planar",
    gravity: bool = False,
    inertia=None,
    material: sf.Material = MATERIAL,
    **beam_options,
):
    """The one-link bar as a cantilever with its beam model; gravity off unless asked."""
    mass = material.density * section.area * L
    if inertia is None:
        if isinstance(section, sf.RectangularSection):
            inertia = box_inertia(mass, section)
        else:  # a round bar
            r2 = (section.diameter / 2) ** 2
            inertia = (mass * r2 / 2, mass * (3 * r2 + L * L) / 12, mass * (3 * r2 + L * L) / 12)
    arm = sf.FlexibleArm.from_urdf(link_urdf(mass, inertia), dofs=dofs)
    if not gravity:
        arm.model.gravity = pin.Motion.Zero()
    beam = sf.BeamModel(arm, section, material, **beam_options)
    arm.set_deflection_model(beam)
    return arm, beam


def bending(result, count: int) -> np.ndarray:
    """Frequencies of the first ``count`` modes that bend in the plane (δy, dφ) of O0."""
    names = result.coordinates
    lateral = np.array([n.endswith(("_dy", "_dphi")) for n in names])
    keep = [
        c
        for c in range(len(result.frequencies))
        if np.abs(result.vectors[lateral, c]).max() > 0.5 * np.abs(result.vectors[:, c]).max()
    ]
    return result.frequencies[keep][:count]


def strain_shares(dyn: SegmentedDynamics, result) -> dict[str, np.ndarray]:
    """Per mode, the share of its strain energy in each kind of virtual joint."""
    K = dyn.springs(result.equilibrium.z.ravel())[1]
    kinds = sorted({n.rsplit("_", 1)[1] for n in dyn.coordinates})
    out = {}
    for kind in kinds:
        mask = np.array([n.endswith("_" + kind) for n in dyn.coordinates])
        part = np.where(mask[:, None], result.vectors, 0.0)
        out[kind] = np.einsum("ic,ij,jc->c", part, K, result.vectors) / np.einsum(
            "ic,ij,jc->c", result.vectors, K, result.vectors
        )
    return out


@pytest.fixture(scope="module")
def reference() -> sf.FlexibleArm:
    """A private reference arm with the rig's beam model."""
    return sf.load_reference_arm()


# ---------------------------------------------------------------------- mass model
def link_inertia(dyn: SegmentedDynamics) -> tuple[float, np.ndarray, np.ndarray]:
    """Mass, centre of mass and inertia about it of every body of the model, in O0."""
    model = dyn.model
    data = model.createData()
    q = dyn.configuration(np.zeros(1), np.zeros(len(dyn.coordinates)))
    pin.forwardKinematics(model, data, q)
    total = pin.Inertia.Zero()
    for j in range(1, model.njoints):
        total = total + data.oMi[j].act(model.inertias[j])
    base = model.frames[model.getFrameId("base_link")].placement
    total = base.actInv(total)
    return total.mass, total.lever, total.inertia


def lumping_excess(mass: float, com, k: int) -> np.ndarray:
    """The lumping's own inertia about the centre of mass, beyond the URDF's (link along x).

    Two lumps of f·m/(2k) at h/6 from each segment's ends: (h/3)² instead of h²/12 about
    the segment's middle, f·m·h²/36 about the transverse axes in all; the lumps of node s
    sit at (w_s/n_s)·e instead of e laterally (w: the moment weights, n_s = 1/2 at the
    ends, 1 inside), f·m/k·Σ n_s·(w_s/n_s − 1)²·(|e|²·1 − e·eᵀ).
    """
    a, e = com[0], np.array([0.0, com[1], com[2]])
    f = 2 * min(a, L - a) / L
    h = L / k
    w = moment_weights(k)
    n = np.ones(k + 1)
    n[[0, -1]] = 0.5
    g = float((n * (w / n - 1) ** 2).sum())
    axial = f * mass * h * h / 36 * np.diag([0.0, 1.0, 1.0])
    return axial + f * mass * g / k * (e @ e * np.eye(3) - np.outer(e, e))


@pytest.mark.parametrize("k", [1, 4, 16])
@pytest.mark.parametrize("com", [(L / 2, 0.0, 0.0), (0.3 * L, 0.002, -0.001)], ids=["mid", "off"])
def test_segments_keep_the_urdf_mass_centre_of_mass_and_inertia(k, com):
    # mass and centre of mass exact; the inertia about it is the URDF's plus the lumping's
    # own excess (lumping_excess, computed here from the stated rule)
    mass = 0.7
    inertia = (2e-4, 0.09, 0.1)
    arm = sf.FlexibleArm.from_urdf(link_urdf(mass, inertia, com))
    dyn = SegmentedDynamics(sf.BeamModel(arm, STRIP, MATERIAL), k)
    m, c, I_c = link_inertia(dyn)
    assert m == pytest.approx(mass, rel=1e-14)
    # the link frame is O0's orientation here (x along the link)
    assert_close(c, com, atol=1e-15, what="centre of mass")
    excess = lumping_excess(mass, com, k)
    assert_close(
        I_c, np.diag(inertia) + excess, atol=1e-14, what="inertia about the centre of mass"
    )
    # the excess the statics' lumps have, by their public description
    seg, weight = dyn.segmented, dyn.beam.link_weights[0]
    assert_close(seg.lumped_inertia(0) - weight.inertia(), excess, atol=1e-15, what="excess")
    points = seg.mass_points(0)
    assert sum(p[2] for p in points) == pytest.approx(mass, rel=1e-14)
    if com[1]:  # the offset's share is small: measured 1.6e-6 (k = 4), 4e-7 (k = 16) of I_yy
        assert np.abs(excess[0]).max() < 1e-5 * inertia[1] / k


def test_the_rotary_inertia_changes_no_gravity_term(reference):
    # the dynamics' segmented model has the statics' masses: same gravity, same equilibria
    dyn = dynamics_of(reference, 4)
    statics = SegmentedBeams(reference.deflection_model, 4)
    eq = dyn.equilibrium(THETA_REF, 3.0)
    assert_close(eq.z, statics.equilibrium(THETA_REF, 3.0).z, atol=1e-15, what="equilibrium")
    assert np.abs(dyn.section_inertia).max() > 0


def test_a_placeholder_inertia_takes_the_rotary_inertia_from_the_section():
    mass = BEAM_MASS
    arm = sf.FlexibleArm.from_urdf(link_urdf(mass, (1e-9, 1e-9, 1e-9)))
    beam = sf.BeamModel(arm, STRIP, MATERIAL)
    spread = mass * L * L / 12
    with pytest.warns(DynamicsWarning) as record:
        dyn = SegmentedDynamics(beam, 4)
    assert len(record) == 1
    section = mass / STRIP.area * np.array([STRIP.iy + STRIP.iz, STRIP.iy, STRIP.iz])
    assert str(record[0].message) == (
        "link 'link1': its URDF inertia about the centre of mass (principal moments "
        f"{[1e-9, 1e-9, 1e-9]} kg·m²) is not larger than the spread of its mass along its "
        f"axis ({spread:.6g} kg·m² about the transverse axes), which leaves its "
        "cross-sections no rotary inertia; taking it from the beam section instead "
        f"(m/A·(Iy + Iz, Iy, Iz) = {np.round(section, 12).tolist()} kg·m²)"
    )
    assert_close(dyn.section_inertia[0], np.diag(section), atol=1e-20)


def test_the_reference_rig_sections_carry_their_box_rotary_inertia(reference):
    rig = ReferenceRig.from_json()
    dyn = dynamics_of(reference, 4)
    for i in range(2):
        m = rig.link_mass(i)
        h, w = rig.height, rig.width
        expected = m / 12 * np.diag([h * h + w * w, w * w, h * h])
        assert_close(dyn.section_inertia[i], expected, atol=1e-15)


def test_the_joint_space_inertia_of_the_segments_is_positive_definite(reference):
    # the unsegmented arm has massless bodies behind its virtual joints: singular
    arm_M = pin.crba(reference.model, reference.model.createData(), pin.neutral(reference.model))
    arm_M = np.triu(arm_M) + np.triu(arm_M, 1).T
    virtual = [
        reference.model.joints[reference.model.getJointId(j)].idx_v
        for j in ("link2_dx", "link2_dy", "link2_dphi")
    ]
    assert np.linalg.eigvalsh(arm_M[np.ix_(virtual, virtual)]).min() <= 1e-15
    for k in (1, 4, 8):
        dyn = dynamics_of(reference, k)
        q = dyn.equilibrium(THETA_REF).q
        zz = np.ix_(dyn.segmented.z_v, dyn.segmented.z_v)
        M = dyn.mass_matrix(q)[zz]
        d = np.sqrt(np.diag(M))
        scaled = M / np.outer(d, d)
        # measured: condition number of the diagonally scaled matrix 1.9e2 (k=1), 5.2e4 (k=4),
        # 6.5e5 (k=8)
        assert np.linalg.cond(scaled) < 1e7
        np.linalg.cholesky(M)


def test_the_static_equilibrium_is_an_equilibrium_of_the_dynamics(reference):
    dyn = dynamics_of(reference, 8)
    eq = dyn.equilibrium(THETA_REF, 3.0)
    model, data = dyn.model, dyn.data
    zv = dyn.segmented.z_v
    zero = np.zeros(model.nv)
    residual = pin.rnea(model, data, eq.q, zero, zero)[zv] + dyn.springs(eq.z)[0]
    scale = np.abs(dyn.springs(eq.z)[0]).max()
    assert np.abs(residual).max() < 1e-9 * scale


def test_the_tangent_stiffness_is_the_derivative_of_springs_and_gravity(reference):
    dyn = dynamics_of(reference, 4)
    eq = dyn.equilibrium(THETA_REF, 3.0)
    zv = dyn.segmented.z_v
    tv = np.array([dyn.model.joints[dyn.model.getJointId(n)].idx_v for n in reference.joint_names])
    rows = np.concatenate([tv, zv])

    def force(x):
        q = pin.integrate(dyn.model, eq.q, np.zeros(dyn.model.nv))
        dq = np.zeros(dyn.model.nv)
        dq[rows] = x
        q = pin.integrate(dyn.model, eq.q, dq)
        g = pin.computeGeneralizedGravity(dyn.model, dyn.data, q)[rows]
        g[2:] += dyn.springs(q[dyn.segmented.z_q])[0]
        return g

    numeric = numerical_jacobian(force, np.zeros(rows.size), eps=1e-7)
    K = dyn.tangent(eq.q, joints=True)
    assert_close(K, 0.5 * (numeric + numeric.T), atol=1e-6 * np.abs(K).max())


# ---------------------------------------------------------------------- modes
def bending_errors(k: int) -> np.ndarray:
    """(μ, mode) relative errors of the first three in-plane bending frequencies."""
    arm, beam = cantilever()
    dyn = SegmentedDynamics(beam, k)
    out = []
    for mu in MUS:
        result = dyn.modes(np.zeros(1), mu * BEAM_MASS, count=12)
        out.append(bending(result, 3) / cantilever_frequencies(mu) - 1)
    return np.array(out)


@pytest.fixture(scope="module")
def cantilever_errors() -> dict[int, np.ndarray]:
    return {k: bending_errors(k) for k in (8, 16, 32)}


def test_cantilever_with_tip_mass_matches_the_frequency_equation(cantilever_errors):
    # horizontal cantilever, gravity off; the strip's rotary inertia (h = 1 mm) shifts the
    # third frequency by about 1e-6 (Rayleigh beam), far below the discretisation error.
    # Measured at k = 16 (mu = 0, 0.5, 1, 5): mode 1 −0.025/−0.009/−0.005/−0.001 %,
    # mode 2 −0.18/−0.08/−0.07/−0.07 %, mode 3 −0.42/−0.26/−0.25/−0.24 %
    errors = cantilever_errors[16]
    assert np.abs(errors).max() < 0.01
    assert (errors < 0).all()  # the lumped masses' extra inertia lowers every frequency


def test_cantilever_frequencies_converge_as_the_square_of_the_segment_length(cantilever_errors):
    e8, e16, e32 = (np.abs(cantilever_errors[k]) for k in (8, 16, 32))
    orders = np.log2(np.stack([e8 / e16, e16 / e32]))
    # errors below 2e-5 at k = 32 (mode 1 with a tip mass) meet the rotary inertia's own
    # shift (Rayleigh beam, about 1e-6) and are left out
    mask = np.stack([e32, e32]) > 2e-5
    assert ((orders[mask] > 1.9) & (orders[mask] < 2.1)).all(), orders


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
    # a very stiff bar hanging from a joint on a torsional spring: the first mode is the
    # pendulum, ω² = (k_j + (m·L/2 + M·L)·g) / (I_c + m·L²/4 + M·L²) (the lumping adds
    # m·L²/(36·k²) to I_c, 2e-4 of the inertia at k = 16)
    section = sf.RectangularSection(width=0.05, height=0.05)
    arm, beam = cantilever(section, gravity=True)
    m = MATERIAL.density * section.area * L
    M, kj = 2.0, 50.0
    result = modes(arm, [-math.pi / 2], payload=M, count=2, segments=16, joint_stiffness=kj)
    inertia = box_inertia(m, section)[2] + m * L * L / 4 + M * L * L
    expected = math.sqrt((kj + (m * L / 2 + M * L) * G) / inertia) / (2 * math.pi)
    assert result.frequencies[0] == pytest.approx(expected, rel=2e-4)
    assert result.coordinates[0] == "joint1"
    assert abs(result.vectors[0, 0]) > 0  # the joint moves in it
    locked = modes(arm, [-math.pi / 2], payload=M, count=1, segments=16)
    assert locked.frequencies[0] > 20 * result.frequencies[0]


def spatial_modes(section, count: int, k: int = 16):
    arm, beam = cantilever(section, dofs="spatial")
    dyn = SegmentedDynamics(beam, k)
    result = dyn.modes(np.zeros(1), count=count)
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
    # the discrete rod: masses at the blocks, ω = 2c/h·sin((2n − 1)π/(4k)), i.e. −0.1 % and
    # −1 % for n = 1, 2 at k = 16
    for kind, expected in (("dpsi", torsion), ("dx", axial)):
        found = result.frequencies[shares[kind] > 0.99][:2]
        assert_close(found / expected - 1, np.zeros(2), atol=0.012, what=kind)
        assert (found < expected).all()
    twist = np.argmax(shares["dpsi"] > 0.99)
    assert np.abs(result.shapes["link1"][twist]).max() < 1e-9  # the centreline stays put
    assert np.abs(result.rotations["link1"][twist][:, 0]).max() == pytest.approx(1.0)


# ---------------------------------------------------------------------- simulation
END = np.radians([50.0, -20.0])


def quintic(duration: float):
    """θ(t) from THETA_REF to END along a quintic of the given duration, then held."""

    def theta(t: float) -> np.ndarray:
        s = min(max(t / duration, 0.0), 1.0)
        return THETA_REF + (END - THETA_REF) * (10 * s**3 - 15 * s**4 + 6 * s**5)

    return theta


def crossings(t: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Times of the upward zero crossings of y(t), by linear interpolation."""
    i = np.nonzero((y[:-1] < 0) & (y[1:] >= 0))[0]
    return t[i] - y[i] * (t[i + 1] - t[i]) / (y[i + 1] - y[i])


def vibration(reference, payload: float, **options) -> tuple[Simulation, np.ndarray, float]:
    """Free vibration from the undeformed arm: the run, the tip signal along mode 1, f1."""
    dyn = dynamics_of(reference, 4)
    first = dyn.modes(THETA_REF, payload, count=1)
    f1 = first.frequencies[0]
    sim = dyn.simulate(THETA_REF, options.pop("periods", 20) / f1, payload, **options)
    tip_eq = first.centreline["link2"][-1]
    direction = first.shapes["link2"][0, -1]
    return sim, (sim.tip - tip_eq) @ direction, f1


def test_undamped_vibration_conserves_energy(reference):
    # 100 periods of the first mode from the undeformed arm (all modes excited, the axial
    # ones at kHz included), default step (ω₁·dt = 0.11); relative to the vibration energy
    # E(0) − E(equilibrium). Measured: 3.3e-7 without payload, 7.2e-7 with 3 kg; at the
    # step of 0.4 % frequency error (ω₁·dt = 0.22): 4.7e-7 and 2.1e-6.
    dyn = dynamics_of(reference, 4)
    f1 = dyn.modes(THETA_REF, count=1).frequencies[0]
    sim = dyn.simulate(THETA_REF, 100 / f1)
    energy = sim.energy()
    eq = dyn.equilibrium(THETA_REF)
    rest = dyn.energy(THETA_REF, eq.z.ravel(), np.zeros(2), np.zeros(eq.z.size))
    vibration_energy = energy[0] - rest
    assert vibration_energy > 0
    assert np.abs(energy - energy[0]).max() < 1e-6 * vibration_energy


def test_free_vibration_has_the_frequency_of_the_first_mode(reference):
    sim, y, f1 = vibration(reference, 3.0)
    up = crossings(sim.time, y)
    f = (len(up) - 1) / (up[-1] - up[0])
    assert f == pytest.approx(f1, rel=5e-3)
    # the midpoint rule's own shift at the default step is −0.1 %: measured −0.11 %
    assert f / f1 - 1 == pytest.approx(-1e-3, abs=3e-4)


@pytest.mark.parametrize("damping", ["modal", "rayleigh"])
def test_damping_decays_the_first_mode_at_its_ratio(reference, damping):
    zeta = 0.02
    sim, y, f1 = vibration(reference, 3.0, damping_ratio=zeta, damping=damping, periods=10)
    peaks = [y[i] for i in range(1, len(y) - 1) if y[i - 1] < y[i] >= y[i + 1] and y[i] > 0]
    decrement = math.log(peaks[1] / peaks[-1]) / (len(peaks) - 2)
    assert decrement / math.sqrt(4 * math.pi**2 + decrement**2) == pytest.approx(zeta, rel=0.03)


def test_the_equilibrium_start_stays_at_rest(reference):
    dyn = dynamics_of(reference, 4)
    sim = dyn.simulate(THETA_REF, 0.1, 3.0, start="equilibrium")
    eq = dyn.equilibrium(THETA_REF, 3.0)
    assert np.abs(sim.z - eq.z.ravel()).max() < 1e-9 * np.abs(eq.z).max()
    assert_close(sim.deflection[-1], dyn.segmented.deflection(THETA_REF, 3.0), atol=1e-15)


def test_outputs_follow_the_arm(reference):
    dyn = dynamics_of(reference, 4)
    sim = simulate(reference, THETA_REF, 0.05, payload=3.0, segments=4)
    N = len(sim.time)
    assert sim.time[0] == 0.0 and sim.time[-1] == pytest.approx(0.05)
    assert sim.theta.shape == (N, 2) and sim.z.shape == (N, 24) and sim.tip.shape == (N, 3)
    assert sim.deflection.shape == (N, 2, 3)
    assert_close(sim.theta, np.tile(THETA_REF, (N, 1)), atol=0)
    assert_close(sim.z[0], np.zeros(24), atol=0)
    # the tip is where exact FK of the original arm with the deflection rows puts it
    for a in (0, N // 2, N - 1):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", sf.LinearizationWarning)
            T = reference.forward_kinematics(sim.theta[a], sim.deflection[a])
        assert_close(sim.tip[a], T[:3, 3], atol=1e-12, what=f"tip at sample {a}")
    assert sim.dynamics is dyn


def test_a_slow_move_reproduces_the_static_deflection(reference):
    dyn = dynamics_of(reference, 4)
    move = quintic(3.0)
    sim = dyn.simulate(move, 4.0, 3.0, damping_ratio=0.1, start="equilibrium")
    assert_close(sim.theta[-1], END, atol=1e-15)
    static = dyn.segmented.deflection(END, 3.0)
    # measured: 6e-11 at the end (1 s after the move), 3e-4 in the middle of the move
    assert np.abs(sim.deflection[-1] - static).max() < 1e-8 * np.abs(static).max()
    mid = np.argmin(np.abs(sim.time - 1.5))
    moving = dyn.segmented.deflection(sim.theta[mid], 3.0)
    assert np.abs(sim.deflection[mid] - moving).max() < 2e-3 * np.abs(moving).max()
    assert_close(sim.theta[mid], move(sim.time[mid]), atol=1e-15)


def test_a_motion_with_its_derivatives_gives_the_same_run(reference):
    dyn = dynamics_of(reference, 4)
    w = 2 * math.pi * 2.0

    def plain(t):
        return THETA_REF + 0.1 * np.sin(w * t)

    def exact(t):
        return (
            plain(t),
            0.1 * w * np.cos(w * t) * np.ones(2),
            -0.1 * w * w * np.sin(w * t) * np.ones(2),
        )

    a = dyn.simulate(plain, 0.2, 1.0)
    b = dyn.simulate(exact, 0.2, 1.0)
    assert_close(a.theta_dot, b.theta_dot, atol=1e-6)
    assert_close(a.z, b.z, atol=1e-6 * np.abs(b.z).max())  # central differences: 2e-7


def test_a_step_that_does_not_converge_is_halved_with_a_warning(reference):
    dyn = dynamics_of(reference, 4)
    # 1 rad at 10 Hz (63 rad/s): the iteration matrix has no centrifugal or Coriolis terms
    violent = 2 * math.pi * 10.0

    with pytest.warns(DynamicsWarning) as record:
        sim = dyn.simulate(lambda t: THETA_REF + np.sin(violent * t), 0.3, 3.0, dt=0.005)
    assert len(record) == 1
    assert re.fullmatch(
        r"the implicit step did not converge at t=[0-9.e-]+ s with dt=0\.005 s: "
        r"halving it where needed",
        str(record[0].message),
    )
    assert sim.dt == pytest.approx(0.005)
    assert np.isfinite(sim.z).all()


# ---------------------------------------------------------------------- bad input
@pytest.mark.parametrize("inertial, mass", [(False, 1.0), (True, 0.0)], ids=["none", "massless"])
def test_a_flexible_link_without_mass_is_refused(inertial, mass):
    arm = sf.FlexibleArm.from_urdf(link_urdf(mass, (1e-3, 1e-3, 1e-3), inertial=inertial))
    beam = sf.BeamModel(arm, STRIP, MATERIAL)
    with raises_exactly(
        sf.ParameterError,
        "flexible link 'link1' has no <inertial> with a mass > 0 in the URDF: its vibration "
        "needs its mass [kg] and inertia [kg·m²]",
    ):
        modes(beam, [0.0])


def test_an_arm_without_a_beam_model_is_refused():
    arm, beam = cantilever()
    arm.set_deflection_model(None)
    with raises_exactly(
        sf.InvalidOptionError,
        "no deflection model attached: call arm.set_deflection_model(sf.BeamModel(...)) first",
    ):
        modes(arm, [0.0])
    arm.set_deflection_model(lambda theta, payload: np.zeros((1, 3)))
    with raises_exactly(
        sf.InvalidOptionError,
        "vibration needs a BeamModel attached to the arm (sections and materials of the "
        f"links), got {arm.deflection_model!r}",
    ):
        simulate(arm, [0.0], 1.0)
    with raises_exactly(sf.InvalidOptionError, "expected a FlexibleArm or a BeamModel, got 42"):
        modes(42, [0.0])
    weightless = sf.BeamModel(arm, STRIP, MATERIAL, include_self_weight=False)
    with raises_exactly(
        sf.InvalidOptionError,
        "vibration needs the links' mass on their segments: build the BeamModel with "
        "include_self_weight=True",
    ):
        modes(weightless, [0.0])


@pytest.mark.parametrize(
    "options, message",
    [
        ({"duration": 0.0}, "duration must be a finite number > 0 [s], got 0.0"),
        ({"duration": -1}, "duration must be a finite number > 0 [s], got -1"),
        ({"duration": math.nan}, "duration must be a finite number > 0 [s], got nan"),
        ({"dt": 0.0}, "dt must be a finite number > 0 [s], got 0.0"),
        ({"dt": -1e-3}, "dt must be a finite number > 0 [s], got -0.001"),
        ({"damping_ratio": -0.1}, "damping_ratio must be a finite number >= 0 [-], got -0.1"),
        ({"damping_ratio": "x"}, "damping_ratio must be a finite number >= 0 [-], got 'x'"),
        ({"frequency_error": 0.5}, "frequency_error must be in (0, 0.1], got 0.5"),
        ({"tolerance": 0.1}, "tolerance must be in (0, 1e-3], got 0.1"),
        ({"accurate_modes": 0}, "accurate_modes must be an integer from 1 to 24, got 0"),
        ({"segments": 0}, "segments must be an integer >= 1, got 0"),
    ],
)
def test_bad_simulation_parameters_are_refused(reference, options, message):
    args = {"duration": 0.1, **options}
    duration = args.pop("duration")
    with raises_exactly(sf.ParameterError, message):
        simulate(reference, THETA_REF, duration, **{"segments": 4, **args})


def test_a_step_too_large_for_the_first_mode_is_refused(reference):
    dyn = dynamics_of(reference, 4)
    omega = 2 * math.pi * dyn.modes(THETA_REF, 3.0, count=1).frequencies[0]
    default = dyn.simulate(THETA_REF, 0.01, 3.0).dt
    # the midpoint rule's frequency is (2/dt)·atan(ω·dt/2): 0.1 % low at ω·dt = x
    x = brentq(lambda x: 1 - 2 / x * math.atan(x / 2) - 1e-3, 0.01, 1.0, xtol=1e-15)
    with raises_exactly(
        sf.ParameterError,
        f"dt=0.02 s is too large: the first mode ({omega / (2 * math.pi):.6g} Hz) needs "
        f"dt <= {0.5 * math.pi / omega:.6g} s (4 steps per period; the default step is "
        f"{x / omega:.6g} s)",
    ):
        dyn.simulate(THETA_REF, 1.0, 3.0, dt=0.02)
    assert default == pytest.approx(0.01 / math.ceil(0.01 * omega / x), rel=1e-12)


@pytest.mark.parametrize(
    "options, error, message",
    [
        (
            {"start": "rest"},
            sf.InvalidOptionError,
            "start must be 'undeformed' or 'equilibrium', got 'rest'",
        ),
        (
            {"damping": "viscous"},
            sf.InvalidOptionError,
            "damping must be 'modal' or 'rayleigh', got 'viscous'",
        ),
    ],
)
def test_bad_simulation_options_are_refused(reference, options, error, message):
    with raises_exactly(error, message):
        simulate(reference, THETA_REF, 0.1, segments=4, **options)


def test_a_bad_prescribed_motion_is_refused(reference):
    with raises_exactly(
        sf.ShapeError,
        "theta(t) must return an array of shape (2,) [rad] (or a tuple (theta, theta_dot, "
        "theta_ddot) of them), got [0.1] at t=0.0 s",
    ):
        simulate(reference, lambda t: [0.1], 0.1, segments=4)
    with raises_exactly(sf.NonFiniteError, "theta(t) returned [0.1, nan] at t=0.05 s"):
        simulate(reference, lambda t: [0.1, 0.2 if t < 0.05 else math.nan], 0.1, segments=4)
    with raises_exactly(
        sf.ShapeError,
        "theta must have shape (2,) [rad], one per joint of ('joint1', 'joint2'), got shape (3,)",
    ):
        simulate(reference, [0.1, 0.2, 0.3], 0.1, segments=4)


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
    with raises_exactly(sf.ParameterError, message):
        modes(reference, THETA_REF, segments=4, **options)


def test_joints_too_soft_to_hold_the_arm_are_refused():
    # an upright stiff bar on a weak joint spring topples: no stable equilibrium
    section = sf.RectangularSection(width=0.05, height=0.05)
    arm, beam = cantilever(section, gravity=True)
    with pytest.raises(
        sf.SingularityError, match=re.escape("is unstable with joint stiffness [1.0]")
    ):
        modes(arm, [math.pi / 2], count=1, segments=4, joint_stiffness=1.0)


def test_the_spatial_reference_arm_vibrates_in_its_plane_as_the_planar_one():
    planar = dynamics_of(sf.load_reference_arm("planar"), 4)
    spatial_arm = sf.load_reference_arm("spatial")
    spatial = dynamics_of(spatial_arm, 4)
    inplane = planar.modes(THETA_REF, 3.0, count=3).frequencies
    result = spatial.modes(THETA_REF, 3.0, count=8)
    shares = strain_shares(spatial, result)
    found = result.frequencies[shares["dy"] + shares["dphi"] + shares["dx"] > 0.99][:3]
    assert_close(found, inplane, atol=1e-9 * inplane.max())
    # out of the plane the bars are 40 mm wide against 46.31 mm high: lower frequencies
    out = result.frequencies[shares["dz"] + shares["dbeta"] + shares["dpsi"] > 0.99][:2]
    assert (out < inplane[:2]).all()
    # and the spatial springs conserve the energy too (30 periods from the undeformed arm)
    sim = spatial.simulate(THETA_REF, 30 / inplane[0], 3.0)
    energy = sim.energy()
    eq = spatial.equilibrium(THETA_REF, 3.0)
    rest = spatial.energy(THETA_REF, eq.z.ravel(), np.zeros(2), np.zeros(eq.z.size))
    assert np.abs(energy - energy[0]).max() < 2e-6 * (energy[0] - rest)  # measured 9e-7


def test_a_link_with_its_mass_beyond_its_ends_is_refused():
    arm = sf.FlexibleArm.from_urdf(link_urdf(1.0, (1e-3, 1e-1, 1e-1), com=(-0.1, 0.0, 0.0)))
    with raises_exactly(
        sf.ParameterError,
        "flexible link 'link1' has its centre of mass beyond its ends (its whole mass sits "
        "rigidly at one end): its segments carry no mass, so its vibration cannot be modelled",
    ):
        SegmentedDynamics(sf.BeamModel(arm, STRIP, MATERIAL), 4)
    arm = sf.FlexibleArm.from_urdf(link_urdf(1.0, (1e-3, 1e-1, 1e-1), com=(1.2, 0.0, 0.0)))
    with pytest.raises(sf.ParameterError, match="has its centre of mass beyond its ends"):
        SegmentedDynamics(sf.BeamModel(arm, STRIP, MATERIAL), 4)


def test_segments_without_rotary_inertia_are_refused(monkeypatch):
    # without the sections' rotary inertia the last segment is a point mass on three joints
    monkeypatch.setattr(SegmentedDynamics, "_section_inertia", lambda *args: np.zeros((3, 3)))
    arm, beam = cantilever()
    with raises_exactly(
        sf.SingularityError,
        "the joint-space inertia of the segments is singular (a segment without mass or "
        "rotary inertia): vibration cannot be modelled",
    ):
        SegmentedDynamics(beam, 4)
