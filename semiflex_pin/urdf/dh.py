"""A URDF of a serial arm of revolute joints from a Denavit–Hartenberg table."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from ..exceptions import NonFiniteError, ShapeError

__all__ = ["urdf_from_dh"]


def urdf_from_dh(
    table: Sequence[Sequence[float]] | np.ndarray,
    name: str = "dh_robot",
    link_radius: float = 0.02,
) -> str:
    """A URDF of a serial arm of revolute joints from a Denavit–Hartenberg table.

    Row i of ``table`` is (θ offset [rad], d [m], a [m], α [rad]) of joint i, so that the
    DH frame i is A_1·…·A_i with A_i = Rot(z, θ_i + offset_i)·Trans(z, d_i)·Trans(x, a_i)·
    Rot(x, α_i) (paper eq 10). Links are ``base_link`` (frame 0), ``link1`` … ``linkn``
    (moved by ``joint1`` … ``jointn``), fixed frames ``frame1`` … ``frame{n-1}`` at DH frames
    1 … n−1 and ``tip`` at DH frame n. The distal frame of ``linki`` is therefore DH frame i,
    which is where the paper puts its deflection block (eq 20).

    Args:
        table: (n, 4) array of DH parameters, one row per joint.
        name: Robot name written into the URDF.
        link_radius: Radius of the cylinder visuals [m].

    Returns:
        The URDF as XML text.

    Raises:
        ShapeError: ``table`` is not of shape (n, 4) with n ≥ 1.
        NonFiniteError: A NaN or inf in the table.
    """
    dh = np.asarray(table, dtype=float)
    if dh.ndim != 2 or dh.shape[1] != 4 or dh.shape[0] < 1:
        raise ShapeError(
            f"DH table must have shape (n, 4) with rows (theta_offset, d, a, alpha), "
            f"got shape {dh.shape}"
        )
    if not np.isfinite(dh).all():
        row = int(np.argwhere(~np.isfinite(dh))[0, 0])
        raise NonFiniteError(f"DH table row {row} is not finite: {dh[row].tolist()}")
    n = dh.shape[0]
    f = repr

    def origin(xyz: Sequence[float], rpy: Sequence[float]) -> str:
        xyz_s = " ".join(map(f, map(float, xyz)))
        rpy_s = " ".join(map(f, map(float, rpy)))
        return f'<origin xyz="{xyz_s}" rpy="{rpy_s}"/>'

    parts = [f'<?xml version="1.0"?>\n<robot name="{name}">']
    parts.append('  <link name="base_link"/>')
    parent = "base_link"
    for i in range(n):
        offset, d, a, alpha = dh[i]
        k = i + 1
        length = math.hypot(a, d)
        visual = ""
        if length > 0:
            # cylinder from the link frame origin to DH frame k, along (0, 0, d) then (a, 0, 0)
            visual = (
                f"    <visual>{origin((a / 2, 0, d / 2), (0, math.atan2(a, d), 0))}"
                f'<geometry><cylinder radius="{link_radius!r}" length="{length!r}"/></geometry>'
                "</visual>\n"
            )
        parts.append(
            f'  <joint name="joint{k}" type="revolute">\n'
            f'    <parent link="{parent}"/><child link="link{k}"/>\n'
            f"    {origin((0, 0, 0), (0, 0, offset))}\n"
            '    <axis xyz="0 0 1"/>\n'
            f'    <limit lower="{-math.pi!r}" upper="{math.pi!r}" effort="10" velocity="3"/>\n'
            "  </joint>"
        )
        parts.append(f'  <link name="link{k}">\n{visual}  </link>')
        frame = "tip" if k == n else f"frame{k}"
        parts.append(
            f'  <joint name="link{k}_to_{frame}" type="fixed">\n'
            f'    <parent link="link{k}"/><child link="{frame}"/>\n'
            f"    {origin((a, 0, d), (alpha, 0, 0))}\n"
            "  </joint>"
        )
        parts.append(f'  <link name="{frame}"/>')
        parent = frame
    parts.append("</robot>\n")
    return "\n".join(parts)
