import numpy as np
import pytest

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
