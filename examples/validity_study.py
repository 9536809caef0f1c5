"""The linear beam model's validity estimate against a 32-segment nonlinear solve.

On random spatial configurations of the reference arm (spatial rows; gravity tilted out of
its plane, so that link 1 carries link 2's load as torsion; and near upright, compressed)
and of a UR5 with soft aluminium tubes (its shoulder and elbow offsets twist the links),
under payload bodies whose centre of mass is off the tip frame and random tip wrenches
(dead and follower), it compares:

* the true error e of the linear beam model: its tip error relative to the tip
  deflection, against ``NonlinearBeamModel(..., segments=32)``;
* the estimate ``BeamModel.geometric_error`` (a 3-segment nonlinear solve) and the
  :class:`~semiflex_pin.BeamRangeWarning` (silent below 1 %);
* a fully linear frame (the same rows, their tip displacement to first order) against
  the model's exact kinematics of its rows.

Prints the distribution (min, median, max) of estimate / e where e >= 1 %, the
warnings, and the frame's difference. ``tests/test_validity.py`` asserts the same study.

    python examples/validity_study.py [--count N] [--segments K] [--seed S]
"""

from __future__ import annotations

import argparse
import gc
import time
import warnings
from collections.abc import Callable

import example_robot_data
import numpy as np
import pinocchio as pin

import semiflex_pin as sf
from semiflex_pin.deflection.validity import tip_error

ALU = sf.Material.aluminium()
G = 9.81
#: (theta, payload, loads, gravity) of one random configuration.
Sample = tuple[np.ndarray, sf.Payload, list[sf.Wrench], np.ndarray]


def log_uniform(rng: np.random.Generator, low: float, high: float) -> float:
    """A number between ``low`` and ``high``, uniform in its logarithm."""
    return float(np.exp(rng.uniform(np.log(low), np.log(high))))


def tilted_gravity(rng: np.random.Generator, max_tilt: float) -> np.ndarray:
    """Gravity [m/s²] tilted off −z by up to ``max_tilt`` [rad], in a random azimuth."""
    tilt = rng.uniform(0.0, max_tilt)
    azimuth = rng.uniform(0.0, 2.0 * np.pi)
    return G * np.array(
        [np.sin(tilt) * np.cos(azimuth), np.sin(tilt) * np.sin(azimuth), -np.cos(tilt)]
    )


def payload_body(rng: np.random.Generator, mass: float, offset: float) -> sf.Payload:
    """A ball of radius 3 cm and ``mass`` [kg] whose centre is up to ``offset`` [m] off."""
    com = rng.uniform(-offset, offset, 3)
    return sf.Payload(mass, com=com, inertia=np.eye(3) * 0.4 * mass * 0.03**2)


def tip_wrench(rng: np.random.Generator, frame: str, force: float, torque: float) -> sf.Wrench:
    """A random force of ``force`` [N] and torque up to ``torque`` [N·m], dead or follower."""
    direction = rng.normal(size=3)
    return sf.Wrench(
        frame,
        force=force * direction / np.linalg.norm(direction),
        torque=rng.uniform(-torque, torque, 3),
        expressed="local" if rng.random() < 0.5 else "world",
    )


def spatial_cases() -> list[tuple[str, sf.FlexibleArm, object, Callable[..., Sample]]]:
    """(name, arm, sections, sample) per family; sample(rng) -> :data:`Sample`."""
    ref = sf.load_reference_arm("spatial")
    ref_tip = ref.tip_frame

    def ref_tilted(rng: np.random.Generator) -> Sample:
        theta = rng.uniform(-np.pi, np.pi, 2)
        mass = log_uniform(rng, 0.2, 10.0)
        loads = [tip_wrench(rng, ref_tip, log_uniform(rng, 0.5, 50.0), 1.0)]
        return theta, payload_body(rng, mass, 0.1), loads, tilted_gravity(rng, 1.2)

    def ref_upright(rng: np.random.Generator) -> Sample:
        theta = np.array([np.pi / 2 + rng.normal(0.0, 0.3), rng.normal(0.0, 0.5)])
        mass = log_uniform(rng, 0.2, 20.0)
        loads = [tip_wrench(rng, ref_tip, log_uniform(rng, 0.1, 10.0), 0.3)]
        return theta, payload_body(rng, mass, 0.05), loads, np.array([0.0, 0.0, -G])

    ur5 = sf.FlexibleArm.from_urdf(
        example_robot_data.load("ur5").urdf,
        flexible_links=["upper_arm_link", "forearm_link"],
        dofs="spatial",
        tip_frame="tool0",
    )
    soft = {
        "upper_arm_link": sf.TubeSection(0.03, 0.0015),
        "forearm_link": sf.TubeSection(0.025, 0.0015),
    }

    def ur5_random(rng: np.random.Generator) -> Sample:
        theta = rng.uniform(-np.pi, np.pi, 6)
        if rng.random() < 0.2:  # near upright
            theta[1], theta[2] = -np.pi / 2 + rng.normal(0.0, 0.2), rng.normal(0.0, 0.3)
        mass = log_uniform(rng, 0.5, 30.0)
        loads = [tip_wrench(rng, "tool0", log_uniform(rng, 1.0, 100.0), 5.0)]
        return theta, payload_body(rng, mass, 0.15), loads, np.array([0.0, 0.0, -G])

    return [
        ("reference, tilted gravity", ref, sf.RectangularSection(0.02, 0.01), ref_tilted),
        ("reference, upright", ref, sf.TubeSection(0.025, 0.002), ref_upright),
        ("ur5", ur5, soft, ur5_random),
    ]


