"""Tests of semiflex_pin.threads: the package's rule for threads and processes.

Every public call is safe from several threads (the results are bit-identical to the same
calls made one after the other, the reference computed here in one thread), and every arm
and deflection model survives pickle and deepcopy with bit-identical results (the
reference: the original object).
"""

from __future__ import annotations

import copy
import math
import multiprocessing
import pickle
import sys
import threading
import warnings
from concurrent.futures import ProcessPoolExecutor

import numpy as np
import pinocchio as pin
import pytest
from helpers import (
    REFERENCE_URDF,
    SYNTHETIC_READINGS_CSV,
    copy_results,
    flat_arm,
    panda_arm,
    reference_arm,
    robot_urdf,
    skew_arm,
    ur5_arm,
    with_tubes,
    without_data,
)

import semiflex_pin as sf
from semiflex_pin.paper.measured import MeasuredDeflection
from semiflex_pin.paper.rig import ReferenceRig
from semiflex_pin.threads import locked, new_lock, state_without

THREADS = 4
CALLS = 10_000  # per thread


# ---------------------------------------------------------------------- the helpers
class _Counter:
    def __init__(self) -> None:
        self.lock = new_lock()
        self.inside = 0
        self.most = 0

    @locked
    def step(self, pause: float) -> int:
        self.inside += 1
        self.most = max(self.most, self.inside)
        threading.Event().wait(pause)  # let the other threads try to come in
        self.inside -= 1
        return self.most


