"""Tests of semiflex_pin.batch: vectorised kinematics equal to the single-configuration calls."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from helpers import (
    REFERENCE_URDF,
    assert_close,
    independent_linearised,
    raises_exactly,
    random_inputs,
    ur5_arm,
)

import semiflex_pin as sf
from semiflex_pin.kinematics import batch
from semiflex_pin.paper.rig import ReferenceRig

RNG = np.random.default_rng(6)

#: Agreement promised by the batch functions: per configuration, the largest deviation
#: from the single call is at most 1e-15 times the largest magnitude of the single result.
REL = 1e-15


def assert_rows_equal(actual: np.ndarray, expected: np.ndarray, what: str = "") -> None:
    assert actual.shape == expected.shape, f"{what}: shape {actual.shape} != {expected.shape}"
    n = expected.shape[0]
    dev = np.abs(actual - expected).reshape(n, -1).max(axis=1)
    scale = np.abs(expected).reshape(n, -1).max(axis=1)
    worst = float((dev / np.where(scale > 0, scale, 1.0)).max()) if n else 0.0
    assert (dev <= REL * scale).all(), f"{what}: relative deviation {worst:.3e} > {REL}"


def singles(arm, thetas, deflections, linearized=False, frame=None):
    return np.array(
        [
            arm.forward_kinematics(t, e, linearized=linearized, frame=frame)
            for t, e in zip(thetas, deflections)
        ]
    )


@pytest.fixture(scope="module")
def ur5() -> sf.FlexibleArm:
    return ur5_arm()


# ---------------------------------------------------------------- forward kinematics
@pytest.mark.parametrize("linearized", [False, True])
@pytest.mark.parametrize("name", ["arm", "spatial_arm", "ur5", "skew", "flat"])
def test_fk_batch_equals_single(request, name, linearized):
    arm = request.getfixturevalue(name)
    thetas, deflections = random_inputs(RNG, arm)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", sf.LinearizationWarning)
        expected = singles(arm, thetas, deflections, linearized)
    got = arm.forward_kinematics_batch(thetas, deflections, linearized=linearized)
    assert_rows_equal(got, expected, f"{name} linearized={linearized}")


@pytest.mark.parametrize("linearized", [False, True])
@pytest.mark.parametrize("frame", ["link1_actual", "link2_ideal", "link2_dy_link"])
def test_fk_batch_of_another_frame(arm, spatial_arm, frame, linearized):
    for a in (arm, spatial_arm):
        thetas, deflections = random_inputs(RNG, a, 20)
        expected = singles(a, thetas, deflections, linearized, frame)
        got = a.forward_kinematics_batch(thetas, deflections, linearized=linearized, frame=frame)
        assert_rows_equal(got, expected, frame)


@pytest.mark.parametrize("name", ["arm", "spatial_arm", "ur5"])
def test_linearised_batch_equals_an_independent_product(request, name):
    arm = request.getfixturevalue(name)
    thetas, deflections = random_inputs(RNG, arm, 30)
    got = arm.forward_kinematics_batch(thetas, deflections, linearized=True)
    for T, theta, eps in zip(got, thetas, deflections):
        assert_close(T, independent_linearised(arm, theta, eps), atol=1e-14)


def test_exact_batch_equals_the_closed_form_eq_53_54(arm):
    from semiflex_pin.paper import closed_forms as cf

    # inputs of its own (not the module's RNG, whose draws depend on the tests run before);
    # the chain and the closed form round differently: over 300 draws of 200 the poses
    # differ by up to 1.3e-15 m (6 ulps of the 0.9 m reach), the linearised tips by 2.2e-16
    thetas, deflections = random_inputs(np.random.default_rng(53), arm, 200)
    got = arm.forward_kinematics_batch(thetas, deflections)
    assert_close(got, cf.planar_two_link_pose(thetas, deflections, [0.5, 0.4]), atol=4e-15)
    lin = arm.forward_kinematics_batch(thetas, deflections, linearized=True)
    expected = cf.planar_two_link_position_linearized(thetas, deflections, [0.5, 0.4])
    assert_close(lin[:, :2, 3], expected, atol=1e-15)


def test_no_deflection_is_the_rigid_arm(arm):
    thetas, _ = random_inputs(RNG, arm, 10)
    rigid = arm.forward_kinematics_batch(thetas)
    assert_rows_equal(rigid, singles(arm, thetas, np.zeros((10, 2, 3))))
    assert_rows_equal(arm.forward_kinematics_batch(thetas, linearized=True), rigid)


@pytest.mark.parametrize("chunk", [1, 7, 64])
def test_chunking_gives_the_same_result(arm, spatial_arm, chunk):
    for a in (arm, spatial_arm):
        thetas, deflections = random_inputs(RNG, a, 64)
        payloads = RNG.uniform(0, 2, 64)
        for linearized in (False, True):
            one = a.forward_kinematics_batch(thetas, deflections, linearized, chunk_size=64)
            many = a.forward_kinematics_batch(thetas, deflections, linearized, chunk_size=chunk)
            assert np.array_equal(one, many)
            one = a.tip_position_batch(thetas, payloads, linearized, chunk_size=64)
            assert np.array_equal(one, a.tip_position_batch(thetas, payloads, linearized, chunk))
        one = a.deflection_batch(thetas, payloads, chunk_size=64)
        assert np.array_equal(one, a.deflection_batch(thetas, payloads, chunk_size=chunk))


def test_inputs_that_numpy_converts(arm):
    thetas, deflections = random_inputs(RNG, arm, 5)
    got = arm.forward_kinematics_batch(thetas.tolist(), deflections.tolist())
    assert np.array_equal(got, arm.forward_kinematics_batch(thetas, deflections))
    strided = np.asfortranarray(deflections)
    assert np.array_equal(arm.forward_kinematics_batch(thetas, strided), got)


def test_empty_batches(arm, spatial_arm):
    for a in (arm, spatial_arm):
        n, (m, k) = len(a.joint_names), a.deflection_shape
        assert a.forward_kinematics_batch(np.zeros((0, n)), np.zeros((0, m, k))).shape == (0, 4, 4)
        assert a.deflection_batch(np.zeros((0, n)), np.zeros(0)).shape == (0, m, k)
        assert a.tip_position_batch(np.zeros((0, n)), []).shape == (0, 3)


def test_large_angles_warn_once_naming_the_first_row(arm):
    thetas, deflections = random_inputs(RNG, arm, 6)
    deflections[4, 1, 2] = 0.2
    deflections[5, 0, 2] = -0.3
    with pytest.warns(sf.LinearizationWarning) as record:
        arm.forward_kinematics_batch(thetas, deflections, linearized=True, chunk_size=2)
    assert len(record) == 1
    assert str(record[0].message) == (
        "deflection angles up to 0.3 rad exceed 0.1 rad (first in row 4): "
        "the first-order model (eq 19) is poor there"
    )
    with warnings.catch_warnings():  # the exact model: no warning (issue 10 item 6)
        warnings.simplefilter("error")
        arm.forward_kinematics_batch(thetas, deflections, chunk_size=2)


# ---------------------------------------------------------------- deflection and tip
@pytest.mark.parametrize("name", ["arm", "spatial_arm"])
def test_deflection_batch_equals_single(request, name):
    """The chunks go to the model's own vectorised kernel (BeamModel.batch): that kernel and
    the single call (Pinocchio RNEA) sum the beam terms in different orders, so they agree
    to a few 1e-15 of the largest deflection, not to 1e-15."""
    arm = request.getfixturevalue(name)
    thetas, _ = random_inputs(RNG, arm, 40)
    payloads = RNG.uniform(0, 3, 40)
    got = arm.deflection_batch(thetas, payloads, chunk_size=16)
    assert np.array_equal(got, arm.deflection_model.batch(thetas, payloads))
    expected = np.array([arm.deflection(t, p) for t, p in zip(thetas, payloads)])
    scale = np.abs(expected).reshape(40, -1).max(axis=1)
    assert (np.abs(got - expected).reshape(40, -1).max(axis=1) <= 1e-14 * scale).all()


class _BufferedModel(sf.CallableDeflection):
    """A model whose batch hands out one buffer of its own, overwritten by the next call."""

    def batch(self, thetas, payloads, workers=None, loads=()):
        self.buffer = getattr(self, "buffer", None)
        fresh = super().batch(thetas, payloads, workers, loads)
        if self.buffer is None or self.buffer.shape != fresh.shape:
            self.buffer = np.empty_like(fresh)
        self.buffer[...] = fresh
        return self.buffer


def test_one_chunk_of_a_model_with_new_arrays_is_returned_without_a_copy(arm):
    thetas, _ = random_inputs(RNG, arm, 6)
    payloads = RNG.uniform(0, 3, 6)
    model = arm.deflection_model
    assert model.batch_returns_new and not sf.CallableDeflection.batch_returns_new
    first = arm.deflection_batch(thetas, payloads)
    assert first.flags.owndata and first.shape == (6, *arm.deflection_shape)
    again = arm.deflection_batch(thetas, payloads)
    assert again is not first and not np.shares_memory(again, first)
    assert np.array_equal(again, first)
    assert np.array_equal(arm.deflection_batch(thetas, payloads, chunk_size=4), first)
    assert arm.deflection_batch(thetas[:0], payloads[:0]).shape == (0, *arm.deflection_shape)
    # a model that may hand out its own state is copied: its next call leaves ours alone
    buffered = _BufferedModel(lambda theta, payload: model(theta, payload), arm=arm)
    arm.set_deflection_model(buffered)
    try:
        kept = arm.deflection_batch(thetas, payloads)
        arm.deflection_batch(thetas[::-1], payloads[::-1])
        assert not np.shares_memory(kept, buffered.buffer)
        assert np.array_equal(kept, first)
    finally:
        arm.set_deflection_model(model)


@pytest.mark.parametrize("linearized", [False, True])
@pytest.mark.parametrize("name", ["arm", "spatial_arm"])
def test_tip_position_batch_equals_single(request, name, linearized):
    arm = request.getfixturevalue(name)
    thetas, _ = random_inputs(RNG, arm, 40)
    payloads = RNG.uniform(0, 3, 40)
    expected = np.array([arm.tip_position(t, p, linearized) for t, p in zip(thetas, payloads)])
    got = arm.tip_position_batch(thetas, payloads, linearized=linearized)
    assert_rows_equal(got, expected, name)


def test_tip_position_batch_with_a_callable_model():
    arm = sf.FlexibleArm.from_urdf(REFERENCE_URDF)
    arm.set_deflection_model(lambda theta, payload: np.full((2, 3), 1e-4 * payload + theta[0] / 99))
    thetas, _ = random_inputs(RNG, arm, 8)
    payloads = np.linspace(0, 1, 8)
    expected = np.array([arm.tip_position(t, p) for t, p in zip(thetas, payloads)])
    assert_rows_equal(arm.tip_position_batch(thetas, payloads, chunk_size=3), expected)


class _Counting(sf.DeflectionModel):
    """A model whose batch takes no workers; it records how its batch is called."""

    def __init__(self, arm):
        self.arm, self.calls = arm, []

    def __call__(self, theta, payload=0.0):
        return np.full((2, 3), 1e-5 * (payload + theta[0]))

    def batch(self, thetas, payloads):  # the interface before workers existed
        self.calls.append(len(thetas))
        return np.stack([self(t, p) for t, p in zip(thetas, payloads)])


def test_workers_pass_through_to_the_models_batch():
    arm = sf.load_reference_arm()  # its own: the models change below
    nonlinear = ReferenceRig.from_json().beam_model(arm, nonlinear=True, segments=2)
    arm.set_deflection_model(nonlinear)
    thetas, _ = random_inputs(RNG, arm, 6)
    payloads = np.linspace(0, 3, 6)
    one = nonlinear.batch(thetas, payloads)
    seen = []
    real = nonlinear.batch
    arm.deflection_model.batch = lambda th, pl, workers=None: (
        seen.append(workers) or real(th, pl, workers=workers)
    )
    assert np.array_equal(arm.deflection_batch(thetas, payloads, chunk_size=4, workers=2), one)
    assert seen == [2, 2]  # each chunk, over two processes
    tips = arm.tip_position_batch(thetas, payloads, workers=2)
    assert seen == [2, 2, 2]
    expected = np.array([arm.tip_position(t, p) for t, p in zip(thetas, payloads)])
    assert_rows_equal(tips, expected)
    assert batch.deflection_batch(arm, thetas, payloads) is not None and seen[-1] is None
    # a model whose batch takes no workers: None and 1 are fine, more is refused
    model = _Counting(arm)
    arm.set_deflection_model(model)
    assert not batch.takes_workers(model) and batch.takes_workers(nonlinear)
    assert_close(arm.deflection_batch(thetas, payloads, workers=1), model.batch(thetas, payloads))
    with raises_exactly(
        sf.InvalidOptionError,
        f"workers=2: the batch of deflection model {model!r} takes no workers "
        "(batch(thetas, payloads)); pass workers=None or 1",
    ):
        arm.tip_position_batch(thetas, payloads, workers=2)
    with raises_exactly(
        sf.ParameterError,
        "workers must be None, an integer >= 1 or a concurrent.futures.Executor, got True",
    ):
        arm.deflection_batch(thetas, payloads, workers=True)
    # the generic loop (CallableDeflection) refuses more than one process
    arm.set_deflection_model(lambda theta, payload: np.zeros((2, 3)))
    with raises_exactly(
        sf.InvalidOptionError,
        f"workers=3: deflection model {arm.deflection_model!r} evaluates its batch in this "
        "process only; pass workers=None or 1 (BeamModel(..., nonlinear=True) runs over "
        "processes)",
    ):
        arm.deflection_batch(thetas, payloads, workers=3)


# ---------------------------------------------------------------- the single-call fast path
def test_single_fk_fast_path_equals_checked_path(arm, spatial_arm):
    for a in (arm, spatial_arm):
        thetas, deflections = random_inputs(RNG, a, 10, scale=5e-3)
        for t, e in zip(thetas, deflections):
            for lin in (False, True):
                fast = a.forward_kinematics(t, e, linearized=lin)
                checked = a.forward_kinematics(t.tolist(), e.tolist(), linearized=lin)
                assert np.array_equal(fast, checked)


def test_check_payload_batch_and_model_deflections(arm):
    thetas = RNG.uniform(-np.pi, np.pi, (7, 2))
    th, pl = batch.check_payload_batch(arm, thetas.tolist(), [0, 1, 2, 3, 0.5, 1, 1])
    assert th.dtype == pl.dtype == np.float64 and th.shape == (7, 2) and pl.shape == (7,)
    eps = batch.model_deflections(arm, th, pl, offset=10)
    assert_close(eps, np.array([arm.deflection(t, p) for t, p in zip(th, pl)]), atol=1e-18)
    bare = sf.FlexibleArm.from_urdf(REFERENCE_URDF)
    message = "no deflection model attached: call arm.set_deflection_model(...)"
    with raises_exactly(sf.InvalidOptionError, message):
        batch.check_payload_batch(bare, th, pl)
    with raises_exactly(sf.InvalidOptionError, message):
        batch.model_deflections(bare, th, pl)
    broken = sf.FlexibleArm.from_urdf(REFERENCE_URDF)
    broken.set_deflection_model(_BrokenModel())
    with raises_exactly(
        sf.NonFiniteError,
        "output of deflection model BrokenModel() must be finite, got nan in row 12: "
        "[[nan, nan, nan], [nan, nan, nan]]",
    ):
        batch.model_deflections(broken, th[:3], np.array([0.0, 0.0, 1.0]), offset=10)


def test_single_fk_fast_path_still_rejects_and_warns(arm):
    with raises_exactly(
        sf.NonFiniteError,
        "deflection must be finite, got nan at index (1, 0): [[0.0, 0.0, 0.0], [nan, 0.0, 0.0]]",
    ):
        arm.forward_kinematics(np.zeros(2), np.array([[0, 0, 0], [np.nan, 0, 0]], dtype=float))
    with pytest.warns(sf.LinearizationWarning, match="deflection angle 0.2 rad exceeds 0.1 rad"):
        arm.forward_kinematics(np.zeros(2), np.array([[0, 0, 0.0], [0, 0, -0.2]]), True)


def test_linearization_warnings_point_at_the_callers_line(arm):
    """One home builds the three warnings (issue 21 item 4); each names the user's line."""
    large = np.array([[0, 0, 0.0], [0, 0, -0.2]])
    calls = {
        "single, plain": lambda: arm.forward_kinematics(np.zeros(2), large, True),
        "single, checked": lambda: arm.forward_kinematics([0, 0], large.tolist(), True),
        "batch": lambda: arm.forward_kinematics_batch(np.zeros((1, 2)), large[None], True),
    }
    for name, call in calls.items():
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            call()
        assert [w.category for w in caught] == [sf.LinearizationWarning], name
        assert caught[0].filename == __file__, name


