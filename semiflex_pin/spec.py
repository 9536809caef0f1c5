"""Arm specs: which URDF, which links bend and the beams they are made of, as data.

An :class:`ArmSpec` names a robot (a URDF file, a robot of example-robot-data, or the
bundled reference arm), its flexible links, tip frame and deflection rows, and each
flexible link's beam section and material; :meth:`ArmSpec.build` makes the
:class:`~semiflex_pin.arm.FlexibleArm` with a :class:`~semiflex_pin.deflection.BeamModel`
attached. The same spec reads from a small JSON file (:func:`load_arm_spec`) and from the
options of the ``semiflex`` command line, which is a thin layer over this module.

Short forms, used on the command line and accepted in JSON files:

* section ``tube:D,T`` (outer diameter, wall thickness), ``rect:W,H`` (width along the
  beam's z, height along its y: the bending plane of the planar model), ``circle:D``, all
  in [m] (:func:`parse_section`);
* material ``aluminium``, ``steel``, or ``E,RHO[,NU[,G]]`` in [Pa, kg/m³, -, Pa]
  (:func:`parse_material`).
"""

from __future__ import annotations

import dataclasses
import difflib
import json
import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, TypeVar

from .deflection import (
    BeamModel,
    CircularSection,
    Material,
    RectangularSection,
    Section,
    TubeSection,
)
from .deflection.nonlinear import check_segments
from .exceptions import InvalidOptionError, ModelLoadError, ParameterError, UnknownNameError

if TYPE_CHECKING:
    from .arm import FlexibleArm

_T = TypeVar("_T")

__all__ = [
    "DEFAULT_MATERIAL",
    "DEFAULT_SECTION",
    "MATERIALS",
    "ArmSpec",
    "format_material",
    "format_section",
    "load_arm_spec",
    "parse_material",
    "parse_section",
    "robot_urdf",
]

#: Beam section of a flexible link when none is given (robots other than the reference
#: arm): a round tube of 50 mm outer diameter and 3 mm wall.
DEFAULT_SECTION = TubeSection(outer_diameter=0.05, wall_thickness=0.003)

#: Beam material when none is given (robots other than the reference arm).
DEFAULT_MATERIAL = Material.aluminium()

#: Named materials of the short form.
MATERIALS: dict[str, Callable[[], Material]] = {
    "aluminium": Material.aluminium,
    "steel": Material.steel,
}

#: Section shapes: short name, aliases, class, and its dimensions in the short form's order.
_SHAPES: tuple[tuple[str, tuple[str, ...], type[Section], tuple[str, ...]], ...] = (
    ("tube", (), TubeSection, ("outer_diameter", "wall_thickness")),
    ("rect", ("rectangular",), RectangularSection, ("width", "height")),
    ("circle", ("circular",), CircularSection, ("diameter",)),
)
_SHAPE_HELP = "tube:D,T, rect:W,H or circle:D [m]"
_MATERIAL_HELP = "aluminium, steel or E,RHO[,NU[,G]] [Pa, kg/m^3, -, Pa]"
_MATERIAL_FIELDS = ("youngs_modulus", "density", "poissons_ratio", "shear_modulus")


# ---------------------------------------------------------------------- short forms
def _shape(name: str) -> tuple[str, type[Section], tuple[str, ...]] | None:
    for short, aliases, cls, dims in _SHAPES:
        if name.lower() in (short, *aliases):
            return short, cls, dims
    return None


def _make(what: str, text: str, build: Callable[[], _T]) -> _T:
    """``build()``, its ParameterError prefixed with the short form it came from."""
    try:
        return build()
    except ParameterError as err:
        raise ParameterError(f"{what} {text!r}: {err}") from err


