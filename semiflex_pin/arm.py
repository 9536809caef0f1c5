"""The FlexibleArm: a Pinocchio model with virtual deflection joints, and its kinematics."""

from __future__ import annotations

import logging
import math
import os
import warnings
from collections.abc import Callable, Sequence
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from .exceptions import (
    InvalidOptionError,
    LinearizationWarning,
    ModelLoadError,
    NonFiniteError,
    ShapeError,
    TopologyError,
    UnknownNameError,
)
from .urdf import ROW_ORDER, ExtendedURDF, extend_urdf

if TYPE_CHECKING:
    from .deflection import DeflectionModel
    from .ik import IKResult
    from .viz import ArmViewer

#: Rotation deflection larger than this [rad] triggers a :class:`LinearizationWarning`.
LINEARIZATION_WARN_ANGLE = 0.1

_FLOAT64 = np.dtype(np.float64)

logger = logging.getLogger(__name__)


def as_array(value: object, shape: tuple[int, ...], name: str, what: str = "") -> np.ndarray:
    """A float array of the given shape with finite entries, or a clear error.

    Args:
        value: Anything numpy can turn into an array.
        shape: Expected shape.
        name: Name of the argument, for the message.
        what: Extra words after the shape in the message (units, order).

    Returns:
        The value as a float64 array.

    Raises:
        ShapeError: Not numeric, or not of the expected shape.
        NonFiniteError: A NaN or inf.
    """
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as err:
        raise ShapeError(
            f"{name} must be a numeric array of shape {shape}{what}, got {value!r}"
        ) from err
    if arr.shape != shape:
        raise ShapeError(f"{name} must have shape {shape}{what}, got shape {arr.shape}")
    if not np.isfinite(arr).all():
        bad = tuple(int(i) for i in np.argwhere(~np.isfinite(arr))[0])
        index = bad[0] if len(bad) == 1 else bad
        raise NonFiniteError(
            f"{name} must be finite, got {arr[bad]} at index {index}: {arr.tolist()}"
        )
    return arr


