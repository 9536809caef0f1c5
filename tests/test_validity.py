"""Tests of semiflex_pin.deflection.validity: the linear beam model's error, measured.

The estimate (the nonlinear model at 3 segments per link) is checked against the same
beams solved with many more segments (k = 16 here, k = 32 in the study), which converges
to the elastica (tests/test_nonlinear.py), on random spatial arms that carry torsion.
"""

from __future__ import annotations

import gc
import math
import warnings

import numpy as np
import pinocchio as pin
import pytest
from helpers import skew_arm, ur5_arm

import semiflex_pin as sf
from semiflex_pin.deflection.validity import tip_error

ALU = sf.Material.aluminium()
G = 9.81


def log_uniform(rng, low: float, high: float) -> float:
    return float(np.exp(rng.uniform(np.log(low), np.log(high))))


def tilted_gravity(rng, max_tilt: float, upright: float) -> np.ndarray:
    """Gravity [m/s²] tilted off −z by up to ``max_tilt`` [rad] (−z itself with probability
    ``upright``), in a random azimuth."""
    tilt = 0.0 if rng.random() < upright else rng.uniform(0.0, max_tilt)
    azimuth = rng.uniform(0.0, 2.0 * np.pi)
    return G * np.array(
        [np.sin(tilt) * np.cos(azimuth), np.sin(tilt) * np.sin(azimuth), -np.cos(tilt)]
    )


def spatial_cases():
    """(name, arm, sections, sample) per family; sample(rng) -> (theta, payload, gravity).

    * the spatial reference arm with a soft bar (20 × 10 mm) under gravity tilted out of
      its plane, so that link 1 carries link 2's out-of-plane load as torsion;
    * the same arm near upright, compressed (a 25 × 2 mm tube);
    * ur5 with soft tubes (30 × 1.5, 25 × 1.5 mm), whose shoulder and elbow offsets load
      its links in torsion, a fifth of the samples near upright;
    * a 3-link arm whose joint axes are skewed (no plane), links of a 12 mm round bar.
    """
    ref = sf.load_reference_arm("spatial")

    def ref_tilted(rng):
        theta = rng.uniform(-np.pi, np.pi, 2)
        return theta, log_uniform(rng, 0.2, 20.0), tilted_gravity(rng, 1.2, 0.15)

    def ref_upright(rng):
        theta = np.array([np.pi / 2 + rng.normal(0.0, 0.3), rng.normal(0.0, 0.5)])
        return theta, log_uniform(rng, 0.2, 20.0), np.array([0.0, 0.0, -G])

    ur5 = ur5_arm()
    soft = {
        "upper_arm_link": sf.TubeSection(0.03, 0.0015),
        "forearm_link": sf.TubeSection(0.025, 0.0015),
    }

    def ur5_random(rng):
        theta = rng.uniform(-np.pi, np.pi, 6)
        if rng.random() < 0.2:
            theta[1], theta[2] = -np.pi / 2 + rng.normal(0.0, 0.2), rng.normal(0.0, 0.3)
        return theta, log_uniform(rng, 0.5, 50.0), np.array([0.0, 0.0, -G])

    skew = skew_arm()

    def skew_random(rng):
        theta = rng.uniform(-3.0, 3.0, 3)
        theta[2] = rng.uniform(-0.2, 0.2)  # the prismatic joint [m]
        return theta, log_uniform(rng, 0.5, 50.0), tilted_gravity(rng, 1.5, 0.0)

    return [
        ("reference, tilted gravity", ref, sf.RectangularSection(0.02, 0.01), ref_tilted),
        ("reference, upright", ref, sf.TubeSection(0.025, 0.002), ref_upright),
        ("ur5", ur5, soft, ur5_random),
        ("skewed 3-link", skew, sf.CircularSection(0.012), skew_random),
    ]


