"""pytest fixtures shared by the test modules."""

from __future__ import annotations

import pytest

import semiflex_pin as sf


@pytest.fixture(scope="session")
def arm() -> sf.FlexibleArm:
    """The planar reference arm."""
    return sf.load_reference_arm(dofs="planar")


@pytest.fixture(scope="session")
def spatial_arm() -> sf.FlexibleArm:
    """The reference arm with spatial deflection blocks."""
    return sf.load_reference_arm(dofs="spatial")
