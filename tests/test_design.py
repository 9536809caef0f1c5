"""Design of experiments for the stiffness identification (issue 18, item 3)."""

from __future__ import annotations

import itertools
import re

import numpy as np
import pytest
from helpers import UR5_SECTIONS, raises_exactly, ur5_arm

import semiflex_pin as sf
from semiflex_pin.exceptions import InvalidOptionError, MeasurementError, ParameterError

MAT = sf.Material.aluminium()
SIGMA = 2e-5
TOOL = np.array([0.05, 0.02, 0.1])  # the tracker's reflector in tool0 [m]


@pytest.fixture(scope="module")
def ur5():
    arm = ur5_arm()
    arm.set_deflection_model(sf.BeamModel(arm, UR5_SECTIONS, MAT, joint_stiffness=2e4))
    return arm, [f"{j}.k" for j in arm.joint_names]


def ur5_candidates(seed=18, poses=50):
    """Poses x 7 load cases (a hanging mass, pulls along and torques about tool0's axes),
    each at 10-100 % of the rig's full load: 5 kg, 100 N, 10 N·m."""
    rng = np.random.default_rng(seed)
    pose = rng.uniform(-np.pi, np.pi, (poses, 6))
    force, torque = np.zeros((7, 3)), np.zeros((7, 3))
    force[1:4], torque[4:] = 100.0 * np.eye(3), 10.0 * np.eye(3)
    thetas = np.tile(pose, (7, 1))
    case = np.repeat(np.arange(7), poses)
    scale = rng.uniform(0.1, 1.0, thetas.shape[0])
    payloads = np.where(case == 0, 5.0, 0.0) * scale
    wrench = sf.Wrench(
        "tool0", force[case] * scale[:, None], torque[case] * scale[:, None], "local"
    )
    return thetas, payloads, [wrench]


def point_jacobian(arm, names, thetas, payloads, loads, tool):
    """d (tool point) / d compliance by central differences of the attached model's tips
    (an independent path: BeamModels built at perturbed joint stiffnesses)."""
    base = arm.deflection_model
    k0 = 2e4
    out = np.zeros((thetas.shape[0], 3, len(names)))
    for a in range(len(names)):
        for sign in (1.0, -1.0):
            c = 1.0 / k0 * (1.0 + sign * 1e-4)
            stiffness = {n[:-2]: (1.0 / c if b == a else k0) for b, n in enumerate(names)}
            model = sf.BeamModel(arm, UR5_SECTIONS, MAT, joint_stiffness=stiffness)
            eps = model.batch(thetas, payloads, loads=loads, check_range=False)
            dth = model.joint_deflection_batch(thetas, payloads, loads=loads)
            for r in range(thetas.shape[0]):
                P = arm.forward_kinematics(thetas[r], eps[r], joint_deflection=dth[r])
                out[r, :, a] += sign * (P[:3, 3] + P[:3, :3] @ tool) / (2e-4 / k0)
    assert base is arm.deflection_model
    return out


def worst_std(B, names, k0=2e4):
    """The worst stiffness std of rows B (L, p) (whitened), inf when singular."""
    s = np.linalg.svd(B, compute_uv=False)
    if s[-1] < 1e-8 * s[0]:
        return np.inf
    return float(np.sqrt(np.diag(np.linalg.inv(B.T @ B))).max() * k0**2)


def test_d_optimal_beats_random_sets_by_2x_on_ur5(ur5):
    """12 D-optimal rows vs the median of 100 random 12-row sets (seeded): worst std >= 2x."""
    arm, names = ur5
    thetas, payloads, loads = ur5_candidates()
    design = sf.design_experiment(
        arm, thetas, 12, names, sigma=SIGMA, payloads=payloads, loads=loads, tool=TOOL
    )
    assert design.method == "greedy + exchange" and design.criterion == "D"
    assert design.rows.size == 12 and np.unique(design.rows).size == 12
    A = point_jacobian(arm, names, thetas, payloads, loads, TOOL) / SIGMA
    # the design's std from the independent derivative
    chosen = A[design.rows].reshape(-1, len(names))
    cov = np.linalg.inv(chosen.T @ chosen) * 2e4**4
    np.testing.assert_allclose([design.std[n] for n in names], np.sqrt(np.diag(cov)), rtol=1e-5)
    rng = np.random.default_rng(0)
    random = [
        worst_std(A[rng.choice(len(thetas), 12, replace=False)].reshape(-1, len(names)), names)
        for _ in range(100)
    ]
    ratio = np.median(random) / max(design.std.values())
    print(
        f"D-optimal worst std {max(design.std.values()):.4g}, random median "
        f"{np.median(random):.4g}: ratio {ratio:.3f}"
    )
    assert ratio >= 2.0


