"""Identification of joint and link stiffnesses from measured tips (issue 18, items 1-2).

The measurements are synthetic: each test builds a hidden truth as its own BeamModel with
the true sections and joint stiffnesses, computes its tips by the truth's own deflection
rows through forward kinematics, adds seeded noise, and identifies with a nominal model
whose values are off.
"""

from __future__ import annotations

import re
import threading

import numpy as np
import pinocchio as pin
import pytest
import scipy.stats
from helpers import ur5_arm

import semiflex_pin as sf
from semiflex_pin.exceptions import (
    InvalidOptionError,
    MeasurementError,
    ParameterError,
    ShapeError,
    UnknownNameError,
)
from semiflex_pin.identification import parameter_names, sensitivity
from semiflex_pin.identification.parameters import StiffnessSection

MAT = sf.Material.aluminium()
E, G = MAT.youngs_modulus, MAT.shear_modulus
SIGMA = 2e-5  # a laser tracker [m]
Z95 = 1.959963984540054


def truth_tips(arm, model, thetas, payloads, loads=(), tool=None):
    """The truth's tips: its own rows and Δθ through forward kinematics (plus a tool point)."""
    thetas = np.asarray(thetas, dtype=float)
    eps = model.batch(thetas, payloads, loads=loads, check_range=False)  # truth: no warning
    dth = model.joint_deflection_batch(thetas, payloads, loads=loads)
    out = np.zeros((len(thetas), 3))
    for r in range(len(thetas)):
        P = arm.forward_kinematics(thetas[r], eps[r], joint_deflection=dth[r])
        out[r] = P[:3, 3] + (P[:3, :3] @ tool if tool is not None else 0.0)
    return out


# ---------------------------------------------------------------------- the planar arm
PLANAR_NAMES = ["joint1.k", "joint2.k", "link1.EIz"]
# 30 x 12 mm strips, within the linear beam model's range under these loads; the truth's
# link1: the nominal area (EA is not identified) with another height
PLANAR_SECTION = sf.RectangularSection(0.03, 0.012)
PLANAR_TRUE_SECTION = sf.RectangularSection(0.03 * 0.012 / 0.013, 0.013)
PLANAR_TRUE = np.array([2.5e3, 0.8e3, E * PLANAR_TRUE_SECTION.iz])


@pytest.fixture(scope="module")
def planar():
    """(arm with the nominal model attached, the linear truth)."""
    arm = sf.load_reference_arm("planar")
    nominal = sf.BeamModel(arm, PLANAR_SECTION, MAT, joint_stiffness={"joint1": 2e3, "joint2": 1e3})
    sections = {"link1": PLANAR_TRUE_SECTION, "link2": PLANAR_SECTION}
    truth = sf.BeamModel(arm, sections, MAT, joint_stiffness={"joint1": 2.5e3, "joint2": 0.8e3})
    arm.set_deflection_model(nominal)
    return arm, truth


def planar_rows(rng, count):
    """Random postures, payloads [kg] and tip torques [N·m] of a planar design."""
    thetas = rng.uniform(-2.0, 2.0, (count, 2))
    payloads = rng.uniform(0.5, 3.0, count)
    torque = np.zeros((count, 3))
    torque[:, 1] = rng.uniform(-5.0, 5.0, count)  # about the plane's normal (y)
    return thetas, payloads, torque


def differential(arm, truth, rng, count, sigma=SIGMA, noise=True):
    """Loaded rows (payload and tip torque) and their unloaded references at the same poses."""
    thetas, payloads, torque = planar_rows(rng, count)
    loaded = truth_tips(arm, truth, thetas, payloads, [sf.Wrench("tip", torque=torque)])
    unloaded = truth_tips(arm, truth, thetas, np.zeros(count))
    tips = np.vstack([loaded, unloaded])
    if noise:
        tips = tips + sigma * rng.standard_normal(tips.shape)
    wrench = sf.Wrench("tip", torque=np.vstack([torque, np.zeros((count, 3))]))
    return sf.Measurements(
        np.vstack([thetas, thetas]),
        tips,
        np.concatenate([payloads, np.zeros(count)]),
        [wrench],
        sigma=sigma if noise else None,
        reference=list(range(count, 2 * count)) + [-1] * count,
    )


