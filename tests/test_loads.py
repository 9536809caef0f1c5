import numpy as np
import pytest
from helpers import OUT, OUT_OF_PLANE, THETA, WORLD

import semiflex_pin as sf
from semiflex_pin.core.loads import as_payload, bind_wrenches


def test_payload_is_a_checked_rigid_body():
    p = sf.Payload(2.0, com=(0.0, 0.0, 0.1), inertia=np.diag([0.01, 0.01, 0.004]))
    assert p.mass == 2.0
    np.testing.assert_array_equal(p.first_moment, [0.0, 0.0, 0.2])
    assert not p.is_point and sf.Payload(2.0).is_point
    assert p == sf.Payload(2.0, com=[0, 0, 0.1], inertia=np.diag([0.01, 0.01, 0.004]))
    assert hash(p) == hash(sf.Payload(2.0, com=[0, 0, 0.1], inertia=np.diag([0.01, 0.01, 0.004])))
    assert repr(sf.Payload(1.5)) == "Payload(1.5)"
    with pytest.raises(ValueError):
        p.com[0] = 1.0  # read-only


@pytest.mark.parametrize(
    ("kwargs", "error", "message"),
    [
        ({"mass": -1.0}, sf.ParameterError, "payload must be >= 0 kg, got -1.0"),
        ({"mass": True}, sf.ShapeError, "payload mass must be a single number [kg], got True"),
        ({"mass": "2"}, sf.ShapeError, "payload mass must be a single number [kg], got '2'"),
        (
            {"mass": 1.0, "com": (0, 0)},
            sf.ShapeError,
            "payload com must have shape (3,) [m], got shape (2,)",
        ),
        (
            {"mass": 1.0, "inertia": [[1, 0.5, 0], [0, 1, 0], [0, 0, 1]]},
            sf.ParameterError,
            "payload inertia must be symmetric, got [[1.0, 0.5, 0.0], [0.0, 1.0, 0.0], "
            "[0.0, 0.0, 1.0]] (|I - Iᵀ| = 0.5 kg·m²)",
        ),
        (
            {"mass": 1.0, "inertia": np.diag([1.0, 1.0, -0.5])},
            sf.ParameterError,
            "payload inertia must be positive semi-definite, got [[1.0, 0.0, 0.0], "
            "[0.0, 1.0, 0.0], [0.0, 0.0, -0.5]] (principal moments [-0.5, 1.0, 1.0] kg·m²)",
        ),
        (
            {"mass": 1.0, "inertia": np.diag([1.0, 1.0, 3.0])},
            sf.ParameterError,
            "payload inertia breaks the triangle inequality of a rigid body: principal "
            "moments [1.0, 1.0, 3.0] kg·m², and 1 + 1 < 3",
        ),
    ],
)
def test_bad_payloads_are_named(kwargs, error, message):
    with pytest.raises(error) as info:
        sf.Payload(**kwargs)
    assert str(info.value) == message


def test_a_mass_is_a_point_payload():
    assert as_payload(3.0) == sf.Payload(3.0)
    p = sf.Payload(1.0, com=(0.1, 0, 0))
    assert as_payload(p) is p
    with pytest.raises(sf.ShapeError) as info:
        as_payload(False)
    assert str(info.value) == "payload must be a mass [kg] or a Payload, got False"


def test_wrench_rows_broadcast_and_are_checked():
    w = sf.Wrench("tool0", force=np.ones((4, 3)), torque=(0, 0, 1), expressed="local")
    assert w.count == 4 and w.torque.shape == (4, 3)
    assert w.row(2) == sf.Wrench("tool0", (1, 1, 1), (0, 0, 1), "local")
    assert sf.Wrench("tool0").count is None
    assert repr(w) == "Wrench('tool0', force=<4 rows>, torque=<4 rows>, expressed='local')"
    with pytest.raises(sf.ParameterError) as info:
        sf.Wrench("tool0", expressed="base")
    assert str(info.value) == "wrench expressed must be one of 'world', 'local', got 'base'"
    with pytest.raises(sf.NonFiniteError) as info:
        sf.Wrench("tool0", force=(1, 2, np.inf))
    assert str(info.value) == (
        "wrench force at 'tool0' must be finite, got inf at index 2: [1.0, 2.0, inf]"
    )
    with pytest.raises(sf.ShapeError) as info:
        sf.Wrench("tool0", force=np.ones((4, 3)), torque=np.ones((3, 3)))
    assert str(info.value) == (
        "wrench at 'tool0': force has 4 rows and torque 3; give one row per configuration "
        "to both, or (3,) to one of them"
    )
    with pytest.raises(sf.ShapeError):
        sf.Wrench("tool0", force=(1j, 0, 0))


