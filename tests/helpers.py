"""Shared assertions and fixtures data for the semiflex_pin tests."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
REFERENCE_URDF = REPO / "urdf" / "semiflex_2dof.urdf"


def assert_close(actual, expected, atol: float = 1e-12, rtol: float = 0.0, what: str = "") -> None:
    """Arrays equal within tolerances, with the largest deviation in the message."""
    actual = np.asarray(actual, dtype=float)
    expected = np.asarray(expected, dtype=float)
    assert actual.shape == expected.shape, f"{what}: shape {actual.shape} != {expected.shape}"
    err = np.abs(actual - expected)
    tol = atol + rtol * np.abs(expected)
    worst = float(err.max()) if err.size else 0.0
    assert (err <= tol).all(), f"{what}: max deviation {worst:.3e} exceeds atol={atol}, rtol={rtol}"


def assert_rigid(T, atol: float = 1e-12) -> None:
    """A (4, 4) homogeneous matrix with an orthonormal, right-handed rotation."""
    T = np.asarray(T)
    R = T[:3, :3]
    assert_close(R.T @ R, np.eye(3), atol=atol, what="R^T R")
    assert abs(np.linalg.det(R) - 1.0) < atol
    assert_close(T[3], [0, 0, 0, 1], atol=0, what="last row")


def raises_exactly(exc_type: type[BaseException], message: str):
    """pytest.raises for exactly this class and exactly this message."""
    return pytest.raises(exc_type, match="^" + re.escape(message) + "$")


def numerical_jacobian(f, x, eps: float = 1e-6) -> np.ndarray:
    """Central finite-difference Jacobian of f at x, shape f(x).shape + x.shape."""
    x = np.asarray(x, dtype=float)
    f0 = np.asarray(f(x))
    J = np.zeros(f0.shape + x.shape)
    for idx in np.ndindex(x.shape):
        dx = np.zeros_like(x)
        dx[idx] = eps
        J[(...,) + idx] = (np.asarray(f(x + dx)) - np.asarray(f(x - dx))) / (2 * eps)
    return J


def ur5_arm(beam: bool = False):
    """example-robot-data's UR5 with flexible upper arm and forearm (spatial, tip tool0).

    Args:
        beam: Attach a BeamModel of aluminium tubes (60×3 mm upper arm, 50×3 mm forearm).
    """
    import example_robot_data

    import semiflex_pin as sf

    arm = sf.FlexibleArm.from_urdf(
        example_robot_data.load("ur5").urdf,
        flexible_links=["upper_arm_link", "forearm_link"],
        dofs="spatial",
        tip_frame="tool0",
    )
    if beam:
        sections = {
            "upper_arm_link": sf.TubeSection(0.06, 0.003),
            "forearm_link": sf.TubeSection(0.05, 0.003),
        }
        arm.set_deflection_model(sf.BeamModel(arm, sections, sf.Material.aluminium()))
    return arm


def robot_urdf(name: str) -> Path:
    """Path of an example-robot-data robot's URDF (the test is skipped without the package)."""
    example_robot_data = pytest.importorskip("example_robot_data")
    return Path(example_robot_data.load(name).urdf)


def run_isolated(code: str, timeout: float = 120.0, memory: int = 2 * 1024**3):
    """Run Python code in a fresh interpreter with its address space capped, and return it.

    For code that hung with growing memory before a fix: the cap turns that into a
    MemoryError within seconds instead of filling the machine.
    """
    import resource
    import subprocess
    import sys

    def cap() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (memory, memory))

    return subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        timeout=timeout,
        preexec_fn=cap,
    )