# ---------------------------------------------------------------------- ur5
UR5_JOINTS = [
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
]
UR5_LINKS = ["upper_arm_link", "forearm_link"]
UR5_NAMES = [f"{j}.k" for j in UR5_JOINTS] + [
    f"{link}.{kind}" for link in UR5_LINKS for kind in ("EIy", "EIz", "GJ")
]
UR5_NOMINAL_SECTIONS = {
    "upper_arm_link": sf.TubeSection(0.06, 0.003),
    "forearm_link": sf.TubeSection(0.05, 0.003),
}


def same_area_tube(tube, diameter):
    """A tube of another diameter and the area of ``tube`` (EA is not identified)."""
    area = tube.wall_thickness * (tube.outer_diameter - tube.wall_thickness)  # A / π
    return sf.TubeSection(diameter, (diameter - np.sqrt(diameter**2 - 4 * area)) / 2)


UR5_TRUE_SECTIONS = {
    "upper_arm_link": same_area_tube(UR5_NOMINAL_SECTIONS["upper_arm_link"], 0.056),
    "forearm_link": same_area_tube(UR5_NOMINAL_SECTIONS["forearm_link"], 0.053),
}
UR5_TRUE_K = dict(zip(UR5_JOINTS, [2.6e4, 1.5e4, 2.2e4, 1.7e4, 2.4e4, 1.8e4]))
UR5_TOOL = np.array([0.05, 0.02, 0.1])  # the tracker's reflector in tool0 [m]
UR5_REGISTRATION = (pin.exp3(np.array([0.1, 0.2, -0.3])), np.array([2.0, 1.0, 0.5]))


def ur5_true_values():
    values = [UR5_TRUE_K[j] for j in UR5_JOINTS]
    for link in UR5_LINKS:
        s = UR5_TRUE_SECTIONS[link]
        values += [E * s.iy, E * s.iz, G * s.torsion_constant]
    return np.array(values)


@pytest.fixture(scope="module")
def ur5():
    """(ur5 with the nominal model attached, the linear truth)."""
    arm = ur5_arm()
    arm.set_deflection_model(sf.BeamModel(arm, UR5_NOMINAL_SECTIONS, MAT, joint_stiffness=2e4))
    truth = sf.BeamModel(arm, UR5_TRUE_SECTIONS, MAT, joint_stiffness=UR5_TRUE_K)
    return arm, truth


def ur5_absolute(arm, truth, rng, count, sigma=SIGMA, noise=True):
    """Absolute tracker measurements of the tool point under payloads and tip wrenches."""
    thetas = rng.uniform(-np.pi, np.pi, (count, 6))
    payloads = rng.choice([0.0, 2.0, 5.0], count)
    loads = [sf.Wrench("tool0", rng.normal(0, 100, (count, 3)), rng.normal(0, 10, (count, 3)))]
    tips = truth_tips(arm, truth, thetas, payloads, loads, tool=UR5_TOOL)
    R, t = UR5_REGISTRATION
    tracker = tips @ R.T + t
    if noise:
        tracker = tracker + sigma * rng.standard_normal(tracker.shape)
    return sf.Measurements(thetas, tracker, payloads, loads, sigma=sigma if noise else None)


def relative_errors(result, names, true):
    return np.array([result.parameters[n] / v - 1.0 for n, v in zip(names, true)])


# ---------------------------------------------------------------------- exactness
def test_parameter_names(planar, ur5):
    assert parameter_names(planar[0].deflection_model) == (
        "joint1.k",
        "joint2.k",
        "link1.EA",
        "link1.EIz",
        "link2.EA",
        "link2.EIz",
    )
    assert parameter_names(ur5[0].deflection_model) == tuple(
        [f"{j}.k" for j in UR5_JOINTS]
        + [f"{link}.{k}" for link in UR5_LINKS for k in ("EA", "EIy", "EIz", "GJ")]
    )


def test_zero_noise_recovers_every_parameter_planar_differential(planar):
    arm, truth = planar
    meas = differential(arm, truth, np.random.default_rng(1), 8, noise=False)
    result = sf.identify(arm, meas, PLANAR_NAMES)
    assert np.abs(relative_errors(result, PLANAR_NAMES, PLANAR_TRUE)).max() < 1e-8
    assert result.rms < 1e-12 and result.chi2 is None and result.sigma < 1e-12