@pytest.fixture(scope="module")
def planar():
    arm = sf.load_reference_arm("planar")
    arm.set_deflection_model(
        sf.BeamModel(
            arm,
            sf.RectangularSection(0.03, 0.012),
            MAT,
            joint_stiffness={"joint1": 2e3, "joint2": 1e3},
        )
    )
    return arm, ["joint1.k", "joint2.k", "link1.EIz"]


def planar_candidates(count=10, seed=3):
    rng = np.random.default_rng(seed)
    thetas = rng.uniform(-2.0, 2.0, (count, 2))
    payloads = rng.uniform(0.5, 3.0, count)
    torque = np.zeros((count, 3))
    torque[:, 1] = rng.uniform(-5.0, 5.0, count)  # about the plane's normal
    return thetas, payloads, [sf.Wrench("tip", torque=torque)]


def test_exchange_finds_the_brute_force_optimum(planar):
    """Every 3 of 10 candidates enumerated: the design is the D-optimal one."""
    arm, names = planar
    thetas, payloads, loads = planar_candidates()
    design = sf.design_experiment(
        arm, thetas, 3, names, sigma=SIGMA, payloads=payloads, loads=loads
    )
    _, A = sf.identification.sensitivity(arm, thetas, payloads, loads, names)
    A = A.reshape(10, 3, 3) / SIGMA
    best = min(
        itertools.combinations(range(10), 3),
        key=lambda rows: (
            -np.linalg.slogdet(np.einsum("rxa,rxb->ab", A[list(rows)], A[list(rows)]))[1]
        ),
    )
    assert sorted(design.rows.tolist()) == list(best)


def test_predicted_std_matches_the_fit(planar, tmp_path):
    """Measure the differential template (zero noise, nominal truth): identify's std is the
    design's, its loaded rows and references as the CSV lists them."""
    arm, names = planar
    thetas, payloads, loads = planar_candidates(20)
    design = sf.design_experiment(
        arm, thetas, 5, names, sigma=SIGMA, payloads=payloads, loads=loads, differential=True
    )
    path = design.to_csv(tmp_path / "poses.csv")
    header = path.read_text().splitlines()[0].split(",")
    assert header[:2] == ["theta_joint1", "theta_joint2"] and "x" not in header
    assert header[-1] == "reference"
    template = sf.Measurements.from_csv(path, tips=False)
    np.testing.assert_array_equal(template.thetas[:5], thetas[design.rows])
    np.testing.assert_array_equal(template.reference, [5, 6, 7, 8, 9, -1, -1, -1, -1, -1])
    torque = template.loads[0].torque
    with pytest.warns(sf.BeamRangeWarning):
        tips = np.array(
            [
                arm.tip_position(t, p, loads=[sf.Wrench("tip", torque=torque[r])])
                for r, (t, p) in enumerate(zip(template.thetas, template.payloads))
            ]
        )
    meas = sf.Measurements(
        template.thetas,
        tips,
        template.payloads,
        template.loads,
        template.sigma,
        reference=template.reference.tolist(),
    )
    result = sf.identify(arm, meas, names)
    for n in names:
        assert result.parameters[n] == pytest.approx(design.nominal[n], rel=1e-8)
        assert result.std[n] == pytest.approx(design.std[n], rel=1e-6)


def test_test_pose_criterion(planar):
    """The test-pose design predicts a smaller working-pose variance than the D design."""
    arm, names = planar
    thetas, payloads, loads = planar_candidates(40, seed=4)
    work = np.random.default_rng(5).uniform(-1.0, 1.0, (6, 2))
    common = dict(sigma=SIGMA, payloads=payloads, loads=loads, test_poses=work, test_payloads=2.0)
    d = sf.design_experiment(arm, thetas, 4, names, criterion="D", **common)
    t = sf.design_experiment(arm, thetas, 4, names, criterion="test-pose", **common)
    assert t.test_std.shape == (6, 3) and d.test_std.shape == (6, 3)
    assert np.sum(t.test_std**2) <= np.sum(d.test_std**2) * (1 + 1e-12)
    assert t.objective == pytest.approx(np.sum(t.test_std**2), rel=1e-12)
    assert (
        np.linalg.slogdet(d.compliance_covariance)[1]
        <= np.linalg.slogdet(t.compliance_covariance)[1] + 1e-9
    )
    # the predicted tip std at a test pose, from the covariance and the tip's derivative
    _, At = sf.identification.sensitivity(arm, work, 2.0, (), names)
    var = np.einsum("ia,ab,ib->i", At, t.compliance_covariance, At).reshape(6, 3)
    np.testing.assert_allclose(t.test_std, np.sqrt(var), rtol=1e-10, atol=1e-18)
    assert "test-pose tip std" in t.to_markdown()