def fully_linear_difference(arm: sf.FlexibleArm, theta: np.ndarray, rows: np.ndarray) -> float:
    """A fully linear frame against the model's exact kinematics of the same rows.

    The frame's tip is p(θ, 0) + (∂p/∂ε)·ε, first order in the deflection (a central
    difference along ε, exact for that term to about 1e-8 of it); the model's is
    p(θ, ε). Returns their distance relative to the model's tip deflection.
    """
    h = 1e-4

    def tip(eps: np.ndarray) -> np.ndarray:
        return arm.forward_kinematics(theta, eps)[:3, 3]

    rigid = tip(np.zeros_like(rows))
    linear = rigid + (tip(h * rows) - tip(-h * rows)) / (2 * h)
    exact = tip(rows)
    return float(np.linalg.norm(linear - exact) / np.linalg.norm(exact - rigid))


def measure(count: int, segments: int = 32, seed: int = 2017) -> dict[str, np.ndarray]:
    """Per configuration: the true error, the estimate, the bound, the warning, the frame.

    ``count`` configurations of each family of :func:`spatial_cases`, solved at
    ``segments`` per link for the truth (configurations past buckling, where the
    reference finds no equilibrium, are skipped); the arms' gravity is restored
    afterwards.

    Returns:
        Arrays ``family`` (index into :func:`spatial_cases`), ``true``, ``estimate``,
        ``bound``, ``warned`` and ``frame`` (:func:`fully_linear_difference`).
    """
    rng = np.random.default_rng(seed)
    out: dict[str, list] = {
        k: [] for k in ("family", "true", "estimate", "bound", "warned", "frame")
    }
    for family, (_, arm, sections, sample) in enumerate(spatial_cases()):
        gravity = arm.model.gravity.copy()
        linear = sf.BeamModel(arm, sections, ALU)
        reference = sf.NonlinearBeamModel(arm, sections, ALU, segments=segments)
        for _ in range(count):
            theta, payload, loads, g = sample(rng)
            arm.model.gravity = pin.Motion(g, np.zeros(3))
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                rows = linear(theta, payload, loads)
            try:
                true = tip_error(arm, theta, rows, reference(theta, payload, loads))[0]
            except sf.ConvergenceError:
                continue  # beyond buckling: no reference
            out["family"].append(family)
            out["true"].append(true)
            out["estimate"].append(linear.geometric_error(theta, payload, loads))
            out["bound"].append(linear.error_bound(rows))
            out["warned"].append(any(w.category is sf.BeamRangeWarning for w in caught))
            out["frame"].append(fully_linear_difference(arm, theta, rows))
        arm.model.gravity = gravity
        del reference  # its pin.Data grows as nv³ (k = 32: about 2 GB)
        gc.collect()
    return {k: np.array(v) for k, v in out.items()}


def report(result: dict[str, np.ndarray]) -> str:
    """The study's figures as text: the ratio distribution, the warnings, the frame."""
    true, estimate, warned = result["true"], result["estimate"], result["warned"]
    above = true >= 0.01
    r = estimate[above] / true[above]
    names = [name for name, *_ in spatial_cases()]
    lines = [
        f"{true.size} configurations, {above.sum()} with a true error >= 1 %",
        "estimate / true error where true >= 1 %: min {:.3f}, median {:.3f}, max {:.3f}".format(
            *np.percentile(r, [0, 50, 100])
        ),
        f"warned: {warned.sum()}; below 1 % and warned: {(warned & ~above).sum()}; "
        f"at or above 1 % and silent: {(~warned & above).sum()}",
        "cheap bound / true error where true >= 1 %: min {:.2f}, median {:.2f}".format(
            *np.percentile(result["bound"][above] / true[above], [0, 50])
        ),
    ]
    for family, name in enumerate(names):
        mine = (result["family"] == family) & above
        if mine.any():
            ratio = estimate[mine] / true[mine]
            lines.append(
                f"  {name}: {mine.sum()} >= 1 %, ratio {ratio.min():.3f} to {ratio.max():.3f}"
            )
    frame = result["frame"]
    for family, name in enumerate(names):
        mine = (result["family"] == family) & above
        if mine.any():
            lines.append(
                f"fully linear frame vs the exact kinematics of the rows, {name} (e >= 1 %): "
                "median {:.2%}, 95th percentile {:.2%}, max {:.2%}".format(
                    *np.percentile(frame[mine], [50, 95, 100])
                )
            )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Run the study and print its figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--count", type=int, default=12, help="configurations per family")
    parser.add_argument("--segments", type=int, default=32, help="segments of the truth")
    parser.add_argument("--seed", type=int, default=2017)
    args = parser.parse_args(argv)
    start = time.perf_counter()
    result = measure(args.count, args.segments, args.seed)
    print(report(result))
    print(f"({time.perf_counter() - start:.0f} s, truth at k = {args.segments})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
