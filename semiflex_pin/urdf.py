"""URDF editing: insert virtual deflection joints per link, and build a URDF from a DH table."""

from __future__ import annotations

import io
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # yourdfpy (and trimesh) take ~0.8 s to import: only when needed
    import yourdfpy

from .exceptions import (
    InvalidOptionError,
    ModelLoadError,
    NonFiniteError,
    ShapeError,
    TopologyError,
    UnknownNameError,
    UnsupportedJointError,
)

#: Deflection joints inserted per link, in chain order, with their axis and type.
#: The row order of a deflection array is that of eq (24) (see :data:`ROW_ORDER`).
BLOCKS: dict[str, tuple[tuple[str, str, tuple[float, float, float]], ...]] = {
    "planar": (
        ("dx", "prismatic", (1.0, 0.0, 0.0)),
        ("dy", "prismatic", (0.0, 1.0, 0.0)),
        ("dphi", "revolute", (0.0, 0.0, 1.0)),
    ),
    "spatial": (
        ("dx", "prismatic", (1.0, 0.0, 0.0)),
        ("dy", "prismatic", (0.0, 1.0, 0.0)),
        ("dz", "prismatic", (0.0, 0.0, 1.0)),
        ("dphi", "revolute", (0.0, 0.0, 1.0)),
        ("dbeta", "revolute", (0.0, 1.0, 0.0)),
        ("dpsi", "revolute", (1.0, 0.0, 0.0)),
    ),
}

#: Deflection parameters in the row order of a deflection array (paper eq 24).
ROW_ORDER: dict[str, tuple[str, ...]] = {
    "planar": ("dx", "dy", "dphi"),
    "spatial": ("dx", "dy", "dz", "dpsi", "dbeta", "dphi"),
}

ACTUATED_TYPES = ("revolute", "continuous", "prismatic")
_PRISMATIC_LIMIT = 10.0  # [m] travel of a virtual elongation/deflection joint
_UNSUPPORTED_TYPES = ("floating", "planar")


@dataclass(frozen=True)
class FlexibleLinkInfo:
    """Where the deflection block of one flexible link sits in the extended URDF.

    Attributes:
        link: Name of the flexible link.
        distal_joint: Name of the joint whose origin is the link's distal frame O_i^I.
        ideal_frame: Name of the frame O_i^I (``<link>_ideal``).
        actual_frame: Name of the frame O_i^a (``<link>_actual``).
        joints: Names of the virtual joints in chain order.
        rows: Names of the virtual joints in the row order of a deflection array.
        length: Distance from the link's own frame to its distal frame [m].
    """

    link: str
    distal_joint: str
    ideal_frame: str
    actual_frame: str
    joints: tuple[str, ...]
    rows: tuple[str, ...]
    length: float


@dataclass
class ExtendedURDF:
    """A URDF with virtual deflection joints, and what was inserted where.

    Attributes:
        urdf: The extended robot as a yourdfpy object.
        dofs: ``"planar"`` or ``"spatial"``.
        base_link: Name of the base frame O0.
        tip_link: Name of the tip frame.
        actuated_joints: Names of the actuated joints on the root-to-tip chain, in order.
        flexible: One entry per flexible link, in chain order.
        source: Path of the source URDF, or None when it came from a string.
    """

    urdf: yourdfpy.URDF
    dofs: str
    base_link: str
    tip_link: str
    actuated_joints: tuple[str, ...]
    flexible: tuple[FlexibleLinkInfo, ...]
    source: Path | None = None

    def to_xml_string(self) -> str:
        """The extended URDF as XML text, mesh file names kept as in the source."""
        data = self.urdf.write_xml_string()
        return data.decode() if isinstance(data, bytes) else data

    def save(self, path: str | os.PathLike) -> Path:
        """Write the extended URDF to ``path`` and return the path.

        Raises:
            OutputError: The file cannot be written.
        """
        from .files import atomic_write_text

        return atomic_write_text(path, self.to_xml_string(), what="URDF to ")


def _keep_filename(fname: str) -> str:
    return fname


#: How yourdfpy is used here: no scene graph, no meshes, mesh file names kept as written.
_URDF_OPTIONS = dict(
    build_scene_graph=False,
    load_meshes=False,
    build_collision_scene_graph=False,
    load_collision_meshes=False,
    filename_handler=_keep_filename,
)


