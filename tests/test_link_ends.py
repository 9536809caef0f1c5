"""Tests of semiflex_pin.deflection.link_ends: a segmented link's deformed end as its rows."""

from __future__ import annotations

import re
import warnings

import numpy as np
import pinocchio as pin
import pytest
from helpers import EI, RIG, UR5_SECTIONS, UR5_THETA, G, L, assert_close, cantilever, ur5_arm

import semiflex_pin as sf


@pytest.mark.parametrize("case", ["reference", "spatial", "ur5"])
def test_exact_fk_with_the_rows_is_the_segmented_tip(case):
    if case == "ur5":
        arm = ur5_arm()
        beam = sf.NonlinearBeamModel(arm, UR5_SECTIONS, sf.Material.aluminium())
        theta, payload = UR5_THETA, 2.0
    else:
        arm = sf.load_reference_arm("planar" if case == "reference" else "spatial")
        beam = RIG.beam_model(arm, nonlinear=True, segments=5)
        theta, payload = np.radians([-35.0, 70.0]), 4.0
    seg = beam.segmented
    eq = seg.equilibrium(theta, payload)
    pin.framesForwardKinematics(seg.model, seg.data, eq.q)
    base = seg.data.oMf[seg.model.getFrameId(arm.base_frame)]
    expected = (base.inverse() * seg.data.oMf[seg.model.getFrameId(arm.tip_frame)]).homogeneous
    assert_close(arm.forward_kinematics(theta, beam(theta, payload)), expected, atol=1e-15)


def test_exact_fk_with_the_rows_is_the_segmented_tip_at_large_rotations():
    arm, beam = cantilever(6)
    payload = 5.0 * EI / L**2 / G
    seg = beam.segmented
    eq = seg.equilibrium(np.array([0.4]), payload)
    pin.framesForwardKinematics(seg.model, seg.data, eq.q)
    expected = seg.data.oMf[seg.model.getFrameId("tip")]
    base = seg.data.oMf[seg.model.getFrameId("base_link")]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", sf.LinearizationWarning)
        pose = arm.forward_kinematics([0.4], beam([0.4], payload))
    assert_close(pose, (base.inverse() * expected).homogeneous, atol=1e-15)
    assert beam([0.4], payload)[0, 2] < -1.0  # more than 1 rad of tip rotation


def _plain_link_end_rows(z, d):
    """The rows of the plain formula (one array operation per step), written here anew."""

    def minus_identity(angle, axis):
        s, cm1 = np.sin(angle), -2.0 * np.sin(0.5 * angle) ** 2
        a, b = (axis + 1) % 3, (axis + 2) % 3
        E = np.zeros((*np.shape(angle), 3, 3))
        E[..., a, a] = E[..., b, b] = cm1
        E[..., b, a] = s
        E[..., a, b] = -s
        return E

    if z.shape[2] == 3:
        phi = z[:, :, 2]
        s, cm1 = np.sin(phi), -2.0 * np.sin(0.5 * phi) ** 2
        cx = z[:, :, 0] + cm1 * d[:, :, 0] - s * d[:, :, 1]
        cy = z[:, :, 1] + s * d[:, :, 0] + cm1 * d[:, :, 1]
        before = np.cumsum(phi, axis=1) - phi
        sb, cb = np.sin(before), np.cos(before)
        x, y = (cb * cx - sb * cy).sum(axis=1), (sb * cx + cb * cy).sum(axis=1)
        return np.stack([x, y, phi.sum(axis=1)], axis=1)
    rz, ry, rx = (minus_identity(z[..., 3 + i], 2 - i) for i in range(3))
    zy = rz + ry + rz @ ry
    E = zy + rx + zy @ rx
    t = z[..., :3] + np.einsum("mkij,mkj->mki", E, d)
    while E.shape[1] > 1:
        if E.shape[1] % 2:
            E = np.concatenate([E, np.zeros_like(E[:, :1])], axis=1)
            t = np.concatenate([t, np.zeros_like(t[:, :1])], axis=1)
        Ea, Eb, ta, tb = E[:, 0::2], E[:, 1::2], t[:, 0::2], t[:, 1::2]
        t = ta + tb + np.einsum("mkij,mkj->mki", Ea, tb)
        E = Ea + Eb + Ea @ Eb
    E, t = E[:, 0], t[:, 0]
    phi = np.arctan2(E[:, 1, 0], 1.0 + E[:, 0, 0])
    beta = np.arctan2(-E[:, 2, 0], np.hypot(1.0 + E[:, 0, 0], E[:, 1, 0]))
    psi = np.arctan2(E[:, 2, 1], 1.0 + E[:, 2, 2])
    return np.concatenate([t, np.stack([psi, beta, phi], axis=1)], axis=1)


def _cases(blocks):
    """(m, k, d, z) for every k up to 9 and a few larger, small and large angles, zeros.

    Offsets random, and along one axis as a link's are (zeros left out of the generated code).
    """
    rng = np.random.default_rng(blocks)
    for m, k in [(1, 1), (2, 1), *((2, k) for k in range(2, 10)), (3, 16), (2, 33)]:
        for axis in (None, 0):
            d = rng.normal(size=(m, k, 3))
            if axis is not None:
                d[..., 1:] = 0.0
            for scale in (0.0, 1e-9, 1e-3, 0.3, 2.0):
                z = rng.normal(size=(m, k, blocks)) * scale
                z[rng.random(z.shape) < 0.2] = 0.0
                z[rng.random(z.shape) < 0.1] = -0.0
                yield m, k, d, z


