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
    OutputError,
    TopologyError,
    UnknownNameError,
)
from ..threads import restore_state
from .load import (
    ACTUATED_TYPES,
    Joint,
    Robot,
    indent_of,
    numbers,
    read_robot,
    rebase_files,
    serialise,
    yourdfpy_load,
)
from .write import (
    absolute_files,
    check_meshes,
    check_tiny_mass,
    copy_files,
    default_package_dirs,
    fill_massless,
    massless_links,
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
#: Effort [N or N·m] and velocity [m/s or rad/s] limits of a virtual joint: bounds no load
#: or motion reaches, so that tools which enforce limits (a time parameterisation, an
#: effort clamp) leave the joint free. Not used by the model's kinematics or statics.
VIRTUAL_EFFORT_LIMIT = 1e6
VIRTUAL_VELOCITY_LIMIT = 1e3
#: A link this short or shorter [m] has no length for the default choice of flexible links
#: (URDFs write zero as 4.3e-19).
ZERO_LENGTH = 1e-9
_TIP_HINT = "name the tip frame (tip_frame= in Python, --tip on the command line)"
_BASE_HINT = "base_frame= in Python, --base on the command line"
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
        self,
        relative_to: str | os.PathLike | None = None,
        independent: Sequence[str] = (),
        *,
        tiny_mass: float = 0.0,
        meshes: str = "keep",
        package_dirs: Sequence[str | os.PathLike[str]] | None = None,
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
            tiny_mass: Mass [kg] written on every massless link (virtual bodies, ideal
                frames, source links without mass: :meth:`massless_links`; see
                :func:`semiflex_pin.urdf.write.fill_massless`), for clients that refuse or
                misread massless bodies (MuJoCo, PyBullet, Gazebo); 0: none, the text is
                the model's exact copy.
            meshes: ``"keep"`` (file names as above) or ``"absolute"`` (every mesh and
                texture as the absolute path of its file: ``package://`` resolved through
                ``package_dirs``); ``"copy"`` needs a file (:meth:`save`).
            package_dirs: Folders for ``package://`` names. None: the source's folder and
                its parents, then ``ROS_PACKAGE_PATH``.

        Returns:
            The XML text, with an XML declaration.

        Raises:
            ParameterError: ``tiny_mass`` not a finite number >= 0.
            InvalidOptionError: ``meshes`` not keep or absolute.
            ModelLoadError: ``meshes="absolute"`` and a file that cannot be found.
        """
        check_meshes(meshes, ("keep", "absolute"))
        tree = self._edited(relative_to, independent, tiny_mass, meshes, package_dirs)[0]
        return serialise(tree)

    def _edited(
        self,
        relative_to: str | os.PathLike | None,
        independent: Sequence[str],
        tiny_mass: float,
        meshes: str,
        package_dirs: Sequence[str | os.PathLike[str]] | None,
        folder: str = "",
    ) -> tuple[etree._ElementTree, dict[str, Path]]:
        """The document to write (a copy when edited) and the files to copy (``folder``)."""
        mass = check_tiny_mass(tiny_mass)
        tree = self.tree
        rebase = relative_to is not None and self.source is not None and meshes == "keep"
        if rebase or independent or mass > 0 or meshes != "keep":
            tree = copy.deepcopy(tree)
        root = tree.getroot()
        source_dir = None if self.source is None else self.source.absolute().parent
        dirs = (
            default_package_dirs(self.source)
            if package_dirs is None
            else [str(d) for d in package_dirs]
        )
        copies: dict[str, Path] = {}
        if rebase:
            assert source_dir is not None and relative_to is not None
            rebase_files(root, source_dir, Path(relative_to))
        elif meshes == "absolute":
            absolute_files(root, source_dir, dirs)
        elif meshes == "copy":
            copies = copy_files(root, source_dir, dirs, folder)
        for joint in root.findall("joint"):
            mimic = joint.find("mimic")
            if mimic is not None and joint.get("name") in independent:
                joint.remove(mimic)
        if mass > 0:
            fill_massless(root, mass)
        return tree, copies

    def massless_links(self) -> tuple[str, ...]:
        """The links that ``tiny_mass`` gives a mass (see :meth:`to_xml_string`).

        Every link without an ``<inertial>`` or with a zero mass, except a root link named
        ``world``: the written robot weighs ``tiny_mass`` x their number more.
        """
        return tuple(massless_links(self.tree.getroot()))

    def save(
        self,
        path: str | os.PathLike,
        *,
        tiny_mass: float = 0.0,
        meshes: str = "keep",
        package_dirs: Sequence[str | os.PathLike[str]] | None = None,
    ) -> Path:
        """Write the extended URDF to ``path`` and return the path.

        Args:
            path: The URDF file to write.
            tiny_mass: Mass [kg] of each massless link in the file (see
                :meth:`to_xml_string`; :data:`~semiflex_pin.urdf.write.SIMULATOR_MASS` suits
                MuJoCo, PyBullet and Gazebo); 0: the model's exact copy.
            meshes: ``"keep"``: relative mesh and texture names are rewritten for the folder
                of ``path`` (``package://`` names stay); ``"absolute"``: every file name is
                the absolute path of its file; ``"copy"``: the files are copied into the
                folder ``<stem>_meshes`` beside ``path`` and named relative to it.
            package_dirs: Folders for ``package://`` names (see :meth:`to_xml_string`).

        Raises:
            OutputError: The file (or a copy) cannot be written.
            ParameterError, InvalidOptionError, ModelLoadError: As :meth:`to_xml_string`.
        """
        import shutil

        from ..files import atomic_write_text

        check_meshes(meshes)
        path = Path(path)
        folder = f"{path.stem}_meshes"
        tree, copies = self._edited(
            path.absolute().parent, (), tiny_mass, meshes, package_dirs, folder
        )
        if copies:
            target = path.parent / folder
            try:
                target.mkdir(exist_ok=True)
                for name, source in copies.items():
                    shutil.copyfile(source, target / name)
            except OSError as err:
                raise OutputError(
                    f"cannot copy the meshes of the URDF to {str(target)!r}: {err.strerror or err}"
                ) from err
        return atomic_write_text(path, serialise(tree), what="URDF to ")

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
        restore_state(self, {**state, "tree": etree.fromstring(data, parser).getroottree()})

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


def _root_path(chain: list[Joint], root: str, flexible: Sequence[str]) -> list[str]:
    """The chain's root path: the root link and the links fixed to it along the chain.

    It ends at the link on which the first moving joint, or the first deflection block, is
    mounted.
    """
    path = [root]
    bending = set(flexible)
    for joint in chain:
        if joint.type in ACTUATED_TYPES or joint.parent in bending:
            break
        path.append(joint.child)
    return path


def _fixed_to_root(
    robot: Robot, chain: list[Joint], path: list[str], flexible: Sequence[str]
) -> list[str]:
    """The links that no joint and no deflection moves: the root path, then the others.

    The links reached from the root through fixed joints only, not through the distal
    joint of a flexible link (its deflection block moves what hangs below it): the chain's
    root ``path`` first, then side branches (markers fixed to the base) in file order.
    """
    bending = set(flexible)
    chain_links = {joint.child for joint in chain}
    fixed = list(path)
    seen = set(path)
    todo = list(path)
    while todo:
        link = todo.pop(0)
        for joint in robot.children.get(link, ()):
            distal = link in bending and joint.child in chain_links
            if joint.type == "fixed" and joint.child not in seen and not distal:
                seen.add(joint.child)
                fixed.append(joint.child)
                todo.append(joint.child)
    return fixed


def _base_frame(robot: Robot, path: list[str], fixed: list[str], name: str | None) -> str:
    """The base frame O0: ``name`` checked to be fixed to the root, else the root path's end."""
    if name is None:
        return path[-1]
    if not isinstance(name, str):
        raise InvalidOptionError(f"base_frame must be a link name or None, got {name!r}")
    if name not in robot.links:
        raise UnknownNameError(
            f"base frame {name!r} is not a link of this URDF; links are: {', '.join(robot.links)}",
            name=name,
            candidates=robot.links,
        )
    if name not in fixed:
        raise TopologyError(
            f"base frame {name!r} is moved by a joint or a deflection: O0 must be the root "
            "link or a link fixed to it (by fixed joints, not below a flexible link), one of "
            f"{', '.join(fixed)} ({_BASE_HINT})"
        )
    return name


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


def _insert_block(distal: Joint, name: str, dofs: str) -> tuple[tuple[str, ...], float]:
    """Insert the ideal frame and the virtual joints of link ``name`` before its distal joint.

    The distal joint's origin moves to the fixed joint ``<name>_ideal_joint`` (copied as
    written); the distal joint is re-parented to ``<name>_actual`` with an identity origin.
    """
    el = distal.element
    ws, step = indent_of(el)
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
        _sub(
            joint,
            "limit",
            effort=repr(VIRTUAL_EFFORT_LIMIT),
            velocity=repr(VIRTUAL_VELOCITY_LIMIT),
            lower=repr(-lim),
            upper=repr(lim),
        )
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
    base_frame: str | None = None,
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
        base_frame: Name of the base frame O0, in which poses are expressed: the root link
            or a link fixed to it by fixed joints (along the chain or a marker beside it),
            not below a flexible link's deflection block. None: the end of the chain's root
            path, the link on which the chain's first moving joint (or first deflection
            block) is mounted (the root link itself when the chain starts with a moving
            joint). No link name (``base_link``) is special.

    Returns:
        The extended URDF and where each block went.

    Raises:
        ModelLoadError: Missing file or malformed URDF.
        InvalidOptionError: ``dofs`` neither planar nor spatial; ``flexible_links`` not a
            sequence of link names, or a link named twice.
        UnknownNameError: A link name that the URDF does not have.
        TopologyError: A kinematic loop, a link with no distal frame, a branch with no tip
            named, no link that can bend, or a base frame that a joint or a deflection
            moves.
        UnsupportedJointError: A floating or planar joint.
    """
    if dofs not in BLOCKS:
        raise InvalidOptionError(f"dofs must be 'planar' or 'spatial', got {dofs!r}")
    names = None if flexible_links is None else _check_link_names(flexible_links)
    robot = read_robot(source)
    chain, tip = _chain(robot, tip_frame)
    # distal frame of each link on the chain: the next joint of the chain
    next_joint = {joint.parent: joint for joint in chain}
    skipped: dict[str, str] = {}
    if names is None:
        flexible = _default_flexible(robot, chain, tip, next_joint, skipped)
    else:
        flexible = _named_flexible(robot, chain, tip, next_joint, names)
    path = _root_path(chain, robot.root, flexible)
    base = _base_frame(robot, path, _fixed_to_root(robot, chain, path, flexible), base_frame)
    _refuse_name_clashes(robot, flexible, dofs)
    root_el = robot.tree.getroot()
    flat = not (root_el.text and "\n" in root_el.text)  # a source written on one line
    infos = [_extend_link(next_joint[name], name, dofs) for name in flexible]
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


def _default_flexible(
    robot: Robot,
    chain: list[Joint],
    tip: str,
    next_joint: dict[str, Joint],
    skipped: dict[str, str],
) -> list[str]:
    """The links that bend by default, the others in ``skipped`` with the reason.

    Every link that a joint of the chain moves and whose distal frame is more than
    :data:`ZERO_LENGTH` from its own frame.

    Raises:
        TopologyError: No link can bend.
    """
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
            f"no link of the chain from {robot.root!r} to {tip!r} can bend ({why}); {_LINKS_HINT}"
        )
    if skipped:
        logger.info("flexible links by default: %s; skipped %s", flexible, skipped)
    return flexible


def _named_flexible(
    robot: Robot,
    chain: list[Joint],
    tip: str,
    next_joint: dict[str, Joint],
    names: list[str],
) -> list[str]:
    """The links named to bend, checked, in chain order.

    Raises:
        UnknownNameError: A name the URDF has no link of.
        TopologyError: A link with no distal frame on the chain.
        InvalidOptionError: A link named twice.
    """
    for name in names:
        if name not in robot.links:
            raise UnknownNameError(
                f"unknown link {name!r}; links are: {', '.join(robot.links)}",
                name=name,
                candidates=robot.links,
            )
        if name not in next_joint:
            raise TopologyError(
                f"link {name!r} has no distal frame on the chain from {robot.root!r} to "
                f"{tip!r}: it must be a link of that chain other than the tip"
            )
    if len(set(names)) != len(names):
        raise InvalidOptionError(f"flexible_links names a link twice: {names}")
    order = {j.parent: k for k, j in enumerate(chain)}
    return sorted(names, key=order.__getitem__)


def _refuse_name_clashes(robot: Robot, flexible: list[str], dofs: str) -> None:
    """Refuse a URDF that already has a name the blocks of ``flexible`` would add.

    Raises:
        TopologyError: A clash (an URDF extended already, most likely).
    """
    existing = set(robot.links) | {j.name for j in robot.joints}
    block = BLOCKS[dofs]
    for name in flexible:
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


def _extend_link(distal: Joint, name: str, dofs: str) -> FlexibleLinkInfo:
    """Insert link ``name``'s block before its distal joint; where it went."""
    joints, length = _insert_block(distal, name, dofs)
    return FlexibleLinkInfo(
        link=name,
        distal_joint=distal.name,
        ideal_frame=f"{name}_ideal",
        actual_frame=f"{name}_actual",
        joints=joints,
        rows=tuple(f"{name}_{suffix}" for suffix in ROW_ORDER[dofs]),
        length=length,
    )
