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
  in [m] (:func:`parse_section`); ``props:A,IY,IZ,J`` gives the section's properties
  themselves [m², m⁴, m⁴, m⁴] (what ``semiflex identify`` writes for an identified link);
* material ``aluminium``, ``steel``, or ``E,RHO[,NU[,G]]`` in [Pa, kg/m³, -, Pa]
  (:func:`parse_material`);
* payload centre of mass ``X,Y,Z`` in the tip frame [m] (:func:`parse_vector`), payload
  inertia ``IXX,IYY,IZZ[,IXY,IXZ,IYZ]`` about it in tip-frame axes [kg·m²]
  (:func:`parse_inertia`);
* wrench ``FRAME[@world|@local]:FX,FY,FZ[,TX,TY,TZ]`` [N, N·m] (:func:`parse_wrench`;
  ``@world``, the default, a dead load in the world frame of the model, ``@local`` in the
  frame's own axes);
* joint stiffness ``K`` for every actuated joint or ``JOINT=K`` for one [N·m/rad, N/m
  for a prismatic joint] (:func:`parse_joint_stiffness`).

Besides the arm, a spec holds the arm's load case where it belongs to the arm (the tool it
carries, the forces the task puts on it): the payload's mass, centre of mass and inertia,
the wrenches, and the joints' stiffness (passed to the beam model).
"""

from __future__ import annotations

import dataclasses
import difflib
import json
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, TypeVar

import numpy as np

from .core import Payload, Wrench
from .deflection import BeamModel, Material, Section, TubeSection
from .deflection.lumping import check_segments
from .deflection.sections import SECTION_FORMS
from .exceptions import (
    InvalidOptionError,
    ModelLoadError,
    NonFiniteError,
    ParameterError,
    ShapeError,
    UnknownNameError,
)

# the identification's section of properties registers its short form, "props:A,IY,IZ,J"
from .identification import parameters as _identification_sections  # noqa: F401
from .validation import check_payload

if TYPE_CHECKING:
    from .arm import FlexibleArm

_T = TypeVar("_T")

__all__ = [
    "DEFAULT_MATERIAL",
    "DEFAULT_SECTION",
    "MATERIALS",
    "ArmSpec",
    "format_inertia",
    "format_material",
    "format_section",
    "format_vector",
    "format_wrench",
    "load_arm_spec",
    "parse_inertia",
    "parse_joint_stiffness",
    "parse_material",
    "parse_section",
    "parse_vector",
    "parse_wrench",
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


def _shape_help() -> str:
    """``"tube:D,T, rect:W,H or circle:D [m]"``: the listed shapes of :data:`SECTION_FORMS`."""
    forms = [f"{f.name}:{','.join(f.letters)}" for f in SECTION_FORMS.values() if f.letters]
    listed = ", ".join(forms[:-1]) + " or " + forms[-1] if len(forms) > 1 else forms[0]
    return listed + " [m]"


_MATERIAL_HELP = "aluminium, steel or E,RHO[,NU[,G]] [Pa, kg/m^3, -, Pa]"
_MATERIAL_FIELDS = ("youngs_modulus", "density", "poissons_ratio", "shear_modulus")
_INERTIA_HELP = "IXX,IYY,IZZ[,IXY,IXZ,IYZ] [kg·m²]"
_WRENCH_HELP = "FRAME[@world|@local]:FX,FY,FZ[,TX,TY,TZ] [N, N·m]"
_STIFFNESS_HELP = "K or JOINT=K [N·m/rad, N/m for a prismatic joint]"
#: The load errors of the library that a short form's message is prefixed to.
_LOAD_ERRORS = (ParameterError, ShapeError, NonFiniteError)


# ---------------------------------------------------------------------- short forms
def _long_names() -> str:
    """``"tube, rectangular, circular"``: the long names of the listed shapes."""
    return ", ".join(f.long_name for f in SECTION_FORMS.values() if f.letters)


def _shape(name: str) -> tuple[str, type[Section], tuple[str, ...]] | None:
    """The registered shape called ``name``: its name, class and dimensions."""
    for cls, form in SECTION_FORMS.items():
        if name.lower() in (form.name, *form.aliases):
            return form.name, cls, form.dimensions
    return None


def _make(what: str, text: str, build: Callable[[], _T]) -> _T:
    """``build()``, its ParameterError prefixed with the short form it came from."""
    try:
        return build()
    except ParameterError as err:
        raise ParameterError(f"{what} {text!r}: {err}") from err


def parse_section(text: str) -> Section:
    """A beam section from its short form: ``tube:D,T``, ``rect:W,H`` or ``circle:D`` [m].

    ``rect`` is also ``rectangular``, ``circle`` also ``circular``; the shapes are those of
    :data:`~semiflex_pin.deflection.sections.SECTION_FORMS`.

    Raises:
        InvalidOptionError: Not of that form (unknown shape, wrong count, not a number).
        ParameterError: A dimension that is not > 0, or a wall of half the diameter or more.
    """
    shape, sep, dims = str(text).strip().partition(":")
    found = _shape(shape) if sep else None
    if found is None:
        what = f"unknown shape {shape!r}" if sep else "no shape"
        raise InvalidOptionError(f"section {text!r}: {what}; expected {_shape_help()}")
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
    form = SECTION_FORMS.get(type(section))
    if form is None:
        return repr(section)
    return f"{form.name}:" + ",".join(repr(getattr(section, d)) for d in form.dimensions)


def format_material(material: Material) -> str:
    """The short form of a material: its name if it is a named one, else ``E,RHO,NU[,G]``."""
    for name, make in MATERIALS.items():
        if material == make():
            return name
    values = [material.youngs_modulus, material.density, material.poissons_ratio]
    if material != Material(*values):  # a shear modulus of its own (set: never None here)
        values.append(float(material.shear_modulus or 0.0))
    return ",".join(repr(v) for v in values)


def _numbers(
    text: str, what: str, counts: tuple[int, ...], expected: str, numbers: str | None = None
) -> list[float]:
    """The comma-separated numbers of a short form (or of its part ``numbers``)."""
    parts = [part.strip() for part in str(text if numbers is None else numbers).split(",")]
    if len(parts) not in counts:
        raise InvalidOptionError(f"{what} {text!r}: expected {expected}, got {len(parts)} numbers")
    return [_number(part, f"{what} {text!r}") for part in parts]


def _load(what: str, text: str, build: Callable[[], _T]) -> _T:
    """``build()``, a load error of the library prefixed with the short form it came from."""
    try:
        return build()
    except _LOAD_ERRORS as err:
        raise type(err)(f"{what} {text!r}: {err}") from err


def parse_vector(
    text: str, what: str = "payload com", unit: str = "m"
) -> tuple[float, float, float]:
    """A point or vector from its short form ``X,Y,Z`` (e.g. a payload's centre of mass [m]).

    Args:
        text: The short form.
        what: What it is, for the messages.
        unit: Its unit, for the messages.

    Raises:
        InvalidOptionError: Not three comma-separated numbers.
        NonFiniteError: A NaN or inf.
    """
    x, y, z = _numbers(text, what, (3,), f"X,Y,Z [{unit}]")
    values = (x, y, z)
    if not all(np.isfinite(values)):
        raise NonFiniteError(f"{what} {text!r}: the numbers must be finite")
    return values


def parse_inertia(text: str) -> np.ndarray:
    """A payload inertia from its short form ``IXX,IYY,IZZ[,IXY,IXZ,IYZ]`` [kg·m²].

    The moments and products of inertia about the payload's centre of mass in tip-frame
    axes; the products default to zero (principal axes along the tip frame's).

    Returns:
        The (3, 3) inertia matrix, checked as :class:`~semiflex_pin.Payload` checks it.

    Raises:
        InvalidOptionError: Not 3 or 6 comma-separated numbers.
        ParameterError: An inertia that no rigid body has.
        NonFiniteError: A NaN or inf.
    """
    values = _numbers(text, "payload inertia", (3, 6), _INERTIA_HELP)
    ixx, iyy, izz, ixy, ixz, iyz = (*values, 0.0, 0.0, 0.0)[:6]
    matrix = [[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]]
    return _load("payload inertia", text, lambda: Payload(0.0, inertia=matrix).inertia.copy())


def parse_wrench(text: str) -> Wrench:
    """A wrench from its short form ``FRAME[@world|@local]:FX,FY,FZ[,TX,TY,TZ]``.

    The force [N] acts at the frame's origin, the torque [N·m] (default zero) is a free
    moment; ``@world`` (the default) gives both in the world frame of the arm's model (a
    dead load), ``@local`` in the frame's own axes (see :class:`~semiflex_pin.Wrench`).
    A frame name may contain ``:`` but not ``@``.

    Examples:
        ``tool0@local:0,0,-50`` (a drill pushing back along the tool's axis),
        ``forearm_link:0,0,-20,0,1.5,0``.

    Raises:
        InvalidOptionError: Not of that form.
        NonFiniteError: A NaN or inf.
    """
    frame, sep, numbers = str(text).rpartition(":")
    if not sep or not frame.strip():
        raise InvalidOptionError(f"wrench {text!r}: expected {_WRENCH_HELP}")
    frame, at, expressed = frame.strip().partition("@")
    if not at:
        expressed = "world"
    elif expressed not in ("world", "local"):
        raise InvalidOptionError(
            f"wrench {text!r}: {'@' + expressed!r} is neither @world nor @local; expected "
            f"{_WRENCH_HELP}"
        )
    if not frame:
        raise InvalidOptionError(f"wrench {text!r}: expected {_WRENCH_HELP}")
    values = _numbers(text, "wrench", (3, 6), _WRENCH_HELP, numbers)
    force, torque = values[:3], (values[3:] or [0.0, 0.0, 0.0])
    return _load("wrench", text, lambda: Wrench(frame, force, torque, expressed))


def parse_joint_stiffness(texts: Sequence[str]) -> tuple[float | None, dict[str, float]]:
    """Joint stiffnesses from their short forms: ``K`` for every joint, ``JOINT=K`` for one.

    Args:
        texts: The short forms, in order: a later ``K`` replaces an earlier one, a
            ``JOINT=K`` sets that joint's stiffness over ``K``.

    Returns:
        The stiffness of every actuated joint (None: not given) and those of single joints,
        [N·m/rad, N/m for a prismatic joint] (``inf``: a rigid joint). The beam model checks
        the values and the joint names.

    Raises:
        InvalidOptionError: Not of that form.
    """
    every: float | None = None
    own: dict[str, float] = {}
    for text in texts:
        joint, sep, value = str(text).partition("=")
        if sep and not joint.strip():
            raise InvalidOptionError(f"joint stiffness {text!r}: expected {_STIFFNESS_HELP}")
        number = _number((value if sep else text).strip(), f"joint stiffness {text!r}")
        if sep:
            own[joint.strip()] = number
        else:
            every = number
    return every, own


def format_vector(v: Sequence[float] | np.ndarray) -> str:
    """A vector as ``(x, y, z)``, each number as short as ``:g`` writes it."""
    return "(" + ", ".join(f"{float(x):.12g}" for x in v) + ")"


def format_inertia(inertia: np.ndarray) -> str:
    """An inertia's short form ``IXX,IYY,IZZ[,IXY,IXZ,IYZ]`` (:func:`parse_inertia` reads it)."""
    m = np.asarray(inertia, dtype=float)
    values = [m[0, 0], m[1, 1], m[2, 2]]
    if m[0, 1] or m[0, 2] or m[1, 2]:
        values += [m[0, 1], m[0, 2], m[1, 2]]
    return ",".join(f"{float(v):.12g}" for v in values)


def format_wrench(wrench: Wrench) -> str:
    """A wrench's short form, e.g. ``tool0@local:0,0,-50`` (:func:`parse_wrench` reads it).

    A wrench with one row per configuration has no short form: its ``repr``.
    """
    if wrench.count is not None:
        return repr(wrench)
    values = [*wrench.force.tolist()]
    if wrench.torque.any():
        values += wrench.torque.tolist()
    numbers = ",".join(f"{v:.12g}" for v in values)
    return f"{wrench.frame}{'@local' if wrench.expressed == 'local' else ''}:{numbers}"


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
def _check_robot_keys(raw: object, where: str) -> None:
    """Refuse a spec that is not an object, has an unknown key, or names no robot or two.

    Raises:
        ModelLoadError: As :meth:`ArmSpec.from_dict`.
    """
    if not isinstance(raw, dict):
        raise ModelLoadError(f"{where}: expected a JSON object, got {type(raw).__name__}")
    unknown = [key for key in raw if key not in _KEYS]
    if unknown:
        raise ModelLoadError(
            f"{where}: unknown key {unknown[0]!r}; the keys are {', '.join(_KEYS)}"
        )
    reference = raw.get("reference_arm", False)
    if "reference_arm" in raw:
        _typed(reference, bool, f"{where}: 'reference_arm'", "true or false")
    if reference and ("urdf" in raw or "robot" in raw):
        raise ModelLoadError(
            f'{where}: "reference_arm": true is the bundled reference arm; give no '
            '"urdf" or "robot" with it'
        )
    if not reference and ("urdf" in raw) == ("robot" in raw):
        raise ModelLoadError(
            f'{where}: name the robot with "urdf": PATH or "robot": NAME (one of them)'
        )


def _plain_fields(raw: dict[str, object], base: Path | None, where: str) -> dict[str, object]:
    """The fields of a spec's strings, flags, segments, section and material, checked."""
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
        fields["segments"] = _typed(raw["segments"], int, f"{where}: 'segments'", "an integer >= 1")
    if "section" in raw:
        fields["section"] = _section(raw["section"], f"{where}: 'section'")
    if "material" in raw:
        fields["material"] = _material(raw["material"], f"{where}: 'material'")
    return fields


def _link_fields(entries: list[object], where: str) -> dict[str, object]:
    """The links of a spec's ``links`` list and their own sections and materials.

    Raises:
        ModelLoadError: An entry that is not a name or a link object, an unknown key, a
            link listed twice.
    """
    links: list[str] = []
    sections: dict[str, object] = {}
    materials: dict[str, object] = {}
    for k, entry in enumerate(entries):
        at = f"{where}: links[{k}]"
        name = entry if isinstance(entry, str) else _link_entry(entry, at)
        if name in links:
            raise ModelLoadError(f"{at}: link {name!r} is listed twice; list each link once")
        links.append(name)
        if isinstance(entry, dict):
            if "section" in entry:
                sections[name] = _section(entry["section"], f"{at}.section")
            if "material" in entry:
                materials[name] = _material(entry["material"], f"{at}.material")
    return {"links": tuple(links), "sections": sections, "materials": materials}


def _link_entry(entry: object, at: str) -> str:
    """The name of a link object of ``links``, its keys checked."""
    if not isinstance(entry, dict) or not isinstance(entry.get("name"), str):
        raise ModelLoadError(
            f'{at}: expected a link name or {{"name": ..., "section": ..., '
            f'"material": ...}}, got {entry!r}'
        )
    extra = [key for key in entry if key not in ("name", "section", "material")]
    if extra:
        raise ModelLoadError(f"{at}: unknown key {extra[0]!r}; a link has name, section, material")
    return str(entry["name"])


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
        payload: Payload mass at the tip frame [kg]; None: the command's own default (a
            command's ``--payload`` replaces it).
        payload_com: The payload's centre of mass in the tip frame [m]; None: at the tip
            frame's origin.
        payload_inertia: The payload's inertia about its centre of mass in tip-frame axes,
            (3, 3) [kg·m²]; None: a point mass.
        wrenches: External wrenches on the arm (:class:`~semiflex_pin.Wrench`).
        joint_stiffness: Stiffness of every actuated joint [N·m/rad, N/m for a prismatic
            joint]; None: rigid joints, but for those in ``joint_stiffnesses``.
        joint_stiffnesses: Stiffness per joint name, over ``joint_stiffness``.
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
    payload: float | None = None
    payload_com: tuple[float, float, float] | None = None
    payload_inertia: tuple[tuple[float, ...], ...] | None = None
    wrenches: tuple[Wrench, ...] = ()
    joint_stiffness: float | None = None
    joint_stiffnesses: Mapping[str, float] = field(default_factory=dict)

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
        self._check_loads()

    def _check_loads(self) -> None:
        """Check and normalise the load fields (payload, its body, wrenches, joints)."""
        if self.payload is not None:
            if isinstance(self.payload, bool):
                raise ShapeError(f"payload must be a single number [kg], got {self.payload!r}")
            object.__setattr__(self, "payload", check_payload(self.payload))
        if self.payload_com is not None or self.payload_inertia is not None:
            body = Payload(0.0, com=_or_zero(self.payload_com), inertia=self.payload_inertia)
            if self.payload_com is not None:
                object.__setattr__(self, "payload_com", tuple(body.com.tolist()))
            if self.payload_inertia is not None:
                rows = tuple(tuple(row) for row in body.inertia.tolist())
                object.__setattr__(self, "payload_inertia", rows)
        if isinstance(self.wrenches, Wrench) or not isinstance(self.wrenches, (list, tuple)):
            raise ParameterError(f"wrenches must be a sequence of sf.Wrench, got {self.wrenches!r}")
        for k, wrench in enumerate(self.wrenches):
            if not isinstance(wrench, Wrench):
                raise ParameterError(f"wrenches[{k}] must be an sf.Wrench, got {wrench!r}")
        object.__setattr__(self, "wrenches", tuple(self.wrenches))
        if self.joint_stiffness is not None and not _is_number(self.joint_stiffness):
            raise ParameterError(
                f"joint_stiffness must be a number [N·m/rad] or None, got {self.joint_stiffness!r}"
            )
        if not isinstance(self.joint_stiffnesses, Mapping):
            raise ParameterError("joint_stiffnesses must be a dict joint name -> stiffness")
        for joint, value in self.joint_stiffnesses.items():
            if not isinstance(joint, str) or not _is_number(value):
                raise ParameterError(
                    f"joint_stiffnesses[{joint!r}] must be a number [N·m/rad], got {value!r}"
                )
        object.__setattr__(self, "joint_stiffnesses", dict(self.joint_stiffnesses))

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

    # ------------------------------------------------------------------ loads
    def payload_of(self, mass: float | None = None, default: float = 0.0) -> float | Payload:
        """The payload of a call: a mass [kg], or a :class:`~semiflex_pin.Payload` body.

        Args:
            mass: The mass given to the command (its ``--payload``); None: :attr:`payload`,
                else ``default``.
            default: The mass when neither gives one [kg].

        Returns:
            The mass as a float when the spec has neither a centre of mass nor an inertia
            (a point mass at the tip frame's origin), else the Payload body.

        Raises:
            ShapeError, NonFiniteError, ParameterError: A mass that is not a number >= 0.
        """
        if mass is None:
            mass = self.payload if self.payload is not None else default
        if self.payload_com is None and self.payload_inertia is None:
            return mass
        return Payload(mass, com=_or_zero(self.payload_com), inertia=self.payload_inertia)

    @property
    def has_loads(self) -> bool:
        """A payload body, a wrench or a compliant joint beyond a plain payload mass."""
        return (
            self.payload_com is not None
            or self.payload_inertia is not None
            or bool(self.wrenches)
            or self.joint_stiffness is not None
            or bool(self.joint_stiffnesses)
        )

    def joint_stiffness_of(self, joint_names: Sequence[str]) -> float | dict[str, float] | None:
        """The ``joint_stiffness`` argument of the beam model for an arm's actuated joints.

        Args:
            joint_names: The arm's actuated joints (``arm.joint_names``).

        Returns:
            None (rigid joints), the one number of :attr:`joint_stiffness`, or a dict joint
            name -> stiffness: :attr:`joint_stiffness` for every joint (when given) with
            :attr:`joint_stiffnesses` over it.
        """
        if not self.joint_stiffnesses:
            return self.joint_stiffness
        every = (
            {} if self.joint_stiffness is None else dict.fromkeys(joint_names, self.joint_stiffness)
        )
        return {**every, **self.joint_stiffnesses}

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
        options: dict[str, object] = {}
        if self.segments is not None:  # else the model's own default
            options["segments"] = self.segments
        stiffness = self.joint_stiffness_of(arm.joint_names)
        if stiffness is not None:
            options["joint_stiffness"] = stiffness
        beam = BeamModel(
            arm,
            sections,
            materials,
            timoshenko=self.timoshenko,
            nonlinear=self.nonlinear,
            **options,  # type: ignore[arg-type]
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
        _check_robot_keys(raw, where)
        assert isinstance(raw, dict)  # checked
        fields = _plain_fields(raw, base, where)
        if "links" in raw:
            entries = _typed(raw["links"], list, f"{where}: 'links'", "a list")
            fields.update(_link_fields(entries, where))
        fields.update(_json_loads(raw, where))
        try:
            return cls(**fields)  # type: ignore[arg-type]
        except _LOAD_ERRORS as err:  # a payload or a stiffness of the wrong kind
            raise type(err)(f"{where}: {err}") from err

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
            raw = json.loads(text, object_pairs_hook=_unique_keys)
        except json.JSONDecodeError as err:
            raise ModelLoadError(
                f"arm spec {str(path)!r} is not valid JSON: {err.msg} (line {err.lineno}, "
                f"column {err.colno})"
            ) from err
        except _DuplicateKeyError as err:
            raise ModelLoadError(
                f"arm spec {str(path)!r}: the key {err.key!r} appears twice in one object "
                f"(in {err.keys}); JSON would keep the last one silently: give it once"
            ) from None
        return cls.from_dict(raw, base=path.parent, where=f"arm spec {str(path)!r}")

    def to_dict(self, joint_names: Sequence[str] | None = None) -> dict[str, object]:
        """The content of a JSON spec file that :meth:`from_dict` reads back as this spec.

        The bundled reference arm is ``"reference_arm": true``; a URDF path is written
        absolute. Sections and materials are short forms (an identified link's section:
        ``props:A,IY,IZ,J``).

        Args:
            joint_names: The arm's actuated joints; needed only when the spec has both a
                ``joint_stiffness`` for every joint and ``joint_stiffnesses`` of its own
                (a file holds one or the other: the dict of every joint is written).

        Raises:
            InvalidOptionError: Both joint stiffness fields and no ``joint_names``; a wrench
                with one row per configuration (no file form).
        """
        out: dict[str, object] = {}
        if self.robot is not None:
            out["robot"] = self.robot
        elif self.urdf is not None:
            out["urdf"] = str(Path(self.urdf).resolve())
        else:
            out["reference_arm"] = True
        for key, value in (("tip", self.tip), ("base", self.base), ("dofs", self.dofs)):
            if value is not None:
                out[key] = value
        section, material = self.section, self.material
        if self.links is not None or self.sections or self.materials:
            out["links"] = self._link_entries()
        if section is not None:
            out["section"] = format_section(section)
        if material is not None:
            out["material"] = format_material(material)
        for key in ("timoshenko", "nonlinear"):
            if getattr(self, key):
                out[key] = True
        if self.segments is not None:
            out["segments"] = self.segments
        if self.payload is not None:
            out["payload"] = self.payload
        if self.payload_com is not None:
            out["payload_com"] = list(self.payload_com)
        if self.payload_inertia is not None:
            out["payload_inertia"] = [list(row) for row in self.payload_inertia]
        if self.wrenches:
            many = [w for w in self.wrenches if w.count is not None]
            if many:
                raise InvalidOptionError(
                    f"to_dict: {many[0]!r} has one row per configuration; a spec file holds "
                    "one wrench for every configuration"
                )
            out["wrenches"] = [format_wrench(w) for w in self.wrenches]
        stiffness = self._joint_stiffness_entry(joint_names)
        if stiffness is not None:
            out["joint_stiffness"] = stiffness
        return out

    def _link_entries(self) -> list[object]:
        """The file's ``links`` list: a name, or a dict with its own section or material."""
        names = list(self.links or ())
        names += [n for n in (*self.sections, *self.materials) if n not in names]
        entries: list[object] = []
        for name in names:
            entry: dict[str, object] = {"name": name}
            if name in self.sections:
                entry["section"] = format_section(self.sections[name])
            if name in self.materials:
                entry["material"] = format_material(self.materials[name])
            entries.append(entry if len(entry) > 1 else name)
        if self.links is None:
            raise InvalidOptionError(
                "to_dict: a spec with sections or materials of its own links needs "
                "links (the file's links list holds them)"
            )
        return entries

    def _joint_stiffness_entry(self, joint_names: Sequence[str] | None) -> object:
        """The file's ``joint_stiffness``: one value, a dict of joints, or None (absent)."""
        if not self.joint_stiffnesses:
            return self.joint_stiffness
        own = dict(self.joint_stiffnesses)
        if self.joint_stiffness is not None:
            if joint_names is None:
                raise InvalidOptionError(
                    "to_dict: joint_stiffness for every joint and joint_stiffnesses of "
                    "some: give joint_names to write the stiffness of each joint"
                )
            own = {j: own.get(j, self.joint_stiffness) for j in joint_names}
        return own

    def to_json(self, path: str | os.PathLike, joint_names: Sequence[str] | None = None) -> Path:
        """Write the spec as a JSON file :meth:`from_json` reads back (see :meth:`to_dict`)."""
        from .files import atomic_write_text

        text = json.dumps(self.to_dict(joint_names), indent=2) + "\n"
        return atomic_write_text(path, text, "arm spec to ")


class _DuplicateKeyError(Exception):
    """A key given twice in one JSON object (raised by :func:`_unique_keys`)."""

    def __init__(self, key: str, keys: list[str]) -> None:
        super().__init__(key)
        self.key = key
        self.keys = "{" + ", ".join(json.dumps(k) for k in keys) + "}"


def _unique_keys(pairs: list[tuple[str, object]]) -> dict[str, object]:
    """``json.loads``' object hook: the object as a dict, a repeated key refused."""
    out: dict[str, object] = {}
    for key, value in pairs:
        if key in out:
            raise _DuplicateKeyError(key, [k for k, _ in pairs])
        out[key] = value
    return out


#: Keys of a JSON spec file.
_KEYS = (
    "description",
    "reference_arm",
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
    "payload",
    "payload_com",
    "payload_inertia",
    "wrenches",
    "joint_stiffness",
)

_WRENCH_KEYS = ("frame", "force", "torque", "expressed")


def _json_loads(raw: dict[str, object], where: str) -> dict[str, object]:
    """The load fields of a JSON spec: payload, its body, wrenches, joint stiffness."""
    fields: dict[str, object] = {}
    if "payload" in raw:
        fields["payload"] = _json_number(raw["payload"], f"{where}: 'payload'", "a mass [kg]")
    if "payload_com" in raw:
        value = raw["payload_com"]
        at = f"{where}: 'payload_com'"
        if isinstance(value, str):
            text = value
            fields["payload_com"] = _prefixed(at, lambda: parse_vector(text))
        elif isinstance(value, list) and len(value) == 3:
            fields["payload_com"] = tuple(_json_number(v, at, "[x, y, z] [m]") for v in value)
        else:
            raise ModelLoadError(f'{at} must be [x, y, z] [m] or "X,Y,Z", got {value!r}')
    if "payload_inertia" in raw:
        fields["payload_inertia"] = _json_inertia(raw["payload_inertia"], where)
    if "wrenches" in raw:
        entries = _typed(raw["wrenches"], list, f"{where}: 'wrenches'", "a list")
        fields["wrenches"] = tuple(
            _json_wrench(entry, f"{where}: wrenches[{k}]") for k, entry in enumerate(entries)
        )
    if "joint_stiffness" in raw:
        value = raw["joint_stiffness"]
        at = f"{where}: 'joint_stiffness'"
        if isinstance(value, dict):
            fields["joint_stiffnesses"] = {
                str(joint): _json_number(k, f"{at}[{joint!r}]", "a stiffness [N·m/rad]")
                for joint, k in value.items()
            }
        else:
            what = "a stiffness [N·m/rad] for every joint or {joint: stiffness}"
            fields["joint_stiffness"] = _json_number(value, at, what)
    return fields


def _json_number(value: object, where: str, what: str) -> float:
    if not _is_number(value):
        raise ModelLoadError(f"{where} must be {what}, got {value!r}")
    return float(value)  # type: ignore[arg-type]


def _prefixed(where: str, build: Callable[[], _T]) -> _T:
    """``build()``, a library error prefixed with where in the file it came from."""
    try:
        return build()
    except (InvalidOptionError, *_LOAD_ERRORS) as err:
        raise type(err)(f"{where}: {err}") from err


def _json_inertia(value: object, where: str) -> tuple[tuple[float, ...], ...]:
    """A payload inertia from JSON: short form, 3 or 6 numbers, or a 3 x 3 matrix."""
    at = f"{where}: 'payload_inertia'"
    if isinstance(value, str):
        matrix = _prefixed(at, lambda: parse_inertia(value))
        return tuple(tuple(row) for row in matrix.tolist())
    expected = (
        f"{at} must be [IXX, IYY, IZZ], [IXX, IYY, IZZ, IXY, IXZ, IYZ], a 3 x 3 matrix [kg·m²] "
        f'or "{_INERTIA_HELP.split(" ")[0]}", got {value!r}'
    )
    if not isinstance(value, list):
        raise ModelLoadError(expected)
    if len(value) in (3, 6) and all(_is_number(v) for v in value):
        text = ",".join(repr(float(v)) for v in value)
        matrix = _prefixed(at, lambda: parse_inertia(text))
        return tuple(tuple(row) for row in matrix.tolist())
    if len(value) == 3 and all(
        isinstance(row, list) and len(row) == 3 and all(_is_number(v) for v in row) for row in value
    ):
        rows = tuple(tuple(float(v) for v in row) for row in value)
        _prefixed(at, lambda: Payload(0.0, inertia=rows))
        return rows
    raise ModelLoadError(expected)


def _json_wrench(entry: object, where: str) -> Wrench:
    """A wrench from JSON: its short form, or ``{"frame": ..., "force": [...], ...}``."""
    if isinstance(entry, str):
        return _prefixed(where, lambda: parse_wrench(entry))
    if not isinstance(entry, dict) or not isinstance(entry.get("frame"), str):
        raise ModelLoadError(
            f'{where}: expected "{_WRENCH_HELP.split(" ")[0]}" or {{"frame": ..., "force": '
            f'[FX, FY, FZ], "torque": [TX, TY, TZ], "expressed": "world" | "local"}}, got '
            f"{entry!r}"
        )
    extra = [key for key in entry if key not in _WRENCH_KEYS]
    if extra:
        raise ModelLoadError(
            f"{where}: unknown key {extra[0]!r}; a wrench has {', '.join(_WRENCH_KEYS)}"
        )
    vectors = {}
    for key, unit in (("force", "N"), ("torque", "N·m")):
        value = entry.get(key, [0.0, 0.0, 0.0])
        if not (isinstance(value, list) and len(value) == 3 and all(map(_is_number, value))):
            raise ModelLoadError(f"{where}: {key!r} must be 3 numbers [{unit}], got {value!r}")
        vectors[key] = [float(v) for v in value]
    frame, expressed = entry["frame"], entry.get("expressed", "world")
    return _prefixed(where, lambda: Wrench(frame, vectors["force"], vectors["torque"], expressed))


def _or_zero(com: Sequence[float] | None) -> Sequence[float]:
    return (0.0, 0.0, 0.0) if com is None else com


def _is_number(value: object) -> bool:
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(
        value, (bool, np.bool_)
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
                f'{where}: expected a short form ({_shape_help()}) or {{"shape": "tube", '
                f'"outer_diameter": ..., "wall_thickness": ...}} (shapes {_long_names()}), '
                f"got {raw!r}"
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
    example-robot-data name), one of them, or ``"reference_arm": true`` (the bundled
    reference arm, its own defaults); optional ``"tip"``, ``"base"``, ``"dofs"``, ``"links"``
    (names, or objects with a ``"name"`` and their own ``"section"`` / ``"material"``),
    ``"section"`` and ``"material"`` (for every link without its own; defaults
    :data:`DEFAULT_SECTION`, :data:`DEFAULT_MATERIAL`), ``"timoshenko"``, ``"nonlinear"``,
    ``"segments"`` and a free ``"description"``; the load case: ``"payload"`` [kg],
    ``"payload_com"``, ``"payload_inertia"``, ``"wrenches"`` and ``"joint_stiffness"`` (the
    short forms of the module docstring, or JSON numbers, lists and objects; the joint
    stiffness goes to the beam model, the rest is read by :meth:`ArmSpec.from_json`). A
    section is a short form or ``{"shape": "tube" | "rectangular" | "circular",
    <dimensions> [m]}``; a material a short form or an object as in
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
