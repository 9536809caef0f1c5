"""Tests of semiflex_pin.deflection.springs: the segments' block springs."""

from __future__ import annotations

import numpy as np
from helpers import RIG, assert_close, numerical_jacobian

from semiflex_pin.deflection.nonlinear import (
    SegmentedBeams,
)


def test_spatial_springs_are_the_gradient_and_hessian_of_the_spring_energy(spatial_arm):
    seg = SegmentedBeams(RIG.beam_model(spatial_arm).beams, 3)
    z = np.random.default_rng(3).normal(scale=0.05, size=seg.z_q.size)
    force, stiffness = seg.springs(z)
    assert_close(seg.spring_force(z), force, atol=0, what="force alone")
    numeric = numerical_jacobian(seg.spring_energy, z)
    assert_close(force, numeric, atol=1e-9 * np.abs(force).max(), what="gradient")
    hessian = numerical_jacobian(lambda x: seg.springs(x)[0], z)
    assert_close(stiffness, hessian, atol=1e-5 * np.abs(stiffness).max(), what="Hessian")
