"""Tests of semiflex_pin.core.engine: the project's own engine against Pinocchio's algorithms.

The engine without a Data (:class:`WorldEngine`) is checked algorithm by algorithm against
Pinocchio's own (:class:`PinocchioEngine`, the plain Pinocchio calls) on models small enough
for a Data: segmented models of the reference arm (planar) and ur5 (spatial), arms with
prismatic, unaligned and continuous joints, a side branch with a mimic joint, bodies fixed
along a link, payload bodies and external forces; its derivative also against finite
differences. Then the whole nonlinear statics and the modes through it against the same
through Pinocchio, the engine forced by the memory limit.
"""

from __future__ import annotations

import pickle
import warnings

import numpy as np
import pinocchio as pin
import pytest
from helpers import (
    PLANAR_URDF,
    SKEW_URDF,
    UR5_SECTIONS,
    motor_urdf,
    moving_branch_urdf,
    raises_exactly,
    ur5_arm,
)

import semiflex_pin as sf
from semiflex_pin import memory
from semiflex_pin.core.engine import (
    PinocchioEngine,
    WorldEngine,
    engine_kind,
    make_engine,
)
from semiflex_pin.deflection.nonlinear import SegmentedBeams
from semiflex_pin.dynamics.modal import natural_modes
from semiflex_pin.dynamics.model import SegmentedDynamics, dynamics_of
from semiflex_pin.paper.rig import REFERENCE_URDF, ReferenceRig, data_path

RIG = ReferenceRig.from_json()
ALU = sf.Material.aluminium()
REFERENCES = [pin.LOCAL, pin.WORLD, pin.LOCAL_WORLD_ALIGNED]


def rel(actual, expected) -> float:
    """Largest deviation relative to the largest entry of ``expected``."""
    actual, expected = np.asarray(actual, dtype=float), np.asarray(expected, dtype=float)
    assert actual.shape == expected.shape
    scale = float(np.abs(expected).max()) if expected.size else 0.0
    return float(np.abs(actual - expected).max() / scale) if scale else 0.0


def symmetric(M: np.ndarray) -> np.ndarray:
    """A matrix of which Pinocchio's CRBA fills the upper triangle, made whole."""
    return np.triu(M) + np.triu(M, 1).T


# ---------------------------------------------------------------------- the models
def continuous_reference():
    text = data_path(REFERENCE_URDF).read_text()
    return sf.FlexibleArm.from_urdf(
        text.replace('name="joint2" type="revolute"', 'name="joint2" type="continuous"')
    )


def segmented(name: str) -> pin.Model:
    """The segmented model of an arm (its bodies and a payload body on the tip's)."""
    if name == "rig":
        beam = RIG.beam_model(sf.load_reference_arm())
    elif name == "ur5":
        beam = sf.BeamModel(ur5_arm(), UR5_SECTIONS, ALU)
    elif name == "continuous":
        beam = RIG.beam_model(continuous_reference())
    elif name == "branch":  # a prismatic mimic joint on a side branch, spatial blocks
        arm = sf.FlexibleArm.from_urdf(
            moving_branch_urdf(False, True), tip_frame="tip", dofs="spatial"
        )
        beam = RIG.beam_model(arm)
    else:  # "motor": a body fixed on link1 (it rides on a segment)
        arm = sf.FlexibleArm.from_urdf(motor_urdf(0.3, 0.5), tip_frame="tip")
        beam = sf.BeamModel(arm, sf.RectangularSection(0.02, 0.01), ALU)
    seg = SegmentedBeams(beam.beams, 3)
    seg.set_payload(sf.Payload(2.0, com=(0.02, -0.01, 0.03), inertia=np.diag([1e-3, 2e-3, 3e-3])))
    return seg.model


def rigid(urdf: str) -> pin.Model:
    """An arm's (extended) model with a random body on every joint, the root's too."""
    model = pin.Model(sf.FlexibleArm.from_urdf(urdf, dofs="spatial").model)
    pin.seed(3)
    for j in range(model.njoints):
        model.inertias[j] = pin.Inertia.Random()
    model.gravity = pin.Motion(np.array([0.3, -2.0, -9.81, 0.0, 0.0, 0.0]))
    return model


MODELS = {
    "rig": lambda: segmented("rig"),
    "ur5": lambda: segmented("ur5"),
    "continuous": lambda: segmented("continuous"),
    "branch": lambda: segmented("branch"),
    "motor": lambda: segmented("motor"),
    "skew": lambda: rigid(SKEW_URDF),
    "planar-prismatic": lambda: rigid(PLANAR_URDF),
}


@pytest.fixture(scope="module", params=sorted(MODELS))
def engines(request):
    model = MODELS[request.param]()
    return PinocchioEngine(model), WorldEngine(model)