def test_wrenches_bind_to_frames_by_name():
    arm = sf.load_reference_arm()
    (bound,) = bind_wrenches(arm, [sf.Wrench("tip", force=(0, 0, -50))])
    assert bound.frame_id == arm.frame_id("tip") and not bound.local
    assert bind_wrenches(arm, None) == ()
    with pytest.raises(sf.UnknownNameError) as info:
        bind_wrenches(arm, [sf.Wrench("tpi")])
    assert str(info.value).startswith(
        "wrench frame 'tpi' is not a frame of the arm (the closest: 'tip'"
    )
    with pytest.raises(sf.ShapeError) as info:
        bind_wrenches(arm, [sf.Wrench("tip", force=np.ones((2, 3)))])
    assert "but this call takes one configuration" in str(info.value)
    with pytest.raises(sf.ShapeError) as info:
        bind_wrenches(arm, [sf.Wrench("tip", force=np.ones((2, 3)))], count=3)
    assert str(info.value).endswith("has 2 rows, but the batch has 3 configurations")
    with pytest.raises(sf.ParameterError) as info:
        bind_wrenches(arm, [(0, 0, 1)])
    assert str(info.value) == "loads[0] must be an sf.Wrench, got (0, 0, 1)"


# ---------------------------------------------------------------------- planar arms


def _calls(arm: sf.FlexibleArm, payload, loads) -> dict:
    """Every call of an arm that takes loads, single and batch, at THETA."""
    thetas = np.stack([THETA, -THETA])
    batch_payload = payload if isinstance(payload, sf.Payload) else [payload, payload]
    return {
        "deflection": lambda: arm.deflection(THETA, payload, loads=loads),
        "joint_deflection": lambda: arm.joint_deflection(THETA, payload, loads=loads),
        "tip_position": lambda: arm.tip_position(THETA, payload, loads=loads),
        "deflection_batch": lambda: arm.deflection_batch(thetas, batch_payload, loads=loads),
        "tip_position_batch": lambda: arm.tip_position_batch(thetas, batch_payload, loads=loads),
        "jacobian": lambda: arm.deflection_model.jacobian(THETA, payload, loads),
        "total_jacobian": lambda: arm.total_jacobian(THETA, payload, loads=loads),
    }


def _planar(nonlinear: bool) -> sf.FlexibleArm:
    arm = sf.load_reference_arm()
    beam = arm.deflection_model
    arm.set_deflection_model(
        sf.BeamModel(arm, beam.sections, beam.materials, nonlinear=nonlinear, joint_stiffness=2e4)
    )
    return arm


@pytest.fixture(scope="module", params=[False, True], ids=["linear", "nonlinear"])
def planar(request) -> sf.FlexibleArm:
    return _planar(request.param)


@pytest.mark.parametrize("case", list(OUT_OF_PLANE))
def test_a_planar_arm_refuses_loads_out_of_its_plane(planar, case):
    payload, loads, message = OUT_OF_PLANE[case]
    for name, call in _calls(planar, payload, loads).items():
        with pytest.raises(sf.OutOfPlaneError) as info:
            call()
        assert str(info.value) == message, name
    assert issubclass(sf.OutOfPlaneError, sf.ParameterError)


def test_a_planar_arm_refuses_gravity_along_its_normal(planar):
    before = planar.model.gravity.linear.copy()
    try:
        for gravity, along in (([0.0, -9.81, 0.0], "9.81"), ([0.0, 0.5, -9.8], "-0.5")):
            planar.model.gravity.linear = np.array(gravity)
            shown = f"({gravity[0]:g}, {gravity[1]:g}, {gravity[2]:g})"
            message = (
                f"gravity {shown} m/s² (arm.model.gravity.linear) {WORLD}: it has {along} "
                f"m/s² along the normal, {OUT}"
            )
            for name, call in _calls(planar, 1.0, []).items():
                with pytest.raises(sf.OutOfPlaneError) as info:
                    call()
                assert str(info.value) == message, name
    finally:
        planar.model.gravity.linear = before
    planar.deflection(THETA, 1.0)  # the arm is left as it was


