"""Writing a URDF for other tools: stand-in inertials on massless links, mesh file names.

What independent URDF clients need of a written file and the in-memory model does not:

* **mass on every moving body.** MuJoCo refuses to compile a moving body without mass and
  inertia ("mass and inertia of moving bodies must be larger than mjMINVAL"), PyBullet gives
  a link without ``<inertial>`` 1 kg and a unit inertia, and Gazebo's URDF-to-SDF converter
  (sdformat) drops a link whose mass is 1e-6 kg or less, with every link below it.
  :func:`fill_massless` writes a stated tiny inertial on such links;
* **mesh files it can open.** ``package://`` URIs mean nothing to PyBullet or MuJoCo, and a
  relative name means something else once the file is written elsewhere:
  :func:`absolute_files` writes every mesh and texture as an absolute path,
  :func:`copy_files` names copies placed beside the written file.
"""

from __future__ import annotations

import math
import os
import urllib.parse
from collections.abc import Sequence
from numbers import Real
from pathlib import Path

from lxml import etree

from ..exceptions import InvalidOptionError, ModelLoadError, ParameterError
from .load import FILE_TAGS, indent_of, numbers

__all__ = [
    "MESH_MODES",
    "SIMULATOR_MASS",
    "TINY_GYRATION_RADIUS",
    "absolute_files",
    "check_meshes",
    "check_tiny_mass",
    "copy_files",
    "default_package_dirs",
    "fill_massless",
    "massless_links",
    "resolve_file",
]

#: How a written URDF names its mesh and texture files: ``"keep"`` (as the source writes
#: them; relative names rewritten for the new folder), ``"absolute"`` (resolved absolute
#: paths) or ``"copy"`` (copies in a folder beside the file).
MESH_MODES = ("keep", "absolute", "copy")

#: A tiny mass [kg] that every client accepts: above the 1e-6 kg that sdformat (Gazebo)
#: takes for zero, far above MuJoCo's mjMINVAL (1e-15).
SIMULATOR_MASS = 1e-5

#: Radius of gyration [m] of a stand-in inertial: its moments are mass x radius².
TINY_GYRATION_RADIUS = 0.01


def default_package_dirs(source: Path | None) -> list[str]:
    """Where ``package://`` file names are looked up by default.

    Args:
        source: The URDF file (None: a URDF given as text).

    Returns:
        The URDF's folder and each of its parents, then the folders of ``ROS_PACKAGE_PATH``.
    """
    dirs: list[str] = []
    if source is not None:
        here = source.resolve().parent
        dirs += [str(p) for p in (here, *here.parents)]
    dirs += [p for p in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if p]
    return dirs


def resolve_file(name: str, source_dir: Path | None, package_dirs: Sequence[str]) -> Path | None:
    """The existing file that a URDF file name denotes, or None.

    ``package://PKG/REST`` is ``DIR/PKG/REST`` for the first folder DIR of ``package_dirs``
    that has it (as Pinocchio looks it up), or ``DIR/REST`` where DIR is itself named PKG;
    ``file://PATH`` is PATH; a relative name is relative to ``source_dir`` (None: the
    current folder). Other URIs (``http://``) are None.

    Args:
        name: The file name as the URDF writes it.
        source_dir: Folder of the URDF file.
        package_dirs: Folders for ``package://`` names.

    Returns:
        The absolute path of the file, or None when no such file exists.
    """
    if name.startswith("package://"):
        rest = name[len("package://") :]
        package, _, inner = rest.partition("/")
        for folder in map(Path, package_dirs):
            candidates = [folder / rest] + ([folder / inner] if folder.name == package else [])
            for candidate in candidates:
                if candidate.is_file():
                    return candidate.resolve()
        return None
    if name.startswith("file://"):
        path = Path(urllib.parse.unquote(name[len("file://") :]))
    elif "://" in name:
        return None
    else:
        path = Path(name)
        if not path.is_absolute():
            path = (source_dir if source_dir is not None else Path.cwd()) / path
    return path.resolve() if path.is_file() else None


def _file_elements(root: etree._Element) -> list[etree._Element]:
    return [el for tag in FILE_TAGS for el in root.iter(tag) if el.get("filename")]


def _resolved(el: etree._Element, source_dir: Path | None, package_dirs: Sequence[str]) -> Path:
    name = str(el.get("filename"))
    path = resolve_file(name, source_dir, package_dirs)
    if path is None:
        owner = next((a.get("name") for a in el.iterancestors("link")), None)
        where = f"link {owner!r}" if owner is not None else "the URDF"
        folder = "the current folder" if source_dir is None else repr(str(source_dir))
        raise ModelLoadError(
            f"cannot find the {el.tag} file {name!r} of {where}: relative names are looked up "
            f"in {folder}, package:// names in package_dirs {list(package_dirs)}"
        )
    return path


def absolute_files(
    root: etree._Element, source_dir: Path | None, package_dirs: Sequence[str]
) -> None:
    """Rewrite every mesh and texture file name as the absolute path of its file, in place.

    Args:
        root: The ``<robot>`` element.
        source_dir: Folder of the source URDF (None: the current folder).
        package_dirs: Folders for ``package://`` names (see :func:`resolve_file`).

    Raises:
        ModelLoadError: A file that cannot be found (the message names it and its link).
    """
    for el in _file_elements(root):
        el.set("filename", _resolved(el, source_dir, package_dirs).as_posix())