def test_planar_link_ends_give_the_plain_formula_bit_for_bit():
    """LinkEnds (generated code on floats) are the plain array formula's bits, planar.

    On the same object called again, a pickled copy, and :func:`link_end_rows`.
    """
    import pickle

    from semiflex_pin.deflection.link_ends import LinkEnds, link_end_rows

    for _, _, d, z in _cases(3):
        ends = LinkEnds(d, 3)
        copy = pickle.loads(pickle.dumps(ends))
        expected = _plain_link_end_rows(z, d).tobytes()
        assert ends.rows(z).tobytes() == expected
        assert ends.rows(z).tobytes() == expected
        assert copy.rows(z).tobytes() == expected
        assert link_end_rows(z, d).tobytes() == expected


def test_spatial_link_ends_give_the_plain_formula_to_round_off():
    """Spatial LinkEnds within 1e-15 of the plain formula (BLAS sums its 3 × 3 products in
    its own order), relative to each row's scale: the translations to the largest of |δ|
    and |E·d| entering it, the angles to their own size."""
    import pickle

    from semiflex_pin.deflection.link_ends import LinkEnds

    worst = 0.0
    for _, k, d, z in _cases(6):
        ends = LinkEnds(d, 6)
        rows = ends.rows(z)
        assert pickle.loads(pickle.dumps(ends)).rows(z).tobytes() == rows.tobytes()
        expected = _plain_link_end_rows(z, d)
        angles = np.abs(z[..., 3:]).sum(axis=1).max(axis=1, keepdims=True)  # (m, 1)
        lengths = np.abs(z[..., :3]).sum(axis=1).max(axis=1, keepdims=True)
        moved = angles * np.abs(d).sum(axis=(1, 2))[:, None]
        scale = np.concatenate(
            [np.broadcast_to(lengths + moved, (len(d), 3)), np.broadcast_to(angles, (len(d), 3))],
            axis=1,
        )
        error = np.abs(rows - expected)
        assert np.all(error <= 1e-14 * scale), (k, error.max())
        worst = max(worst, float(np.max(error / np.where(scale > 0, scale, 1.0))))
    assert worst > 0.0  # not the same arithmetic: the check is not vacuous


def _homogeneous(translation, angles):
    """Trans(t)·Rz(φ)·Ry(β)·Rx(ψ) as a 4 × 4 matrix, angles (φ, β, ψ)."""

    def rotation(angle, axis):
        c, s = np.cos(angle), np.sin(angle)
        a, b = (axis + 1) % 3, (axis + 2) % 3
        R = np.eye(3)
        R[a, a] = R[b, b] = c
        R[b, a], R[a, b] = s, -s
        return R

    T = np.eye(4)
    T[:3, :3] = rotation(angles[0], 2) @ rotation(angles[1], 1) @ rotation(angles[2], 0)
    T[:3, 3] = translation
    return T


@pytest.mark.parametrize("blocks", [3, 6])
def test_link_end_rows_are_the_product_of_the_segment_transforms(blocks):
    """Independent check: Π_s Trans(−d_s)·B_s·Trans(d_s) as 4 × 4 matrices (numpy), against
    the pose of the rows, Trans(δ)·Rz(dφ)·Ry(dβ)·Rx(dψ) (planar: Trans(δx, δy)·Rz(dφ))."""
    from semiflex_pin.deflection.link_ends import LinkEnds

    rng = np.random.default_rng(10 + blocks)
    for m, k in [(1, 1), (2, 3), (2, 8), (3, 16)]:
        d = rng.normal(size=(m, k, 3))
        if blocks == 3:
            d[..., 2] = 0.0
        for scale in (1e-3, 0.3, 1.0):
            z = rng.normal(size=(m, k, blocks)) * scale
            rows = LinkEnds(d, blocks).rows(z)
            for i in range(m):
                T = np.eye(4)
                for s in range(k):
                    shift = np.eye(4)
                    shift[:3, 3] = d[i, s]
                    if blocks == 3:
                        B = _homogeneous([*z[i, s, :2], 0.0], [z[i, s, 2], 0.0, 0.0])
                    else:
                        B = _homogeneous(z[i, s, :3], z[i, s, 3:])
                    T = T @ np.linalg.inv(shift) @ B @ shift
                if blocks == 3:
                    pose = _homogeneous([*rows[i, :2], 0.0], [rows[i, 2], 0.0, 0.0])
                else:
                    pose = _homogeneous(rows[i, :3], rows[i, 5:2:-1])
                assert_close(pose, T, atol=1e-12)


def test_link_ends_refuse_an_infinite_angle_and_pass_nan_on():
    """math.sin refuses ±inf (numpy gave NaN): a NonFiniteError naming the entry."""
    from semiflex_pin.deflection.link_ends import LinkEnds

    for blocks, angle in ((3, 2), (6, 4)):
        ends = LinkEnds(np.ones((2, 3, 3)), blocks)
        z = np.zeros((2, 3, blocks))
        z[1, 2, angle] = -np.inf
        message = f"the block coordinates z must be finite, got z[1, 2, {angle}] = -inf"
        with pytest.raises(sf.NonFiniteError, match=re.escape(message)):
            ends.rows(z)
        z[1, 2, angle] = np.nan
        rows = ends.rows(z)
        assert np.isnan(rows[1]).any()
        assert np.array_equal(rows[0], np.zeros(blocks))


@pytest.mark.parametrize("blocks", [3, 6])
def test_link_ends_of_no_flexible_link_are_an_empty_array(blocks):
    """An arm without flexible links (its compliance in the joints alone) has no rows."""
    from semiflex_pin.deflection.link_ends import LinkEnds

    rows = LinkEnds(np.zeros((0, 4, 3)), blocks).rows(np.zeros((0, 4, blocks)))
    assert rows.shape == (0, blocks) and rows.dtype == np.float64 and rows.flags.writeable