# ---------------------------------------------------------------- bad input
def test_bad_shapes(arm):
    th, d = np.zeros((5, 2)), np.zeros((5, 2, 3))
    with raises_exactly(
        sf.ShapeError,
        "thetas must have shape (N, 2) [rad], one row per configuration (joint1, joint2), "
        "got shape (5, 3)",
    ):
        arm.forward_kinematics_batch(np.zeros((5, 3)), d)
    with raises_exactly(
        sf.ShapeError,
        "deflections must have shape (N, 2, 3) (rows (dx, dy, dphi) [m, rad] for links "
        "('link1', 'link2')), got shape (5, 2, 6)",
    ):
        arm.forward_kinematics_batch(th, np.zeros((5, 2, 6)))
    with raises_exactly(
        sf.ShapeError,
        "thetas must be a numeric array of shape (N, 2) [rad], one row per configuration "
        "(joint1, joint2), got [['a', 'b']]",
    ):
        arm.forward_kinematics_batch([["a", "b"]])


def test_batches_of_different_sizes_name_both_shapes(arm):
    with raises_exactly(
        sf.ShapeError,
        "thetas and deflections must hold the same number of configurations N: "
        "thetas has shape (5, 2), deflections has shape (4, 2, 3)",
    ):
        arm.forward_kinematics_batch(np.zeros((5, 2)), np.zeros((4, 2, 3)))
    with raises_exactly(
        sf.ShapeError, "payloads must have shape (5,) [kg], one per configuration, got shape (4,)"
    ):
        arm.tip_position_batch(np.zeros((5, 2)), np.zeros(4))
    with raises_exactly(
        sf.ShapeError,
        "payloads must have shape (5,) [kg], one per configuration, got shape (5, 1)",
    ):
        arm.deflection_batch(np.zeros((5, 2)), np.zeros((5, 1)))


