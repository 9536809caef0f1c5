"""A generated serial chain of many links: the long arm of the scaling studies and the bench."""

from __future__ import annotations

import math

from ..exceptions import ParameterError

__all__ = ["serial_chain_urdf"]

#: The joint axes of :func:`serial_chain_urdf`, by letter.
_AXES = {"x": "1 0 0", "y": "0 1 0", "z": "0 0 1"}


def serial_chain_urdf(
    links: int,
    length: float = 0.1,
    mass: float = 0.2,
    axes: str = "zy",
    name: str = "serial_chain",
) -> str:
    """A URDF of a serial chain of ``links`` revolute joints, each link a slender bar.

    Links ``link1`` … ``link{links}`` hang from ``base_link`` one after the other: joint
    ``joint{i}`` turns ``link{i}`` about the axis ``axes[(i − 1) % len(axes)]`` of its frame,
    at ``length`` along the x axis of the link before (the first at the base's origin), and
    the fixed frame ``tip`` sits ``length`` along the last link. Each link is a bar of
    ``mass`` along its x axis (centre of mass at its middle, the inertia of a thin rod). At
    θ = 0 the chain is straight along the base's x axis, so that with the default axes
    ("zy": yaw, pitch, yaw, …) it moves in space and Pinocchio's gravity bends every link.

    Every link's distal frame is away from its own frame: ``FlexibleArm.from_urdf(text,
    dofs="spatial")`` makes all of them flexible (nv = 7·links).

    Args:
        links: Number of links (and joints), an integer >= 1.
        length: Length of each link [m], > 0.
        mass: Mass of each link [kg], >= 0.
        axes: The joints' axes in turn, letters of ``x``, ``y``, ``z``.
        name: Robot name written into the URDF.

    Returns:
        The URDF as XML text.

    Raises:
        ParameterError: ``links`` not an integer >= 1, ``length`` not > 0, ``mass`` not
            >= 0 (or not finite), ``axes`` empty or with another letter.
    """
    if isinstance(links, bool) or not isinstance(links, int) or links < 1:
        raise ParameterError(f"links must be an integer >= 1, got {links!r}")
    if not isinstance(length, int | float) or not math.isfinite(length) or not length > 0:
        raise ParameterError(f"length must be a finite number > 0 [m], got {length!r}")
    if not isinstance(mass, int | float) or not math.isfinite(mass) or not mass >= 0:
        raise ParameterError(f"mass must be a finite number >= 0 [kg], got {mass!r}")
    if not isinstance(axes, str) or not axes or any(a not in _AXES for a in axes):
        raise ParameterError(f"axes must be a non-empty string of x, y and z, got {axes!r}")
    L, m = float(length), float(mass)
    rod = m * L * L / 12.0  # a thin rod about an axis through its middle, across it
    inertial = (
        f'<inertial><origin xyz="{L / 2!r} 0 0"/><mass value="{m!r}"/>'
        f'<inertia ixx="0" ixy="0" ixz="0" iyy="{rod!r}" iyz="0" izz="{rod!r}"/></inertial>'
    )
    parts = [f'<?xml version="1.0"?>\n<robot name="{name}">', '  <link name="base_link"/>']
    parent, at = "base_link", 0.0
    for i in range(1, links + 1):
        axis = _AXES[axes[(i - 1) % len(axes)]]
        parts.append(
            f'  <joint name="joint{i}" type="revolute">'
            f'<parent link="{parent}"/><child link="link{i}"/>'
            f'<origin xyz="{at!r} 0 0"/><axis xyz="{axis}"/>'
            f'<limit lower="{-math.pi!r}" upper="{math.pi!r}" effort="100" velocity="3"/>'
            "</joint>"
        )
        parts.append(f'  <link name="link{i}">{inertial}</link>')
        parent, at = f"link{i}", L
    parts.append(
        f'  <joint name="tip_joint" type="fixed"><parent link="{parent}"/><child link="tip"/>'
        f'<origin xyz="{L!r} 0 0"/></joint>'
    )
    parts.append('  <link name="tip"/>')
    parts.append("</robot>\n")
    return "\n".join(parts)