def parse_section(text: str) -> Section:
    """A beam section from its short form: ``tube:D,T``, ``rect:W,H`` or ``circle:D`` [m].

    ``rect`` is also ``rectangular``, ``circle`` also ``circular``.

    Raises:
        InvalidOptionError: Not of that form (unknown shape, wrong count, not a number).
        ParameterError: A dimension that is not > 0, or a wall of half the diameter or more.
    """
    shape, sep, dims = str(text).strip().partition(":")
    found = _shape(shape) if sep else None
    if found is None:
        what = f"unknown shape {shape!r}" if sep else "no shape"
        raise InvalidOptionError(f"section {text!r}: {what}; expected {_SHAPE_HELP}")
    short, cls, names = found
    parts = [part.strip() for part in dims.split(",")]
    if len(parts) != len(names):
        count = f"{len(names)} number" + ("s" if len(names) > 1 else "")
        raise InvalidOptionError(
            f"section {text!r}: {short} takes {count} ({', '.join(names)} [m]), got {len(parts)}"
        )
    values = [_number(part, f"section {text!r}") for part in parts]
    return _make("section", text, lambda: cls(**dict(zip(names, values))))


def _number(part: str, what: str) -> float:
    try:
        return float(part)
    except ValueError:
        raise InvalidOptionError(f"{what}: {part!r} is not a number") from None


def parse_material(text: str) -> Material:
    """A material from its short form: ``aluminium``, ``steel`` or ``E,RHO[,NU[,G]]``.

    E is Young's modulus [Pa], RHO the density [kg/m³], NU Poisson's ratio (default 0.33)
    and G the shear modulus [Pa] (default E / (2 (1 + NU))).

    Raises:
        InvalidOptionError: Not of that form.
        ParameterError: A modulus or density that is not > 0, or NU outside (−1, 0.5).
    """
    name = str(text).strip()
    if name.lower() in MATERIALS:
        return MATERIALS[name.lower()]()
    parts = [part.strip() for part in name.split(",")]
    if not 2 <= len(parts) <= 4 or not all(parts):
        raise InvalidOptionError(f"material {text!r}: expected {_MATERIAL_HELP}")
    values = [_number(part, f"material {text!r}") for part in parts]
    return _make("material", text, lambda: Material(**dict(zip(_MATERIAL_FIELDS, values))))


def format_section(section: Section) -> str:
    """The short form of a section, e.g. ``tube:0.05,0.003`` (:func:`parse_section` reads it)."""
    for short, _, cls, dims in _SHAPES:
        if type(section) is cls:
            return f"{short}:" + ",".join(repr(getattr(section, d)) for d in dims)
    return repr(section)


def format_material(material: Material) -> str:
    """The short form of a material: its name if it is a named one, else ``E,RHO,NU[,G]``."""
    for name, make in MATERIALS.items():
        if material == make():
            return name
    values = [material.youngs_modulus, material.density, material.poissons_ratio]
    if material != Material(*values):  # a shear modulus of its own (set: never None here)
        values.append(float(material.shear_modulus or 0.0))
    return ",".join(repr(v) for v in values)


# ---------------------------------------------------------------------- example-robot-data
def robot_urdf(name: str) -> Path:
    """The URDF file of a robot of example-robot-data, found without loading the robot.

    The path is the one ``example_robot_data.load(name).urdf`` gives, taken from the
    robot's loader class (``example_robot_data.robots_loader.ROBOTS``): no model, mesh or
    SRDF is read.

    Args:
        name: Robot name, e.g. ``"ur5"``, ``"panda"``.

    Returns:
        The URDF path.

    Raises:
        UnknownNameError: example-robot-data has no robot of that name (the message lists
            the closest names).
        ModelLoadError: The robot has no URDF (an SDF model), its file is missing, or
            example-robot-data is not installed.
    """
    try:
        from example_robot_data.robots_loader import ROBOTS, getModelPath
    except ImportError as err:
        raise ModelLoadError(
            f"robot {name!r} needs example-robot-data: pip install example-robot-data-loaders"
        ) from err
    if name not in ROBOTS:
        close = difflib.get_close_matches(str(name), ROBOTS, n=5, cutoff=0.5)
        hint = f"closest: {', '.join(close)}" if close else f"e.g. {', '.join(sorted(ROBOTS)[:8])}"
        raise UnknownNameError(
            f"example-robot-data has no robot {name!r} ({hint}; {len(ROBOTS)} robots in all)",
            name=str(name),
            candidates=close,
        )
    loader = ROBOTS[name]
    if not loader.urdf_filename:
        raise ModelLoadError(f"robot {name!r} of example-robot-data has no URDF (an SDF model)")
    relative = os.path.join(loader.path, loader.urdf_subpath, loader.urdf_filename)
    try:
        root = loader.model_path or getModelPath(relative)
    except OSError as err:
        raise ModelLoadError(f"robot {name!r}: example-robot-data has no file {relative}") from err
    return Path(root) / relative