def test_non_finite_values_name_the_first_bad_row(arm):
    th, d = np.zeros((5, 2)), np.zeros((5, 2, 3))
    bad = th.copy()
    bad[3, 1] = np.nan
    with raises_exactly(sf.NonFiniteError, "thetas must be finite, got nan in row 3: [0.0, nan]"):
        arm.forward_kinematics_batch(bad, d)
    bad_d = d.copy()
    bad_d[3, 0, 2] = np.inf
    bad_d[4, 1, 1] = np.nan
    with raises_exactly(
        sf.NonFiniteError,
        "deflections must be finite, got inf in row 3: [[0.0, 0.0, inf], [0.0, 0.0, 0.0]]",
    ):
        arm.forward_kinematics_batch(th, bad_d, chunk_size=2)
    both = th.copy()
    both[4, 0] = np.inf
    with raises_exactly(
        sf.NonFiniteError,
        "deflections must be finite, got inf in row 3: [[0.0, 0.0, inf], [0.0, 0.0, 0.0]]",
    ):
        arm.forward_kinematics_batch(both, bad_d)
    with raises_exactly(
        sf.NonFiniteError,
        "payloads must be finite, got nan at index 2: [0.0, 0.0, nan, 0.0, 0.0]",
    ):
        arm.tip_position_batch(th, [0, 0, np.nan, 0, 0])
    with raises_exactly(sf.NonFiniteError, "thetas must be finite, got nan in row 3: [0.0, nan]"):
        arm.deflection_batch(bad, np.zeros(5), chunk_size=2)