def test_zero_noise_recovers_every_parameter_planar_absolute(planar):
    """Absolute mode: the arm's own weight separates joint2.k and link2.EIz too."""
    arm, truth = planar
    rng = np.random.default_rng(2)
    thetas, payloads, _ = planar_rows(rng, 30)
    tips = truth_tips(arm, truth, thetas, payloads)
    R, t = pin.exp3(np.array([0.01, -0.02, 0.3])), np.array([1.0, 2.0, 3.0])
    meas = sf.Measurements(thetas, tips @ R.T + t, payloads)
    result = sf.identify(arm, meas, PLANAR_NAMES)
    assert np.abs(relative_errors(result, PLANAR_NAMES, PLANAR_TRUE)).max() < 1e-8
    np.testing.assert_allclose(result.nuisance["rotation"], R, atol=1e-12)
    np.testing.assert_allclose(result.nuisance["translation"], t, atol=1e-12)


def test_zero_noise_recovers_every_parameter_ur5(ur5):
    """12 parameters (6 joints, 2 links × EIy, EIz, GJ), registration and tool offset."""
    arm, truth = ur5
    meas = ur5_absolute(arm, truth, np.random.default_rng(3), 40, noise=False)
    result = sf.identify(arm, meas, UR5_NAMES)
    assert np.abs(relative_errors(result, UR5_NAMES, ur5_true_values())).max() < 1e-8
    np.testing.assert_allclose(result.nuisance["tool"], UR5_TOOL, atol=1e-12)
    np.testing.assert_allclose(result.nuisance["rotation"], UR5_REGISTRATION[0], atol=1e-12)


def test_result_model_and_predict(planar):
    """result.model is a new BeamModel with the values; predict is its tip with a std."""
    arm, truth = planar
    nominal = arm.deflection_model
    before = nominal.compliance.copy()
    meas = differential(arm, truth, np.random.default_rng(4), 8)
    result = sf.identify(arm, meas, PLANAR_NAMES)
    assert arm.deflection_model is nominal  # not touched
    np.testing.assert_array_equal(nominal.compliance, before)
    model = result.model
    assert isinstance(model, sf.BeamModel) and model is not nominal
    k = model.joint_stiffness
    assert k[0] == pytest.approx(result.parameters["joint1.k"], rel=1e-14)
    assert k[1] == pytest.approx(result.parameters["joint2.k"], rel=1e-14)
    theta = np.array([0.4, -0.9])
    tip, std = result.predict(theta, 1.5)
    assert tip.shape == std.shape == (3,) and (std[:2] > 0).all()
    arm.set_deflection_model(model)
    try:
        np.testing.assert_allclose(arm.tip_position(theta, 1.5), tip, atol=1e-14)
    finally:
        arm.set_deflection_model(nominal)
    tips, stds = result.predict(np.array([theta, theta]), [1.5, 1.5])
    np.testing.assert_allclose(tips[1], tip, atol=1e-15)
    np.testing.assert_allclose(stds[1], std, rtol=1e-12)


def test_to_markdown_and_statistics(planar):
    arm, truth = planar
    result = sf.identify(arm, differential(arm, truth, np.random.default_rng(5), 8), PLANAR_NAMES)
    text = result.to_markdown()
    assert text.startswith("| parameter | identified | std | nominal |\n|---|---:|---:|---:|\n")
    for name in PLANAR_NAMES:
        assert f"| `{name}` | {result.parameters[name]:.6g} |" in text
    assert "χ² = " in text and "condition number (scaled)" in text
    assert result.dof == 2 * 8 - 3
    assert result.residuals.shape == (8, 3) and (result.residuals[:, 2] == 0).all()
    np.testing.assert_array_equal(result.rows, np.arange(8))
    assert 0 < result.p_value < 1 and result.condition_number > 1
    # the survival function of χ²_ν, from scipy.stats here (the package does not import it)
    assert result.p_value == scipy.stats.chi2.sf(result.chi2, result.dof)
    assert result.covariance.shape == result.correlation.shape == (3, 3)
    np.testing.assert_allclose(np.diag(result.correlation), 1.0, atol=1e-12)
    np.testing.assert_allclose(
        np.sqrt(np.diag(result.covariance)), [result.std[n] for n in PLANAR_NAMES], rtol=1e-12
    )


