"""pytest fixtures shared by the test modules."""

from __future__ import annotations

import pytest
from helpers import flat_arm, skew_arm

import semiflex_pin as sf


@pytest.fixture(scope="session")
def arm() -> sf.FlexibleArm:
    """The planar reference arm."""
    return sf.load_reference_arm(dofs="planar")


@pytest.fixture(scope="session")
def spatial_arm() -> sf.FlexibleArm:
    """The reference arm with spatial deflection blocks."""
    return sf.load_reference_arm(dofs="spatial")


@pytest.fixture(scope="module")
def skew() -> sf.FlexibleArm:
    """A chain that is not planar in any coordinate axis (helpers.SKEW_URDF)."""
    return skew_arm()


@pytest.fixture(scope="module")
def flat() -> sf.FlexibleArm:
    """A planar chain with a -z axis and an in-plane prismatic joint (helpers.PLANAR_URDF)."""
    return flat_arm()
