"""Closed forms of semiflex_pin.closed_forms vs numpy products of elementary matrices."""

from __future__ import annotations

import itertools

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from semiflex_pin.exceptions import ShapeError
from semiflex_pin.paper import closed_forms as cf

ATOL = 1e-12
RNG_SEED = 20120202


# --- elementary matrices, written independently of the module under test -------------------


def rot_x(q: float) -> np.ndarray:
    c, s = np.cos(q), np.sin(q)
    return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])


def rot_y(q: float) -> np.ndarray:  # standard right-handed
    c, s = np.cos(q), np.sin(q)
    return np.array([[c, 0, s, 0], [0, 1, 0, 0], [-s, 0, c, 0], [0, 0, 0, 1.0]])


def rot_z(q: float) -> np.ndarray:
    c, s = np.cos(q), np.sin(q)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def trans(x: float, y: float, z: float) -> np.ndarray:
    m = np.eye(4)
    m[:3, 3] = (x, y, z)
    return m


def dh_product(theta: float, d: float, a: float, alpha: float) -> np.ndarray:
    return rot_z(theta) @ trans(0, 0, d) @ trans(a, 0, 0) @ rot_x(alpha)


def exact_block(row: np.ndarray) -> np.ndarray:
    dx, dy, dz, dpsi, dbeta, dphi = row
    return trans(dx, dy, dz) @ rot_z(dphi) @ rot_y(dbeta) @ rot_x(dpsi)


def planar_block(row: np.ndarray) -> np.ndarray:
    dx, dy, dphi = row
    return trans(dx, dy, 0) @ rot_z(dphi)


def linear_block(row: np.ndarray) -> np.ndarray:
    """I + hat(ω) with ω = (dψ, dβ, dφ), plus the translation: eq (19) from its definition."""
    dx, dy, dz, dpsi, dbeta, dphi = row
    w = np.array([dpsi, dbeta, dphi])
    hat = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
    m = np.eye(4)
    m[:3, :3] += hat
    m[:3, 3] = (dx, dy, dz)
    return m


def planar_to_spatial(row: np.ndarray) -> np.ndarray:
    dx, dy, dphi = row
    return np.array([dx, dy, 0.0, 0.0, 0.0, dphi])


def two_link_product(theta, deflection, a, d=(0.0, 0.0), alpha=(0.0, 0.0), block=planar_block):
    return (
        dh_product(theta[0], d[0], a[0], alpha[0])
        @ block(deflection[0])
        @ dh_product(theta[1], d[1], a[1], alpha[1])
        @ block(deflection[1])
    )


# --- random inputs ---------------------------------------------------------------------------


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(RNG_SEED)