def test_bad_input(planar):
    arm, names = planar
    thetas, payloads, loads = planar_candidates()
    kw = dict(sigma=SIGMA, payloads=payloads, loads=loads)
    with raises_exactly(
        ParameterError,
        "count must be an integer from the number of parameters (3) to the number of "
        "candidates (10), got 2",
    ):
        sf.design_experiment(arm, thetas, 2, names, **kw)
    with raises_exactly(
        ParameterError,
        "count must be an integer from the number of parameters (3) to the number of "
        "candidates (10), got 11",
    ):
        sf.design_experiment(arm, thetas, 11, names, **kw)
    with raises_exactly(
        InvalidOptionError, "unknown criterion 'A'; expected one of 'D', 'test-pose'"
    ):
        sf.design_experiment(arm, thetas, 4, names, criterion="A", **kw)
    with raises_exactly(
        InvalidOptionError,
        "criterion 'test-pose' needs test_poses: the (M, n) joint angles [rad] where the "
        "arm will work (with test_payloads and test_loads)",
    ):
        sf.design_experiment(arm, thetas, 4, names, criterion="test-pose", **kw)
    with raises_exactly(
        MeasurementError,
        "design_experiment needs the measurement noise: give sigma [m] (one value or "
        "(N, 3)), or candidates with a sigma",
    ):
        sf.design_experiment(arm, thetas, 4, names, payloads=payloads, loads=loads)
    one = np.tile([0.3, -0.5], (6, 1))  # tip masses at one posture: joint2, link2 alike
    with pytest.raises(MeasurementError) as err:
        sf.design_experiment(
            arm,
            one,
            3,
            ["joint2.k", "link2.EIz"],
            sigma=SIGMA,
            payloads=[1.0, 2.0, 3.0, 1.0, 2.0, 3.0],
            differential=True,
        )
    assert re.match(
        r"the measurements cannot separate (joint2\.k, link2\.EIz|link2\.EIz, joint2\.k): "
        r"the combination [-+]1·\S+ [-+]1·\S+ \(of compliances scaled by their effect\) "
        r"leaves the tips unchanged \(condition number \S+ > 1e\+08\); measure more "
        r"postures or load directions, or leave one of them out of parameters$",
        str(err.value),
    )
    with raises_exactly(
        MeasurementError,
        "the measurements do not see 'shoulder_pan_joint.k': no measured tip moves with it "
        "(measure postures and loads that load it, or leave it out of parameters)",
    ):
        ur5_arm_ = ur5_arm()
        ur5_arm_.set_deflection_model(
            sf.BeamModel(ur5_arm_, UR5_SECTIONS, MAT, joint_stiffness=2e4)
        )
        sf.design_experiment(
            ur5_arm_,
            np.zeros((4, 6)),
            2,
            ["shoulder_pan_joint.k", "elbow_joint.k"],
            sigma=SIGMA,
            payloads=[1.0, 2.0, 3.0, 4.0],
        )
    with raises_exactly(InvalidOptionError, "differential must be True or False, got 'yes'"):
        sf.design_experiment(arm, thetas, 4, names, differential="yes", **kw)


def test_candidates_as_measurements(ur5):
    """A Measurements template (its own joint order and σ) is a candidate table."""
    arm, names = ur5
    thetas, payloads, loads = ur5_candidates(poses=4)
    order = list(reversed(arm.joint_names))
    table = sf.Measurements(
        thetas[:, ::-1], np.zeros((28, 3)), payloads, loads, SIGMA, joint_names=order
    )
    a = sf.design_experiment(arm, table, 8, names, tool=TOOL)
    b = sf.design_experiment(
        arm, thetas, 8, names, sigma=SIGMA, payloads=payloads, loads=loads, tool=TOOL
    )
    assert a.rows.tolist() == b.rows.tolist()
    np.testing.assert_array_equal(a.thetas, thetas[a.rows])
    assert "ExperimentDesign(8 rows, D, worst relative std" in repr(a)


def test_nonlinear_model_designs_alike():
    """Stiff strips: the nonlinear model's derivative (k = 4) gives the linear design's rows
    and std within 2 %."""
    arm = sf.load_reference_arm("planar")
    rng = np.random.default_rng(3)
    thetas, payloads = rng.uniform(-2, 2, (20, 2)), rng.uniform(0.5, 3, 20)
    names = ["joint1.k", "joint2.k", "link1.EIz"]
    designs = []
    for nonlinear in (False, True):
        extra = {"segments": 4} if nonlinear else {}
        arm.set_deflection_model(
            sf.BeamModel(
                arm,
                sf.RectangularSection(0.03, 0.02),
                MAT,
                joint_stiffness={"joint1": 2e4, "joint2": 1e4},
                nonlinear=nonlinear,
                **extra,
            )
        )
        designs.append(
            sf.design_experiment(
                arm, thetas, 5, names, sigma=SIGMA, payloads=payloads, differential=True
            )
        )
    linear, nonlinear = designs
    assert linear.rows.tolist() == nonlinear.rows.tolist()
    for n in names:
        assert nonlinear.std[n] == pytest.approx(linear.std[n], rel=0.02)
