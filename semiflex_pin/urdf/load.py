"""Reading and checking a URDF: the lxml document as written, its links and joints, a tree.

Every element, attribute and comment is kept; the checks name the bad link, joint or value
(see :func:`parse_urdf`). yourdfpy is imported only where a parsed robot is asked for.
"""

from __future__ import annotations

import io
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from lxml import etree

if TYPE_CHECKING:  # yourdfpy (and trimesh) take ~0.8 s to import: only when needed
    import yourdfpy

from ..exceptions import ModelLoadError, TopologyError, UnsupportedJointError

__all__ = [
    "ACTUATED_TYPES",
    "FILE_TAGS",
    "Joint",
    "Robot",
    "indent_of",
    "load_urdf",
    "numbers",
    "parse_urdf",
    "read_robot",
    "rebase_files",
    "serialise",
    "yourdfpy_load",
]

#: Joint types that move (a coordinate of theta, or a mimic of one).
ACTUATED_TYPES = ("revolute", "continuous", "prismatic")
_UNSUPPORTED_TYPES = ("floating", "planar")
#: Elements whose ``filename`` names a file (meshes, textures).
FILE_TAGS = ("mesh", "texture")


def serialise(tree: etree._ElementTree) -> str:
    """XML text of a document: declaration, top-level comments on their own lines, robot."""
    root = tree.getroot()
    parts = ['<?xml version="1.0" encoding="utf-8"?>']
    nodes = [*reversed(list(root.itersiblings(preceding=True))), root, *root.itersiblings()]
    for node in nodes:
        parts.append(etree.tostring(node, encoding="unicode", with_tail=False))
    return "\n".join(parts) + "\n"


def rebase_files(root: etree._Element, source_dir: Path, out_dir: Path) -> None:
    """Rewrite relative file names, in place, from ``source_dir`` to ``out_dir``.

    URIs (``package://``, ``file://``) and absolute paths stay as they are.
    """
    out_dir = Path(os.path.abspath(out_dir))
    for tag in FILE_TAGS:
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


def indent_of(el: etree._Element) -> tuple[str, str]:
    """The whitespace before an element and one indentation step, as the source has them."""
    prev = el.getprevious()
    ws = prev.tail if prev is not None else el.getparent().text
    if not ws or "\n" not in ws or ws.strip():
        return "", ""
    step = ws.rsplit("\n", 1)[1]
    return ws, step or "  "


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


def yourdfpy_load(data: bytes, where: str) -> yourdfpy.URDF:
    """The URDF document ``data`` parsed by yourdfpy, without meshes (``where``: for errors)."""
    import yourdfpy

    try:
        return yourdfpy.URDF.load(io.BytesIO(data), **_URDF_OPTIONS)
    except Exception as err:  # yourdfpy raises bare exceptions on bad content
        raise ModelLoadError(f"malformed URDF {where}: {type(err).__name__}: {err}") from err


# ---------------------------------------------------------------------- reading and checking
@dataclass(eq=False)
class Joint:
    """A joint of a checked URDF: its name, type, links, the joint it follows, its element."""

    name: str
    type: str
    parent: str
    child: str
    mimic: str | None
    element: etree._Element


@dataclass(eq=False)
class Robot:
    """A checked URDF: the document, its link names and its joints (a tree)."""

    tree: etree._ElementTree
    path: Path | None
    where: str
    links: list[str]
    joints: list[Joint]
    root: str = ""
    parent_joint: dict[str, Joint] = field(default_factory=dict)
    children: dict[str, list[Joint]] = field(default_factory=dict)


def _read_source(source: str | os.PathLike | yourdfpy.URDF) -> tuple[bytes, Path | None]:
    if hasattr(source, "write_xml_string"):  # a yourdfpy URDF (its own elements only)
        data = source.write_xml_string()
        return (data if isinstance(data, bytes) else data.encode()), None
    if isinstance(source, str) and source.lstrip().startswith("<"):
        return source.encode(), None
    path = Path(source)
    if not path.is_file():
        raise ModelLoadError(f"URDF file not found: {str(path)!r}")
    try:
        return path.read_bytes(), path
    except OSError as err:
        raise ModelLoadError(f"cannot read URDF {str(path)!r}: {err}") from err