def random_deflection(rng: np.random.Generator, shape: tuple[int, ...], dof: int) -> np.ndarray:
    """Rows (δx, δy, dφ) or (δx, δy, δz, dψ, dβ, dφ) with large values (the forms are exact)."""
    q = rng.uniform(-0.5, 0.5, shape + (dof,))
    q[..., dof // 2 :] *= 2 * np.pi  # angles up to ±π
    return q


def loop(shape: tuple[int, ...]):
    return itertools.product(*(range(n) for n in shape))


# --- eq (10) ---------------------------------------------------------------------------------


def test_dh_transform_matches_product(rng):
    shape = (4, 5)
    theta, alpha = rng.uniform(-np.pi, np.pi, (2,) + shape)
    d, a = rng.uniform(-2, 2, (2,) + shape)
    out = cf.dh_transform(theta, d, a, alpha)
    assert out.shape == shape + (4, 4)
    for idx in loop(shape):
        expected = dh_product(theta[idx], d[idx], a[idx], alpha[idx])
        np.testing.assert_allclose(out[idx], expected, rtol=0, atol=ATOL)


@settings(max_examples=60, deadline=None)
@given(
    st.floats(-10, 10),
    st.floats(-5, 5),
    st.floats(-5, 5),
    st.floats(-10, 10),
)
def test_dh_transform_scalar_hypothesis(theta, d, a, alpha):
    out = cf.dh_transform(theta, d, a, alpha)
    assert out.shape == (4, 4)
    np.testing.assert_allclose(out, dh_product(theta, d, a, alpha), rtol=0, atol=ATOL)


def test_dh_transform_broadcasts():
    theta = np.linspace(-1, 1, 6)
    out = cf.dh_transform(theta, 0.1, 0.5, np.pi / 2)
    assert out.shape == (6, 4, 4)
    for k, t in enumerate(theta):
        np.testing.assert_allclose(out[k], dh_product(t, 0.1, 0.5, np.pi / 2), atol=ATOL)


# --- eq (17)/(18), (27), (19) ----------------------------------------------------------------


def test_deflection_transform_matches_product(rng):
    q = random_deflection(rng, (3, 7), 6)
    out = cf.deflection_transform(q)
    assert out.shape == (3, 7, 4, 4)
    for idx in loop((3, 7)):
        np.testing.assert_allclose(out[idx], exact_block(q[idx]), rtol=0, atol=ATOL)


def test_deflection_rotation_is_pinocchio_rpy(rng):
    """Rz(dφ)·Ry(dβ)·Rx(dψ) is pinocchio's roll-pitch-yaw convention (standard Ry)."""
    for row in random_deflection(rng, (20,), 6):
        dpsi, dbeta, dphi = row[3:]
        rot = pin.rpy.rpyToMatrix(dpsi, dbeta, dphi)
        np.testing.assert_allclose(cf.deflection_transform(row)[:3, :3], rot, atol=ATOL)


def test_exact_rotations_orthonormal(rng):
    for out in (
        cf.deflection_transform(random_deflection(rng, (50,), 6)),
        cf.planar_deflection_transform(random_deflection(rng, (50,), 3)),
    ):
        rot = out[..., :3, :3]
        eye = np.broadcast_to(np.eye(3), rot.shape)
        np.testing.assert_allclose(rot @ np.swapaxes(rot, -1, -2), eye, atol=ATOL)
        np.testing.assert_allclose(np.linalg.det(rot), 1.0, atol=ATOL)
        np.testing.assert_array_equal(out[..., 3, :], np.broadcast_to([0, 0, 0, 1.0], (50, 4)))


def test_planar_deflection_transform_matches_product(rng):
    q = random_deflection(rng, (2, 9), 3)
    out = cf.planar_deflection_transform(q)
    for idx in loop((2, 9)):
        np.testing.assert_allclose(out[idx], planar_block(q[idx]), rtol=0, atol=ATOL)
        spatial = cf.deflection_transform(planar_to_spatial(q[idx]))
        np.testing.assert_allclose(out[idx], spatial, rtol=0, atol=ATOL)


def test_linearized_matches_definition(rng):
    q6 = random_deflection(rng, (4, 3), 6)
    out = cf.linearized_deflection_transform(q6)
    for idx in loop((4, 3)):
        np.testing.assert_allclose(out[idx], linear_block(q6[idx]), rtol=0, atol=ATOL)
    q3 = random_deflection(rng, (4, 3), 3)
    out3 = cf.linearized_deflection_transform(q3)
    out6 = cf.linearized_deflection_transform(np.apply_along_axis(planar_to_spatial, -1, q3))
    np.testing.assert_array_equal(out3, out6)


def test_linearized_is_first_order_taylor_of_exact(rng):
    """Eq (19) = E(0) + dE(0)·q: central difference of the exact block at zero."""
    h = 1e-5
    for q in random_deflection(rng, (10,), 6):
        fd = (cf.deflection_transform(h * q) - cf.deflection_transform(-h * q)) / (2 * h)
        linear_part = cf.linearized_deflection_transform(q) - np.eye(4)
        np.testing.assert_allclose(fd, linear_part, rtol=0, atol=1e-8)
        # remainder is second order: shrinking q by 10 shrinks the error by about 100
        err = [
            np.abs(cf.deflection_transform(e * q) - cf.linearized_deflection_transform(e * q)).max()
            for e in (1e-2, 1e-3)
        ]
        assert 50 < err[0] / err[1] < 200


def test_linearized_is_not_rigid():
    rot = cf.linearized_deflection_transform([0, 0, 0.1])[:3, :3]
    assert not np.allclose(rot @ rot.T, np.eye(3), atol=1e-6)


@pytest.mark.parametrize(
    ("func", "bad"),
    [
        (cf.deflection_transform, np.zeros(3)),
        (cf.planar_deflection_transform, np.zeros(6)),
        (cf.linearized_deflection_transform, np.zeros(4)),
        (cf.deflection_transform, 0.0),
    ],
)
def test_block_shape_errors(func, bad):
    with pytest.raises(ShapeError):
        func(bad)


# --- eq (32)-(58) ----------------------------------------------------------------------------


def test_two_link_pose_matches_product(rng):
    shape = (3, 4)
    theta = rng.uniform(-np.pi, np.pi, shape + (2,))
    defl = random_deflection(rng, shape + (2,), 3)
    a = rng.uniform(0.1, 1.5, shape + (2,))
    d = rng.uniform(-0.5, 0.5, shape + (2,))
    alpha = rng.uniform(-np.pi, np.pi, shape + (2,))
    out = cf.two_link_pose(theta, defl, a, d, alpha)
    assert out.shape == shape + (4, 4)
    for idx in loop(shape):
        expected = two_link_product(theta[idx], defl[idx], a[idx], d[idx], alpha[idx])
        np.testing.assert_allclose(out[idx], expected, rtol=0, atol=ATOL)


def test_two_link_pose_default_and_broadcast_parameters(rng):
    theta = rng.uniform(-np.pi, np.pi, (8, 2))
    defl = random_deflection(rng, (8, 2), 3)
    a = (0.4, 0.3)
    out = cf.two_link_pose(theta, defl, a)
    out_pi = cf.two_link_pose(theta, defl, a, d=(0.05, -0.02), alpha=(np.pi / 2, 0.3))
    for k in range(8):
        np.testing.assert_allclose(out[k], two_link_product(theta[k], defl[k], a), atol=ATOL)
        expected = two_link_product(theta[k], defl[k], a, (0.05, -0.02), (np.pi / 2, 0.3))
        np.testing.assert_allclose(out_pi[k], expected, atol=ATOL)


def test_two_link_rotation_orthonormal(rng):
    theta = rng.uniform(-np.pi, np.pi, (30, 2))
    defl = random_deflection(rng, (30, 2), 3)
    alpha = rng.uniform(-np.pi, np.pi, (30, 2))
    rot = cf.two_link_pose(theta, defl, (1.0, 0.5), alpha=alpha)[..., :3, :3]
    np.testing.assert_allclose(
        rot @ np.swapaxes(rot, -1, -2), np.broadcast_to(np.eye(3), rot.shape), atol=ATOL
    )


def test_planar_two_link_pose_matches_product(rng):
    shape = (5, 3)
    theta = rng.uniform(-np.pi, np.pi, shape + (2,))
    defl = random_deflection(rng, shape + (2,), 3)
    a = rng.uniform(0.1, 1.5, shape + (2,))
    out = cf.planar_two_link_pose(theta, defl, a)
    np.testing.assert_allclose(out, cf.two_link_pose(theta, defl, a), rtol=0, atol=ATOL)
    for idx in loop(shape):
        expected = two_link_product(theta[idx], defl[idx], a[idx])
        np.testing.assert_allclose(out[idx], expected, rtol=0, atol=ATOL)
        total = theta[idx].sum() + defl[idx][:, 2].sum()
        assert out[idx][0, 0] == pytest.approx(np.cos(total), abs=ATOL)  # eq 44
        assert out[idx][1, 0] == pytest.approx(np.sin(total), abs=ATOL)  # eq 45 (corrected)


def test_planar_position_linearized_matches_product(rng):
    shape = (6, 2)
    theta = rng.uniform(-np.pi, np.pi, shape + (2,))
    defl = random_deflection(rng, shape + (2,), 3)
    a = rng.uniform(0.1, 1.5, shape + (2,))
    out = cf.planar_two_link_position_linearized(theta, defl, a)
    assert out.shape == shape + (2,)

    def lin3(row):
        return linear_block(planar_to_spatial(row))

    for idx in loop(shape):
        expected = two_link_product(theta[idx], defl[idx], a[idx], block=lin3)[:2, 3]
        np.testing.assert_allclose(out[idx], expected, rtol=0, atol=ATOL)


def test_linearized_position_close_to_exact_for_small_deflection(rng):
    theta = rng.uniform(-np.pi, np.pi, (20, 2))
    defl = random_deflection(rng, (20, 2), 3) * 1e-4
    a = (0.5, 0.4)
    exact = cf.planar_two_link_pose(theta, defl, a)[..., :2, 3]
    approx = cf.planar_two_link_position_linearized(theta, defl, a)
    assert np.abs(exact - approx).max() < 1e-6


@pytest.mark.parametrize(
    "func",
    [cf.two_link_pose, cf.planar_two_link_pose, cf.planar_two_link_position_linearized],
)
def test_two_link_batch_equals_loop(rng, func):
    shape = (2, 3, 4)
    theta = rng.uniform(-np.pi, np.pi, shape + (2,))
    defl = random_deflection(rng, shape + (2,), 3)
    a = rng.uniform(0.1, 1.5, shape + (2,))
    batch = func(theta, defl, a)
    for idx in loop(shape):
        np.testing.assert_array_equal(batch[idx], func(theta[idx], defl[idx], a[idx]))


@pytest.mark.parametrize(
    "func",
    [
        cf.deflection_transform,
        cf.planar_deflection_transform,
        cf.linearized_deflection_transform,
    ],
)
def test_block_batch_equals_loop(rng, func):
    dof = 3 if func is cf.planar_deflection_transform else 6
    q = random_deflection(rng, (3, 2, 5), dof)
    batch = func(q)
    for idx in loop((3, 2, 5)):
        np.testing.assert_array_equal(batch[idx], func(q[idx]))


@pytest.mark.parametrize(
    ("theta", "defl"),
    [(np.zeros(3), np.zeros((2, 3))), (np.zeros(2), np.zeros((2, 6))), (np.zeros(2), np.zeros(3))],
)
def test_two_link_shape_errors(theta, defl):
    for func in (cf.two_link_pose, cf.planar_two_link_pose, cf.planar_two_link_position_linearized):
        with pytest.raises(ShapeError):
            func(theta, defl, (1.0, 1.0))
