"""Tests of semiflex_pin.dynamics.model: the mass and stiffness model of the segmented arm.

The references are computed here: the lumping's inertia excess by its stated rule, the
box inertia of the rig's sections, finite differences of the tangent stiffness.
"""

from __future__ import annotations

import gc
import weakref

import numpy as np
import pinocchio as pin
import pytest
from helpers import assert_close, numerical_jacobian, raises_exactly
from vibration_cases import (
    BEAM_MASS,
    MATERIAL,
    STRIP,
    THETA_REF,
    L,
    cantilever,
    link_urdf,
)

import semiflex_pin as sf
from semiflex_pin.deflection.lumping import moment_weights
from semiflex_pin.deflection.nonlinear import SegmentedBeams
from semiflex_pin.dynamics import (
    SegmentedDynamics,
    dynamics_of,
    modes,
    residual_vibration,
    simulate,
)
from semiflex_pin.dynamics.modal import natural_modes
from semiflex_pin.dynamics.model import KEPT_DYNAMICS
from semiflex_pin.exceptions import DynamicsWarning
from semiflex_pin.paper.rig import ReferenceRig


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
    # a centre of mass off the x-y plane: spatial blocks (a planar arm refuses it)
    dofs = "spatial" if com[2] else "planar"
    arm = sf.FlexibleArm.from_urdf(link_urdf(mass, inertia, com), dofs=dofs)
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
    statics = SegmentedBeams(reference.deflection_model.beams, 4)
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


@pytest.mark.parametrize(
    "build",
    [
        lambda arm, beam: SegmentedDynamics(beam, 4),
        lambda arm, beam: arm.simulate([0.3], 0.002, segments=4, dt=0.001),
        lambda arm, beam: residual_vibration(
            arm, [0.1], [0.3], 0.5, 0.0, shapers=(), settle=2.5, segments=2
        ),
    ],
    ids=["SegmentedDynamics", "arm.simulate", "residual_vibration"],
)
def test_the_placeholder_inertia_warning_points_at_the_caller(build):
    arm = sf.FlexibleArm.from_urdf(link_urdf(BEAM_MASS, (1e-9, 1e-9, 1e-9)))
    beam = sf.BeamModel(arm, STRIP, MATERIAL)
    arm.set_deflection_model(beam)
    with pytest.warns(DynamicsWarning) as record:
        build(arm, beam)
    assert [r.filename for r in record if r.category is DynamicsWarning] == [__file__]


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


# ---------------------------------------------------------------------- the cache
def test_the_dynamics_are_kept_per_arm_and_beam_model_object():
    arm, beam = cantilever()
    dyn = dynamics_of(arm, 2)
    assert dynamics_of(beam, 2) is dyn and dynamics_of(arm, 3) is not dyn
    # a new beam model (a stiffer strip) of the same arm gets its own dynamics, as built
    # directly, even where the freed model's id is given to the new one
    stiffer = sf.RectangularSection(width=0.02, height=2e-3)
    expected = natural_modes(SegmentedDynamics(sf.BeamModel(arm, stiffer, MATERIAL), 2), [0.0])
    old = natural_modes(dyn, [0.0]).frequencies
    del dyn, beam
    arm.set_deflection_model(sf.BeamModel(arm, stiffer, MATERIAL))
    found = dynamics_of(arm, 2)
    assert found.beam is arm.deflection_model
    assert np.array_equal(natural_modes(found, [0.0]).frequencies, expected.frequencies)
    assert not np.allclose(expected.frequencies, old)
    # the last KEPT_DYNAMICS are kept: the first is built anew after as many others
    first = arm.deflection_model
    others = [sf.BeamModel(arm, stiffer, MATERIAL) for _ in range(KEPT_DYNAMICS)]
    for other in others:
        dynamics_of(other, 2)
    assert dynamics_of(first, 2) is not found


def test_the_dynamics_keep_no_freed_arm_alive():
    # a module-level cache kept the last beam models (and their arms) alive
    arm, beam = cantilever()
    dynamics_of(arm, 2)
    gone = weakref.ref(beam), weakref.ref(arm)
    del arm, beam
    gc.collect()
    assert gone[0]() is None and gone[1]() is None
