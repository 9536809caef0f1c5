"""URDF editing: insert virtual deflection joints per link, and build a URDF from a DH table.

The URDF is read, checked and edited as an lxml tree: the inserted blocks are new elements
and the distal joint of each flexible link gets a new ``<parent>`` and an identity
``<origin>``; every other element, attribute and comment of the source stays as written.
"""

from __future__ import annotations

import copy
import io
import logging
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from lxml import etree

if TYPE_CHECKING:  # yourdfpy (and trimesh) take ~0.8 s to import: only when needed
    import yourdfpy

from ..exceptions import (
    InvalidOptionError,
    ModelLoadError,
    NonFiniteError,
    ShapeError,
    TopologyError,
    UnknownNameError,
    UnsupportedJointError,
)

logger = logging.getLogger(__name__)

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
#: A link this short or shorter [m] has no length for the default choice of flexible links
#: (URDFs write zero as 4.3e-19).
ZERO_LENGTH = 1e-9
_UNSUPPORTED_TYPES = ("floating", "planar")
_TIP_HINT = "name the tip frame (tip_frame= in Python, --tip on the command line)"
_LINKS_HINT = "name the links that bend (flexible_links= in Python, --links on the command line)"
#: Elements whose ``filename`` attribute is a file the URDF refers to (meshes, textures).
_FILE_TAGS = ("mesh", "texture")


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
        tree: The extended robot as an lxml document (the source's own elements, attributes
            and comments, plus the inserted blocks).
        dofs: ``"planar"`` or ``"spatial"``.
        base_link: Name of the base frame O0.
        tip_link: Name of the tip frame.
        actuated_joints: Names of the joints whose coordinates are ``theta``, in chain
            order: the moving joints of the root-to-tip chain, except that a mimic joint
            is replaced by the joint it follows (listed once).
        flexible: One entry per flexible link, in chain order.
        chain: Names of the source's joints from the root link to the tip, in order.
        source: Path of the source URDF, or None when it came from a string.
        skipped: Links that the default choice of flexible links (``flexible_links=None``)
            left rigid, with the reason (e.g. zero length).
        mimic: Each mimic joint of the URDF and the joint it follows.
    """

    tree: etree._ElementTree
    dofs: str
    base_link: str
    tip_link: str
    actuated_joints: tuple[str, ...]
    flexible: tuple[FlexibleLinkInfo, ...]
    chain: tuple[str, ...] = ()
    source: Path | None = None
    skipped: dict[str, str] = field(default_factory=dict)
    mimic: dict[str, str] = field(default_factory=dict)

    def to_xml_string(
        self, relative_to: str | os.PathLike | None = None, independent: Sequence[str] = ()
    ) -> str:
        """The extended URDF as XML text.

        Args:
            relative_to: Folder in which the text will be saved. Relative mesh and texture
                file names (``../meshes/bar.stl``) are rewritten relative to it, so that they
                still name the source's files; None keeps them as written in the source
                (relative to the source's folder). ``package://`` and other URIs and
                absolute paths are never changed, nor are relative names of a source
                given as XML text.
            independent: Mimic joints written without their ``<mimic>`` element (a model
                built from the text has them as independent joints).

        Returns:
            The XML text, with an XML declaration.
        """
        tree = self.tree
        rebase = relative_to is not None and self.source is not None
        if rebase or independent:
            tree = copy.deepcopy(tree)
        if rebase:
            _rebase_files(tree.getroot(), self.source.absolute().parent, Path(relative_to))
        for joint in tree.getroot().findall("joint"):
            mimic = joint.find("mimic")
            if mimic is not None and joint.get("name") in independent:
                joint.remove(mimic)
        return _serialise(tree)

    def save(self, path: str | os.PathLike) -> Path:
        """Write the extended URDF to ``path`` and return the path.

        Relative mesh and texture file names are rewritten for the folder of ``path``
        (see :meth:`to_xml_string`).

        Raises:
            OutputError: The file cannot be written.
        """
        from ..files import atomic_write_text

        path = Path(path)
        text = self.to_xml_string(relative_to=path.absolute().parent)
        return atomic_write_text(path, text, what="URDF to ")

    @cached_property
    def urdf(self) -> yourdfpy.URDF:
        """The extended robot parsed by yourdfpy, on first use.

        yourdfpy drops elements it does not know: save with :meth:`save`, not through it.
        """
        return _yourdfpy_load(self.to_xml_string().encode(), "<extended URDF>")


def _serialise(tree: etree._ElementTree) -> str:
    """XML text of a document: declaration, top-level comments on their own lines, robot."""
    root = tree.getroot()
    parts = ['<?xml version="1.0" encoding="utf-8"?>']
    nodes = [*reversed(list(root.itersiblings(preceding=True))), root, *root.itersiblings()]
    for node in nodes:
        parts.append(etree.tostring(node, encoding="unicode", with_tail=False))
    return "\n".join(parts) + "\n"


def _rebase_files(root: etree._Element, source_dir: Path, out_dir: Path) -> None:
    """Rewrite relative file names, in place, from ``source_dir`` to ``out_dir``.

    URIs (``package://``, ``file://``) and absolute paths stay as they are.
    """
    out_dir = Path(os.path.abspath(out_dir))
    for tag in _FILE_TAGS:
        for el in root.iter(tag):
            name = el.get("filename")
            if not name or "://" in name or os.path.isabs(name):
                continue
            target = os.path.normpath(source_dir / name)
            try:
                new = os.path.relpath(target, out_dir)
            except ValueError:  # another drive (Windows): no relative path exists
                new = target
            el.set("filename", Path(new).as_posix())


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


def _yourdfpy_load(data: bytes, where: str) -> yourdfpy.URDF:
    import yourdfpy

    try:
        return yourdfpy.URDF.load(io.BytesIO(data), **_URDF_OPTIONS)
    except Exception as err:  # yourdfpy raises bare exceptions on bad content
        raise ModelLoadError(f"malformed URDF {where}: {type(err).__name__}: {err}") from err


# ---------------------------------------------------------------------- reading and checking
@dataclass(eq=False)
class _Joint:
    name: str
    type: str
    parent: str
    child: str
    mimic: str | None
    element: etree._Element


@dataclass(eq=False)
class _Robot:
    """A checked URDF: the document, its link names and its joints (a tree)."""

    tree: etree._ElementTree
    path: Path | None
    where: str
    links: list[str]
    joints: list[_Joint]
    root: str = ""
    parent_joint: dict[str, _Joint] = field(default_factory=dict)
    children: dict[str, list[_Joint]] = field(default_factory=dict)


def _read_source(source: str | os.PathLike | yourdfpy.URDF) -> tuple[bytes, Path | None]:
    if hasattr(source, "write_xml_string"):  # a yourdfpy URDF (its own elements only)
        data = source.write_xml_string()  # type: ignore[union-attr]
        return (data if isinstance(data, bytes) else data.encode()), None
    if isinstance(source, str) and source.lstrip().startswith("<"):
        return source.encode(), None
    path = Path(source)  # type: ignore[arg-type]
    if not path.is_file():
        raise ModelLoadError(f"URDF file not found: {str(path)!r}")
    try:
        return path.read_bytes(), path
    except OSError as err:
        raise ModelLoadError(f"cannot read URDF {str(path)!r}: {err}") from err


def _numbers(text: str | None, n: int, default: str | None = None) -> list[float] | None:
    """``n`` finite numbers from an attribute's text, or None when it is not that."""
    text = default if text is None else text
    if text is None:
        return None
    try:
        values = [float(v) for v in text.split()]
    except ValueError:
        return None
    if len(values) != n or not all(math.isfinite(v) for v in values):
        return None
    return values


def _check_origins(el: etree._Element, owner: str, where: str) -> None:
    for origin in el.iter("origin"):
        for attr in ("xyz", "rpy"):
            if _numbers(origin.get(attr), 3, "0 0 0") is None:
                raise ModelLoadError(
                    f"malformed URDF {where}: {owner} has <origin {attr}="
                    f'"{origin.get(attr)}">: expected 3 finite numbers'
                )


def _check_inertial(link: etree._Element, name: str, where: str) -> None:
    inertial = link.find("inertial")
    if inertial is None:
        return
    mass_el = inertial.find("mass")
    text = None if mass_el is None else mass_el.get("value")
    mass = _numbers(text, 1)
    if mass is None or mass[0] < 0:
        got = "no <mass value=...>" if text is None else f"mass {text!r}"
        raise ModelLoadError(
            f"malformed URDF {where}: link {name!r} has {got}: a mass must be a finite "
            "number >= 0 [kg]"
        )
    inertia = inertial.find("inertia")
    keys = ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")
    values = [_numbers(None if inertia is None else inertia.get(k), 1) for k in keys]
    if any(v is None for v in values):
        got = "no <inertia>" if inertia is None else dict(inertia.attrib)
        raise ModelLoadError(
            f"malformed URDF {where}: link {name!r} has inertia {got}: expected finite "
            f"numbers {', '.join(keys)} [kg m^2]"
        )
    diagonal = {key: value[0] for key, value in zip(keys[:3], values[:3])}  # type: ignore[index]
    scale = max(abs(v) for v in diagonal.values())
    # real robots ship inertias that are not quite positive definite, and zeros written as
    # -5e-20: only a clearly negative moment is refused
    negative = {k: v for k, v in diagonal.items() if v < -(1e-9 * scale + 1e-15)}
    if negative:
        bad = ", ".join(f"{k}={v!r}" for k, v in negative.items())
        raise ModelLoadError(
            f"malformed URDF {where}: link {name!r} has a negative moment of inertia {bad}: "
            "ixx, iyy and izz must be >= 0 [kg m^2]"
        )


def _check_joint(el: etree._Element, name: str, jtype: str, where: str) -> None:
    if jtype in _UNSUPPORTED_TYPES:
        raise UnsupportedJointError(
            f"joint {name!r} is of type {jtype!r}; semiflex_pin supports "
            "revolute, continuous, prismatic and fixed joints (a floating base is not "
            "supported: remove the world joint or fix it)"
        )
    if jtype not in (*ACTUATED_TYPES, "fixed"):
        raise UnsupportedJointError(
            f"joint {name!r} has unknown type {jtype!r}; expected one of "
            "revolute, continuous, prismatic, fixed"
        )
    _check_origins(el, f"joint {name!r}", where)
    if jtype == "fixed":
        return
    axis_el = el.find("axis")
    text = None if axis_el is None else axis_el.get("xyz")
    axis = _numbers(text, 3, "1 0 0")
    if axis is None or not any(axis):
        raise ModelLoadError(
            f'malformed URDF {where}: joint {name!r} has <axis xyz="{text}"/>: a {jtype} '
            "joint needs 3 finite numbers, not all zero"
        )
    if jtype == "continuous":
        return
    limit = el.find("limit")
    for attr in ("effort", "velocity"):
        value = None if limit is None else limit.get(attr)
        if _numbers(value, 1) is None:
            got = "no <limit>" if limit is None else f"<limit {attr}={value!r}>"
            raise ModelLoadError(
                f"malformed URDF {where}: {jtype} joint {name!r} has {got}: it needs "
                "<limit effort=... velocity=...> (and lower, upper) with finite numbers"
            )


def _parse(source: str | os.PathLike | yourdfpy.URDF) -> _Robot:
    """Read a URDF, check every element semiflex_pin relies on, and check it is a tree."""
    data, path = _read_source(source)
    where = repr(str(path)) if path is not None else "<string>"
    parser = etree.XMLParser(resolve_entities=False, no_network=True, remove_comments=False)
    try:
        root = etree.fromstring(data, parser)
    except etree.XMLSyntaxError as err:
        raise ModelLoadError(f"malformed URDF {where}: {err}") from err
    if root.tag != "robot":
        raise ModelLoadError(
            f"malformed URDF {where}: root element is <{root.tag}>, expected <robot>"
        )
    links: dict[str, None] = {}  # names in file order
    for k, link in enumerate(root.findall("link")):
        name = link.get("name")
        if not name:
            raise ModelLoadError(f"malformed URDF {where}: <link> number {k + 1} has no name")
        if name in links:
            raise ModelLoadError(f"malformed URDF {where}: two links are named {name!r}")
        links[name] = None
        _check_origins(link, f"link {name!r}", where)
        _check_inertial(link, name, where)
    if not links:
        raise ModelLoadError(f"malformed URDF {where}: it has no <link>")
    joints: list[_Joint] = []
    names: set[str] = set()
    for k, el in enumerate(root.findall("joint")):
        name = el.get("name")
        if not name:
            raise ModelLoadError(f"malformed URDF {where}: <joint> number {k + 1} has no name")
        if name in names:
            raise ModelLoadError(f"malformed URDF {where}: two joints are named {name!r}")
        names.add(name)
        jtype = el.get("type")
        if not jtype:
            raise ModelLoadError(f"malformed URDF {where}: joint {name!r} has no type")
        ends = {}
        for role in ("parent", "child"):
            end = el.find(role)
            link = None if end is None else end.get("link")
            if not link:
                raise ModelLoadError(
                    f'malformed URDF {where}: joint {name!r} has no <{role} link="..."/>'
                )
            if link not in links:
                raise ModelLoadError(
                    f"malformed URDF {where}: joint {name!r} names {role} link {link!r}, "
                    "which does not exist"
                )
            ends[role] = link
        _check_joint(el, name, jtype, where)
        mimic_el = el.find("mimic")
        mimic = None
        if mimic_el is not None and jtype != "fixed":
            mimic = mimic_el.get("joint") or ""
            for attr, default in (("multiplier", "1"), ("offset", "0")):
                if _numbers(mimic_el.get(attr), 1, default) is None:
                    raise ModelLoadError(
                        f"malformed URDF {where}: joint {name!r} has <mimic {attr}="
                        f'"{mimic_el.get(attr)}">: expected a finite number'
                    )
        joints.append(_Joint(name, jtype, ends["parent"], ends["child"], mimic, el))
    robot = _Robot(etree.ElementTree(root), path, where, list(links), joints)
    _check_tree(robot)
    _check_mimic(robot)
    return robot


def _check_tree(robot: _Robot) -> None:
    """Refuse loops and links with two parents; find the root and index the tree."""
    loop = _find_loop(robot.links, robot.joints)
    if loop is not None:
        steps = ", ".join(f"{j.name!r} ({j.parent} -> {j.child})" for j in loop)
        raise TopologyError(
            f"the URDF has a kinematic loop through joints {steps}: semiflex_pin needs a "
            "tree (every link reached from the root by one path); remove one of these joints"
        )
    parents: dict[str, list[_Joint]] = {name: [] for name in robot.links}
    children: dict[str, list[_Joint]] = {name: [] for name in robot.links}
    for joint in robot.joints:
        parents[joint.child].append(joint)
        children[joint.parent].append(joint)
    for name, js in parents.items():
        if len(js) > 1:
            raise TopologyError(
                f"link {name!r} has {len(js)} parent joints ({', '.join(j.name for j in js)}): "
                "in a URDF every link but the root has exactly one"
            )
    roots = [name for name in robot.links if not parents[name]]
    if len(roots) != 1:
        raise TopologyError(f"the URDF must have exactly one root link, it has {roots}")
    robot.root = roots[0]
    robot.parent_joint = {name: js[0] for name, js in parents.items() if js}
    robot.children = children


def _find_loop(links: list[str], joints: list[_Joint]) -> list[_Joint] | None:
    """The joints of one closed loop of the link graph (joints as undirected edges), if any.

    Returned in loop order, starting at the loop's first joint in the file, in the
    direction of that joint where the loop is a directed cycle.
    """
    adjacent: dict[str, list[tuple[str, int]]] = {name: [] for name in links}
    for k, joint in enumerate(joints):
        if joint.parent == joint.child:
            return [joint]
        adjacent[joint.parent].append((joint.child, k))
        adjacent[joint.child].append((joint.parent, k))
    up: dict[str, tuple[str, int] | None] = {}  # link -> (link above it, joint) in the search
    for start in links:
        if start in up:
            continue
        up[start] = None
        stack = [start]
        while stack:
            u = stack.pop()
            for v, k in adjacent[u]:
                above = up[u]
                if above is not None and above[1] == k:
                    continue
                if v in up:
                    return _loop_order(joints, _loop_edges(up, u, v, k))
                up[v] = (u, k)
                stack.append(v)
    return None


def _loop_edges(up: dict[str, tuple[str, int] | None], u: str, v: str, k: int) -> list[int]:
    """Edge indices of the loop closed by edge k between u and v, in loop order."""

    def path(link: str) -> list[tuple[str, int]]:
        out = []
        step = up[link]
        while step is not None:
            out.append((link, step[1]))
            link = step[0]
            step = up[link]
        out.append((link, -1))
        return out

    pu, pv = path(u), path(v)
    on_v = {link for link, _ in pv}
    edges_u = []
    meet = u
    for link, edge in pu:
        if link in on_v:
            meet = link
            break
        edges_u.append(edge)
    edges_v = []
    for link, edge in pv:
        if link == meet:
            break
        edges_v.append(edge)
    # u -> ... -> meet, then meet -> ... -> v, then v -> u by edge k
    return [*edges_u, *edges_v[::-1], k]


def _loop_order(joints: list[_Joint], edges: list[int]) -> list[_Joint]:
    start = edges.index(min(edges))
    forward = edges[start:] + edges[:start]
    backward = [forward[0], *forward[:0:-1]]
    for order in (forward, backward):
        seq = [joints[k] for k in order]
        if all(a.child == b.parent for a, b in zip(seq, seq[1:] + seq[:1])):
            return seq  # a directed cycle, in its own direction
    return [joints[k] for k in forward]


def _check_mimic(robot: _Robot) -> None:
    by_name = {j.name: j for j in robot.joints}
    for joint in robot.joints:
        if joint.mimic is None:
            continue
        leader = by_name.get(joint.mimic)
        where = robot.where
        if leader is None:
            raise ModelLoadError(
                f"malformed URDF {where}: joint {joint.name!r} mimics joint {joint.mimic!r}, "
                "which does not exist"
            )
        if leader is joint:
            raise ModelLoadError(f"malformed URDF {where}: joint {joint.name!r} mimics itself")
        if leader.type not in ACTUATED_TYPES or leader.mimic is not None:
            what = "a mimic joint" if leader.mimic is not None else f"a {leader.type} joint"
            raise ModelLoadError(
                f"malformed URDF {where}: joint {joint.name!r} mimics {leader.name!r}, which "
                f"is {what}: a mimic joint must follow a revolute, continuous or prismatic "
                "joint that is not a mimic joint itself"
            )
        if (leader.type == "continuous") != (joint.type == "continuous"):
            raise ModelLoadError(
                f"malformed URDF {where}: {joint.type} joint {joint.name!r} mimics "
                f"{leader.type} joint {leader.name!r}: a continuous joint can only mimic or be "
                "mimicked by a continuous joint (their configurations differ in size)"
            )
        link = leader.parent
        while link in robot.parent_joint:  # the leader must not be moved by its follower
            above = robot.parent_joint[link]
            if above is joint:
                raise ModelLoadError(
                    f"malformed URDF {where}: joint {joint.name!r} mimics {leader.name!r}, "
                    "which it moves itself: the followed joint must not be below its mimic"
                )
            link = above.parent


def parse_urdf(source: str | os.PathLike) -> tuple[etree._ElementTree, Path | None]:
    """Read and check a URDF: the lxml document as written (comments kept) and its path.

    Checked: XML, a ``<robot>`` root, named and unique links and joints, each joint's
    ``<parent>`` and ``<child>``, its type, finite origins, a non-zero axis on moving
    joints, limits where URDF requires them, finite masses >= 0 and finite inertias with
    ixx, iyy, izz >= 0, mimic joints that follow an existing moving joint, and a tree (no
    loop, one parent per link, one root).

    Args:
        source: Path of a URDF file, or the XML text itself.

    Returns:
        The document and the file path (None for XML text).

    Raises:
        ModelLoadError: The file is missing or is not a valid URDF.
        TopologyError: A kinematic loop, a link with two parent joints, several roots.
        UnsupportedJointError: A floating, planar or unknown joint type.
    """
    robot = _parse(source)
    return robot.tree, robot.path


def load_urdf(source: str | os.PathLike) -> tuple[yourdfpy.URDF, Path | None]:
    """Check a URDF (see :func:`parse_urdf`) and parse it with yourdfpy, without meshes.

    Args:
        source: Path of a URDF file, or the XML text itself.

    Returns:
        The parsed robot and the file path (None for XML text).

    Raises:
        ModelLoadError: The file is missing or is not a valid URDF.
        TopologyError: A kinematic loop, a link with two parent joints, several roots.
        UnsupportedJointError: A floating, planar or unknown joint type.
    """
    robot = _parse(source)
    return _yourdfpy_load(etree.tostring(robot.tree), robot.where), robot.path


# ---------------------------------------------------------------------- the chain
def _moving(robot: _Robot) -> dict[str, bool]:
    """Per joint name: whether the joint or a joint below it moves."""
    moves: dict[str, bool] = {}
    order: list[_Joint] = []
    stack = list(robot.children[robot.root])
    while stack:
        joint = stack.pop()
        order.append(joint)
        stack.extend(robot.children[joint.child])
    for joint in reversed(order):  # children before parents
        moves[joint.name] = joint.type in ACTUATED_TYPES or any(
            moves[j.name] for j in robot.children[joint.child]
        )
    return moves


def _follow(robot: _Robot, link: str, moves: dict[str, bool]) -> list[_Joint]:
    """The joints worth following from a link towards the tip.

    Those that lead to a moving joint, or all of them when none does (side branches of
    fixed frames only, e.g. markers, are not the chain).
    """
    kids = robot.children[link]
    moving = [j for j in kids if moves[j.name]]
    return moving or kids


def _leaves(robot: _Robot, link: str, moves: dict[str, bool]) -> list[str]:
    """The tip frames reachable from a link by the rule of :func:`_follow`."""
    out: list[str] = []
    stack = [link]
    while stack:
        here = stack.pop()
        follow = _follow(robot, here, moves)
        if not follow:
            out.append(here)
        stack.extend(j.child for j in reversed(follow))
    return out


def _chain(robot: _Robot, tip_link: str | None) -> tuple[list[_Joint], str]:
    """Joints from the root link to the tip link, and the tip.

    With no tip named, the chain follows the single joint worth following (see
    :func:`_follow`) down to a leaf; where there are several, the tip must be named.
    """
    if tip_link is None:
        moves = _moving(robot)
        chain: list[_Joint] = []
        link = robot.root
        while True:
            follow = _follow(robot, link, moves)
            if not follow:
                return chain, link
            if len(follow) > 1:
                names = ", ".join(j.name for j in follow)
                tips = ", ".join(_leaves(robot, link, moves))
                raise TopologyError(
                    f"the chain branches at link {link!r} into joints {names}: {_TIP_HINT}; "
                    f"candidate tip frames: {tips} (or a link of the chain up to {link!r})"
                )
            chain.append(follow[0])
            link = follow[0].child
    if tip_link not in robot.links:
        raise UnknownNameError(
            f"tip frame {tip_link!r} is not a link of this URDF; links are: "
            f"{', '.join(robot.links)}"
        )
    chain = []
    link = tip_link
    while link in robot.parent_joint:
        chain.append(robot.parent_joint[link])
        link = robot.parent_joint[link].parent
    chain.reverse()
    return chain, tip_link


def _origin_xyz(joint: _Joint) -> np.ndarray:
    origin = joint.element.find("origin")
    xyz = _numbers(None if origin is None else origin.get("xyz"), 3, "0 0 0")
    return np.array(xyz, dtype=float)


def _theta_joints(chain: list[_Joint]) -> tuple[str, ...]:
    """The joints whose coordinates move the chain: mimic joints give way to their leader."""
    on_chain = {j.name for j in chain}
    out: list[str] = []
    for joint in chain:
        if joint.type not in ACTUATED_TYPES:
            continue
        name = joint.name if joint.mimic is None else joint.mimic
        if joint.mimic is not None and joint.mimic in on_chain:
            continue
        if name not in out:
            out.append(name)
    return tuple(out)


def _check_link_names(flexible_links: object) -> list[str]:
    if isinstance(flexible_links, str | bytes):
        raise InvalidOptionError(
            f"flexible_links must be a sequence of link names, got the string {flexible_links!r}"
        )
    try:
        names = list(flexible_links)  # type: ignore[call-overload]
    except TypeError:
        raise InvalidOptionError(
            f"flexible_links must be a sequence of link names, got {flexible_links!r}"
        ) from None
    for name in names:
        if not isinstance(name, str):
            raise InvalidOptionError(
                f"flexible_links must be a sequence of link names, got {name!r} in "
                f"{flexible_links!r}"
            )
    return names


def _element(tag: str, tail: str, **attrib: str) -> etree._Element:
    el = etree.Element(tag, attrib)
    el.tail = tail
    return el


def _sub(parent: etree._Element, tag: str, **attrib: str) -> etree._Element:
    return etree.SubElement(parent, tag, attrib)


def _indent_of(el: etree._Element) -> tuple[str, str]:
    """The whitespace before an element and one indentation step, as the source has them."""
    prev = el.getprevious()
    ws = prev.tail if prev is not None else el.getparent().text  # type: ignore[union-attr]
    if not ws or "\n" not in ws or ws.strip():
        return "", ""
    step = ws.rsplit("\n", 1)[1]
    return ws, step or "  "


def _insert_block(distal: _Joint, name: str, dofs: str) -> tuple[tuple[str, ...], float]:
    """Insert the ideal frame and the virtual joints of link ``name`` before its distal joint.

    The distal joint's origin moves to the fixed joint ``<name>_ideal_joint`` (copied as
    written); the distal joint is re-parented to ``<name>_actual`` with an identity origin.
    """
    el = distal.element
    ws, step = _indent_of(el)
    origin = el.find("origin")
    length = float(np.linalg.norm(_origin_xyz(distal)))
    block = BLOCKS[dofs]
    joints = tuple(f"{name}_{suffix}" for suffix, _, _ in block)
    bodies = [f"{name}_{suffix}_link" for suffix, _, _ in block[:-1]] + [f"{name}_actual"]
    ideal = f"{name}_ideal"
    new = [_element("link", ws, name=ideal)]
    fixed = _element("joint", ws, name=f"{name}_ideal_joint", type="fixed")
    _sub(fixed, "parent", link=name)
    _sub(fixed, "child", link=ideal)
    if origin is not None:
        kept = copy.deepcopy(origin)
        kept.tail = None
        fixed.append(kept)
    new.append(fixed)
    parent = ideal
    for (_, jtype, axis), jname, body in zip(block, joints, bodies, strict=True):
        lim = _PRISMATIC_LIMIT if jtype == "prismatic" else math.pi
        joint = _element("joint", ws, name=jname, type=jtype)
        _sub(joint, "parent", link=parent)
        _sub(joint, "child", link=body)
        _sub(joint, "origin", xyz="0 0 0", rpy="0 0 0")
        _sub(joint, "axis", xyz=" ".join(f"{a:g}" for a in axis))
        _sub(joint, "limit", effort="0", velocity="0", lower=repr(-lim), upper=repr(lim))
        new += [_element("link", ws, name=body), joint]
        parent = body
    for item in new:
        if step:
            etree.indent(item, space=step, level=1)
            item.tail = ws
        el.addprevious(item)
    el.find("parent").set("link", f"{name}_actual")  # type: ignore[union-attr]
    if origin is not None:
        origin.attrib.clear()
        origin.set("xyz", "0 0 0")
        origin.set("rpy", "0 0 0")
    return joints, length


def extend_urdf(
    source: str | os.PathLike | yourdfpy.URDF,
    flexible_links: Sequence[str] | None = None,
    dofs: str = "planar",
    tip_frame: str | None = None,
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
    re-parented to it with an identity origin. Every other element, attribute and comment
    of the URDF is kept as written (the edit is done on its XML tree).

    Args:
        source: URDF path, URDF XML text, or a yourdfpy URDF (not modified; only what
            yourdfpy keeps of it is seen).
        flexible_links: Names of the links that bend. None: every link moved by a joint of
            the chain that has a distal frame more than :data:`ZERO_LENGTH` from its own
            frame (the others are listed in :attr:`ExtendedURDF.skipped`).
        dofs: ``"planar"`` (δx, δy, dφ) or ``"spatial"`` (all six parameters).
        tip_frame: Name of the tip link. None: the chain's only leaf link, found by
            following from the root the joints that lead to a moving joint (side branches
            of fixed frames only, e.g. markers, are left aside).

    Returns:
        The extended URDF and where each block went.

    Raises:
        ModelLoadError: Missing file or malformed URDF.
        InvalidOptionError: ``dofs`` neither planar nor spatial; ``flexible_links`` not a
            sequence of link names, or a link named twice.
        UnknownNameError: A link name that the URDF does not have.
        TopologyError: A kinematic loop, a link with no distal frame, a branch with no tip
            named, or no link that can bend.
        UnsupportedJointError: A floating or planar joint.
    """
    if dofs not in BLOCKS:
        raise InvalidOptionError(f"dofs must be 'planar' or 'spatial', got {dofs!r}")
    names = None if flexible_links is None else _check_link_names(flexible_links)
    robot = _parse(source)
    chain, tip = _chain(robot, tip_frame)
    root = robot.root
    base = "base_link" if "base_link" in robot.links else root
    # distal frame of each link on the chain: the next joint of the chain
    next_joint = {joint.parent: joint for joint in chain}
    skipped: dict[str, str] = {}
    if names is None:
        flexible = []
        for joint in chain:
            link = joint.child
            if joint.type not in ACTUATED_TYPES or link not in next_joint:
                continue
            length = float(np.linalg.norm(_origin_xyz(next_joint[link])))
            if length > ZERO_LENGTH:
                flexible.append(link)
            else:
                skipped[link] = (
                    f"length {length:g} m: its distal frame (the origin of joint "
                    f"{next_joint[link].name!r}) is at its own frame"
                )
        if not flexible:
            why = "; ".join(f"{k}: {v}" for k, v in skipped.items()) or (
                "no link of it is moved by a joint and followed by another joint"
            )
            raise TopologyError(
                f"no link of the chain from {root!r} to {tip!r} can bend ({why}); {_LINKS_HINT}"
            )
        if skipped:
            logger.info("flexible links by default: %s; skipped %s", flexible, skipped)
    else:
        flexible = names
        if not flexible:
            raise InvalidOptionError(
                "flexible_links is empty: name at least one link (None: every link of the "
                "chain of non-zero length)"
            )
        for name in flexible:
            if name not in robot.links:
                raise UnknownNameError(
                    f"unknown link {name!r}; links are: {', '.join(robot.links)}"
                )
            if name not in next_joint:
                raise TopologyError(
                    f"link {name!r} has no distal frame on the chain from {root!r} to "
                    f"{tip!r}: it must be a link of that chain other than the tip"
                )
        if len(set(flexible)) != len(flexible):
            raise InvalidOptionError(f"flexible_links names a link twice: {flexible}")
        order = {j.parent: k for k, j in enumerate(chain)}
        flexible.sort(key=order.__getitem__)

    existing = set(robot.links) | {j.name for j in robot.joints}
    infos = []
    for name in flexible:
        block = BLOCKS[dofs]
        new = {f"{name}_ideal", f"{name}_ideal_joint", f"{name}_actual"}
        new |= {f"{name}_{suffix}" for suffix, _, _ in block}
        new |= {f"{name}_{suffix}_link" for suffix, _, _ in block[:-1]}
        clash = sorted(new & existing)
        if clash:
            raise TopologyError(
                f"link {name!r} cannot be extended: the URDF already has {clash} "
                "(is it extended already?)"
            )
        existing |= new
    root_el = robot.tree.getroot()
    flat = not (root_el.text and "\n" in root_el.text)  # a source written on one line
    for name in flexible:
        distal = next_joint[name]
        joints, length = _insert_block(distal, name, dofs)
        infos.append(
            FlexibleLinkInfo(
                link=name,
                distal_joint=distal.name,
                ideal_frame=f"{name}_ideal",
                actual_frame=f"{name}_actual",
                joints=joints,
                rows=tuple(f"{name}_{suffix}" for suffix in ROW_ORDER[dofs]),
                length=length,
            )
        )
    if flat:
        etree.indent(root_el, space="  ")
    return ExtendedURDF(
        tree=robot.tree,
        dofs=dofs,
        base_link=base,
        tip_link=tip,
        actuated_joints=_theta_joints(chain),
        flexible=tuple(infos),
        chain=tuple(j.name for j in chain),
        source=robot.path,
        skipped=skipped,
        mimic={j.name: j.mimic for j in robot.joints if j.mimic is not None},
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