def test_bad_payloads_chunk_size_and_model(arm):
    with raises_exactly(sf.ParameterError, "payloads must be >= 0 kg, got -1.0 at index 3"):
        arm.deflection_batch(np.zeros((5, 2)), [0, 0, 0, -1, 0], chunk_size=2)
    with raises_exactly(sf.InvalidOptionError, "chunk_size must be an integer >= 1, got 0"):
        arm.forward_kinematics_batch(np.zeros((5, 2)), chunk_size=0)
    bare = sf.FlexibleArm.from_urdf(REFERENCE_URDF)
    with raises_exactly(
        sf.InvalidOptionError, "no deflection model attached: call arm.set_deflection_model(...)"
    ):
        bare.tip_position_batch(np.zeros((1, 2)), [0.0])


class _BrokenModel(sf.DeflectionModel):
    """A model whose batch kernel returns NaN for payloads above 0.5 kg, or a wrong shape."""

    def __init__(self, shape=(2, 3)):
        self.shape = shape

    def __call__(self, theta, payload=0.0):
        return np.zeros(self.shape)

    def batch(self, thetas, payloads):
        out = np.zeros((len(thetas), *self.shape))
        out[np.asarray(payloads) > 0.5] = np.nan
        return out

    def __repr__(self):
        return "BrokenModel()"


def test_bad_model_output_is_caught():
    arm = sf.FlexibleArm.from_urdf(REFERENCE_URDF)
    arm.set_deflection_model(_BrokenModel())
    with raises_exactly(
        sf.NonFiniteError,
        "output of deflection model BrokenModel() must be finite, got nan in row 2: "
        "[[nan, nan, nan], [nan, nan, nan]]",
    ):
        arm.deflection_batch(np.zeros((4, 2)), [0, 0, 1, 0], chunk_size=2)
    arm.set_deflection_model(_BrokenModel((3, 3)))
    with raises_exactly(
        sf.ShapeError,
        "output of deflection model BrokenModel() must have shape (N, 2, 3), got shape (2, 3, 3)",
    ):
        arm.tip_position_batch(np.zeros((4, 2)), [0, 0, 1, 0], chunk_size=2)
