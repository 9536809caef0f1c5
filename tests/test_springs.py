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


def _plain_spatial_springs(z, K, d_stiffness):
    """Strain, gradient, Hessian and dgradient/dp of spatial blocks by the plain formula.

    One array operation per step, written here anew: e = z with the rotation vector's
    second-order terms, J = de/dz, F = K·e, ∇U = Jᵀ·F, ∇²U = Jᵀ·K·J plus the geometric
    term of F, block by block.
    """
    Z = z.reshape(-1, 6)
    phi, beta, psi = Z[:, 3], Z[:, 4], Z[:, 5]
    E = Z.copy()
    E[:, 3] = phi - 0.5 * beta * psi
    E[:, 4] = beta + 0.5 * phi * psi
    E[:, 5] = psi - 0.5 * phi * beta
    J = np.broadcast_to(np.eye(6), (Z.shape[0], 6, 6)).copy()
    J[:, 3, 4], J[:, 3, 5], J[:, 4, 3] = -(0.5 * psi), -(0.5 * beta), 0.5 * psi
    J[:, 4, 5], J[:, 5, 3], J[:, 5, 4] = 0.5 * phi, -(0.5 * beta), -(0.5 * phi)
    F = np.einsum("nij,nj->ni", K, E)
    H = np.swapaxes(J, 1, 2) @ K @ J
    half = 0.5 * F
    H[:, 4, 5] += -half[:, 3]
    H[:, 5, 4] += -half[:, 3]
    H[:, 3, 5] += half[:, 4]
    H[:, 5, 3] += half[:, 4]
    H[:, 3, 4] += -half[:, 5]
    H[:, 4, 3] += -half[:, 5]
    n = Z.shape[0]
    tangent = np.zeros((6 * n, 6 * n))
    for s in range(n):
        tangent[6 * s : 6 * s + 6, 6 * s : 6 * s + 6] = H[s]
    gradient = np.einsum("nji,nj->ni", J, F).ravel()
    dF = np.einsum("nij,nj->ni", d_stiffness, E)
    return E, gradient, tangent, np.einsum("nji,nj->ni", J, dF).ravel()


def test_spatial_springs_give_the_plain_formula_bit_for_bit():
    """BlockSprings (flat work arrays made once) are the plain formula's bits.

    Several link and segment counts, small and large angles, exact zeros of both signs,
    the same object called again and a pickled copy.
    """
    import pickle

    from semiflex_pin.deflection.springs import BlockSprings

    rng = np.random.default_rng(21)
    for m, k in [(1, 1), (2, 4), (3, 5), (1, 9)]:
        A = rng.normal(size=(m, 6, 6))
        stiffness = A @ np.swapaxes(A, 1, 2) + 6.0 * np.eye(6)
        d_stiffness = rng.normal(size=(m, 6, 6))
        springs = BlockSprings(stiffness, k, "spatial")
        copy = pickle.loads(pickle.dumps(springs))
        K, dK = np.repeat(stiffness, k, axis=0), np.repeat(d_stiffness, k, axis=0)
        for scale in (0.0, 1e-9, 1e-3, 0.3, 2.0):
            z = rng.normal(size=m * k * 6) * scale
            z[rng.random(z.size) < 0.2] = 0.0
            z[rng.random(z.size) < 0.1] = -0.0
            E, gradient, tangent, derivative = _plain_spatial_springs(z, K, dK)
            for one in (springs, copy, springs):
                g, H = one.gradient_and_hessian(z)
                assert g.tobytes() == gradient.tobytes()
                assert H.tobytes() == tangent.tobytes()
                assert one.force(z).tobytes() == gradient.tobytes()
                assert one.strain(z).tobytes() == E.reshape(m, k, 6).tobytes()
                assert one.force_derivative(z, d_stiffness).tobytes() == derivative.tobytes()