def load_urdf(source: str | os.PathLike) -> tuple[yourdfpy.URDF, Path | None]:
    """Parse a URDF file (or XML text) with yourdfpy, without loading meshes.

    Args:
        source: Path of a URDF file, or the XML text itself.

    Returns:
        The parsed robot and the file path (None for XML text).

    Raises:
        ModelLoadError: The file is missing or is not a valid URDF.
    """
    text: str | None = None
    path: Path | None = None
    if isinstance(source, str) and source.lstrip().startswith("<"):
        text = source
    else:
        path = Path(source)
        if not path.is_file():
            raise ModelLoadError(f"URDF file not found: {str(path)!r}")
        try:
            text = path.read_text()
        except (OSError, UnicodeDecodeError) as err:
            raise ModelLoadError(f"cannot read URDF {str(path)!r}: {err}") from err
    where = repr(str(path)) if path is not None else "<string>"
    import yourdfpy
    from lxml import etree

    try:
        root = etree.fromstring(text.encode())
    except etree.XMLSyntaxError as err:
        raise ModelLoadError(f"malformed URDF {where}: {err}") from err
    if root.tag != "robot":
        raise ModelLoadError(
            f"malformed URDF {where}: root element is <{root.tag}>, expected <robot>"
        )
    try:
        urdf = yourdfpy.URDF.load(io.BytesIO(text.encode()), **_URDF_OPTIONS)
    except Exception as err:  # yourdfpy raises bare exceptions on bad content
        raise ModelLoadError(f"malformed URDF {where}: {type(err).__name__}: {err}") from err
    robot = urdf.robot
    if not robot.links:
        raise ModelLoadError(f"malformed URDF {where}: it has no <link>")
    names = [link.name for link in robot.links]
    for joint in robot.joints:
        for role in ("parent", "child"):
            if getattr(joint, role) not in names:
                raise ModelLoadError(
                    f"malformed URDF {where}: joint {joint.name!r} names {role} link "
                    f"{getattr(joint, role)!r}, which does not exist"
                )
    return urdf, path


def _make_urdf(robot: yourdfpy.Robot) -> yourdfpy.URDF:
    import yourdfpy

    return yourdfpy.URDF(robot=robot, **_URDF_OPTIONS)


def _chain(robot: yourdfpy.Robot, tip_link: str | None) -> tuple[list[yourdfpy.Joint], str, str]:
    """Joints from the root link to the tip link, the root and the tip.

    With no tip named, the chain follows the single child joint that leads to actuated
    joints; where none or several do, the tip must be named.
    """
    links = [link.name for link in robot.links]
    parent_joint = {j.child: j for j in robot.joints}
    children: dict[str, list[yourdfpy.Joint]] = {name: [] for name in links}
    for joint in robot.joints:
        children[joint.parent].append(joint)
    roots = [name for name in links if name not in parent_joint]
    if len(roots) != 1:
        raise TopologyError(f"the URDF must have exactly one root link, it has {roots}")
    root = roots[0]
    if tip_link is None:

        def moves(joint: yourdfpy.Joint) -> bool:
            """Whether the joint or a joint below it is actuated."""
            return joint.type in ACTUATED_TYPES or any(moves(j) for j in children[joint.child])

        chain: list[yourdfpy.Joint] = []
        link = root
        while children[link]:
            # side branches of fixed frames only (e.g. a "base" marker) are not the chain
            moving = [j for j in children[link] if moves(j)]
            if len(moving) == 1:
                chain.append(moving[0])
                link = moving[0].child
                continue
            if len(children[link]) > 1:
                names = ", ".join(j.name for j in children[link])
                raise TopologyError(
                    f"link {link!r} has {len(children[link])} child joints ({names}): "
                    "name the tip frame with tip_frame=..."
                )
            chain.append(children[link][0])
            link = children[link][0].child
        return chain, root, link
    if tip_link not in links:
        raise UnknownNameError(
            f"tip frame {tip_link!r} is not a link of this URDF; links are: {', '.join(links)}"
        )
    chain = []
    link = tip_link
    while link in parent_joint:
        chain.append(parent_joint[link])
        link = parent_joint[link].parent
    chain.reverse()
    return chain, root, tip_link


def _origin(joint: yourdfpy.Joint) -> np.ndarray:
    return np.eye(4) if joint.origin is None else np.asarray(joint.origin, dtype=float)


