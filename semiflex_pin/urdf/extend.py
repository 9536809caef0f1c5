"""URDF editing: insert virtual deflection joints per link of a checked URDF.

The URDF is read, checked and edited as an lxml tree: the inserted blocks are new elements
and the distal joint of each flexible link gets a new ``<parent>`` and an identity
``<origin>``; every other element, attribute and comment of the source stays as written.
"""

from __future__ import annotations

import copy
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
    TopologyError,
    UnknownNameError,
)
from .load import (
    ACTUATED_TYPES,
    Joint,
    Robot,
    numbers,
    read_robot,
    rebase_files,
    serialise,
    yourdfpy_load,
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

_PRISMATIC_LIMIT = 10.0  # [m] travel of a virtual elongation/deflection joint
#: A link this short or shorter [m] has no length for the default choice of flexible links
#: (URDFs write zero as 4.3e-19).
ZERO_LENGTH = 1e-9
_TIP_HINT = "name the tip frame (tip_frame= in Python, --tip on the command line)"
_LINKS_HINT = "name the links that bend (flexible_links= in Python, --links on the command line)"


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
        if (relative_to is not None and self.source is not None) or independent:
            tree = copy.deepcopy(tree)
        if relative_to is not None and self.source is not None:
            rebase_files(tree.getroot(), self.source.absolute().parent, Path(relative_to))
        for joint in tree.getroot().findall("joint"):
            mimic = joint.find("mimic")
            if mimic is not None and joint.get("name") in independent:
                joint.remove(mimic)
        return serialise(tree)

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

    def __getstate__(self) -> dict[str, object]:
        """The state to pickle: the document as XML bytes, without the parsed :attr:`urdf`."""
        state = {name: value for name, value in self.__dict__.items() if name != "urdf"}
        state["tree"] = etree.tostring(self.tree, encoding="utf-8")
        return state

    def __setstate__(self, state: dict[str, object]) -> None:
        """Restore a pickled extended URDF: the document parsed again, as it was."""
        data = state["tree"]
        assert isinstance(data, bytes)
        parser = etree.XMLParser(resolve_entities=False, no_network=True, remove_comments=False)
        self.__dict__.update(state, tree=etree.fromstring(data, parser).getroottree())

    @cached_property
    def urdf(self) -> yourdfpy.URDF:
        """The extended robot parsed by yourdfpy, on first use.

        yourdfpy drops elements it does not know: save with :meth:`save`, not through it.
        """
        return yourdfpy_load(self.to_xml_string().encode(), "<extended URDF>")


# ---------------------------------------------------------------------- the chain
def _moving(robot: Robot) -> dict[str, bool]:
    """Per joint name: whether the joint or a joint below it moves."""
    moves: dict[str, bool] = {}
    order: list[Joint] = []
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


def _follow(robot: Robot, link: str, moves: dict[str, bool]) -> list[Joint]:
    """The joints worth following from a link towards the tip.

    Those that lead to a moving joint, or all of them when none does (side branches of
    fixed frames only, e.g. markers, are not the chain).
    """
    kids = robot.children[link]
    moving = [j for j in kids if moves[j.name]]
    return moving or kids


def _leaves(robot: Robot, link: str, moves: dict[str, bool]) -> list[str]:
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


def _chain(robot: Robot, tip_link: str | None) -> tuple[list[Joint], str]:
    """Joints from the root link to the tip link, and the tip.

    With no tip named, the chain follows the single joint worth following (see
    :func:`_follow`) down to a leaf; where there are several, the tip must be named.
    """
    if tip_link is None:
        moves = _moving(robot)
        chain: list[Joint] = []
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
            f"{', '.join(robot.links)}",
            name=tip_link,
            candidates=robot.links,
        )
    chain = []
    link = tip_link
    while link in robot.parent_joint:
        chain.append(robot.parent_joint[link])
        link = robot.parent_joint[link].parent
    chain.reverse()
    return chain, tip_link


def _origin_xyz(joint: Joint) -> np.ndarray:
    origin = joint.element.find("origin")
    xyz = numbers(None if origin is None else origin.get("xyz"), 3, "0 0 0")
    return np.array(xyz, dtype=float)


def _theta_joints(chain: list[Joint]) -> tuple[str, ...]:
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
    ws = prev.tail if prev is not None else el.getparent().text
    if not ws or "\n" not in ws or ws.strip():
        return "", ""
    step = ws.rsplit("\n", 1)[1]
    return ws, step or "  "


def _insert_block(distal: Joint, name: str, dofs: str) -> tuple[tuple[str, ...], float]:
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
    el.find("parent").set("link", f"{name}_actual")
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
            frame (the others are listed in :attr:`ExtendedURDF.skipped`). Empty: no link
            bends (a rigid arm, e.g. for compliant joints alone).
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
    robot = read_robot(source)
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
        for name in flexible:
            if name not in robot.links:
                raise UnknownNameError(
                    f"unknown link {name!r}; links are: {', '.join(robot.links)}",
                    name=name,
                    candidates=robot.links,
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
