"""A URDF from a Pinocchio model: its kinematic tree, inertias, limits, frames and geometry.

:func:`urdf_from_model` writes a ``pin.Model`` built in code or by another parser
(``pin.buildModelFromMJCF``, SDF) as URDF text, so that such a model goes through the one
URDF pipeline (:func:`~semiflex_pin.urdf.extend_urdf`, then Pinocchio builds the extended
model) like any URDF. Every frame becomes a link; what a URDF cannot describe is refused.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin
from lxml import etree

from ..exceptions import ModelLoadError, UnsupportedJointError
from .load import serialise

__all__ = ["urdf_from_model"]

_AXES = {"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)}
#: Pinocchio joint models a URDF joint describes: short name -> (URDF type, axis or None).
_WRITABLE: dict[str, tuple[str, tuple[float, float, float] | None]] = {
    **{f"JointModelR{a}": ("revolute", v) for a, v in _AXES.items()},
    **{f"JointModelRUB{a}": ("continuous", v) for a, v in _AXES.items()},
    **{f"JointModelP{a}": ("prismatic", v) for a, v in _AXES.items()},
    "JointModelRevoluteUnaligned": ("revolute", None),
    "JointModelRevoluteUnboundedUnaligned": ("continuous", None),
    "JointModelPrismaticUnaligned": ("prismatic", None),
}
_KINDS = {
    "JointModelFreeFlyer": "floating",
    "JointModelPlanar": "planar",
    "JointModelComposite": "composite",
    "JointModelSpherical": "spherical",
    "JointModelSphericalZYX": "spherical",
    "JointModelTranslation": "translation",
    "JointModelUniversal": "universal",
    "JointModelEllipsoid": "ellipsoid",
}
_HUGE = sys.float_info.max  # an unbounded limit, as a finite number (URDF needs one)
_ZERO = 1e-12  # relative size of an inertia residual that is round-off


@dataclass
class _Link:
    """A link of the URDF being written: its frame on its joint, its inertia, its geometry."""

    name: str
    joint: int  # the Pinocchio joint that carries it
    placement: pin.SE3  # in that joint's frame
    inertias: list[pin.Inertia] = field(default_factory=list)  # in the link's frame
    shapes: list[etree._Element] = field(default_factory=list)


def _fmt(value: float) -> str:
    """A float as URDF text: exact (repr), whole numbers without a point, inf as the largest."""
    if not math.isfinite(value):
        value = math.copysign(_HUGE, value)
    if value.is_integer() and abs(value) < 1e15:
        return str(int(value))
    return repr(float(value))


def _vec(values: object) -> str:
    return " ".join(_fmt(float(v)) for v in np.asarray(values, dtype=float).ravel())


def _origin(parent: etree._Element, placement: pin.SE3) -> None:
    rpy = pin.rpy.matrixToRpy(placement.rotation)
    etree.SubElement(parent, "origin", xyz=_vec(placement.translation), rpy=_vec(rpy))


def _kind(model: pin.Model, j: int) -> tuple[str, np.ndarray] | str:
    """The URDF type and axis of joint j, or the name of what it is when no URDF joint is."""
    joint = model.joints[j]
    short = joint.shortname()
    if short in _WRITABLE:
        jtype, axis = _WRITABLE[short]
        return jtype, np.array(axis if axis is not None else joint.extract().axis, dtype=float)
    return _KINDS.get(short, short.removeprefix("JointModel").lower())


def _check_joints(model: pin.Model) -> dict[int, tuple[str, np.ndarray]]:
    """The URDF kind and axis of every joint, or an error naming those a URDF cannot hold."""
    kinds: dict[int, tuple[str, np.ndarray]] = {}
    bad: list[str] = []
    mimics = dict(zip(model.mimicking_joints, model.mimicked_joints, strict=True))
    neutral = pin.neutral(model) if mimics else None
    for j in range(1, model.njoints):
        kind = _kind(model, j) if j not in mimics else _mimic_kind(model, j, mimics[j], neutral)
        if isinstance(kind, str):
            bad.append(f"{model.names[j]!r} ({kind})")
        else:
            kinds[j] = kind
    if bad:
        raise UnsupportedJointError(
            f"the model has joints that a URDF cannot describe: {', '.join(bad)}; semiflex_pin "
            "supports revolute, continuous and prismatic joints (and fixed frames): fix a "
            "floating base, split a composite joint into 1-DOF joints"
        )
    return kinds


def _mimic_kind(
    model: pin.Model, j: int, leader_id: int, neutral: np.ndarray | None
) -> tuple[str, np.ndarray] | str:
    """A mimic joint's URDF kind and axis, or why a URDF cannot hold it.

    Its motion subspace from the joint's own data (no model Data: 33 B·nv³), divided by
    its scaling: rotation only (revolute, or continuous after a continuous leader) or
    translation only (prismatic).
    """
    leader = _kind(model, leader_id)
    if isinstance(leader, str):
        return f"mimic of a {leader} joint"
    joint = model.joints[j]
    scaling = float(joint.extract().scaling)
    jdata = joint.createData()
    joint.calc(jdata, neutral)
    motion = np.asarray(jdata.S, dtype=float).ravel() / scaling
    if np.any(motion[3:]) and not np.any(motion[:3]):
        return ("continuous" if leader[0] == "continuous" else "revolute", motion[3:])
    if np.any(motion[:3]) and not np.any(motion[3:]):
        return ("prismatic", motion[:3])
    return "a mimic joint that is not 1-DOF"


def _shape_element(shape: etree._Element, obj: pin.GeometryObject, kind: str) -> None:
    """The URDF element of a geometry object's shape in ``shape`` (its ``<geometry>``).

    Raises:
        ModelLoadError: A shape a URDF cannot describe (not a mesh file, box, sphere or
            cylinder).
    """
    import coal

    g = obj.geometry
    if obj.meshPath and not isinstance(g, coal.ShapeBase):
        attrs = {"filename": obj.meshPath}
        if not np.array_equal(obj.meshScale, np.ones(3)):
            attrs["scale"] = _vec(obj.meshScale)
        etree.SubElement(shape, "mesh", attrs)
    elif isinstance(g, coal.Box):
        etree.SubElement(shape, "box", size=_vec(2 * np.asarray(g.halfSide)))
    elif isinstance(g, coal.Sphere):
        etree.SubElement(shape, "sphere", radius=_fmt(g.radius))
    elif isinstance(g, coal.Cylinder):
        etree.SubElement(shape, "cylinder", radius=_fmt(g.radius), length=_fmt(2 * g.halfLength))
    else:
        raise ModelLoadError(
            f"{kind} geometry {obj.name!r} is a {type(g).__name__}, which a URDF "
            "cannot describe: a mesh file, box, sphere or cylinder can be written"
        )


class _Writer:
    """The URDF of one model: every frame a link (or a joint), every joint a URDF joint."""

    def __init__(self, model: pin.Model) -> None:
        self.model = model
        self.kinds = _check_joints(model)
        frames = model.frames
        self.links: dict[str, _Link] = {}
        self.taken = {frame.name for frame in frames} | set(model.names)
        self.link_of_frame: dict[int, str] = {}
        self.fixed_of_body: dict[int, int] = {}  # body frame -> the FIXED_JOINT frame above it
        joint_frames = {
            f.parentJoint: k
            for k, f in reversed(list(enumerate(frames)))
            if f.type == pin.FrameType.JOINT and k > 0
        }
        self.joint_frame = joint_frames
        # the link each joint moves: its body frame at the joint's origin, else a new link
        self.child: dict[int, str] = {}
        for j in range(model.njoints):
            body = self._body_of(j)
            if body is not None:
                self.child[j] = frames[body].name
                self.link_of_frame[body] = frames[body].name
                self._add(frames[body].name, j, pin.SE3.Identity())
            else:
                name = self._fresh("world" if j == 0 else f"{model.names[j]}_link")
                self.child[j] = name
                self._add(name, j, pin.SE3.Identity())
        self.link_of_frame[0] = self.child[0]
        for j, k in joint_frames.items():
            self.link_of_frame[k] = self.child[j]

    def _fresh(self, name: str) -> str:
        base, k = name, 1
        while name in self.taken:
            k += 1
            name = f"{base}_{k}"
        self.taken.add(name)
        return name

    def _add(self, name: str, joint: int, placement: pin.SE3) -> None:
        if name in self.links:
            raise ModelLoadError(
                f"the model has two frames named {name!r} that would both be URDF links: "
                "rename one (URDF link names are unique)"
            )
        self.links[name] = _Link(name, joint, placement)

    def _body_of(self, j: int) -> int | None:
        """The body frame that joint j moves with its own origin (universe: the root link)."""
        frames = self.model.frames
        above = 0 if j == 0 else self.joint_frame.get(j)
        for k, frame in enumerate(frames):
            if (
                k > 0
                and frame.type == pin.FrameType.BODY
                and frame.parentJoint == j
                and (above is None or frame.parentFrame == above)
                and frame.placement.isIdentity()
            ):
                return k
        return None

    def parent_link(self, frame: int, joint: int) -> str:
        """The link a frame or joint hangs from: its parent frame's link, on the same joint."""
        name = self.link_of_frame.get(frame)
        if name is not None and self.links[name].joint == joint:
            return name
        return self.child[joint]

    def carry(self, link: _Link, placement: pin.SE3, inertia: pin.Inertia) -> None:
        """Put an inertia given in the frame ``placement`` (on the link's joint) on a link."""
        same = np.array_equal(placement.homogeneous, link.placement.homogeneous)
        link.inertias.append(
            inertia if same else (link.placement.inverse() * placement).act(inertia)
        )

    def write(
        self, name: str, visual: pin.GeometryModel | None, collision: pin.GeometryModel | None
    ) -> str:
        model, frames = self.model, self.model.frames
        robot = etree.Element("robot", name=name)
        joints: list[etree._Element] = []
        order: list[str] = [self.child[0]]
        written: set[int] = set()
        for k in range(1, len(frames)):  # in the model's order: joints where their frame is
            frame = frames[k]
            if frame.type == pin.FrameType.JOINT:
                j = frame.parentJoint
                if self.joint_frame.get(j) == k:
                    joints.append(self._joint(j))
                    order.append(self.child[j])
                    written.add(j)
                continue
            if k in self.link_of_frame:
                continue  # the link a joint moves: written with the joint
            if frame.type == pin.FrameType.FIXED_JOINT and self._carries_body(k):
                continue  # written as the fixed joint of the body below it
            joints.append(self._frame_link(k))
            order.append(frame.name)
        for j in range(1, model.njoints):  # joints without a frame of their own
            if j not in written:
                joints.append(self._joint(j))
                order.append(self.child[j])
        self._inertias()
        for geometry, kind in ((visual, "visual"), (collision, "collision")):
            if geometry is not None:
                self._geometry(geometry, kind)
        for link_name in order:
            robot.append(self._link_element(self.links[link_name]))
        for joint in joints:
            robot.append(joint)
        etree.indent(robot, space="  ")
        return serialise(etree.ElementTree(robot))

    def _inertias(self) -> None:
        """What each frame carries on its link; the rest of each joint's on the link it moves."""
        model, frames = self.model, self.model.frames
        for j in range(model.njoints):
            total = model.inertias[j]
            carried = np.zeros(10)
            for k, frame in enumerate(frames):
                params = frame.inertia.toDynamicParameters()
                if k == 0 or frame.parentJoint != j or not np.any(params):
                    continue
                self.carry(self.links[self._link_holding(k)], frame.placement, frame.inertia)
                carried += frame.placement.act(frame.inertia).toDynamicParameters()
            if not np.any(carried):  # the joint's inertia as it is (no round-off)
                if np.any(total.toDynamicParameters()):
                    self.links[self.child[j]].inertias.append(total)
                continue
            rest = total.toDynamicParameters() - carried
            scale = max(float(np.abs(total.toDynamicParameters()).max()), 1e-300)
            if float(np.abs(rest).max()) <= _ZERO * scale:
                continue  # round-off: the frames carry all of it
            if rest[0] <= 0:
                raise ModelLoadError(
                    f"the inertias of the frames on joint {model.names[j]!r} exceed the "
                    "joint's own: a frame's inertia must be a part of its joint's"
                )
            self.links[self.child[j]].inertias.append(pin.Inertia.FromDynamicParameters(rest))

    def _carries_body(self, k: int) -> bool:
        """A FIXED_JOINT frame with a body frame below it at its own placement (as URDF has)."""
        frames = self.model.frames
        for b, frame in enumerate(frames):
            if (
                frame.type == pin.FrameType.BODY
                and frame.parentFrame == k
                and frame.parentJoint == frames[k].parentJoint
                and frame.placement.isApprox(frames[k].placement, 0.0)
                and b not in self.link_of_frame
            ):
                self.fixed_of_body[b] = k
                return True
        return False

    def _link_holding(self, k: int) -> str:
        """The link that carries what frame k carries (a fixed joint's: its body's)."""
        if k in self.link_of_frame:
            return self.link_of_frame[k]
        for body, fixed in self.fixed_of_body.items():
            if fixed == k:
                return self.link_of_frame[body]
        return self.child[self.model.frames[k].parentJoint]

    def _frame_link(self, k: int) -> etree._Element:
        """Frame k as a link, and the fixed joint that attaches it to its parent frame's link."""
        frames = self.model.frames
        frame = frames[k]
        fixed = self.fixed_of_body.get(k)
        above = frame.parentFrame if fixed is None else frames[fixed].parentFrame
        parent = self.parent_link(above, frame.parentJoint)
        self._add(frame.name, frame.parentJoint, frame.placement)
        self.link_of_frame[k] = frame.name
        joint = frames[fixed].name if fixed is not None else self._fresh(f"{frame.name}_joint")
        el = etree.Element("joint", name=joint, type="fixed")
        etree.SubElement(el, "parent", link=parent)
        etree.SubElement(el, "child", link=frame.name)
        _origin(el, self.links[parent].placement.inverse() * frame.placement)
        return el

    def _joint(self, j: int) -> etree._Element:
        model = self.model
        jtype, axis = self.kinds[j]
        above = self.joint_frame.get(j)
        parent = self.parent_link(
            -1 if above is None else model.frames[above].parentFrame, int(model.parents[j])
        )
        el = etree.Element("joint", name=model.names[j], type=jtype)
        etree.SubElement(el, "parent", link=parent)
        etree.SubElement(el, "child", link=self.child[j])
        _origin(el, self.links[parent].placement.inverse() * model.jointPlacements[j])
        etree.SubElement(el, "axis", xyz=_vec(axis / np.linalg.norm(axis)))
        mimics = dict(zip(model.mimicking_joints, model.mimicked_joints, strict=True))
        leader = mimics.get(j)
        source = model.joints[j if leader is None else leader]
        limits = {}
        if source.nv == 1:
            v = source.idx_v
            limits = {"effort": model.effortLimit[v], "velocity": model.velocityLimit[v]}
        if jtype != "continuous" and source.nq == 1:
            lo = float(model.lowerPositionLimit[source.idx_q])
            hi = float(model.upperPositionLimit[source.idx_q])
            if leader is not None:
                mimic = model.joints[j].extract()
                lo, hi = sorted(
                    (mimic.scaling * lo + mimic.offset, mimic.scaling * hi + mimic.offset)
                )
            limits |= {"lower": lo, "upper": hi}
        if limits:
            etree.SubElement(el, "limit", {k: _fmt(float(v)) for k, v in limits.items()})
        if leader is not None:
            mimic = model.joints[j].extract()
            etree.SubElement(
                el,
                "mimic",
                joint=model.names[leader],
                multiplier=_fmt(float(mimic.scaling)),
                offset=_fmt(float(mimic.offset)),
            )
        elif source.nv == 1:
            damping = float(model.damping[source.idx_v])
            friction = float(model.friction[source.idx_v])
            if damping or friction:
                etree.SubElement(el, "dynamics", damping=_fmt(damping), friction=_fmt(friction))
        return el

    def _geometry(self, geometry: pin.GeometryModel, kind: str) -> None:

        for obj in geometry.geometryObjects:
            link = self.links[self.parent_link(int(obj.parentFrame), int(obj.parentJoint))]
            el = etree.Element(kind, name=obj.name)
            _origin(el, link.placement.inverse() * obj.placement)
            _shape_element(etree.SubElement(el, "geometry"), obj, kind)
            if kind == "visual":
                material = etree.SubElement(el, "material", name=f"{obj.name}_material")
                etree.SubElement(material, "color", rgba=_vec(obj.meshColor))
            link.shapes.append(el)

    def _link_element(self, link: _Link) -> etree._Element:
        el = etree.Element("link", name=link.name)
        if link.inertias:
            inertia = link.inertias[0]
            for more in link.inertias[1:]:
                inertia = inertia + more
            inertial = etree.SubElement(el, "inertial")
            _origin(inertial, pin.SE3(np.eye(3), inertia.lever))
            etree.SubElement(inertial, "mass", value=_fmt(inertia.mass))
            moments = inertia.inertia
            etree.SubElement(
                inertial,
                "inertia",
                ixx=_fmt(moments[0, 0]),
                ixy=_fmt(moments[0, 1]),
                ixz=_fmt(moments[0, 2]),
                iyy=_fmt(moments[1, 1]),
                iyz=_fmt(moments[1, 2]),
                izz=_fmt(moments[2, 2]),
            )
        el.extend(link.shapes)
        return el