def configuration(model: pin.Model, rng: np.random.Generator) -> np.ndarray:
    """A random configuration (continuous joints on their circle)."""
    return pin.integrate(model, pin.neutral(model), rng.uniform(-1.0, 1.0, model.nv))


def forces(model: pin.Model, rng: np.random.Generator) -> list[pin.Force]:
    return [pin.Force(rng.normal(size=3) * 20.0, rng.normal(size=3) * 3.0) for _ in model.joints]


# ---------------------------------------------------------------------- algorithm by algorithm
def test_the_placements_are_pinocchios(engines):
    ref, own = engines
    model = ref.model
    rng = np.random.default_rng(1)
    for _ in range(3):
        q = configuration(model, rng)
        ref.kinematics(q)
        own.kinematics(q)
        for j in range(model.njoints):
            assert rel(own.joint_rotation(j), ref.joint_rotation(j)) < 1e-12
        frames = range(len(model.frames))
        for a, b in zip(own.frame_placements(frames), ref.frame_placements(frames)):
            assert rel(a.homogeneous, b.homogeneous) < 1e-12
        assert rel(own.frame_placement(2).homogeneous, ref.frame_placement(2).homogeneous) < 1e-12


def test_the_jacobians_are_pinocchios(engines):
    ref, own = engines
    model = ref.model
    q = configuration(model, np.random.default_rng(2))
    ref.jacobians(q)
    own.jacobians(q)
    frames = list(range(len(model.frames)))
    for reference in REFERENCES:
        for j in range(model.njoints):
            expected = ref.joint_jacobian(j, reference)
            assert rel(own.joint_jacobian(j, reference), expected) < 1e-12, (j, reference)
        expected = ref.frame_jacobians(frames, reference)
        assert rel(own.frame_jacobians(frames, reference), expected) < 1e-12
        assert rel(own.frame_jacobian(3, reference), ref.frame_jacobian(3, reference)) < 1e-12


def test_the_static_torque_and_its_derivatives_are_pinocchios(engines):
    ref, own = engines
    model = ref.model
    rng = np.random.default_rng(3)
    for _ in range(2):
        q = configuration(model, rng)
        g, dg = (np.array(x) for x in ref.gravity_derivatives(q))
        g_own, dg_own = own.gravity_derivatives(q)
        assert rel(g_own, g) < 1e-12 and rel(dg_own, dg) < 1e-12
        fext = forces(model, rng)
        tau, dtau = (np.array(x) for x in ref.static_torque_derivatives(q, fext))
        tau_own, dtau_own = own.static_torque_derivatives(q, fext)
        assert rel(tau_own, tau) < 1e-12 and rel(dtau_own, dtau) < 1e-12


def test_the_static_torque_derivative_is_its_finite_difference(engines):
    # the forces follow their joints' frames: τ(q) at fixed local forces
    _, own = engines
    model = own.model
    rng = np.random.default_rng(4)
    q = configuration(model, rng)
    fext = forces(model, rng)
    eps = 1e-6
    numeric = np.zeros((model.nv, model.nv))
    for c in range(model.nv):
        step = np.zeros(model.nv)
        step[c] = eps
        up = own.static_torque_derivatives(pin.integrate(model, q, step), fext)[0].copy()
        down = own.static_torque_derivatives(pin.integrate(model, q, -step), fext)[0].copy()
        numeric[:, c] = (up - down) / (2 * eps)
    assert rel(own.static_torque_derivatives(q, fext)[1], numeric) < 1e-7


def test_the_mass_matrix_inverse_dynamics_and_energies_are_pinocchios(engines):
    ref, own = engines
    model = ref.model
    rng = np.random.default_rng(5)
    q = configuration(model, rng)
    v, a = rng.normal(size=model.nv), rng.normal(size=model.nv)
    M = own.mass_matrix(q)
    assert np.array_equal(M, M.T)
    assert rel(M, symmetric(ref.mass_matrix(q))) < 1e-12
    assert rel(own.rnea(q, v, a), ref.rnea(q, v, a)) < 1e-12
    fext = forces(model, rng)
    assert rel(own.rnea(q, v, a, fext), ref.rnea(q, v, a, fext)) < 1e-12
    assert rel(own.kinetic_energy(q, v), ref.kinetic_energy(q, v)) < 1e-12
    assert rel(own.potential_energy(q), ref.potential_energy(q)) < 1e-12
    assert own.kinetic_energy(q, v) == pytest.approx(0.5 * v @ M @ v, rel=1e-12)


def test_a_new_body_reaches_the_engine(engines):
    ref, own = engines
    model = ref.model
    q = configuration(model, np.random.default_rng(6))
    j = model.njoints - 1
    before = model.inertias[j].copy()
    try:
        own.set_inertia(j, before + pin.Inertia(3.0, np.array([0.1, 0.2, 0.0]), np.eye(3)))
        assert rel(own.gravity_derivatives(q)[1], np.array(ref.gravity_derivatives(q)[1])) < 1e-12
        assert rel(own.mass_matrix(q), symmetric(ref.mass_matrix(q))) < 1e-12
    finally:
        own.set_inertia(j, before)