def copy_files(
    root: etree._Element, source_dir: Path | None, package_dirs: Sequence[str], folder: str
) -> dict[str, Path]:
    """Name copies of the mesh and texture files in a folder beside the written file.

    Each file element is rewritten, in place, to ``FOLDER/NAME`` (a name relative to the
    written file): NAME is the file's own name, made unique with ``_2``, ``_3``, … where
    two different files share one. Files that a mesh names itself (a COLLADA file's
    textures) are not copied.

    Args:
        root: The ``<robot>`` element.
        source_dir: Folder of the source URDF (None: the current folder).
        package_dirs: Folders for ``package://`` names (see :func:`resolve_file`).
        folder: The folder's name, relative to the written file.

    Returns:
        Name in the folder → the file to copy there.

    Raises:
        ModelLoadError: A file that cannot be found.
    """
    copies: dict[str, Path] = {}
    names: dict[Path, str] = {}
    for el in _file_elements(root):
        path = _resolved(el, source_dir, package_dirs)
        name = names.get(path)
        if name is None:
            name, k = path.name, 1
            while name in copies:
                k += 1
                name = f"{path.stem}_{k}{path.suffix}"
            copies[name] = path
            names[path] = name
        el.set("filename", f"{folder}/{name}")
    return copies


def check_tiny_mass(mass: object) -> float:
    """``mass`` as a float >= 0 [kg], or ParameterError."""
    real = isinstance(mass, Real) and not isinstance(mass, bool)
    value = float(mass) if real else math.nan  # type: ignore[arg-type]
    if not (math.isfinite(value) and value >= 0):
        raise ParameterError(
            f"tiny_mass must be a finite number >= 0 [kg] (0: massless links stay massless), "
            f"got {mass!r}"
        )
    return value


def _root_link(root: etree._Element) -> str | None:
    children = {c.get("link") for j in root.findall("joint") for c in j.findall("child")}
    roots = [el.get("name") for el in root.findall("link") if el.get("name") not in children]
    return roots[0] if len(roots) == 1 else None


def massless_links(root: etree._Element) -> list[str]:
    """The links that :func:`fill_massless` gives a mass, in file order.

    Every link without an ``<inertial>`` or with a zero mass, except a root link named
    ``world`` (which sdformat and MuJoCo take as the world itself; every other root is a
    static body to them, and Gazebo drops a massless one with all it carries).

    Args:
        root: The ``<robot>`` element.
    """
    world_root = _root_link(root) == "world"
    out = []
    for link in root.findall("link"):
        name = str(link.get("name"))
        if world_root and name == "world":
            continue
        inertial = link.find("inertial")
        mass_el = None if inertial is None else inertial.find("mass")
        mass = None if mass_el is None else numbers(mass_el.get("value"), 1)
        if inertial is None or (mass is not None and mass[0] == 0.0):
            out.append(name)
    return out


def _number(value: float) -> str:
    return repr(float(f"{value:.15g}"))


def fill_massless(root: etree._Element, mass: float) -> list[str]:
    """Write a stand-in inertial on every massless link (see :func:`massless_links`), in place.

    The inertial is a point of ``mass`` [kg] at the link's origin with the moments of
    inertia mass x :data:`TINY_GYRATION_RADIUS`² [kg m²] about each axis; a zero-mass
    ``<inertial>`` is replaced. The written robot weighs ``mass`` x (number of links filled)
    more than the source.

    Args:
        root: The ``<robot>`` element.
        mass: The mass of each stand-in [kg], > 0.

    Returns:
        The names of the links filled.
    """
    names = massless_links(root)
    moment = _number(mass * TINY_GYRATION_RADIUS**2)
    by_name = {link.get("name"): link for link in root.findall("link")}
    for name in names:
        link = by_name[name]
        old = link.find("inertial")
        outer, step = indent_of(link)
        outer, step = outer or "\n", step or "  "
        outer = "\n" + outer.rsplit("\n", 1)[1]
        inner = outer + step
        inertial = etree.Element("inertial")
        parts = [
            etree.SubElement(inertial, "origin", xyz="0 0 0", rpy="0 0 0"),
            etree.SubElement(inertial, "mass", value=_number(mass)),
            etree.SubElement(
                inertial,
                "inertia",
                ixx=moment,
                ixy="0",
                ixz="0",
                iyy=moment,
                iyz="0",
                izz=moment,
            ),
        ]
        inertial.text = inner + step
        for k, part in enumerate(parts):
            part.tail = inner + step if k < len(parts) - 1 else inner
        if old is not None:
            inertial.tail = old.tail
            link.replace(old, inertial)
        elif len(link):
            inertial.tail = link.text
            link.insert(0, inertial)
        else:
            link.text = inner
            inertial.tail = outer
            link.append(inertial)
    return names


def check_meshes(meshes: object, allowed: Sequence[str] = MESH_MODES) -> str:
    """``meshes`` if it is one of ``allowed``, else InvalidOptionError."""
    if meshes not in allowed:
        raise InvalidOptionError(
            f"meshes must be {', '.join(repr(m) for m in allowed[:-1])} or {allowed[-1]!r}, "
            f"got {meshes!r}"
        )
    return str(meshes)