def urdf_from_model(
    model: pin.Model,
    visual_model: pin.GeometryModel | None = None,
    collision_model: pin.GeometryModel | None = None,
    name: str | None = None,
) -> str:
    """A URDF of a Pinocchio model: joints, placements, inertias, limits, frames, geometry.

    Every frame is a link: a body frame at its joint's origin is the link that joint moves,
    any other frame (a body off its joint's origin, an operational frame or an MJCF site, a
    sensor) a link attached by a fixed joint to its parent frame's link, named as the frame
    (a fixed joint keeps its frame's name). A joint with no body frame at its origin moves
    a new link ``<joint>_link``; a model with no root body gets a root link ``world``.
    Inertias: what a frame carries (``frame.inertia``, as Pinocchio's parsers store a fixed
    link's) goes on its link, the rest of each joint's inertia on the link the joint moves.
    Limits are the model's (an infinite one is written as the largest float); mimic joints
    keep their ``<mimic>``; damping and friction go in ``<dynamics>``. Armature, rotor
    inertias and gravity have no URDF element and are not written.

    Args:
        model: The Pinocchio model.
        visual_model: Its visual geometry, or None (no ``<visual>``).
        collision_model: Its collision geometry, or None (no ``<collision>``).
        name: The robot's name; None: ``model.name`` (``"robot"`` if empty).

    Returns:
        The URDF text.

    Raises:
        UnsupportedJointError: Joints that no URDF joint describes (floating, planar,
            spherical, composite, helical, ...), all named.
        ModelLoadError: Two frames that would be links of one name, or a geometry that is
            not a mesh file, box, sphere or cylinder.
    """
    writer = _Writer(model)
    return writer.write(name or model.name or "robot", visual_model, collision_model)