def extend_urdf(
    source: str | os.PathLike | yourdfpy.URDF,
    flexible_links: Sequence[str] | None = None,
    dofs: str = "planar",
    tip_frame: str | None = "tip",
) -> ExtendedURDF:
    """Insert a block of virtual deflection joints at the distal frame of each flexible link.

    For flexible link i the block sits at O_i^I, the origin of the link's next joint on
    the root-to-tip chain (for the last link: the tip frame), and is, in chain order,

    * ``planar``: prismatic x ``<link>_dx``, prismatic y ``<link>_dy``, revolute z
      ``<link>_dphi``: Trans(δx, δy, 0)·Rot(z, dφ), the paper's eq (27);
    * ``spatial``: prismatic x, y, z, then revolute z, y, x (``<link>_dx``, ``_dy``, ``_dz``,
      ``_dphi``, ``_dbeta``, ``_dpsi``): Trans(δx, δy, δz)·Rot(z, dφ)·Rot(y, dβ)·Rot(x, dψ),
      eq (17).

    The bodies between virtual joints have no mass. A fixed link ``<link>_ideal`` marks
    O_i^I and the last virtual body is ``<link>_actual`` (O_i^a); the link's next joint is
    re-parented to it. Everything else in the URDF is kept as it is.

    Args:
        source: URDF path, URDF XML text, or a yourdfpy URDF (not modified).
        flexible_links: Names of the links that bend. None: every link moved by an
            actuated joint of the chain that has a distal frame.
        dofs: ``"planar"`` (δx, δy, dφ) or ``"spatial"`` (all six parameters).
        tip_frame: Name of the tip link; None follows the single chain from the root.

    Returns:
        The extended URDF and where each block went.

    Raises:
        ModelLoadError: Missing file or malformed URDF.
        InvalidOptionError: ``dofs`` is neither planar nor spatial.
        UnknownNameError: A link name that the URDF does not have.
        TopologyError: A link with no distal frame, or a branch with no tip named.
        UnsupportedJointError: A floating or planar joint.
    """
    import yourdfpy

    if dofs not in BLOCKS:
        raise InvalidOptionError(f"dofs must be 'planar' or 'spatial', got {dofs!r}")
    if isinstance(source, yourdfpy.URDF):
        urdf, path = _make_urdf(source.robot), None
        urdf = load_urdf(urdf.write_xml_string().decode())[0]  # deep copy
    else:
        urdf, path = load_urdf(source)
    robot = urdf.robot
    for joint in robot.joints:
        if joint.type in _UNSUPPORTED_TYPES:
            raise UnsupportedJointError(
                f"joint {joint.name!r} is of type {joint.type!r}; semiflex_pin supports "
                "revolute, continuous, prismatic and fixed joints (a floating base is not "
                "supported: remove the world joint or fix it)"
            )
        if joint.type not in (*ACTUATED_TYPES, "fixed"):
            raise UnsupportedJointError(
                f"joint {joint.name!r} has unknown type {joint.type!r}; expected one of "
                "revolute, continuous, prismatic, fixed"
            )
    chain, root, tip = _chain(robot, tip_frame)
    link_names = [link.name for link in robot.links]
    base = "base_link" if "base_link" in link_names else root
    # distal frame of each link on the chain: the next joint of the chain
    next_joint = {joint.parent: joint for joint in chain}
    moved = [j.child for j in chain if j.type in ACTUATED_TYPES]
    if flexible_links is None:
        flexible = [name for name in moved if name in next_joint]
    else:
        flexible = list(flexible_links)
        for name in flexible:
            if name not in link_names:
                raise UnknownNameError(f"unknown link {name!r}; links are: {', '.join(link_names)}")
            if name not in next_joint:
                raise TopologyError(
                    f"link {name!r} has no distal frame on the chain from {root!r} to "
                    f"{tip!r}: it must be a link of that chain other than the tip"
                )
        if len(set(flexible)) != len(flexible):
            raise InvalidOptionError(f"flexible_links names a link twice: {flexible}")
        order = {j.parent: k for k, j in enumerate(chain)}
        flexible.sort(key=order.__getitem__)

    existing = set(link_names) | {j.name for j in robot.joints}
    infos = []
    for name in flexible:
        distal = next_joint[name]
        offset = _origin(distal)
        block = BLOCKS[dofs]
        joints = tuple(f"{name}_{suffix}" for suffix, _, _ in block)
        bodies = [f"{name}_{suffix}_link" for suffix, _, _ in block[:-1]] + [f"{name}_actual"]
        ideal = f"{name}_ideal"
        new = {ideal, f"{name}_ideal_joint", *joints, *bodies}
        clash = sorted(new & existing)
        if clash:
            raise TopologyError(
                f"link {name!r} cannot be extended: the URDF already has {clash} "
                "(is it extended already?)"
            )
        existing |= new
        robot.links.append(yourdfpy.Link(name=ideal))
        robot.joints.append(
            yourdfpy.Joint(
                name=f"{name}_ideal_joint", type="fixed", parent=name, child=ideal, origin=offset
            )
        )
        parent = ideal
        for (_, jtype, axis), jname, body in zip(block, joints, bodies, strict=True):
            lim = _PRISMATIC_LIMIT if jtype == "prismatic" else math.pi
            robot.links.append(yourdfpy.Link(name=body))
            robot.joints.append(
                yourdfpy.Joint(
                    name=jname,
                    type=jtype,
                    parent=parent,
                    child=body,
                    origin=np.eye(4),
                    axis=np.array(axis),
                    limit=yourdfpy.Limit(effort=0.0, velocity=0.0, lower=-lim, upper=lim),
                )
            )
            parent = body
        distal.parent = f"{name}_actual"
        distal.origin = np.eye(4)
        infos.append(
            FlexibleLinkInfo(
                link=name,
                distal_joint=distal.name,
                ideal_frame=ideal,
                actual_frame=f"{name}_actual",
                joints=joints,
                rows=tuple(f"{name}_{suffix}" for suffix in ROW_ORDER[dofs]),
                length=float(np.linalg.norm(offset[:3, 3])),
            )
        )
    actuated = tuple(j.name for j in chain if j.type in ACTUATED_TYPES)
    return ExtendedURDF(
        urdf=_make_urdf(robot),
        dofs=dofs,
        base_link=base,
        tip_link=tip,
        actuated_joints=actuated,
        flexible=tuple(infos),
        source=path,
    )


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