def test_identify_is_thread_safe(planar):
    arm, truth = planar
    meas = differential(arm, truth, np.random.default_rng(6), 8)
    expected = sf.identify(arm, meas, PLANAR_NAMES).parameters
    out = []

    def run():
        out.append(sf.identify(arm, meas, PLANAR_NAMES).parameters)

    threads = [threading.Thread(target=run) for _ in range(3)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert out == [expected] * 3


# ---------------------------------------------------------------------- statistics
@pytest.mark.slow  # 200 identifications
def test_coverage_residuals_and_prediction_over_200_seeds(planar):
    """Linear model, 12 loaded rows and their references, σ = 20 µm, seeds 0..199.

    Measured once with these seeds: the 95 % intervals of the 600 (3 parameters × 200
    seeds) cover the truth 576 times (96.0 %); the residual RMS over σ of a difference
    (σ·√2) is 0.944 pooled (√(21/24) = 0.935 expected with 3 parameters fitted to 24
    values); held-out prediction errors over predict's std have RMS 0.936 (3 poses × 2
    axes × 200 seeds).
    """
    arm, truth = planar
    covered = 0
    squares = values = 0.0
    normalised = []
    for seed in range(200):
        rng = np.random.default_rng(seed)
        result = sf.identify(arm, differential(arm, truth, rng, 12), PLANAR_NAMES)
        estimate = np.array([result.parameters[n] for n in PLANAR_NAMES])
        std = np.array([result.std[n] for n in PLANAR_NAMES])
        covered += int(np.sum(np.abs(estimate - PLANAR_TRUE) <= Z95 * std))
        squares += float(np.sum(result.residuals[:, :2] ** 2))
        values += 24
        thetas, payloads, _ = planar_rows(rng, 3)
        tip, tip_std = result.predict(thetas, payloads)
        error = tip - truth_tips(arm, truth, thetas, payloads)
        normalised += list((error[:, :2] / tip_std[:, :2]).ravel())  # planar: x, y
    assert 0.93 * 600 <= covered <= 0.97 * 600, covered
    ratio = np.sqrt(squares / values) / (SIGMA * np.sqrt(2))
    assert 0.9 <= ratio <= 1.1, ratio
    rms = float(np.sqrt(np.mean(np.square(normalised))))
    assert 0.85 <= rms <= 1.15, rms


def test_residual_rms_over_sigma_ur5(ur5):
    """100 absolute measurements of ur5: residual RMS / σ, and χ² not rejected."""
    arm, truth = ur5
    result = sf.identify(arm, ur5_absolute(arm, truth, np.random.default_rng(7), 100), UR5_NAMES)
    assert 0.9 <= result.rms / SIGMA <= 1.1, result.rms / SIGMA
    assert result.p_value > 1e-3
    errors = relative_errors(result, UR5_NAMES, ur5_true_values())
    z = errors * ur5_true_values() / np.array([result.std[n] for n in UR5_NAMES])
    assert np.abs(z).max() < 4.0


def test_sigma_estimated_when_not_given(ur5):
    arm, truth = ur5
    meas = ur5_absolute(arm, truth, np.random.default_rng(8), 60)
    unknown = sf.Measurements(meas.thetas, meas.tips, meas.payloads, meas.loads)
    given = sf.identify(arm, meas, UR5_NAMES)
    estimated = sf.identify(arm, unknown, UR5_NAMES)
    assert estimated.chi2 is None and estimated.p_value is None
    assert 0.8 <= estimated.sigma / SIGMA <= 1.2
    for name in UR5_NAMES:
        assert estimated.parameters[name] == pytest.approx(given.parameters[name], rel=1e-9)
        ratio = estimated.std[name] / given.std[name]
        assert ratio == pytest.approx(estimated.sigma / SIGMA, rel=1e-6)


# ---------------------------------------------------------------------- nonlinear
@pytest.fixture(scope="module")
def soft():
    """The planar arm, whose linear model errs by up to 26 % of the deflection here."""
    arm = sf.load_reference_arm("planar")
    section = sf.RectangularSection(0.03, 0.006)
    joints = {"joint1": 2e3, "joint2": 1e3}
    truth_sections = {
        "link1": sf.RectangularSection(0.03 * 0.006 / 0.0065, 0.0065),
        "link2": section,
    }
    truth_joints = {"joint1": 2.5e3, "joint2": 0.8e3}
    truth = sf.BeamModel(
        arm, truth_sections, MAT, joint_stiffness=truth_joints, nonlinear=True, segments=4
    )
    linear = sf.BeamModel(arm, section, MAT, joint_stiffness=joints)
    nonlinear = sf.BeamModel(arm, section, MAT, joint_stiffness=joints, nonlinear=True, segments=4)
    true = np.array([2.5e3, 0.8e3, E * truth_sections["link1"].iz])
    return arm, truth, linear, nonlinear, true


def soft_measurements(arm, truth, rng, count, noise=True):
    thetas = rng.uniform(-2.0, 2.0, (count, 2))
    payloads = rng.uniform(0.5, 3.0, count)
    torque = np.zeros((count, 3))
    torque[:, 1] = rng.uniform(-5.0, 5.0, count)  # about the plane's normal (y)
    loaded = truth_tips(arm, truth, thetas, payloads, [sf.Wrench("tip", torque=torque)])
    unloaded = truth_tips(arm, truth, thetas, np.zeros(count))
    tips = np.vstack([loaded, unloaded])
    if noise:
        tips = tips + SIGMA * rng.standard_normal(tips.shape)
    return sf.Measurements(
        np.vstack([thetas, thetas]),
        tips,
        np.concatenate([payloads, np.zeros(count)]),
        [sf.Wrench("tip", torque=np.vstack([torque, np.zeros((count, 3))]))],
        sigma=SIGMA,
        reference=list(range(count, 2 * count)) + [-1] * count,
    )


def test_nonlinear_identifies_a_soft_arm_the_linear_model_cannot_fit(soft):
    arm, truth, linear, nonlinear, true = soft
    meas = soft_measurements(arm, truth, np.random.default_rng(9), 12)
    arm.set_deflection_model(linear)
    lin = sf.identify(arm, meas, PLANAR_NAMES)
    assert lin.p_value < 1e-3  # the linear model's χ² is rejected
    arm.set_deflection_model(nonlinear)
    fit = sf.identify(arm, meas, PLANAR_NAMES)
    assert fit.nonlinear and fit.p_value > 0.01
    z = [(fit.parameters[n] - v) / fit.std[n] for n, v in zip(PLANAR_NAMES, true)]
    assert np.abs(z).max() < 4.0
    assert fit.model.nonlinear
    # the nonlinear=False override fits the linear model with the nonlinear one attached
    assert sf.identify(arm, meas, PLANAR_NAMES, nonlinear=False).p_value == pytest.approx(
        lin.p_value, rel=1e-6, abs=1e-300
    )


def test_nonlinear_zero_noise_recovers_every_parameter(soft):
    arm, truth, _, nonlinear, true = soft
    arm.set_deflection_model(nonlinear)
    meas = soft_measurements(arm, truth, np.random.default_rng(10), 8, noise=False)
    result = sf.identify(arm, meas, PLANAR_NAMES)
    assert np.abs(relative_errors(result, PLANAR_NAMES, true)).max() < 1e-8


# ---------------------------------------------------------------------- derivatives
def _stiffness_model(arm, base, link_values, joint_values, nonlinear):
    """A BeamModel with given link stiffnesses {link: {kind: value}} and joint stiffnesses."""
    sections = {}
    for link in arm.flexible_links:
        s = base.sections[link]
        v = {"EA": E * s.area, "EIy": E * s.iy, "EIz": E * s.iz, "GJ": G * s.torsion_constant}
        v |= link_values.get(link, {})
        sections[link] = StiffnessSection(v["EA"] / E, v["EIy"] / E, v["EIz"] / E, v["GJ"] / G)
    return sf.BeamModel(
        arm, sections, MAT, joint_stiffness=joint_values, nonlinear=nonlinear, segments=3
    )


@pytest.mark.filterwarnings("ignore::semiflex_pin.BeamRangeWarning")  # its loads are large
@pytest.mark.parametrize("nonlinear", [False, True])
@pytest.mark.parametrize("robot", ["planar", "ur5"])
def test_sensitivity_matches_central_differences(robot, nonlinear, request):
    """d tip / d compliance of the seam against central differences of rebuilt models."""
    arm, _ = request.getfixturevalue(robot)
    base = arm.deflection_model
    names = [n for n in parameter_names(base) if not n.startswith("shoulder_pan")]
    names = [n for n in names if not n.startswith("wrist_3")]  # no torque from these loads
    joints = dict(zip(arm.joint_names, base.joint_stiffness))
    own = sf.load_reference_arm("planar") if robot == "planar" else ur5_arm()
    model = _stiffness_model(own, base, {}, joints, nonlinear)
    own.set_deflection_model(model)
    rng = np.random.default_rng(11)
    thetas = rng.uniform(-1.0, 1.0, (3, len(arm.joint_names)))
    com = (0.01, 0.02, 0.03) if robot == "ur5" else (0.01, 0.02, 0.0)  # planar: in its plane
    payloads = [1.0, 2.0, sf.Payload(1.5, com=com)]
    tips, A = sensitivity(own, thetas, payloads, parameters=names)
    expected = np.array([own.tip_position(t, p) for t, p in zip(thetas, payloads)])
    np.testing.assert_allclose(tips, expected, atol=1e-15)
    values = {}
    for link in arm.flexible_links:
        s = base.sections[link]
        values[link] = {
            "EA": E * s.area,
            "EIy": E * s.iy,
            "EIz": E * s.iz,
            "GJ": G * s.torsion_constant,
        }
    for a, name in enumerate(names):
        owner, kind = name.rsplit(".", 1)
        value = joints[owner] if kind == "k" else values[owner][kind]
        h = 1e-4 / value  # a relative step of 1e-4 in the compliance 1/value

        def tips_at(c, owner=owner, kind=kind):
            if kind == "k":
                m = _stiffness_model(own, base, {}, joints | {owner: 1.0 / c}, nonlinear)
            else:
                m = _stiffness_model(own, base, {owner: {kind: 1.0 / c}}, joints, nonlinear)
            poses = [
                own.forward_kinematics(t, m(t, p), joint_deflection=m.joint_deflection(t, p))
                for t, p in zip(thetas, payloads)
            ]
            return np.array([pose[:3, 3] for pose in poses]).ravel()

        c = 1.0 / value
        fd = (tips_at(c + h) - tips_at(c - h)) / (2 * h)
        scale = np.abs(fd).max()
        assert np.abs(A[:, a] - fd).max() <= 1e-5 * scale + 1e-12, name


# ---------------------------------------------------------------------- bad input
def test_unidentifiable_combination_is_refused(planar):
    """Under tip masses, a planar arm's joint2 spring and link2's bending move the tip alike
    (a tip torque bends link2 otherwise: it would separate them)."""
    arm, truth = planar
    thetas, payloads, _ = planar_rows(np.random.default_rng(12), 8)
    loaded = truth_tips(arm, truth, thetas, payloads)
    unloaded = truth_tips(arm, truth, thetas, np.zeros(8))
    meas = sf.Measurements(
        np.vstack([thetas, thetas]),
        np.vstack([loaded, unloaded]),
        np.concatenate([payloads, np.zeros(8)]),
        reference=list(range(8, 16)) + [-1] * 8,
    )
    pattern = (
        r"the measurements cannot separate (joint2\.k, link2\.EIz|link2\.EIz, joint2\.k): "
        r"the combination [-+]1·\S+ [-+]1·\S+ \(of compliances scaled by their effect\) "
        r"leaves the tips unchanged \(condition number \S+ > 1e\+08\); measure more "
        r"postures or load directions, or leave one of them out of parameters$"
    )
    with pytest.raises(MeasurementError, match=pattern):
        sf.identify(arm, meas, ["joint2.k", "link2.EIz"])


def test_one_posture_cannot_separate_three_parameters(planar):
    arm, truth = planar
    thetas = np.tile([0.3, -0.5], (6, 1))
    payloads = np.array([1.0, 2.0, 3.0, 0.0, 0.0, 0.0])
    tips = truth_tips(arm, truth, thetas, payloads)
    meas = sf.Measurements(thetas, tips, payloads, reference=[3, 4, 5, -1, -1, -1])
    with pytest.raises(MeasurementError, match=r"^the measurements cannot separate "):
        sf.identify(arm, meas, PLANAR_NAMES)


def test_a_parameter_no_tip_sees_is_refused(ur5):
    arm, truth = ur5
    thetas = np.zeros((4, 6))
    payloads = np.array([1.0, 2.0, 0.0, 0.0])
    tips = truth_tips(arm, truth, thetas, payloads)
    meas = sf.Measurements(thetas, tips, payloads, reference=[2, 3, -1, -1])
    with pytest.raises(MeasurementError) as err:
        sf.identify(arm, meas, ["shoulder_pan_joint.k", "elbow_joint.k"])
    assert str(err.value) == (
        "the measurements do not see 'shoulder_pan_joint.k': no measured tip moves with it "
        "(measure postures and loads that load it, or leave it out of parameters)"
    )


def test_fewer_measurements_than_unknowns(planar):
    arm, truth = planar
    meas = differential(arm, truth, np.random.default_rng(13), 1)
    with pytest.raises(MeasurementError) as err:
        sf.identify(arm, meas, PLANAR_NAMES)
    assert str(err.value) == (
        "1 measurement(s) give 2 values, fewer than the 3 unknowns (joint1.k, joint2.k, "
        "link1.EIz): measure more rows"
    )


def test_unknown_parameter_names_the_valid_ones(planar):
    arm, _ = planar
    meas = differential(arm, planar[1], np.random.default_rng(14), 4)
    valid = "joint1.k, joint2.k, link1.EA, link1.EIz, link2.EA, link2.EIz"
    with pytest.raises(UnknownNameError) as err:
        sf.identify(arm, meas, ["joint2.K"])
    assert str(err.value) == (
        "unknown parameter 'joint2.K' (the closest: 'joint2.k', 'joint1.k', 'link2.EA'); "
        f"valid names are: {valid}"
    )
    with pytest.raises(UnknownNameError) as err:  # a planar link does not bend out of plane
        sf.identify(arm, meas, ["link2.EIy"])
    assert str(err.value) == (
        f"unknown parameter 'link2.EIy' (the closest: 'link2.EIz', 'link2.EA', 'link1.EIz'); "
        f"valid names are: {valid}"
    )
    with pytest.raises(ParameterError, match="^parameter 'joint1.k' is given twice$"):
        sf.identify(arm, meas, ["joint1.k", "joint1.k"])
    with pytest.raises(ParameterError, match=r"^parameters must be a non-empty list"):
        sf.identify(arm, meas, "joint1.k")


def test_a_fit_that_leaves_the_bounds_is_refused(planar):
    """Tips that move against the loads: a negative stiffness, refused by name."""
    arm, truth = planar
    rng = np.random.default_rng(15)
    meas = differential(arm, truth, rng, 8, noise=False)
    count = 8
    flipped = meas.tips.copy()
    flipped[:count] = 2 * meas.tips[count:] - meas.tips[:count]  # deflections reversed
    bad = sf.Measurements(meas.thetas, flipped, meas.payloads, meas.loads, reference=meas.reference)
    with pytest.raises(ParameterError) as err:
        sf.identify(arm, bad, PLANAR_NAMES)
    assert re.fullmatch(
        r"the fit leaves the physical bounds: (joint1\.k|joint2\.k|link1\.EIz) comes out as "
        r"-\S+ \(compliance -\S+ <= 0\), but a stiffness must be > 0; the measurements do "
        r"not support it \(too noisy, or a model that does not describe them\)",
        str(err.value),
    ), str(err.value)


def test_identify_needs_a_beam_model():
    arm = sf.load_reference_arm("planar")
    arm.set_deflection_model(None)
    meas = sf.Measurements(np.zeros((4, 2)), np.zeros((4, 3)), 1.0)
    with pytest.raises(InvalidOptionError, match="^no deflection model attached"):
        sf.identify(arm, meas, ["joint1.k"])
    arm.set_deflection_model(
        sf.BeamModel(arm, sf.RectangularSection(0.03, 0.006), MAT, timoshenko=True)
    )
    with pytest.raises(InvalidOptionError) as err:
        sf.identify(arm, meas, ["link1.EIz"])
    assert str(err.value) == (
        "identify: the identification fits Euler–Bernoulli compliances; the attached "
        "BeamModel has timoshenko=True (build it with timoshenko=False)"
    )


def test_theta_columns_must_match_the_arm(planar):
    arm, truth = planar
    meas = differential(arm, truth, np.random.default_rng(16), 4)
    wide = sf.Measurements(
        np.hstack([meas.thetas, meas.thetas[:, :1]]),
        meas.tips,
        meas.payloads,
        meas.loads,
        reference=meas.reference,
    )
    with pytest.raises(ShapeError) as err:
        sf.identify(arm, wide, PLANAR_NAMES)
    assert str(err.value) == (
        "measurements have 3 joint angles per row, the arm has 2 joints (joint1, joint2)"
    )
    named = sf.Measurements(
        meas.thetas[:, ::-1],
        meas.tips,
        meas.payloads,
        meas.loads,
        reference=meas.reference,
        joint_names=["joint2", "joint1"],
    )
    assert sf.identify(arm, named, PLANAR_NAMES).parameters == pytest.approx(
        sf.identify(arm, meas, PLANAR_NAMES).parameters, rel=1e-12
    )
    misspelt = sf.Measurements(
        meas.thetas, meas.tips, meas.payloads, meas.loads, joint_names=["joint1", "joint_2"]
    )
    with pytest.raises(MeasurementError) as err:
        sf.identify(arm, misspelt, PLANAR_NAMES)
    assert str(err.value) == (
        "column 'theta_joint_2' names no joint of the arm (did you mean 'theta_joint2'?); "
        "its joints are: joint1, joint2"
    )


def test_sensitivity_seam(ur5):
    """The seam a design of experiments uses: tips and d tip / d compliance, rows x, y, z."""
    arm, _ = ur5
    thetas = np.random.default_rng(17).uniform(-1, 1, (5, 6))
    tips, A = sensitivity(arm, thetas, 2.0, parameters=UR5_NAMES[:3])
    assert tips.shape == (5, 3) and A.shape == (15, 3)
    np.testing.assert_allclose(tips, [arm.tip_position(t, 2.0) for t in thetas], atol=1e-15)
    every_tips, every = sensitivity(arm, thetas, 2.0)  # every finite parameter
    assert every.shape == (15, len(parameter_names(arm.deflection_model)))
    np.testing.assert_allclose(every[:, :3], A, rtol=1e-12, atol=0)


def test_rows_sharing_a_reference_are_correlated(planar):
    """Three loaded rows per unloaded reference: χ² = rᵀ·Σ⁻¹·r with the reference's σ² shared."""
    arm, truth = planar
    rng = np.random.default_rng(18)
    poses, payloads, torque = planar_rows(rng, 6)
    thetas = np.vstack([np.repeat(poses, 3, axis=0), poses])  # 18 loaded rows, 6 references
    masses = np.concatenate([np.tile([1.0, 2.0, 3.0], 6), np.zeros(6)])
    torques = np.vstack([np.repeat(torque, 3, axis=0), np.zeros((6, 3))])
    wrench = sf.Wrench("tip", torque=torques)
    tips = truth_tips(arm, truth, thetas, masses, [wrench])
    sigma = rng.uniform(1e-5, 3e-5, (24, 3))
    tips = tips + sigma * rng.standard_normal(tips.shape)
    reference = [18 + a // 3 for a in range(18)] + [-1] * 6
    meas = sf.Measurements(thetas, tips, masses, [wrench], sigma, reference=reference)
    result = sf.identify(arm, meas, PLANAR_NAMES)
    chi2 = 0.0
    for x in range(2):
        cov = np.diag(sigma[:18, x] ** 2)
        for a in range(18):
            for b in range(18):
                if reference[a] == reference[b]:
                    cov[a, b] += sigma[reference[a], x] ** 2
        r = result.residuals[:, x]
        chi2 += float(r @ np.linalg.solve(cov, r))
    assert result.chi2 == pytest.approx(chi2, rel=1e-10)
    assert result.dof == 36 - 3


def test_bad_options(planar):
    arm, truth = planar
    meas = differential(arm, truth, np.random.default_rng(19), 4)
    with pytest.raises(InvalidOptionError) as err:
        sf.identify(arm, meas, PLANAR_NAMES, nonlinear="yes")
    assert str(err.value) == "nonlinear must be None, True or False, got 'yes'"
    with pytest.raises(ParameterError) as err:
        sf.identify(arm, meas, PLANAR_NAMES, max_iterations=0)
    assert str(err.value) == "max_iterations must be an integer >= 1, got 0"
    with pytest.raises(ParameterError) as err:
        sf.identify(arm, meas.tips, PLANAR_NAMES)
    assert str(err.value).startswith("measurements must be a sf.Measurements, got array(")


def test_nonlinear_zero_noise_recovers_every_parameter_ur5():
    """The spatial nonlinear model (k = 3): 12 parameters, registration and tool offset."""
    arm = ur5_arm()
    arm.set_deflection_model(
        sf.BeamModel(
            arm, UR5_NOMINAL_SECTIONS, MAT, joint_stiffness=2e4, nonlinear=True, segments=3
        )
    )
    truth = sf.BeamModel(
        arm, UR5_TRUE_SECTIONS, MAT, joint_stiffness=UR5_TRUE_K, nonlinear=True, segments=3
    )
    meas = ur5_absolute(arm, truth, np.random.default_rng(20), 30, noise=False)
    result = sf.identify(arm, meas, UR5_NAMES)
    assert result.nonlinear
    assert np.abs(relative_errors(result, UR5_NAMES, ur5_true_values())).max() < 1e-8
    np.testing.assert_allclose(result.nuisance["tool"], UR5_TOOL, atol=1e-11)