def test_locked_runs_one_call_at_a_time_and_is_reentrant():
    counter = _Counter()
    threads = [threading.Thread(target=counter.step, args=(0.01,)) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert counter.most == 1
    with counter.lock:  # the lock is re-entrant: a locked call inside another one
        assert counter.step(0.0) == 1
    assert counter.step.__name__ == "step"


def test_state_without_leaves_out_the_names_given():
    counter = _Counter()
    state = state_without(counter, "lock", "absent")
    assert state == {"inside": 0, "most": 0}
    assert "lock" in vars(counter)  # the object keeps its own


# ---------------------------------------------------------------------- threads
def _same(a: object, b: object) -> bool:
    """Bit-identical results: arrays (or IK results' arrays and counts) equal entry by entry."""
    if isinstance(a, sf.IKResult):
        assert isinstance(b, sf.IKResult)
        return (
            np.array_equal(a.theta, b.theta)
            and np.array_equal(a.deflection, b.deflection)
            and a.iterations == b.iterations
            and a.residual == b.residual
        )
    return np.array_equal(np.asarray(a), np.asarray(b))


def _mixed_calls(rng: np.random.Generator, count: int) -> list:
    """``count`` calls, each a (label, function) of no argument, on three arms.

    The planar reference arm (the rig's linear beam model), the same arm with the
    nonlinear model (2 segments per link) and ur5 with a linear tube model: FK exact and
    linearised (tip and another frame), deflections, tip positions, Jacobians, IK and
    small batches, in a random mix.
    """
    planar = sf.load_reference_arm()
    nonlinear = sf.load_reference_arm()
    nonlinear.set_deflection_model(
        ReferenceRig.from_json().beam_model(nonlinear, nonlinear=True, segments=2)
    )
    ur5 = ur5_arm(beam=True)
    bare = without_data(lambda: ur5_arm(beam=True))  # as a large model: no pinocchio Data
    compliant = reference_arm(joint_stiffness={"joint1": 4e3, "joint2": 2.5e3})
    relative = sf.load_reference_arm()
    relative.set_deflection_model(
        sf.RelativeDeflection(
            ReferenceRig.from_json().beam_model(relative, joint_stiffness=3e3),
            np.radians([10.0, -5.0]),
            payload_ref=0.5,
        )
    )
    loaded = reference_arm(nonlinear=True, segments=1, joint_stiffness=5e3)
    kinds = {  # name: (weight, maker of one call)
        "fk": (24, lambda th, p, a: lambda: a.forward_kinematics(th, a.deflection(th, p))),
        "fk lin": (
            14,
            lambda th, p, a: lambda: a.forward_kinematics(th, 1e-3 * np.ones((2, 3)), True),
        ),
        "fk frame": (4, lambda th, p, a: lambda: a.forward_kinematics(th, frame="link2")),
        "deflection": (10, lambda th, p, a: lambda: a.deflection(th, p)),
        "tip": (10, lambda th, p, a: lambda: a.tip_position(th, p)),
        "tip lin": (4, lambda th, p, a: lambda: a.tip_position(th, p, linearized=True)),
        "jacobian": (3, lambda th, p, a: lambda: a.jacobian(th, a.deflection(th, p))),
        "jacobian lin": (
            2,
            lambda th, p, a: lambda: a.jacobian(th, a.deflection(th, p), True, wrt="deflection"),
        ),
        "total jacobian": (2, lambda th, p, a: lambda: a.total_jacobian(th, p)),
        "ik": (
            3,
            lambda th, p, a: lambda: a.solve_ik(a.forward_kinematics(th)[:2, 3] * 0.98, p),
        ),
        "fk batch": (
            2,
            lambda th, p, a: (
                lambda: a.forward_kinematics_batch(
                    th + np.linspace(0, 1, 8)[:, None], linearized=True
                )
            ),
        ),
        "tip batch": (
            2,
            lambda th, p, a: (
                lambda: a.tip_position_batch(th + np.linspace(0, 1, 8)[:, None], np.full(8, p))
            ),
        ),
        "ur5 fk": (8, lambda th, p, a: lambda: ur5.forward_kinematics(th6(th), ur5_eps(th))),
        "ur5 fk lin": (
            4,
            lambda th, p, a: lambda: ur5.forward_kinematics(th6(th), ur5_eps(th), True),
        ),
        "ur5 tip": (4, lambda th, p, a: lambda: ur5.tip_position(th6(th), p)),
        "ur5 jacobian": (1, lambda th, p, a: lambda: ur5.total_jacobian(th6(th), p)),
        "ur5 fk, no Data": (
            3,
            lambda th, p, a: lambda: bare.forward_kinematics(th6(th), ur5_eps(th)),
        ),
        "ur5 tip, no Data": (2, lambda th, p, a: lambda: bare.tip_position(th6(th), p)),
        "ur5 jacobian, no Data": (1, lambda th, p, a: lambda: bare.total_jacobian(th6(th), p)),
        "ur5 ik, no Data": (
            0.3,
            lambda th, p, a: (
                lambda: bare.solve_ik(bare.tip_position(th6(th), p), p, theta0=th6(th) + 0.05)
            ),
        ),
        "nonlinear": (0.6, lambda th, p, a: lambda: nonlinear.deflection(th, p)),
        "nonlinear tip": (0.4, lambda th, p, a: lambda: nonlinear.tip_position(th, p)),
        # issue 17: wrenches, payload bodies and compliant joints, on the same arms
        "loads": (4, lambda th, p, a: lambda: compliant.deflection(th, p, wrenches(th))),
        "joint deflection": (
            4,
            lambda th, p, a: lambda: compliant.joint_deflection(th, body(p), wrenches(th)),
        ),
        "fk joint deflection": (
            3,
            lambda th, p, a: (
                lambda: compliant.forward_kinematics(
                    th,
                    compliant.deflection(th, p),
                    joint_deflection=compliant.joint_deflection(th, p),
                )
            ),
        ),
        "tip loads": (
            3,
            lambda th, p, a: lambda: compliant.tip_position(th, p, False, wrenches(th)),
        ),
        "total jacobian loads": (
            1,
            lambda th, p, a: lambda: compliant.total_jacobian(th, p, loads=wrenches(th)),
        ),
        "joint batch loads": (
            1,
            lambda th, p, a: (
                lambda: compliant.joint_deflection_batch(
                    th + np.linspace(0, 1, 8)[:, None], np.full(8, p), loads=row_wrenches(th)
                )
            ),
        ),
        "tip batch loads": (
            1,
            lambda th, p, a: (
                lambda: compliant.tip_position_batch(
                    th + np.linspace(0, 1, 8)[:, None], body(p), loads=row_wrenches(th)
                )
            ),
        ),
        "ik loads": (
            1,
            lambda th, p, a: (
                lambda: compliant.solve_ik(
                    compliant.forward_kinematics(th)[:2, 3] * 0.98, p, loads=wrenches(th)
                )
            ),
        ),
        "relative": (2, lambda th, p, a: lambda: relative.tip_position(th, p, False, wrenches(th))),
        "relative joints": (1, lambda th, p, a: lambda: relative.joint_deflection(th, p)),
        "nonlinear loads": (
            0.3,
            lambda th, p, a: lambda: loaded.tip_position(th, body(p), False, wrenches(th)),
        ),
        "nonlinear joints": (
            0.2,
            lambda th, p, a: lambda: loaded.joint_deflection(th, p, wrenches(th)),
        ),
    }

    def wrenches(th: np.ndarray) -> list[sf.Wrench]:
        return [
            sf.Wrench("tip", (2.0 * th[0], -3.0, 0.0), (0.0, 0.0, 0.5 * th[1]), "local"),
            sf.Wrench("link2", (0.0, 0.0, -1.0 - th[1] ** 2)),  # in the plane (x, z)
        ]

    def row_wrenches(th: np.ndarray) -> list[sf.Wrench]:
        forces = np.outer(np.linspace(-1.0, 1.0, 8), [1.0, 0.0, 2.0 + th[0]])
        return [sf.Wrench("tip", forces)]

    def body(p: float) -> sf.Payload:
        return sf.Payload(p, com=(0.02, -0.01, 0.0), inertia=np.diag([1e-3, 2e-3, 3e-3]) * p)

    def th6(th: np.ndarray) -> np.ndarray:
        return np.array([th[0], -1.2 + th[1], 1.0, th[0] * th[1], 0.4, -th[1]])

    def ur5_eps(th: np.ndarray) -> np.ndarray:
        return 1e-4 * np.outer([1.0, -2.0], [1.0, 2.0, -1.0, 3.0, 0.5, -2.0]) * math.cos(th[0])

    names = list(kinds)
    weights = np.array([kinds[k][0] for k in names], dtype=float)
    picks = rng.choice(len(names), size=count, p=weights / weights.sum())
    thetas = rng.uniform(-1.2, 1.2, (count, 2))
    payloads = rng.uniform(0.0, 3.0, count)
    return [
        (names[k], kinds[names[k]][1](thetas[i], float(payloads[i]), planar))
        for i, k in enumerate(picks)
    ]


@pytest.mark.slow  # 4 threads x 10 000 calls at a 1 us switch interval
def test_threads_sharing_arms_get_the_results_of_sequential_calls():
    # before issue 19 two threads shared the arms' pin.Data and q buffer: 1184 of 12000
    # FK calls came back with entries off by up to 1.99 at this switch interval
    calls = _mixed_calls(np.random.default_rng(19), CALLS)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the warnings are not what is checked here
        expected = [call() for _, call in calls]
        results: list[list] = [[] for _ in range(THREADS)]
        orders = [np.random.default_rng(t).permutation(CALLS) for t in range(THREADS)]
        errors: list[BaseException] = []

        def run(t: int) -> None:
            try:
                results[t] = [(i, calls[i][1]()) for i in orders[t]]
            except BaseException as err:  # reported below
                errors.append(err)

        interval = sys.getswitchinterval()
        sys.setswitchinterval(1e-6)
        try:
            threads = [threading.Thread(target=run, args=(t,)) for t in range(THREADS)]
            for thread in threads:
                thread.start()
            for thread in threads:
                thread.join()
        finally:
            sys.setswitchinterval(interval)
    assert not errors, errors[0]
    wrong: dict[str, int] = {}
    for t in range(THREADS):
        assert len(results[t]) == CALLS
        for i, value in results[t]:
            if not _same(value, expected[i]):
                wrong[calls[i][0]] = wrong.get(calls[i][0], 0) + 1
    assert not wrong, f"calls whose results differ from the sequential ones: {wrong}"


def test_each_thread_has_its_own_data_and_the_arm_data_is_the_builders():
    # the single FK takes no lock: the thread that built the arm writes arm.data, every
    # other thread a Data of its own, made at its first call
    arm = sf.load_reference_arm()
    tip = arm.layout.tip_frame_id
    mine = arm.forward_kinematics(np.radians([20.0, 30.0]))
    theirs = np.radians([-70.0, 45.0])
    kept = arm.data.oMf[tip].homogeneous.copy()
    found: list[np.ndarray] = []
    thread = threading.Thread(target=lambda: found.append(arm.forward_kinematics(theirs)))
    thread.start()
    thread.join()
    assert np.array_equal(arm.data.oMf[tip].homogeneous, kept)  # untouched by the thread
    assert np.array_equal(found[0], arm.forward_kinematics(theirs))
    assert not np.array_equal(found[0], mine)


# ---------------------------------------------------------------------- pickling
def module_level_deflection(theta: np.ndarray, payload: float) -> np.ndarray:
    """A picklable deflection function of the reference arm (2 links, planar rows)."""
    s, c = math.sin(theta[0]), math.cos(theta[1])
    return payload * np.array([[1e-7 * s, -2e-4 * c, -5e-4 * s], [3e-8, -1e-4 * s * c, -4e-4]])


def _callable() -> sf.FlexibleArm:
    arm = sf.load_reference_arm()
    arm.set_deflection_model(module_level_deflection)
    return arm


def _measured() -> sf.FlexibleArm:
    arm = sf.load_reference_arm()
    arm.set_deflection_model(MeasuredDeflection.from_csv(SYNTHETIC_READINGS_CSV, arm=arm))
    return arm


def _mimic_on_chain() -> sf.FlexibleArm:
    arm = sf.FlexibleArm.from_urdf(
        robot_urdf("panda"),
        flexible_links=["panda_link2", "panda_link4"],
        dofs="spatial",
        tip_frame="panda_rightfinger",
    )
    return with_tubes(arm)


def _mimic_off_chain() -> sf.FlexibleArm:
    # Pinocchio cannot couple romeo's finger joints: the arm builds them independent
    arm = sf.FlexibleArm.from_urdf(
        robot_urdf("romeo"),
        flexible_links=["RShoulderYawLink", "RElbowYawLink"],
        dofs="spatial",
        tip_frame="RThumb3Link",
    )
    assert arm.independent_mimic_joints
    return with_tubes(arm)


def _rigid_links() -> sf.FlexibleArm:
    arm = sf.FlexibleArm.from_urdf(REFERENCE_URDF, flexible_links=[])
    arm.set_deflection_model(sf.BeamModel(arm, joint_stiffness=3e3))
    return arm


def _relative(**options) -> sf.FlexibleArm:
    arm = sf.load_reference_arm()
    beam = ReferenceRig.from_json().beam_model(arm, **options)
    arm.set_deflection_model(
        sf.RelativeDeflection(beam, np.radians([10.0, -5.0]), payload_ref=sf.Payload(0.5))
    )
    return arm


def _flat_upright() -> sf.FlexibleArm:
    """The planar arm of PLANAR_URDF with gravity in its plane (its normal is world z)."""
    arm = flat_arm()
    arm.model.gravity = pin.Motion(np.array([0.0, -9.81, 0.0]), np.zeros(3))
    return arm


#: Every kind of arm and model of the test suite's fixtures, and what each is checked on.
#: (builder, joint angles [rad] inside a MeasuredDeflection's grid, payload [kg], modes)
ARMS = {
    "planar reference arm, linear beams": (reference_arm, True),
    "spatial reference arm, linear beams": (lambda: reference_arm("spatial"), False),
    "reference arm, Timoshenko beams": (lambda: reference_arm(timoshenko=True), False),
    "reference arm, nonlinear beams": (lambda: reference_arm(nonlinear=True, segments=2), True),
    "spatial reference arm, nonlinear beams": (
        lambda: reference_arm("spatial", nonlinear=True, segments=1),
        False,
    ),
    "ur5, linear tubes": (lambda: ur5_arm(beam=True), False),
    "ur5, nonlinear tubes": (lambda: with_tubes(ur5_arm(), nonlinear=True, segments=1), False),
    "panda, linear tubes": (lambda: with_tubes(panda_arm()), False),
    "panda to a finger (a mimic joint on the chain)": (_mimic_on_chain, False),
    "romeo (independent mimic joints)": (_mimic_off_chain, False),
    "reference arm, linear beams and compliant joints": (
        lambda: reference_arm(joint_stiffness={"joint1": 4e3, "joint2": 2.5e3}),
        False,
    ),
    "reference arm, nonlinear beams and compliant joints": (
        lambda: reference_arm(nonlinear=True, segments=2, joint_stiffness=4e3),
        False,
    ),
    "reference arm, rigid links and compliant joints": (_rigid_links, False),
    "ur5, linear tubes and compliant joints": (
        lambda: with_tubes(ur5_arm(), joint_stiffness=2e4),
        False,
    ),
    "reference arm, RelativeDeflection of linear beams": (
        lambda: _relative(joint_stiffness=3e3),
        False,
    ),
    "reference arm, RelativeDeflection of nonlinear beams": (
        lambda: _relative(nonlinear=True, segments=1),
        False,
    ),
    "skewed axes and a prismatic joint, tubes and compliant joints": (
        lambda: with_tubes(skew_arm(), joint_stiffness=5e3),
        False,
    ),
    "planar, prismatic and continuous joints, nonlinear tubes": (
        lambda: with_tubes(_flat_upright(), nonlinear=True, segments=1),
        False,
    ),
    "reference arm, CallableDeflection": (_callable, False),
    "reference arm, MeasuredDeflection": (_measured, False),
}


def _equal(a: object, b: object) -> bool:
    if isinstance(a, list):
        return isinstance(b, list) and all(_equal(x, y) for x, y in zip(a, b, strict=True))
    return np.array_equal(a, b)


@pytest.mark.parametrize("name", list(ARMS))
def test_an_arm_and_its_model_survive_pickle_and_deepcopy_bit_for_bit(name):
    build, modes = ARMS[name]
    arm = build()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a beam beyond its linear range warns alike
        expected = copy_results(arm, modes)
        for copied in (pickle.loads(pickle.dumps(arm)), copy.deepcopy(arm)):
            assert type(copied) is type(arm)
            assert copied.deflection_model.arm in (copied, None)
            model = copied.deflection_model
            if isinstance(model, sf.RelativeDeflection):
                assert model.model.arm is copied and model.arm is copied
                assert not model.reference.flags.writeable  # read-only, as the original's
                model = model.model
            segmented = getattr(model, "segmented", None)
            if segmented is not None:
                assert segmented.beams is model.beams
            assert copied.independent_mimic_joints == arm.independent_mimic_joints
            assert copied.extended.to_xml_string() == arm.extended.to_xml_string()
            found = copy_results(copied, modes)
            assert len(found) == len(expected)
            for k, (a, b) in enumerate(zip(found, expected)):
                assert _equal(a, b), (name, k)
    # the copy is an arm of its own: its model is refused by the original, and back
    twin = pickle.loads(pickle.dumps(arm))
    if arm.deflection_model.arm is not None:
        with pytest.raises(sf.InvalidOptionError, match="was built for arm"):
            arm.set_deflection_model(twin.deflection_model)


def test_a_model_pickled_alone_brings_its_arm_along():
    arm = reference_arm(nonlinear=True, segments=2)
    beam = pickle.loads(pickle.dumps(arm.deflection_model))
    assert beam.arm is not arm and beam.arm.deflection_model is beam
    assert beam.segmented.beams is beam.beams
    theta = np.radians([20.0, 30.0])
    assert np.array_equal(beam(theta, 2.0), arm.deflection(theta, 2.0))


def test_a_pickled_arm_leaves_out_its_pinocchio_data():
    # a pin.Data costs about 33 B·nv³ (and pickles as large): made anew when loaded
    arm = reference_arm(nonlinear=True, segments=8)
    text = pickle.dumps(arm)
    assert len(pickle.dumps(arm.deflection_model.segmented.data)) > len(text)
    copied = pickle.loads(text)
    assert copied.data is not arm.data and copied.model.nv == arm.model.nv


def test_arms_go_to_spawned_worker_processes():
    arms = [reference_arm(), reference_arm(nonlinear=True, segments=2), _callable()]
    thetas = np.radians([[20.0, 30.0], [-40.0, 75.0], [5.0, -10.0]])
    payloads = np.array([0.5, 1.0, 3.0])
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(2, mp_context=context) as pool:
        futures = [pool.submit(arm.tip_position_batch, thetas, payloads) for arm in arms]
        singles = [pool.submit(arm.forward_kinematics, thetas[1], None, True) for arm in arms]
        for arm, future, single in zip(arms, futures, singles):
            assert np.array_equal(future.result(), arm.tip_position_batch(thetas, payloads))
            assert np.array_equal(single.result(), arm.forward_kinematics(thetas[1], None, True))