# ---------------------------------------------------------------------- the spec
@dataclass(frozen=True)
class ArmSpec:
    """A flexible arm as data: the robot, its flexible links and their beams.

    With neither ``urdf`` nor ``robot`` it is the bundled reference arm, whose defaults are
    its own: tip ``"tip"`` and the rig's bars (:class:`~semiflex_pin.paper.rig.ReferenceRig`), so
    ``ArmSpec().build()`` is :func:`~semiflex_pin.arm.load_reference_arm`'s arm.

    Attributes:
        urdf: A URDF file.
        robot: A robot of example-robot-data (see :func:`robot_urdf`).
        links: The flexible links; None: the library's default (see
            :meth:`~semiflex_pin.arm.FlexibleArm.from_urdf`).
        tip: The tip frame; None: the library's default (``"tip"`` for the reference arm).
        base: The base frame O0 in which poses are expressed; None: the library's default
            (see :meth:`~semiflex_pin.arm.FlexibleArm.from_urdf`).
        dofs: ``"planar"`` or ``"spatial"`` deflection rows.
        section: Beam section of every flexible link without one in ``sections``; None:
            :data:`DEFAULT_SECTION` (the reference arm: the rig's bar).
        material: Material likewise; None: :data:`DEFAULT_MATERIAL` (reference: the rig's).
        sections: Section per link name, over ``section``.
        materials: Material per link name, over ``material``.
        timoshenko: Add the shear deflection (see :class:`~semiflex_pin.deflection.BeamModel`).
        nonlinear: Geometrically nonlinear beams (``BeamModel(..., nonlinear=True)``).
        segments: Segments per link of the nonlinear beams; None: the model's default (8).
            Only with ``nonlinear``.
    """

    urdf: Path | None = None
    robot: str | None = None
    links: tuple[str, ...] | None = None
    tip: str | None = None
    base: str | None = None
    dofs: str = "planar"
    section: Section | None = None
    material: Material | None = None
    sections: Mapping[str, Section] = field(default_factory=dict)
    materials: Mapping[str, Material] = field(default_factory=dict)
    timoshenko: bool = False
    nonlinear: bool = False
    segments: int | None = None

    def __post_init__(self) -> None:
        if self.urdf is not None and self.robot is not None:
            raise InvalidOptionError(
                f"an arm spec names a URDF or a robot, not both: got urdf {str(self.urdf)!r} "
                f"and robot {self.robot!r}"
            )
        if self.urdf is not None:
            object.__setattr__(self, "urdf", Path(self.urdf))
        if not isinstance(self.nonlinear, bool):
            raise InvalidOptionError(f"nonlinear must be True or False, got {self.nonlinear!r}")
        if self.segments is not None:
            if not self.nonlinear:
                raise InvalidOptionError(
                    f"segments={self.segments!r} needs nonlinear beams: nonlinear=True "
                    "(on the command line: --nonlinear)"
                )
            object.__setattr__(self, "segments", check_segments(self.segments))
        if self.links is not None:
            if isinstance(self.links, str) or not all(isinstance(n, str) for n in self.links):
                raise InvalidOptionError(
                    f"links must be a sequence of link names, got {self.links!r}"
                )
            object.__setattr__(self, "links", tuple(self.links))
        for name, kind, value in (
            ("section", Section, self.section),
            ("material", Material, self.material),
        ):
            if value is not None and not isinstance(value, kind):
                raise ParameterError(f"{name} must be a {kind.__name__} or None, got {value!r}")
        for name, kind, mapping in (
            ("sections", Section, self.sections),
            ("materials", Material, self.materials),
        ):
            if not isinstance(mapping, Mapping):
                raise ParameterError(f"{name} must be a dict link name -> {kind.__name__}")
            for link, value in mapping.items():
                if not isinstance(value, kind):
                    raise ParameterError(
                        f"{name}[{link!r}] must be a {kind.__name__}, got {value!r}"
                    )
            object.__setattr__(self, name, dict(mapping))

    # ------------------------------------------------------------------ what it names
    @property
    def is_reference(self) -> bool:
        """The bundled reference arm (neither ``urdf`` nor ``robot``)."""
        return self.urdf is None and self.robot is None

    @property
    def label(self) -> str:
        """A short name for messages: ``"reference arm"``, the robot's name or the URDF path."""
        if self.robot is not None:
            return self.robot
        return "reference arm" if self.urdf is None else str(self.urdf)

    def urdf_path(self) -> Path:
        """The URDF file the arm is built from.

        Raises:
            UnknownNameError: An unknown robot (see :func:`robot_urdf`).
        """
        if self.robot is not None:
            return robot_urdf(self.robot)
        if self.urdf is not None:
            return self.urdf
        from .paper.rig import REFERENCE_URDF, data_path

        return data_path(REFERENCE_URDF)

    def default_section(self) -> Section:
        """The section of links given none: the rig's bar, or :data:`DEFAULT_SECTION`."""
        if self.is_reference:
            from .paper.rig import ReferenceRig

            return ReferenceRig.from_json().section()
        return DEFAULT_SECTION

    def default_material(self) -> Material:
        """The material of links given none: the rig's, or :data:`DEFAULT_MATERIAL`."""
        if self.is_reference:
            from .paper.rig import ReferenceRig

            return ReferenceRig.from_json().material()
        return DEFAULT_MATERIAL

    def section_of(self, link: str) -> Section:
        """The beam section of a flexible link: ``sections``, ``section``, or the default."""
        if link in self.sections:
            return self.sections[link]
        return self.section if self.section is not None else self.default_section()

    def material_of(self, link: str) -> Material:
        """The material of a flexible link: ``materials``, ``material``, or the default."""
        if link in self.materials:
            return self.materials[link]
        return self.material if self.material is not None else self.default_material()

    # ------------------------------------------------------------------ building
    def build(self) -> FlexibleArm:
        """The flexible arm, with a :class:`~semiflex_pin.deflection.BeamModel` attached.

        Returns:
            The arm; ``arm.deflection_model`` is the beam model of :meth:`section_of` and
            :meth:`material_of` for every flexible link.

        Raises:
            ModelLoadError: As :meth:`~semiflex_pin.arm.FlexibleArm.from_urdf` (which also
                raises UnknownNameError, TopologyError, InvalidOptionError and
                UnsupportedJointError), and an unknown robot (:func:`robot_urdf`).
            UnknownNameError: ``sections`` or ``materials`` names a link that does not bend.
            ParameterError: A flexible link of zero length (no beam).
        """
        from .arm import FlexibleArm

        if self.tip is not None:
            tip = {"tip_frame": self.tip}
        else:  # the reference arm's tip, or the library's default
            tip = {"tip_frame": "tip"} if self.is_reference else {}
        arm = FlexibleArm.from_urdf(
            self.urdf_path(), flexible_links=self.links, dofs=self.dofs, base_frame=self.base, **tip
        )
        links = arm.flexible_links
        sections = {link: self.section_of(link) for link in links}
        materials = {link: self.material_of(link) for link in links}
        sections.update(self.sections)  # a link that does not bend: BeamModel says so
        materials.update(self.materials)
        if self.segments is None:  # the model's own default
            beam = BeamModel(
                arm, sections, materials, timoshenko=self.timoshenko, nonlinear=self.nonlinear
            )
        else:
            beam = BeamModel(
                arm,
                sections,
                materials,
                timoshenko=self.timoshenko,
                nonlinear=self.nonlinear,
                segments=self.segments,
            )
        arm.set_deflection_model(beam)
        return arm

    def replace(self, **changes: object) -> ArmSpec:
        """A copy with some fields changed (and checked again)."""
        return dataclasses.replace(self, **changes)  # type: ignore[arg-type]

    # ------------------------------------------------------------------ JSON
    @classmethod
    def from_dict(cls, raw: object, base: Path | None = None, where: str = "arm spec") -> ArmSpec:
        """A spec from the content of a JSON spec file (see :func:`load_arm_spec`).

        Args:
            raw: The parsed JSON.
            base: Folder a relative ``urdf`` path is relative to (default: the working one).
            where: Words that start every error message.

        Raises:
            ModelLoadError: A malformed spec (unknown key, wrong type, no robot named).
            InvalidOptionError, ParameterError: A section or material that is not valid.
        """
        if not isinstance(raw, dict):
            raise ModelLoadError(f"{where}: expected a JSON object, got {type(raw).__name__}")
        unknown = [key for key in raw if key not in _KEYS]
        if unknown:
            raise ModelLoadError(
                f"{where}: unknown key {unknown[0]!r}; the keys are {', '.join(_KEYS)}"
            )
        if ("urdf" in raw) == ("robot" in raw):
            raise ModelLoadError(
                f'{where}: name the robot with "urdf": PATH or "robot": NAME (one of them)'
            )
        fields: dict[str, object] = {}
        for key in ("urdf", "robot", "tip", "base", "dofs"):
            if key in raw:
                fields[key] = _typed(raw[key], str, f"{where}: {key!r}", "a string")
        if "urdf" in fields:
            path = Path(str(fields["urdf"]))
            fields["urdf"] = path if base is None or path.is_absolute() else base / path
        for key in ("timoshenko", "nonlinear"):
            if key in raw:
                fields[key] = _typed(raw[key], bool, f"{where}: {key!r}", "true or false")
        if "segments" in raw:
            fields["segments"] = _typed(
                raw["segments"], int, f"{where}: 'segments'", "an integer >= 1"
            )
        if "section" in raw:
            fields["section"] = _section(raw["section"], f"{where}: 'section'")
        if "material" in raw:
            fields["material"] = _material(raw["material"], f"{where}: 'material'")
        if "links" in raw:
            entries = _typed(raw["links"], list, f"{where}: 'links'", "a list")
            links, sections, materials = [], {}, {}
            for k, entry in enumerate(entries):
                at = f"{where}: links[{k}]"
                if isinstance(entry, str):
                    links.append(entry)
                    continue
                if not isinstance(entry, dict) or not isinstance(entry.get("name"), str):
                    raise ModelLoadError(
                        f'{at}: expected a link name or {{"name": ..., "section": ..., '
                        f'"material": ...}}, got {entry!r}'
                    )
                extra = [key for key in entry if key not in ("name", "section", "material")]
                if extra:
                    raise ModelLoadError(
                        f"{at}: unknown key {extra[0]!r}; a link has name, section, material"
                    )
                links.append(entry["name"])
                if "section" in entry:
                    sections[entry["name"]] = _section(entry["section"], f"{at}.section")
                if "material" in entry:
                    materials[entry["name"]] = _material(entry["material"], f"{at}.material")
            fields.update(links=tuple(links), sections=sections, materials=materials)
        return cls(**fields)  # type: ignore[arg-type]

    @classmethod
    def from_json(cls, path: str | os.PathLike) -> ArmSpec:
        """Read a spec file; a relative ``urdf`` in it is relative to the file's folder.

        Raises:
            ModelLoadError: The file is missing, not JSON, or malformed.
            InvalidOptionError, ParameterError: A section or material that is not valid.
        """
        path = Path(path)
        try:
            text = path.read_text(encoding="utf-8")
        except FileNotFoundError as err:
            raise ModelLoadError(f"arm spec file not found: {str(path)!r}") from err
        except (OSError, UnicodeDecodeError) as err:
            raise ModelLoadError(f"cannot read arm spec {str(path)!r}: {err}") from err
        try:
            raw = json.loads(text)
        except json.JSONDecodeError as err:
            raise ModelLoadError(
                f"arm spec {str(path)!r} is not valid JSON: {err.msg} (line {err.lineno}, "
                f"column {err.colno})"
            ) from err
        return cls.from_dict(raw, base=path.parent, where=f"arm spec {str(path)!r}")