def linearized_block(row: np.ndarray, dofs: str) -> np.ndarray:
    """The first-order deflection transform of eq (19) for one row of a deflection array.

    Args:
        row: (δx, δy, dφ) for planar, (δx, δy, δz, dψ, dβ, dφ) for spatial [m, rad].
        dofs: ``"planar"`` or ``"spatial"``.

    Returns:
        The (4, 4) matrix [[1, −dφ, dβ, δx], [dφ, 1, −dψ, δy], [−dβ, dψ, 1, δz], [0, 0, 0, 1]]
        (not a rigid transform).
    """
    if dofs == "planar":
        dx, dy, dphi = row
        dz = dpsi = dbeta = 0.0
    else:
        dx, dy, dz, dpsi, dbeta, dphi = row
    return np.array(
        [
            [1.0, -dphi, dbeta, dx],
            [dphi, 1.0, -dpsi, dy],
            [-dbeta, dpsi, 1.0, dz],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def _default_package_dirs(source: Path | None) -> list[str]:
    dirs: list[str] = []
    if source is not None:
        here = source.resolve().parent
        dirs += [str(p) for p in (here, *here.parents)]
    dirs += [p for p in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if p]
    return dirs


def _check_chain_mimic_order(extended: ExtendedURDF, xml: str) -> None:
    """ModelLoadError naming the mimic joints of the chain built before the joint they follow.

    Pinocchio couples a mimic joint only to a joint that it builds before it (a leader off
    the chain may come later in its joint order); a mimic joint on the chain cannot be
    built as independent, since it moves the tip.

    Args:
        extended: The extended URDF.
        xml: Its XML text.

    Raises:
        ModelLoadError: Such a mimic joint is on the chain.
    """
    try:  # the joint order, every joint built as its own
        order = pin.buildModelFromXML(xml, mimic=False)
    except (RuntimeError, ValueError):
        return  # the caller reports Pinocchio's own error
    late = [
        (joint, extended.mimic[joint])
        for joint in extended.chain
        if joint in extended.mimic
        and order.getJointId(extended.mimic[joint]) > order.getJointId(joint)
    ]
    if not late:
        return
    (joint, leader), others = late[0], late[1:]
    also = "".join(f"; {j!r} follows {a!r} likewise" for j, a in others)
    raise ModelLoadError(
        f"Pinocchio cannot build the model: mimic joint {joint!r} of the chain follows "
        f"{leader!r}, which Pinocchio builds after it (it couples a mimic joint only to a "
        f"joint built before it){also}; choose a tip frame above {joint!r} (tip_frame= in "
        "Python, --tip on the command line)"
    )


def find_frame(model: pin.Model, name: str) -> int:
    """Index of the frame of a Pinocchio model that a name denotes.

    A name that one frame has gives that frame. Where several frames share it (a URDF may
    name a joint and a link alike: Pinocchio then has a joint frame and a body frame of
    that name), the link's body frame is meant.

    Args:
        model: The Pinocchio model.
        name: A frame name (link, joint or added frame).

    Returns:
        The frame index.

    Raises:
        UnknownNameError: No frame of that name (the message lists them), or several and
            none or more than one of them a body frame.
    """
    ids = [i for i, frame in enumerate(model.frames) if frame.name == name]
    if len(ids) == 1:
        return ids[0]
    if not ids:
        names = dict.fromkeys(frame.name for frame in model.frames)
        raise UnknownNameError(f"unknown frame {name!r}; frames are: {', '.join(names)}")
    bodies = [i for i in ids if model.frames[i].type == pin.FrameType.BODY]
    if len(bodies) == 1:
        return bodies[0]
    kinds = ", ".join(f"{i} ({str(model.frames[i].type).split('.')[-1]})" for i in ids)
    raise UnknownNameError(
        f"frame name {name!r} is ambiguous: frames {kinds} have it, and not exactly one of "
        "them is a link's body frame"
    )


class FlexibleArm:
    """A serial robot whose links bend, as a Pinocchio model with virtual deflection joints.

    Build it with :meth:`from_urdf` or :func:`semiflex_pin.load_reference_arm`. The native
    Pinocchio objects stay reachable as :attr:`model`, :attr:`data`, :attr:`visual_model`
    and :attr:`collision_model`; :meth:`configuration` gives the full Pinocchio ``q``.

    Attributes:
        model: Pinocchio model of the extended robot (actuated plus virtual joints).
        data: Pinocchio data of :attr:`model`, holding the last exact forward kinematics.
        extended: The extended URDF and where each deflection block sits.
    """

    def __init__(
        self, extended: ExtendedURDF, package_dirs: Sequence[str | os.PathLike] | None = None
    ) -> None:
        """Build the Pinocchio model of an extended URDF.

        Args:
            extended: Output of :func:`semiflex_pin.urdf.extend_urdf`.
            package_dirs: Folders where ``package://`` mesh paths are looked up. Default:
                the URDF's folder and its parents, then ``ROS_PACKAGE_PATH``.

        Raises:
            ModelLoadError: Pinocchio cannot build the model.
        """
        self.extended = extended
        self._xml = extended.to_xml_string()
        #: Mimic joints off the chain built as independent joints (held at their neutral
        #: value like every joint off the chain): Pinocchio couples a mimic joint only to a
        #: joint that comes before it in its own joint order, and where that fails for a
        #: joint off the chain, all mimic joints off the chain are built uncoupled.
        self.independent_mimic_joints: tuple[str, ...] = ()
        try:
            self.model: pin.Model = pin.buildModelFromXML(self._xml, mimic=True)
        except (RuntimeError, ValueError) as err:
            off_chain = tuple(j for j in extended.mimic if j not in extended.chain)
            if "mimic" in str(err):
                _check_chain_mimic_order(extended, self._xml)
            if "mimic" not in str(err) or not off_chain:
                raise ModelLoadError(f"Pinocchio cannot build the model: {err}") from err
            xml = extended.to_xml_string(independent=off_chain)
            try:
                self.model = pin.buildModelFromXML(xml, mimic=True)
            except (RuntimeError, ValueError) as err2:
                raise ModelLoadError(f"Pinocchio cannot build the model: {err2}") from err2
            self._xml, self.independent_mimic_joints = xml, off_chain
            logger.info("mimic joints off the chain built as independent: %s", off_chain)
        self.data: pin.Data = self.model.createData()
        self._lin_data: pin.Data = self.model.createData()
        self._package_dirs = (
            [str(p) for p in package_dirs]
            if package_dirs is not None
            else _default_package_dirs(extended.source)
        )
        model = self.model
        self._q0 = pin.neutral(model)
        self._theta_idx = np.array(
            [model.joints[model.getJointId(n)].idx_q for n in extended.actuated_joints],
            dtype=int,
        )
        nqs = [model.joints[model.getJointId(n)].nq for n in extended.actuated_joints]
        self._continuous = np.array([nq == 2 for nq in nqs], dtype=bool)
        k = len(ROW_ORDER[extended.dofs])
        self._defl_idx = np.array(
            [
                [model.joints[model.getJointId(j)].idx_q for j in info.rows]
                for info in extended.flexible
            ],
            dtype=int,
        ).reshape(len(extended.flexible), k)
        self._rot_cols = [
            i for i, n in enumerate(ROW_ORDER[extended.dofs]) if n.startswith("dp") or n == "dbeta"
        ]
        self._frame_ids: dict[str, int] = {}  # names resolved by frame_id
        base_id = self.frame_id(extended.base_link)
        if model.frames[base_id].parentJoint != 0:
            raise TopologyError(
                f"base frame {extended.base_link!r} is moved by a joint; it must be fixed"
            )
        pin.framesForwardKinematics(model, self.data, self._q0)
        self._base_inv = self.data.oMf[base_id].inverse()
        self._tip_id = self.frame_id(extended.tip_link)
        # per flexible link: frame id of O_i^I and the joint that carries O_i^a
        self._ideal_ids = [self.frame_id(info.ideal_frame) for info in extended.flexible]
        self._block_joint = [model.getJointId(info.joints[-1]) for info in extended.flexible]
        #: Deflection model ε = E(F, q) used by :meth:`deflection` (see set_deflection_model).
        self.deflection_model: DeflectionModel | None = None
        self._setup_fast_path()

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_urdf(
        cls,
        path: str | os.PathLike,
        flexible_links: Sequence[str] | None = None,
        dofs: str = "planar",
        tip_frame: str | None = None,
        package_dirs: Sequence[str | os.PathLike] | None = None,
    ) -> FlexibleArm:
        """Read a serial URDF and make the chosen links flexible.

        Mimic joints are built as such (coupled to the joint they follow): a mimic joint on
        the chain is not a coordinate of ``theta``, the joint it follows is (see
        :attr:`joint_names`).

        Args:
            path: URDF file (or its XML text).
            flexible_links: Links that bend. None: every link moved by a joint of the chain
                whose distal frame is away from its own frame (the others:
                :attr:`skipped_links`).
            dofs: ``"planar"`` (δx, δy, dφ per link) or ``"spatial"`` (δx, δy, δz, dψ, dβ, dφ).
            tip_frame: Name of the tip link. None: the chain's only leaf link (side
                branches of fixed frames only are left aside); where the chain branches,
                the error lists the candidates.
            package_dirs: Folders for ``package://`` mesh paths (see :class:`FlexibleArm`).

        Returns:
            The flexible arm.

        Raises:
            ModelLoadError: Missing file or malformed URDF.
            UnknownNameError: A link name the URDF does not have.
            TopologyError: A kinematic loop, a link with no distal frame, a branch and no
                tip named, or no link that can bend.
            InvalidOptionError: ``dofs`` not planar or spatial; ``flexible_links`` not a
                sequence of link names.
            UnsupportedJointError: A floating or planar joint.
        """
        extended = extend_urdf(path, flexible_links=flexible_links, dofs=dofs, tip_frame=tip_frame)
        return cls(extended, package_dirs=package_dirs)

    # ------------------------------------------------------------------ description
    @property
    def dofs(self) -> str:
        """``"planar"`` or ``"spatial"``."""
        return self.extended.dofs

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Joints whose coordinates are ``theta``, in chain order.

        The moving joints of the root-to-tip chain; a mimic joint of the chain is replaced
        by the joint it follows (listed once, even when it is off the chain).
        """
        return self.extended.actuated_joints

    @property
    def flexible_links(self) -> tuple[str, ...]:
        """Flexible links, in the order of the rows of a deflection array."""
        return tuple(info.link for info in self.extended.flexible)

    @property
    def skipped_links(self) -> dict[str, str]:
        """Links of the chain that ``flexible_links=None`` left rigid, with the reason."""
        return dict(self.extended.skipped)

    @property
    def deflection_names(self) -> tuple[tuple[str, ...], ...]:
        """Virtual joint names, shaped like a deflection array (m, k), e.g. ``link1_dphi``."""
        return tuple(info.rows for info in self.extended.flexible)

    @property
    def deflection_shape(self) -> tuple[int, int]:
        """Shape (m, k) of a deflection array: k = 3 (planar) or 6 (spatial)."""
        return self._defl_idx.shape  # type: ignore[return-value]

    @property
    def link_lengths(self) -> np.ndarray:
        """Length of each flexible link, its frame to its distal frame, a_i [m]."""
        return np.array([info.length for info in self.extended.flexible])

    @property
    def base_frame(self) -> str:
        """Name of the base frame O0 in which poses are expressed."""
        return self.extended.base_link

    @property
    def tip_frame(self) -> str:
        """Name of the tip frame."""
        return self.extended.tip_link

    @property
    def frame_names(self) -> tuple[str, ...]:
        """Names of all frames of the extended Pinocchio model."""
        return tuple(f.name for f in self.model.frames)

    @property
    def urdf_xml(self) -> str:
        """The extended URDF as XML text."""
        return self._xml

    def save_urdf(self, path: str | os.PathLike) -> Path:
        """Write the extended URDF, loadable by any URDF tool.

        Args:
            path: File to write.

        Returns:
            The path written.

        Raises:
            OutputError: The file cannot be written.
        """
        return self.extended.save(path)

    def frame_id(self, name: str) -> int:
        """Pinocchio frame index of a frame name: the one resolver of every name given.

        A link name gives the link's body frame, also where a joint has the same name
        (see :func:`find_frame`).

        Raises:
            UnknownNameError: No such frame (the message lists them), or a name that
                several frames share and none or several of them a link's.
        """
        fid = self._frame_ids.get(name)
        if fid is None:
            fid = self._frame_ids[name] = find_frame(self.model, name)
        return fid

    @cached_property
    def visual_model(self) -> pin.GeometryModel:
        """Visual geometry of the extended model (built on first use).

        Raises:
            ModelLoadError: A mesh cannot be found.
        """
        return self._geometry(pin.GeometryType.VISUAL)

    @cached_property
    def collision_model(self) -> pin.GeometryModel:
        """Collision geometry of the extended model (built on first use).

        Raises:
            ModelLoadError: A mesh cannot be found.
        """
        return self._geometry(pin.GeometryType.COLLISION)

    def _geometry(self, kind: pin.GeometryType) -> pin.GeometryModel:
        try:
            return pin.buildGeomFromUrdfString(
                self.model, self._xml, kind, package_dirs=self._package_dirs
            )
        except (RuntimeError, ValueError) as err:
            raise ModelLoadError(
                f"cannot load the {str(kind).split('.')[-1].lower()} geometry: {err} "
                f"(package_dirs searched: {self._package_dirs})"
            ) from err

    # ------------------------------------------------------------------ inputs
    def check_theta(self, theta: object) -> np.ndarray:
        """``theta`` as a float array of shape (n,), or a clear error."""
        n = len(self.joint_names)
        return as_array(theta, (n,), "theta", f" [rad], one per joint of {self.joint_names}")

    def check_deflection(self, deflection: object | None) -> np.ndarray:
        """``deflection`` as a float array of shape (m, k) (None: zeros), or a clear error."""
        if deflection is None:
            return np.zeros(self.deflection_shape)
        rows = ", ".join(ROW_ORDER[self.dofs])
        return as_array(
            deflection,
            self.deflection_shape,
            "deflection",
            f" (rows ({rows}) [m, rad] for links {self.flexible_links})",
        )

    def _warn_large(self, deflection: np.ndarray) -> None:
        if deflection.size and self._rot_cols:
            worst = np.abs(deflection[:, self._rot_cols]).max()
            if worst > LINEARIZATION_WARN_ANGLE:
                warnings.warn(
                    f"deflection angle {worst:.3g} rad exceeds {LINEARIZATION_WARN_ANGLE} rad: "
                    "the first-order model (eq 19) is poor there",
                    LinearizationWarning,
                    stacklevel=3,
                )

    def configuration(self, theta: object, deflection: object | None = None) -> np.ndarray:
        """The full Pinocchio configuration ``q`` of the extended model.

        Args:
            theta: Joint angles, shape (n,) [rad] (prismatic joints: [m]).
            deflection: Deflection array (m, k) [m, rad]; None for zero deflection.

        Returns:
            ``q`` of shape (model.nq,); joints off the chain stay at their neutral value.
        """
        theta = self.check_theta(theta)
        deflection = self.check_deflection(deflection)
        return self._q(theta, deflection)

    def _q(self, theta: np.ndarray, deflection: np.ndarray) -> np.ndarray:
        q = self._q0.copy()
        if self._continuous.any():
            idx = self._theta_idx
            c = self._continuous
            q[idx[~c]] = theta[~c]
            q[idx[c]] = np.cos(theta[c])
            q[idx[c] + 1] = np.sin(theta[c])
        else:
            q[self._theta_idx] = theta
        q[self._defl_idx] = deflection
        return q

    # ------------------------------------------------------------------ kinematics
    def forward_kinematics(
        self,
        theta: object,
        deflection: object | None = None,
        linearized: bool = False,
        frame: str | None = None,
    ) -> np.ndarray:
        """Pose of a frame in the base frame O0, exact or first-order in the deflection.

        The exact model chains the DH-like joint transforms with the full deflection
        transform of each link (paper eq 17/18, or eq 27 when planar, inside eq 20): it is
        Pinocchio's forward kinematics of the extended model. The linearised model is the
        same chain with each deflection block replaced by eq (19), a 4×4 that is not a rigid
        transform, as in the paper's approximate model (eq 57, 58).

        Args:
            theta: Joint angles, shape (n,) in :attr:`joint_names` order [rad].
            deflection: Shape (m, 3) with rows (δx, δy, dφ) for planar arms or (m, 6) with
                rows (δx, δy, δz, dψ, dβ, dφ) for spatial ones, one row per flexible link
                [m, rad]. None: no deflection.
            linearized: Use the first-order deflection block (eq 19).
            frame: Frame name; None for the tip frame.

        Returns:
            The (4, 4) homogeneous matrix of the frame in O0.

        Raises:
            ShapeError: ``theta`` or ``deflection`` of the wrong shape.
            NonFiniteError: A NaN or inf in the inputs.
            UnknownNameError: An unknown frame name.

        Warns:
            LinearizationWarning: A deflection angle above 0.1 rad.
        """
        if frame is None and type(theta) is np.ndarray and type(deflection) is np.ndarray:
            q = self._fast_q(theta, deflection)
            if q is not None:  # float arrays of the right shapes, finite, no warning due
                if linearized:
                    return self._fk_linearized(theta, deflection, self._tip_id, q)
                pin.forwardKinematics(self.model, self.data, q)
                H = pin.updateFramePlacement(self.model, self.data, self._tip_id).homogeneous
                return H if self._base_identity else self._base_inv_h.dot(H)
        theta = self.check_theta(theta)
        deflection = self.check_deflection(deflection)
        self._warn_large(deflection)
        fid = self._tip_id if frame is None else self.frame_id(frame)
        if linearized:
            return self._fk_linearized(theta, deflection, fid)
        q = self._q(theta, deflection)
        pin.forwardKinematics(self.model, self.data, q)
        H = pin.updateFramePlacement(self.model, self.data, fid).homogeneous
        return H if self._base_identity else self._base_inv_h.dot(H)

    def _setup_fast_path(self) -> None:
        """State of the unchecked single-call path of :meth:`forward_kinematics`."""
        self._fast_shapes = ((len(self.extended.actuated_joints),), self.deflection_shape)
        self._fast_ok = not self._continuous.any()
        self._qbuf = self._q0.copy()
        self._base_inv_h = self._base_inv.homogeneous
        # O0 is the world frame: no product (it would only turn -0.0 into 0.0)
        self._base_identity = bool((self._base_inv_h == np.eye(4)).all())
        self._rot_q = tuple(int(j) for j in self._defl_idx[:, self._rot_cols].ravel())
        self._lin_programs: dict = {}  # frame id -> compiled linearised chain (batch.py)

    def _fast_q(self, theta: np.ndarray, deflection: np.ndarray) -> np.ndarray | None:
        """``q`` of plain inputs, else None (the checked path then raises or warns).

        Plain: float64 arrays of the right shapes, finite, every deflection angle within
        :data:`LINEARIZATION_WARN_ANGLE`. The array is a buffer reused by the next call.
        """
        shapes = self._fast_shapes
        if not (
            theta.dtype is _FLOAT64
            and deflection.dtype is _FLOAT64
            and theta.shape == shapes[0]
            and deflection.shape == shapes[1]
            and self._fast_ok
        ):
            return None
        q = self._qbuf
        q[self._theta_idx] = theta
        q[self._defl_idx] = deflection
        values = q.tolist()
        if not math.isfinite(sum(values)):
            return None
        for i in self._rot_q:
            if abs(values[i]) > LINEARIZATION_WARN_ANGLE:
                return None
        return q

    def _blocks_above(self, fid: int) -> list[int]:
        """Indices of the flexible links whose block lies between the base and frame ``fid``."""
        ancestors = set()
        j = self.model.frames[fid].parentJoint
        while j > 0:
            ancestors.add(j)
            j = self.model.parents[j]
        return [i for i, j in enumerate(self._block_joint) if j in ancestors]

    def _fk_linearized(
        self, theta: np.ndarray, deflection: np.ndarray, fid: int, q: np.ndarray | None = None
    ) -> np.ndarray:
        """First-order pose of frame ``fid``: base⁻¹·A_0·L_1·A_1·…·L_j·A_j.

        A is the rigid chain (zero deflection) between the distal frames O_i^I and L_i the
        eq (19) block. Planar chains (the reference arm) run the compiled chain of
        :mod:`semiflex_pin.batch` on Python floats; others compose Pinocchio's placements at
        zero deflection. ``q``: the configuration of the inputs when already built.
        """
        prog = self._lin_programs.get(fid)
        if prog is None:
            from .batch import ChainProgram

            prog = self._lin_programs[fid] = ChainProgram(self, fid, linearized=True)
        if prog.planar:
            if q is not None:
                return prog.pose_scalar(q.tolist(), by_q=True)
            return prog.pose_scalar(theta.tolist() + deflection.ravel().tolist())
        model, data = self.model, self._lin_data
        q = self._q(theta, np.zeros_like(deflection))
        pin.forwardKinematics(model, data, q)
        T = self._base_inv_h
        acc = pin.SE3.Identity()  # the rigid chain since the last block, from local placements
        for j in prog.chain:
            i = prog.block_at.get(j)
            if i is None:
                acc = acc * data.liMi[j]
                continue
            ideal = model.frames[self._ideal_ids[i]].placement
            T = T @ (acc * ideal).homogeneous @ linearized_block(deflection[i], self.dofs)
            acc = ideal.actInv(data.liMi[j])
        return T @ (acc * model.frames[fid].placement).homogeneous

    def tip_pose(
        self, theta: object, deflection: object | None = None, linearized: bool = False
    ) -> np.ndarray:
        """Shorthand for :meth:`forward_kinematics` of the tip frame, (4, 4) in O0."""
        return self.forward_kinematics(theta, deflection, linearized=linearized)

    # ------------------------------------------------------------------ batches
    def forward_kinematics_batch(
        self,
        thetas: object,
        deflections: object | None = None,
        linearized: bool = False,
        frame: str | None = None,
        chunk_size: int | None = None,
    ) -> np.ndarray:
        """:meth:`forward_kinematics` of N configurations at once, vectorised.

        See :func:`semiflex_pin.batch.forward_kinematics_batch`.

        Args:
            thetas: Joint angles, shape (N, n) [rad].
            deflections: Deflection arrays, shape (N, m, k) [m, rad]; None: no deflection.
            linearized: Use the first-order deflection block (eq 19).
            frame: Frame name; None for the tip frame.
            chunk_size: Configurations evaluated at once; None: ``batch.DEFAULT_CHUNK``.

        Returns:
            The (N, 4, 4) poses in O0.
        """
        from .batch import DEFAULT_CHUNK, forward_kinematics_batch

        chunk = DEFAULT_CHUNK if chunk_size is None else chunk_size
        return forward_kinematics_batch(self, thetas, deflections, linearized, frame, chunk)

    def deflection_batch(
        self, thetas: object, payloads: object, chunk_size: int | None = None
    ) -> np.ndarray:
        """:meth:`deflection` of N configurations: ``deflection_model.batch`` chunk by chunk.

        Args:
            thetas: Joint angles, shape (N, n) [rad].
            payloads: Mass hanging at the tip frame, shape (N,) [kg].
            chunk_size: Configurations evaluated at once; None: ``batch.DEFAULT_CHUNK``.

        Returns:
            The (N, m, k) deflection arrays [m, rad].
        """
        from .batch import DEFAULT_CHUNK, deflection_batch

        chunk = DEFAULT_CHUNK if chunk_size is None else chunk_size
        return deflection_batch(self, thetas, payloads, chunk)

    def tip_position_batch(
        self,
        thetas: object,
        payloads: object,
        linearized: bool = False,
        chunk_size: int | None = None,
    ) -> np.ndarray:
        """:meth:`tip_position` of N configurations: deflection model, then the chain.

        Args:
            thetas: Joint angles, shape (N, n) [rad].
            payloads: Mass hanging at the tip frame, shape (N,) [kg].
            linearized: Use the first-order deflection block (eq 19), as eq (57, 58).
            chunk_size: Configurations evaluated at once; None: ``batch.DEFAULT_CHUNK``.

        Returns:
            The (N, 3) tip positions in O0 [m].
        """
        from .batch import DEFAULT_CHUNK, tip_position_batch

        chunk = DEFAULT_CHUNK if chunk_size is None else chunk_size
        return tip_position_batch(self, thetas, payloads, linearized, chunk)

    # ------------------------------------------------------------------ deflection from load
    def set_deflection_model(
        self, model: DeflectionModel | Callable[[np.ndarray, float], object] | None
    ) -> None:
        """Attach the deflection model used by :meth:`deflection` and :meth:`tip_position`.

        Args:
            model: A :class:`~semiflex_pin.deflection.DeflectionModel` (e.g. ``BeamModel``),
                any function ``f(theta, payload) -> (m, k)`` (wrapped in a
                ``CallableDeflection``), or None to detach.

        Raises:
            InvalidOptionError: Neither a model, a callable nor None.
        """
        from .deflection import CallableDeflection, DeflectionModel

        if model is None or isinstance(model, DeflectionModel):
            self.deflection_model = model
        elif callable(model):
            self.deflection_model = CallableDeflection(model, shape=self.deflection_shape, arm=self)
        else:
            raise InvalidOptionError(
                f"deflection model must be a DeflectionModel, a function "
                f"f(theta, payload) or None, got {model!r}"
            )

    def deflection(self, theta: object, payload: float = 0.0) -> np.ndarray:
        """Deflection of every flexible link at θ under a payload, from the attached model.

        Args:
            theta: Joint angles, shape (n,) [rad].
            payload: Mass hanging at the tip frame [kg], >= 0.

        Returns:
            The deflection array (m, k) [m, rad] (see :meth:`forward_kinematics`).

        Raises:
            InvalidOptionError: No deflection model attached.
            ShapeError: A wrong ``theta``, or a model output of the wrong shape.
            NonFiniteError: A NaN or inf in the inputs or the model output.
            ParameterError: A negative payload.
        """
        model = self.deflection_model
        if model is None:
            raise InvalidOptionError(
                "no deflection model attached: call arm.set_deflection_model(...)"
            )
        shapes = self._fast_shapes
        if not (  # plain θ and a plain output skip the checks (they would return them as is)
            type(theta) is np.ndarray
            and theta.dtype is _FLOAT64
            and theta.shape == shapes[0]
            and math.isfinite(sum(theta.tolist()))
        ):
            theta = self.check_theta(theta)
        out = model(theta, payload)
        if (
            type(out) is np.ndarray
            and out.dtype is _FLOAT64
            and out.shape == shapes[1]
            and math.isfinite(sum(out.ravel().tolist()))
        ):
            return out
        rows = ", ".join(ROW_ORDER[self.dofs])
        return as_array(
            out,
            self.deflection_shape,
            f"output of deflection model {self.deflection_model!r}",
            f" (rows ({rows}) [m, rad] for links {self.flexible_links})",
        )

    def tip_position(
        self, theta: object, payload: float = 0.0, linearized: bool = False
    ) -> np.ndarray:
        """Tip position in O0 with the deflection of the attached model at θ and payload.

        Args:
            theta: Joint angles, shape (n,) [rad].
            payload: Mass hanging at the tip frame [kg], >= 0.
            linearized: Use the first-order deflection block (eq 19), as eq (57, 58).

        Returns:
            (px, py, pz) [m] in O0.

        Raises:
            InvalidOptionError: No deflection model attached.
        """
        eps = self.deflection(theta, payload)
        return self.forward_kinematics(theta, eps, linearized=linearized)[:3, 3].copy()

    # ------------------------------------------------------------------ Jacobians and IK
    def jacobian(
        self,
        theta: object,
        deflection: object | None = None,
        linearized: bool = False,
        frame: str | None = None,
        wrt: str = "theta",
    ) -> np.ndarray:
        """Jacobian of a frame's pose in O0 w.r.t. θ or ε (see :mod:`semiflex_pin.jacobians`).

        Rows (v_x, v_y, v_z, ω_x, ω_y, ω_z) in O0: the frame origin's velocity and the
        angular velocity (linearised model: vee(skew(dR·Rᵀ)) of its 3×3 block).

        Args:
            theta: Joint angles, shape (n,) [rad].
            deflection: Deflection array (m, k) [m, rad]; None: zeros.
            linearized: Differentiate the first-order model (eq 19 blocks).
            frame: Frame name; None for the tip frame.
            wrt: ``"theta"`` → shape (6, n); ``"deflection"`` → shape (6, m, k).

        Raises:
            InvalidOptionError: ``wrt`` neither theta nor deflection.
        """
        from .jacobians import check_wrt, frame_jacobians

        check_wrt(wrt)
        jt, je = frame_jacobians(self, theta, deflection, linearized=linearized, frame=frame)
        return jt if wrt == "theta" else je

    def total_jacobian(
        self,
        theta: object,
        payload: float = 0.0,
        linearized: bool = False,
        frame: str | None = None,
    ) -> np.ndarray:
        """Total derivative of the pose w.r.t. θ through the deflection model, (6, n) in O0.

        ∂f/∂θ + ∂f/∂ε·dε/dθ (see :func:`semiflex_pin.jacobians.total_jacobian`).
        """
        from .jacobians import total_jacobian

        return total_jacobian(self, theta, payload, linearized=linearized, frame=frame)

    def solve_ik(
        self,
        target: object,
        payload: float = 0.0,
        compensate: bool = True,
        linearized: bool = False,
        theta0: object | None = None,
        tol: float = 1e-10,
        rot_tol: float | None = None,
        max_iterations: int = 50,
        raise_on_failure: bool = True,
        orientation_weight: float | None = None,
    ) -> IKResult:
        """Joint angles that put the (deflected) tip on a target: :func:`semiflex_pin.ik.solve_ik`.

        Args:
            target: Planar arm: position (x, y) or (x, y, z) in O0 [m]; else a position
                (x, y, z) in O0 [m], ``pin.SE3`` or a (4, 4) pose in O0.
            payload: Mass hanging at the tip frame [kg].
            compensate: Compensate the deflection of ``deflection_model`` (False: rigid IK).
            linearized: Compensate with the first-order kinematics (eq 19).
            theta0: Initial guess / preferred elbow branch, shape (n,) [rad].
            tol: Position tolerance [m].
            rot_tol: Orientation tolerance [rad] (pose targets); None: ``tol``.
            max_iterations: Most iterations.
            raise_on_failure: Raise on non-convergence (False: ``converged=False``).
            orientation_weight: Weight of a pose's orientation error [m/rad] in the
                least-squares cost; None: the arm's reach.

        Returns:
            An :class:`~semiflex_pin.ik.IKResult` (theta, residual, iterations, converged, ...).
        """
        from .ik import solve_ik

        return solve_ik(
            self,
            target,
            payload=payload,
            compensate=compensate,
            linearized=linearized,
            theta0=theta0,
            tol=tol,
            rot_tol=rot_tol,
            max_iterations=max_iterations,
            raise_on_failure=raise_on_failure,
            orientation_weight=orientation_weight,
        )

    # ------------------------------------------------------------------ visualisation
    def show(
        self,
        theta: object,
        payload: float = 0.0,
        exaggerate: float | None = None,
        linearized: bool = False,
        deflection: object | None = None,
        frames: bool = True,
        viewer: object | None = None,
        open: bool = False,
    ) -> ArmViewer:
        """The rigid arm as a ghost and the deflected arm, exaggerated, in meshcat.

        See :func:`semiflex_pin.viz.show` (meshcat is imported only here).

        Args:
            theta: Joint angles, shape (n,) [rad].
            payload: Mass hanging at the tip frame [kg] (drawn as a sphere).
            exaggerate: Factor on every deflection parameter; None: the tip moves by about
                5 % of the reach. Shown in the scene.
            linearized: Draw the deflected arm with the first-order blocks (eq 19).
            deflection: Deflection array (m, k) [m, rad]; None: from ``deflection_model``.
            frames: Triads at each flexible link's ideal and actual frames.
            viewer: A ``meshcat.Visualizer`` to draw into; None starts a server.
            open: Open the viewer in the web browser.

        Returns:
            An :class:`~semiflex_pin.viz.ArmViewer` (``update``, ``animate_sweep``,
            ``static_html``, ``save_html``, ``url``).
        """
        from .viz import show

        return show(
            self,
            theta,
            payload=payload,
            exaggerate=exaggerate,
            linearized=linearized,
            deflection=deflection,
            frames=frames,
            viewer=viewer,
            open=open,
        )

    def __repr__(self) -> str:
        skipped = f", skipped={list(self.extended.skipped)}" if self.extended.skipped else ""
        return (
            f"FlexibleArm(joints={list(self.joint_names)}, flexible_links="
            f"{list(self.flexible_links)}{skipped}, dofs={self.dofs!r}, tip={self.tip_frame!r})"
        )


def load_reference_arm(dofs: str = "planar") -> FlexibleArm:
    """The bundled 2-DOF arm of the paper (``urdf/semiflex_2dof.urdf``), links 1 and 2 flexible.

    Args:
        dofs: ``"planar"`` (δx, δy, dφ per link, the paper's case) or ``"spatial"``.

    Returns:
        The reference arm, a1 = 0.50 m, a2 = 0.40 m, with the rig's beam model attached
        (:meth:`semiflex_pin.rig.ReferenceRig.beam_model`: rectangular aluminium bars).
    """
    from .rig import REFERENCE_URDF, ReferenceRig, data_path

    arm = FlexibleArm.from_urdf(
        data_path(REFERENCE_URDF), flexible_links=None, dofs=dofs, tip_frame="tip"
    )
    arm.set_deflection_model(ReferenceRig.from_json().beam_model(arm))
    return arm