# ---------------------------------------------------------------------- choice and refusals
def test_the_engine_is_chosen_by_the_size_of_a_data(monkeypatch):
    assert engine_kind(126) == "pinocchio" and engine_kind(127) == "world"
    arm = sf.load_reference_arm()
    beam = RIG.beam_model(arm)
    assert isinstance(SegmentedBeams(beam.beams, 16).engine, PinocchioEngine)  # nv = 98
    big = SegmentedBeams(beam.beams, 32)  # nv = 194: a Data of 230 MiB
    assert isinstance(big.engine, WorldEngine) and big.data is None
    assert isinstance(SegmentedBeams(beam.beams, 32, engine="pinocchio").engine, PinocchioEngine)
    monkeypatch.setattr(memory, "PINOCCHIO_DATA_LIMIT", 0.0)
    assert isinstance(SegmentedBeams(beam.beams, 2).engine, WorldEngine)
    with raises_exactly(
        sf.InvalidOptionError,
        "engine must be one of ['pinocchio', 'world'] or None (chosen by size), got 'numpy'",
    ):
        make_engine(beam.arm.model, "numpy")


def test_a_joint_it_does_not_model_is_refused():
    model = pin.Model()
    model.addJoint(0, pin.JointModelSpherical(), pin.SE3.Identity(), "ball")
    with raises_exactly(
        sf.UnsupportedJointError,
        "joint 'ball' (JointModelSpherical) is not a 1-DOF revolute or prismatic "
        "joint: the engine without a pinocchio Data does not model it",
    ):
        WorldEngine(model)
    model = pin.Model()
    model.addJoint(0, pin.JointModelHZ(0.1), pin.SE3.Identity(), "screw")
    with raises_exactly(
        sf.UnsupportedJointError,
        "joint 'screw' (JointModelHZ) is not a revolute or prismatic joint about one fixed "
        "axis through its origin: the engine without a pinocchio Data does not model it",
    ):
        WorldEngine(model)
    mimic = sf.FlexibleArm.from_urdf(moving_branch_urdf(False), tip_frame="tip").model
    with raises_exactly(
        sf.UnsupportedJointError,
        "joint 'side_cam' (JointModelMimic) is not a 1-DOF revolute or prismatic joint: the "
        "engine without a pinocchio Data does not model it",
    ):
        WorldEngine(mimic)


def test_the_gravity_must_not_turn():
    model = rigid(PLANAR_URDF)
    model.gravity = pin.Motion(np.array([0.0, 0.0, -9.81, 0.0, 0.0, 1.0]))
    with raises_exactly(
        sf.InvalidOptionError,
        "model.gravity must have no angular part, got [ 0.    0.   -9.81  0.    0.    1.  ]",
    ):
        WorldEngine(model).gravity_derivatives(pin.neutral(model))


# ---------------------------------------------------------------------- the whole statics
def own_engine(monkeypatch):
    monkeypatch.setattr(memory, "PINOCCHIO_DATA_LIMIT", 0.0)


def beams(monkeypatch, build):
    """The same beam model built with Pinocchio's engine, then with the own one."""
    ref = build()
    own_engine(monkeypatch)
    own = build()
    assert isinstance(ref.segmented.engine, PinocchioEngine)
    assert isinstance(own.segmented.engine, WorldEngine)
    return ref, own


def rig_beam():
    arm = sf.load_reference_arm()
    beam = RIG.beam_model(arm, nonlinear=True, segments=4)
    arm.set_deflection_model(beam)
    return beam


def rig_compliant_beam():
    arm = sf.load_reference_arm()
    beam = RIG.beam_model(arm, nonlinear=True, segments=3)
    return sf.BeamModel(
        arm,
        beam.sections,
        beam.materials,
        nonlinear=True,
        segments=3,
        joint_stiffness={"joint1": 4000.0},
    )


def ur5_beam():
    arm = ur5_arm()
    beam = sf.NonlinearBeamModel(arm, UR5_SECTIONS, ALU, segments=2)
    arm.set_deflection_model(beam)
    return beam


def branch_beam():
    arm = sf.FlexibleArm.from_urdf(moving_branch_urdf(False, True), tip_frame="tip", dofs="spatial")
    return RIG.beam_model(arm, nonlinear=True, segments=3)


LOADS = {
    "rig": [
        sf.Wrench("tip", (3.0, 0.0, -20.0)),  # the plane of the rig: the world's x-z
        sf.Wrench("tip", (1.0, 2.0, 0.0), expressed="local"),
    ],
    "ur5": [
        sf.Wrench("tool0", (10.0, -5.0, 20.0), (1.0, 0.0, -2.0)),
        sf.Wrench("tool0", (0.0, 8.0, 0.0), expressed="local"),
    ],
}