#: Keys of a JSON spec file.
_KEYS = (
    "description",
    "urdf",
    "robot",
    "tip",
    "base",
    "dofs",
    "links",
    "section",
    "material",
    "timoshenko",
    "nonlinear",
    "segments",
)


def _typed(value: object, kind: type[_T], where: str, what: str) -> _T:
    if not isinstance(value, kind) or (kind is not bool and isinstance(value, bool)):
        raise ModelLoadError(f"{where} must be {what}, got {value!r}")
    return value


def _section(raw: object, where: str) -> Section:
    """A section from JSON: its short form, or ``{"shape": ..., <dimensions>}``."""
    try:
        if isinstance(raw, str):
            return parse_section(raw)
        shape = raw.get("shape") if isinstance(raw, dict) else None
        found = _shape(shape) if isinstance(shape, str) else None
        if found is None:
            raise ModelLoadError(
                f'{where}: expected a short form ({_SHAPE_HELP}) or {{"shape": "tube", '
                f'"outer_diameter": ..., "wall_thickness": ...}} (shapes tube, rectangular, '
                f"circular), got {raw!r}"
            )
        assert isinstance(raw, dict)  # found: a dict with a known shape
        short, cls, names = found
        keys = sorted(set(raw) - {"shape"})
        if keys != sorted(names):
            raise ModelLoadError(
                f"{where}: a {short} section has {', '.join(names)} [m], got {', '.join(keys)}"
            )
        return cls(**{name: raw[name] for name in names})
    except (InvalidOptionError, ParameterError) as err:
        raise type(err)(f"{where}: {err}") from err