def measure(count: int, segments: int, seed: int) -> dict[str, np.ndarray]:
    """Per configuration: the true error (nonlinear at ``segments``), the estimate, the bound.

    ``count`` configurations of each family of :func:`spatial_cases`; the arms' gravity is
    restored afterwards. Returns arrays ``true``, ``estimate``, ``bound``, ``warned`` and
    ``kinematic`` (the first-order kinematics of the linear rows against their exact
    kinematics, relative to the tip deflection).
    """
    rng = np.random.default_rng(seed)
    out: dict[str, list] = {k: [] for k in ("true", "estimate", "bound", "warned", "kinematic")}
    for _, arm, sections, sample in spatial_cases():
        gravity = arm.model.gravity.copy()
        linear = sf.BeamModel(arm, sections, ALU)
        reference = sf.BeamModel(arm, sections, ALU, nonlinear=True, segments=segments)
        for _ in range(count):
            theta, payload, g = sample(rng)
            arm.model.gravity = pin.Motion(g, np.zeros(3))
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                rows = linear(theta, payload)
            try:
                true = tip_error(arm, theta, rows, reference(theta, payload))[0]
            except sf.ConvergenceError:
                continue  # beyond buckling: no reference
            out["true"].append(true)
            out["estimate"].append(linear.geometric_error(theta, payload))
            out["bound"].append(linear.error_bound(rows))
            out["warned"].append(any(w.category is sf.BeamRangeWarning for w in caught))
            exact = arm.forward_kinematics(theta, rows)[:3, 3]
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", sf.LinearizationWarning)  # angles > 0.1 rad
                first = arm.forward_kinematics(theta, rows, linearized=True)[:3, 3]
            rigid = arm.forward_kinematics(theta)[:3, 3]
            out["kinematic"].append(np.linalg.norm(first - exact) / np.linalg.norm(exact - rigid))
        arm.model.gravity = gravity
        del reference  # its Data grows as nv³ (k = 32: about 2 GB)
        gc.collect()
    return {k: np.array(v) for k, v in out.items()}


def check_study(result: dict[str, np.ndarray], ratio: float) -> None:
    """The estimate within ``ratio`` of the truth at and above 1 %, the bound above it,
    and the warning where (and only where) the estimate passes 1 %."""
    true, estimate = result["true"], result["estimate"]
    above = true >= 0.01
    assert above.sum() >= 0.3 * true.size and (~above).sum() >= 0.1 * true.size
    r = estimate[above] / true[above]
    assert 1 / ratio <= r.min() and r.max() <= ratio, np.percentile(r, [0, 50, 100])
    # the bound is above the estimate wherever it matters (it decides when to solve)
    assert (result["bound"] >= np.minimum(estimate, 0.01)).all()
    assert (result["warned"] == (estimate > 0.01)).all()
    assert not result["warned"][true < 0.0095].any()  # silent below 1 %
    assert result["warned"][true > 0.0105].all()


def test_the_estimate_is_within_10_percent_of_a_16_segment_solve():
    # 40 random spatial configurations; the study below does 400 against k = 32
    result = measure(10, 16, seed=11)
    check_study(result, ratio=1.1)


@pytest.mark.slow
def test_study_against_32_segments():
    # the measurement behind the docs' figures: >= 100 configurations against k = 32
    result = measure(100, 32, seed=2017)
    check_study(result, ratio=1.1)
    above = result["true"] >= 0.01
    r = result["estimate"][above] / result["true"][above]
    print("\nestimate / true (true >= 1 %):", above.sum(), "of", above.size, "configurations")
    print("  min, 5 %, median, 95 %, max:", np.percentile(r, [0, 5, 50, 95, 100]).round(3))
    print("  bound / estimate:", np.percentile(result["bound"][above] / result["estimate"][above], [0, 50, 100]).round(2))
    k = result["kinematic"][above]
    print("  first-order kinematics of the rows vs exact:", np.percentile(k, [0, 5, 50, 95, 100]).round(4))
