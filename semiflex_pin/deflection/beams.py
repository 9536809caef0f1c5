"""The beams of an arm's flexible links: what the linear and the nonlinear beam model share.

:class:`ArmBeams` is the one description of the beams, built once from the arm and the
options and checked there: each flexible link's section and material, its length and beam
frame, where its own weight is (:class:`~semiflex_pin.deflection.LinkWeight`), what rides
on it before O_i^I, and the stiffness of the compliant joints. The linear model
(:class:`~semiflex_pin.deflection.BeamModel`) and the nonlinear one
(:class:`~semiflex_pin.deflection.NonlinearBeamModel`) each hold one as ``beams`` and read
nothing of each other; :class:`BeamsModel` is their common base, which reads the
description's values through (``model.sections``, ``model.link_weights``, ...) and builds
the segmented solver of the beams (:meth:`BeamsModel.segmented_beams`, the
:class:`~semiflex_pin.deflection.base.BeamLinks` protocol that the dynamics ask).
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from ..core import placements
from ..exceptions import NonFiniteError, ParameterError, UnknownNameError
from .attached import LinkAttachments, check_merged_inertias, frame_links, link_attachments
from .base import DeflectionModel
from .compliance import beam_frame
from .sections import Material, Section
from .statics import moving_joints
from .weight import LinkWeight, check_weight_placement, link_weight

if TYPE_CHECKING:
    import pinocchio as pin

    from ..core import ArmModel
    from .nonlinear import SegmentedBeams

__all__ = ["ArmBeams", "BeamsModel"]


class ArmBeams:
    """The beams of an arm's flexible links, checked: the description both beam models share.

    Link i is a straight beam of length L = ``arm.link_lengths[i]`` from its own frame's
    origin to its distal frame O_i^I, of the given section and material. Its own weight is
    spread as :class:`~semiflex_pin.deflection.LinkWeight` says (``weight_placement``);
    the bodies fixed to it before O_i^I and the side branches hanging off it are its
    :attr:`attachments`. Everything is taken at θ = 0 when it is built: build a new one
    (a new model) after editing ``arm.model`` (other than its gravity).

    Attributes:
        arm: The arm.
        sections: Section per flexible link (link name → section).
        materials: Material per flexible link.
        timoshenko: Shear deflection included.
        include_self_weight: The links' own weight included.
        weight_placement: ``"com"`` (at the URDF centre of mass) or ``"uniform"``.
        link_masses: Mass of each flexible link, from the URDF [kg] (m,).
        link_weights: How each link's own weight is spread (:class:`LinkWeight`; its mass
            is 0 without ``include_self_weight``).
        beam_rotations: (m, 3, 3) beam frame of each link in O_i^I (columns x, y, z:
            x along the axis, :func:`~semiflex_pin.deflection.beam_frame`).
        attachments: What rides on each link before its O_i^I
            (:class:`~semiflex_pin.deflection.attached.LinkAttachments`).
    """

    def __init__(
        self,
        arm: ArmModel,
        sections: Section | Mapping[str, Section] | None = None,
        material: Material | Mapping[str, Material] | None = None,
        timoshenko: bool = False,
        include_self_weight: bool = True,
        weight_placement: str = "com",
        joint_stiffness: float | Mapping[str, float] | None = None,
    ) -> None:
        """Check the options and take each flexible link's beam from the arm at θ = 0.

        Args:
            arm: The flexible arm.
            sections: One section for every flexible link, or a dict link name → section.
            material: One material for every link, or a dict link name → material.
            timoshenko: Add the Timoshenko shear deflection L/(κGA).
            include_self_weight: Load each link by its own weight.
            weight_placement: ``"com"``: each link's weight at its URDF centre of mass
                (:class:`LinkWeight`); ``"uniform"``: as a uniform bar on its axis.
            joint_stiffness: Stiffness of the actuated joints [N·m/rad, N/m for prismatic
                joints]: one number for every joint, or a dict joint name → stiffness;
                None: rigid joints. A mimic joint has no stiffness of its own: it gives
                with the joint it follows.

        Raises:
            ParameterError: A wrong arm, section or material, a link missing from a dict,
                a link of zero length, a joint stiffness that is not a number > 0 or is
                given to a mimic joint, or ``arm.model``'s body inertias edited after the
                arm was built (they are no longer the URDF's).
            NonFiniteError: A joint stiffness that is NaN or inf.
            UnknownNameError: A dict key that is not a flexible link, or a joint stiffness
                for a joint that is not an actuated joint (the message names the closest).
            InvalidOptionError: An unknown ``weight_placement``.
        """
        from ..core import ArmModel

        check_weight_placement(weight_placement)
        self.weight_placement = str(weight_placement)
        if not isinstance(arm, ArmModel):
            raise ParameterError(f"arm must be a FlexibleArm, got {arm!r}")
        self.arm = arm
        self._joint_stiffness = _joint_stiffness(arm, joint_stiffness)
        links = arm.flexible_links
        self.sections: dict[str, Section] = _per_link(sections, Section, "sections", links)
        self.materials: dict[str, Material] = _per_link(material, Material, "material", links)
        self.timoshenko = bool(timoshenko)
        self.include_self_weight = bool(include_self_weight)
        self._place()

    def _place(self) -> None:
        """Each link's mass, beam frame and weight, and what rides on it, at θ = 0."""
        arm = self.arm
        model = arm.model
        # the placements at θ = 0 on the thread's Data of the arm (None: a large model)
        data = placements(model, arm.layout.neutral, arm.thread_data())
        infos = arm.extended.flexible
        m = len(infos)
        moving = {model.names[mj.joint_id] for mj in moving_joints(model, arm.layout, data)}
        self.attachments: list[LinkAttachments] = link_attachments(arm, data, moving) if m else []
        frame_link = frame_links(model) if m else []
        carriers = {
            int(model.frames[fid].parentJoint)
            for fid, name in enumerate(frame_link)
            if any(name in att.links for att in self.attachments)
        }
        check_merged_inertias(arm, data, carriers)
        urdf_links = {link.name: link for link in arm.extended.urdf.robot.links}
        self.link_masses = np.zeros(m)
        self.beam_rotations = np.zeros((m, 3, 3))
        self.link_weights: list[LinkWeight] = []
        for i, info in enumerate(infos):
            oM_ideal = data.oMi[model.getJointId(info.joints[0])]
            oM_link = data.oMf[arm.frame_id(info.link)]
            self._place_link(i, urdf_links[info.link].inertial, oM_link, oM_ideal)

    def _place_link(self, i: int, inertial: Any, oM_link: pin.SE3, oM_ideal: pin.SE3) -> None:
        """Link i's mass, beam frame and weight, in O_i^I axes.

        Args:
            i: The flexible link's index.
            inertial: Its URDF inertial (None: no mass).
            oM_link: Its frame's placement at θ = 0.
            oM_ideal: Its O_i^I at θ = 0.

        Raises:
            ParameterError: A link of length <= 0.
        """
        info = self.arm.extended.flexible[i]
        length = float(self.arm.link_lengths[i])
        if not length > 0:
            raise ParameterError(
                f"link {info.link!r} has length {length!r} m: a beam needs its distal "
                "frame away from its own frame"
            )
        mass = float(inertial.mass) if inertial is not None and inertial.mass else 0.0
        self.link_masses[i] = mass
        axis = oM_ideal.rotation.T @ (oM_ideal.translation - oM_link.translation)
        origin = (
            np.asarray(inertial.origin)[:3, 3]
            if inertial is not None and inertial.origin is not None
            else np.zeros(3)
        )
        com = oM_ideal.rotation.T @ (oM_link.rotation @ origin)  # from the link's start
        self.beam_rotations[i] = beam_frame(axis)
        self.link_weights.append(
            link_weight(
                mass if self.include_self_weight else 0.0,
                com,
                length,
                axis,
                self.weight_placement,
            )
        )

    @property
    def joint_stiffness(self) -> np.ndarray | None:
        """Stiffness of each joint of θ, shape (n,) [N·m/rad, N/m], inf where rigid.

        None when no joint is compliant (``joint_stiffness=None``).
        """
        return None if self._joint_stiffness is None else self._joint_stiffness.copy()

    def __repr__(self) -> str:
        return (
            f"ArmBeams(links={list(self.arm.flexible_links)}, timoshenko={self.timoshenko}, "
            f"include_self_weight={self.include_self_weight}, "
            f"weight_placement={self.weight_placement!r})"
        )


class BeamsModel(DeflectionModel):
    """The common base of the two beam models: an :class:`ArmBeams` and its values.

    A subclass sets :attr:`beams` and :attr:`segments` in its constructor; the
    description's values read through (one description, no copies), and
    :meth:`segmented_beams` builds the segmented solver of these beams: what the
    :class:`~semiflex_pin.deflection.base.BeamLinks` protocol asks.

    Attributes:
        beams: The beams (:class:`ArmBeams`).
        segments: Segments per link of the segmented model (the nonlinear model's own;
            the dynamics' default for both).
        nonlinear: Geometrically nonlinear statics (a class attribute).
    """

    beams: ArmBeams
    segments: int
    nonlinear: ClassVar[bool]
    arm: ArmModel  # always an arm (the base class allows None)

    @property
    def sections(self) -> dict[str, Section]:
        """Section per flexible link (:attr:`ArmBeams.sections`)."""
        return self.beams.sections

    @property
    def materials(self) -> dict[str, Material]:
        """Material per flexible link (:attr:`ArmBeams.materials`)."""
        return self.beams.materials

    @property
    def timoshenko(self) -> bool:
        """Shear deflection included (:attr:`ArmBeams.timoshenko`)."""
        return self.beams.timoshenko

    @property
    def include_self_weight(self) -> bool:
        """The links' own weight included (:attr:`ArmBeams.include_self_weight`)."""
        return self.beams.include_self_weight

    @property
    def weight_placement(self) -> str:
        """``"com"`` or ``"uniform"`` (:attr:`ArmBeams.weight_placement`)."""
        return self.beams.weight_placement

    @property
    def link_masses(self) -> np.ndarray:
        """Mass of each flexible link, from the URDF [kg] (:attr:`ArmBeams.link_masses`)."""
        return self.beams.link_masses

    @property
    def link_weights(self) -> list[LinkWeight]:
        """How each link's own weight is spread (:attr:`ArmBeams.link_weights`)."""
        return self.beams.link_weights

    @property
    def beam_rotations(self) -> np.ndarray:
        """(m, 3, 3) beam frame of each link in O_i^I (:attr:`ArmBeams.beam_rotations`)."""
        return self.beams.beam_rotations

    @property
    def attachments(self) -> list[LinkAttachments]:
        """What rides on each link before its O_i^I (:attr:`ArmBeams.attachments`)."""
        return self.beams.attachments

    @property
    def joint_stiffness(self) -> np.ndarray | None:
        """Stiffness of each joint of θ, shape (n,) [N·m/rad, N/m], inf where rigid.

        None when no joint is compliant (:attr:`ArmBeams.joint_stiffness`).
        """
        return self.beams.joint_stiffness

    def segmented_beams(
        self, segments: int, section_inertia: np.ndarray | None = None
    ) -> SegmentedBeams:
        """A new segmented model of these beams, k segments per link.

        Args:
            segments: k, an integer >= 1.
            section_inertia: None, or (m, 3, 3) the rotary inertia of each link's sections
                (:class:`~semiflex_pin.deflection.nonlinear.SegmentedBeams`) [kg·m²].

        Raises:
            ParameterError: ``segments`` not an integer >= 1.
            InvalidOptionError: A planar arm whose link bends out of its plane.
        """
        from .nonlinear import SegmentedBeams

        return SegmentedBeams(self.beams, segments, section_inertia=section_inertia)


def _per_link(value: object, kind: type, name: str, links: tuple[str, ...]) -> dict:
    """One value for all links, or a dict link → value, as a dict over ``links``.

    None is no value, which an arm without flexible links needs.
    """
    if value is None and not links:
        return {}
    if isinstance(value, kind):
        return {link: value for link in links}
    if isinstance(value, Mapping):
        unknown = [key for key in value if key not in links]
        if unknown:
            raise UnknownNameError(
                f"{name} names {unknown[0]!r}, which is not a flexible link; flexible links "
                f"are: {', '.join(links)}"
            )
        missing = [link for link in links if link not in value]
        if missing:
            raise ParameterError(
                f"{name} has no entry for link {missing[0]!r}; give one for every flexible "
                f"link {links} or a single {kind.__name__}"
            )
        for key, item in value.items():
            if not isinstance(item, kind):
                raise ParameterError(f"{name}[{key!r}] must be a {kind.__name__}, got {item!r}")
        return dict(value)
    raise ParameterError(
        f"{name} must be a {kind.__name__} or a dict link name -> {kind.__name__}, got {value!r}"
    )


def _joint_stiffness(arm: ArmModel, value: object) -> np.ndarray | None:
    """The stiffness of each joint of θ [N·m/rad, N/m] (inf: rigid), or None: all rigid.

    Args:
        arm: The arm.
        value: None, one number for every actuated joint, or a dict joint name → number.

    Raises:
        ParameterError: Not a number > 0 (bools and strings are not numbers), a dict key
            that is not a string, or a mimic joint named.
        NonFiniteError: NaN or inf.
        UnknownNameError: A name that is not an actuated joint (the closest named).
    """
    if value is None:
        return None
    names = arm.joint_names
    if isinstance(value, Mapping):
        out = np.full(len(names), math.inf)
        for name, k in value.items():
            if not isinstance(name, str):
                raise ParameterError(
                    f"joint_stiffness keys must be joint names (strings), got {name!r}; "
                    f"actuated joints are: {', '.join(names)}"
                )
            if name in arm.extended.mimic:
                leader = arm.extended.mimic[name]
                raise ParameterError(
                    f"joint_stiffness names mimic joint {name!r}, which follows {leader!r} "
                    f"and has no actuator of its own: give the stiffness of {leader!r} (the "
                    "generalised torque of the joint it follows includes its own)"
                )
            if name not in names:
                close = difflib.get_close_matches(name, names, n=3, cutoff=0.4)
                hint = f"the closest: {', '.join(map(repr, close))}" if close else "none is close"
                raise UnknownNameError(
                    f"joint_stiffness names {name!r}, which is not an actuated joint of the "
                    f"arm ({hint}); actuated joints are: {', '.join(names)}",
                    name=name,
                    candidates=close or names,
                )
            out[names.index(name)] = _stiffness(k, f"joint_stiffness[{name!r}]")
        return None if np.isinf(out).all() else out
    return np.full(len(names), _stiffness(value, "joint_stiffness"))


def _stiffness(value: object, name: str) -> float:
    """A joint stiffness: a finite number > 0 [N·m/rad or N/m], or a clear error."""
    unit = "[N·m/rad, N/m for a prismatic joint]"
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.number)):
        raise ParameterError(
            f"{name} must be a number > 0 {unit}, or a dict joint name -> number, got {value!r}"
        )
    number = float(value)
    if not math.isfinite(number):
        raise NonFiniteError(
            f"{name} must be finite {unit} (leave a rigid joint out), got {number}"
        )
    if number <= 0:
        raise ParameterError(f"{name} must be > 0 {unit}, got {value!r}")
    return number