def _material(raw: object, where: str) -> Material:
    """A material from JSON: its short form, or ``{"youngs_modulus": ..., "density": ...}``."""
    try:
        if isinstance(raw, str):
            return parse_material(raw)
        if not isinstance(raw, dict):
            raise ModelLoadError(
                f"{where}: expected a short form ({_MATERIAL_HELP}) or an object with "
                f"youngs_modulus, density[, poissons_ratio, shear_modulus], got {raw!r}"
            )
        keys = [key for key in raw if key != "name"]  # "name" labels it, as in the rig file
        unknown = [key for key in keys if key not in _MATERIAL_FIELDS]
        if unknown or not {"youngs_modulus", "density"} <= set(keys):
            raise ModelLoadError(
                f"{where}: a material has youngs_modulus [Pa], density [kg/m^3] and optionally "
                f"poissons_ratio, shear_modulus [Pa] (and a name), got {', '.join(raw)}"
            )
        return Material(**{key: raw[key] for key in keys})
    except (InvalidOptionError, ParameterError) as err:
        raise type(err)(f"{where}: {err}") from err


def load_arm_spec(path: str | os.PathLike) -> FlexibleArm:
    """Build the flexible arm an arm spec file describes, its beam model attached.

    The file is a JSON object::

        {
          "description": "ur5 with a flexible upper arm and forearm",
          "robot": "ur5",
          "tip": "tool0",
          "dofs": "spatial",
          "links": [
            {"name": "upper_arm_link", "section": "tube:0.06,0.003"},
            {"name": "forearm_link",
             "section": {"shape": "tube", "outer_diameter": 0.05, "wall_thickness": 0.003},
             "material": {"youngs_modulus": 70e9, "density": 2700, "poissons_ratio": 0.33}}
          ],
          "material": "aluminium"
        }

    Keys: ``"urdf"`` (a path, relative to the spec file's folder) or ``"robot"`` (an
    example-robot-data name), one of them; optional ``"tip"``, ``"base"``, ``"dofs"``, ``"links"``
    (names, or objects with a ``"name"`` and their own ``"section"`` / ``"material"``),
    ``"section"`` and ``"material"`` (for every link without its own; defaults
    :data:`DEFAULT_SECTION`, :data:`DEFAULT_MATERIAL`), ``"timoshenko"`` and a free
    ``"description"``. A section is a short form or ``{"shape": "tube" | "rectangular" |
    "circular", <dimensions> [m]}``; a material a short form or an object as in
    ``urdf/semiflex_2dof_rig.json``.

    Args:
        path: The spec file.

    Returns:
        The arm, with its :class:`~semiflex_pin.deflection.BeamModel` attached.

    Raises:
        ModelLoadError: A missing, non-JSON or malformed file (the message says where).
        InvalidOptionError, ParameterError: A section or material that is not valid.
        UnknownNameError, TopologyError: As :meth:`ArmSpec.build`.
    """
    return ArmSpec.from_json(path).build()