def numbers(text: str | None, n: int, default: str | None = None) -> list[float] | None:
    """``n`` finite numbers from an attribute's text (``default`` when absent), else None."""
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
            if numbers(origin.get(attr), 3, "0 0 0") is None:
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
    mass = numbers(text, 1)
    if mass is None or mass[0] < 0:
        got = "no <mass value=...>" if text is None else f"mass {text!r}"
        raise ModelLoadError(
            f"malformed URDF {where}: link {name!r} has {got}: a mass must be a finite "
            "number >= 0 [kg]"
        )
    inertia = inertial.find("inertia")
    keys = ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")
    values = [numbers(None if inertia is None else inertia.get(k), 1) for k in keys]
    if any(v is None for v in values):
        shown: object = "no <inertia>" if inertia is None else dict(inertia.attrib)
        raise ModelLoadError(
            f"malformed URDF {where}: link {name!r} has inertia {shown}: expected finite "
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
    axis = numbers(text, 3, "1 0 0")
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
        if numbers(value, 1) is None:
            got = "no <limit>" if limit is None else f"<limit {attr}={value!r}>"
            raise ModelLoadError(
                f"malformed URDF {where}: {jtype} joint {name!r} has {got}: it needs "
                "<limit effort=... velocity=...> (and lower, upper) with finite numbers"
            )


def read_robot(source: str | os.PathLike | yourdfpy.URDF) -> Robot:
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
    links = _read_links(root, where)
    joints = _read_joints(root, links, where)
    robot = Robot(etree.ElementTree(root), path, where, list(links), joints)
    _check_tree(robot)
    _check_mimic(robot)
    return robot


def _read_links(root: etree._Element, where: str) -> dict[str, None]:
    """The link names in file order, each link's origins and inertial checked."""
    links: dict[str, None] = {}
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
    return links


def _read_joints(root: etree._Element, links: dict[str, None], where: str) -> list[Joint]:
    """The joints in file order: names, types, ends, limits and mimic attributes checked."""
    joints: list[Joint] = []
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
        parent, child = (_joint_end(el, role, name, links, where) for role in ("parent", "child"))
        _check_joint(el, name, jtype, where)
        mimic = _mimicked(el, name, where) if jtype != "fixed" else None
        joints.append(Joint(name, jtype, parent, child, mimic, el))
    return joints


def _joint_end(el: etree._Element, role: str, name: str, links: dict[str, None], where: str) -> str:
    """The ``parent`` or ``child`` link of joint ``name``, which must exist."""
    end = el.find(role)
    link = None if end is None else end.get("link")
    if not link:
        raise ModelLoadError(f'malformed URDF {where}: joint {name!r} has no <{role} link="..."/>')
    if link not in links:
        raise ModelLoadError(
            f"malformed URDF {where}: joint {name!r} names {role} link {link!r}, "
            "which does not exist"
        )
    return str(link)


def _mimicked(el: etree._Element, name: str, where: str) -> str | None:
    """The joint a moving joint mimics ("" when unnamed), None without <mimic>."""
    mimic_el = el.find("mimic")
    if mimic_el is None:
        return None
    for attr, default in (("multiplier", "1"), ("offset", "0")):
        if numbers(mimic_el.get(attr), 1, default) is None:
            raise ModelLoadError(
                f"malformed URDF {where}: joint {name!r} has <mimic {attr}="
                f'"{mimic_el.get(attr)}">: expected a finite number'
            )
    return mimic_el.get("joint") or ""


def _check_tree(robot: Robot) -> None:
    """Refuse loops and links with two parents; find the root and index the tree."""
    loop = _find_loop(robot.links, robot.joints)
    if loop is not None:
        steps = ", ".join(f"{j.name!r} ({j.parent} -> {j.child})" for j in loop)
        raise TopologyError(
            f"the URDF has a kinematic loop through joints {steps}: semiflex_pin needs a "
            "tree (every link reached from the root by one path); remove one of these joints"
        )
    parents: dict[str, list[Joint]] = {name: [] for name in robot.links}
    children: dict[str, list[Joint]] = {name: [] for name in robot.links}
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


def _find_loop(links: list[str], joints: list[Joint]) -> list[Joint] | None:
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


def _loop_order(joints: list[Joint], edges: list[int]) -> list[Joint]:
    start = edges.index(min(edges))
    forward = edges[start:] + edges[:start]
    backward = [forward[0], *forward[:0:-1]]
    for order in (forward, backward):
        seq = [joints[k] for k in order]
        if all(a.child == b.parent for a, b in zip(seq, seq[1:] + seq[:1])):
            return seq  # a directed cycle, in its own direction
    return [joints[k] for k in forward]


def _check_mimic(robot: Robot) -> None:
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
    robot = read_robot(source)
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
    robot = read_robot(source)
    return yourdfpy_load(etree.tostring(robot.tree), robot.where), robot.path