@pytest.mark.parametrize(
    ("build", "theta", "loads"),
    [
        (rig_beam, [0.35, 0.52], "rig"),
        (rig_compliant_beam, [0.35, -1.1], "rig"),
        (ur5_beam, [0.3, -0.9, 1.2, -0.4, 0.5, 0.2], "ur5"),
        (branch_beam, [0.2, 0.7], None),
    ],
    ids=["rig", "compliant-joint", "ur5", "mimic-branch"],
)
def test_the_nonlinear_statics_are_pinocchios_through_the_own_engine(
    monkeypatch, build, theta, loads
):
    ref, own = beams(monkeypatch, build)
    theta = np.array(theta)
    payload = sf.Payload(3.0, com=(0.01, 0.0, 0.02), inertia=np.diag([1e-3, 1e-3, 2e-3]))
    if ref.arm.dofs == "planar":
        payload = 3.0
    wrenches = LOADS[loads] if loads else []
    for args in ((theta, payload), (theta, payload, wrenches)):
        assert rel(own(*args), ref(*args)) < 1e-10
        assert rel(own.jacobian(*args), ref.jacobian(*args)) < 1e-10
        assert rel(own.joint_deflection(*args), ref.joint_deflection(*args)) < 1e-10
        a, b = own.segmented.shape(*args), ref.segmented.shape(*args)
        for link in a:
            assert rel(a[link], b[link]) < 1e-10
    if ref.segmented.compliant.size:
        assert rel(own.joint_jacobian(theta, payload), ref.joint_jacobian(theta, payload)) < 1e-10


@pytest.mark.parametrize(
    ("build", "theta"),
    [(rig_beam, [0.35, 0.52]), (ur5_beam, [0.3, -0.9, 1.2, -0.4, 0.5, 0.2])],
    ids=["rig", "ur5"],
)
def test_the_modes_are_pinocchios_through_the_own_engine(monkeypatch, build, theta):
    ref, own = beams(monkeypatch, build)
    with warnings.catch_warnings():  # ur5's URDF inertias: the sections' from the beam
        warnings.simplefilter("ignore", sf.DynamicsWarning)
        a = natural_modes(SegmentedDynamics(own, own.segments), theta, 2.0, count=3)
        b = natural_modes(SegmentedDynamics(ref, ref.segments), theta, 2.0, count=3)
    assert rel(a.frequencies, b.frequencies) < 1e-10
    assert rel(a.vectors, b.vectors) < 1e-8  # eigenvectors: less well conditioned
    for link in a.shapes:
        assert rel(a.centreline[link], b.centreline[link]) < 1e-10


def test_a_simulation_is_pinocchios_through_the_own_engine(monkeypatch):
    ref, own = beams(monkeypatch, rig_beam)
    theta = np.radians([20.0, 30.0])
    runs = [
        sf.simulate(beam, theta, 0.02, payload=1.0, segments=4, start="undeformed")
        for beam in (ref, own)
    ]
    assert rel(runs[1].z, runs[0].z) < 1e-9 and rel(runs[1].tip, runs[0].tip) < 1e-12


# ---------------------------------------------------------------------- one model, pickles
def test_the_dynamics_share_the_beam_models_segmented_model():
    beam = rig_beam()
    seg = beam.segmented
    theta = np.radians([20.0, 30.0])
    before = beam(theta, 3.0), beam.jacobian(theta, 3.0)
    dyn = dynamics_of(beam.arm)
    assert dyn.segmented is seg and dyn.engine is seg.engine and dyn.model is seg.model
    assert np.abs(seg.section_inertia).max() > 0  # the sections' rotary inertia, for the modes
    assert np.array_equal(before[0], beam(theta, 3.0))  # the equilibria: the same bits
    assert np.array_equal(before[1], beam.jacobian(theta, 3.0))
    other = dynamics_of(beam.arm, segments=5)  # another k: a model of its own
    assert other.segmented is not seg and other.segmented.segments == 5


def test_a_solver_on_the_own_engine_pickles(monkeypatch):
    own_engine(monkeypatch)
    seg = rig_beam().segmented
    copy = pickle.loads(pickle.dumps(seg))
    assert isinstance(copy.engine, WorldEngine) and copy.engine.model is copy.model
    thetas, payloads = np.radians([[20.0, 30.0], [-60.0, 10.0]]), np.array([3.0, 1.0])
    gravity = sf.load_reference_arm().model.gravity.linear
    for kind in ("rows", "jacobian"):
        assert np.array_equal(
            copy.solve_many(kind, thetas, payloads, gravity),
            seg.solve_many(kind, thetas, payloads, gravity),
        )