def test_a_batch_checks_every_row_of_a_wrench(planar):
    thetas = np.stack([THETA, -THETA, THETA])
    forces = np.array([[0.0, 0.0, -10.0], [0.0, 0.0, -20.0], [0.0, 3.0, -30.0]])
    rows = sf.Wrench("tip", forces)
    with pytest.raises(sf.OutOfPlaneError) as info:
        planar.deflection_batch(thetas, 1.0, loads=[rows])
    assert str(info.value) == (
        f"{rows!r} (row 2) {WORLD}: its force has -3 N along the normal, {OUT}"
    )
    with pytest.raises(sf.OutOfPlaneError):
        planar.tip_position_batch(thetas, 1.0, loads=[rows])
    with pytest.raises(sf.OutOfPlaneError):
        planar.deflection_model.batch_jacobian(thetas, 1.0, loads=[rows])
    planar.deflection_batch(thetas[:2], 1.0, loads=[sf.Wrench("tip", forces[:2])])


def test_in_plane_loads_and_round_off_are_taken(planar):
    # in the plane: accepted; the round-off of loads computed in float32 (two roundings of
    # its epsilon, 1.2e-7 of the load, off the plane) too, and the rows do not see it
    push = sf.Wrench("tip", (3.0, 0.0, -50.0), (0.0, 2.0, 0.0))
    body = sf.Payload(1.0, com=(0.05, 0.02, 0.0), inertia=np.diag([1e-3, 2e-3, 3e-3]))
    tilt = 2 * np.finfo(np.float32).eps  # 1.2e-7
    rough = sf.Wrench("tip", (3.0, 50.0 * float(tilt), -50.0), (2.0 * float(tilt), 2.0, 0.0))
    rough_body = sf.Payload(1.0, com=(0.05, 0.02, 0.1 * float(tilt)), inertia=body.inertia)
    exact = planar.deflection(THETA, body, loads=[push])
    assert np.abs(exact).max() > 1e-5
    np.testing.assert_allclose(
        planar.deflection(THETA, rough_body, loads=[rough]), exact, rtol=1e-6, atol=0
    )
    planar.model.gravity.linear = np.array([0.0, 9.81 * float(tilt), -9.81])
    try:
        np.testing.assert_allclose(
            planar.deflection(THETA, body, loads=[push]), exact, rtol=1e-6, atol=0
        )
    finally:
        planar.model.gravity.linear = np.array([0.0, 0.0, -9.81])


def test_a_spatial_arm_takes_loads_out_of_the_plane():
    arm = sf.load_reference_arm("spatial")
    assert arm.load_plane is None
    for payload, loads, _ in OUT_OF_PLANE.values():
        assert np.abs(arm.deflection(THETA, payload, loads=loads)[:, 2:5]).max() > 0


def test_gravity_along_the_normal_of_a_massless_planar_arm_loads_nothing():
    # a horizontal planar arm with no mass on its links and no payload: nothing to drop
    urdf = sf.urdf_from_dh([[0.0, 0.0, 0.6, 0.0]])
    arm = sf.FlexibleArm.from_urdf(urdf)
    beam = sf.BeamModel(arm, sf.RectangularSection(0.02, 0.002), sf.Material.steel())
    assert arm.load_plane is not None and arm.load_plane.mass == 0.0
    assert arm.model.gravity.linear.tolist() == [0.0, 0.0, -9.81]  # along the normal
    assert np.abs(beam([0.3], 0.0, [sf.Wrench("tip", (0.0, -0.05, 0.0))])).max() > 0
    with pytest.raises(sf.OutOfPlaneError, match="it has -9.81 m/s² along the normal"):
        beam([0.3], 0.1)


def test_tip_position_follows_the_joints_of_the_model_attached_now():
    """The dispatch on compliant joints is kept per model: a model swapped in is asked anew."""
    arm = sf.load_reference_arm()
    rigid = arm.deflection_model
    springs = sf.BeamModel(arm, rigid.sections, rigid.materials, joint_stiffness=2e4)
    tip = arm.tip_position(THETA, 1.0)
    np.testing.assert_array_equal(
        tip, arm.forward_kinematics(THETA, arm.deflection(THETA, 1.0))[:3, 3]
    )
    for model, joints in ((springs, True), (rigid, False), (springs, True)):
        arm.deflection_model = model  # not through set_deflection_model: read at each call
        eps, dtheta = model.deformation(THETA, 1.0)
        expected = arm.forward_kinematics(THETA, eps, joint_deflection=dtheta if joints else None)
        np.testing.assert_array_equal(arm.tip_position(THETA, 1.0), expected[:3, 3])
        assert np.any(dtheta != 0.0) == joints
