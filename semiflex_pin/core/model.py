"""The core model of a flexible arm: the extended Pinocchio model, its names and single FK."""

from __future__ import annotations

import inspect
import logging
import math
import os
import threading
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Protocol, Self, runtime_checkable

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ..exceptions import (
    InvalidOptionError,
    ModelLoadError,
    UnsupportedJointError,
)
from ..threads import cached_attribute, new_lock, restore_state, state_without
from ..urdf import ROW_ORDER, ExtendedURDF, default_package_dirs, extend_urdf, urdf_from_model
from ..validation import as_array, is_numeric, is_plain
from .chain import LINEARIZATION_WARN_ANGLE, ChainProgram, single_function, warn_linearization
from .layout import ArmLayout, find_frame, frame_index
from .loads import LoadPlane, Payload, Wrench, load_plane
from .pinocchio_data import frame_placement, new_data, uses_data

__all__ = [
    "ArmModel",
    "DeflectionProvider",
    "check_takes_loads",
    "takes_loads",
]

_FLOAT64 = np.dtype(np.float64)
_NDARRAY = np.ndarray
# Pinocchio's calls of the single exact FK, looked up once
_forward_kinematics = pin.forwardKinematics
_update_frame_placement = pin.updateFramePlacement

logger = logging.getLogger(__name__)

_get_ident = threading.get_ident

#: What ``_placement`` needs of plain inputs: the shapes of θ and ε, the q buffer, the
#: indices of θ and ε in it, the buffer as floats.
_Plain = tuple[
    tuple[int], tuple[int, int], NDArray[np.float64], NDArray[np.intp], NDArray[np.intp], memoryview
]


@runtime_checkable
class DeflectionProvider(Protocol):
    """What the core needs of a deflection model ε = E(F, q) (paper eq 25).

    :class:`semiflex_pin.deflection.DeflectionModel` is the implementation to subclass;
    the core calls these three, passes ``loads`` (a sequence of :class:`Wrench`) only where
    some are given, and asks for ``joint_deflection`` and ``joint_stiffness`` where the
    model has them (a DeflectionModel does; without them the joints are rigid).
    """

    def __call__(
        self, theta: NDArray[np.float64], payload: float | Payload = 0.0
    ) -> NDArray[np.float64]:
        """Deflection array (m, k) [m, rad] at joint angles θ (n,) [rad] and a payload [kg]."""
        ...

    def batch(self, thetas: NDArray[np.float64], payloads: object) -> NDArray[np.float64]:
        """Deflections (N, m, k) of N configurations (N, n) and payloads (N,)."""
        ...

    def jacobian(
        self, theta: NDArray[np.float64], payload: float | Payload = 0.0
    ) -> NDArray[np.float64]:
        """dε/dθ, shape (m, k, n)."""
        ...


def takes_loads(model: object) -> bool:
    """Whether a deflection model's ``__call__`` takes ``loads`` (a third argument)."""
    try:
        params = list(inspect.signature(model).parameters.values())  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return False
    if any(p.kind is p.VAR_POSITIONAL for p in params) or any(p.name == "loads" for p in params):
        return True
    positional = [p for p in params if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)]
    return len(positional) >= 3


def check_takes_loads(model: object) -> None:
    """An InvalidOptionError naming a deflection model whose call takes no ``loads``."""
    if not takes_loads(model):
        raise InvalidOptionError(
            f"deflection model {model!r} takes no external loads (its call has no loads "
            "argument); use one that does, e.g. sf.BeamModel"
        )


def _in_base_frame(model: pin.Model, layout: ArmLayout) -> pin.Model:
    """A copy of ``model`` whose universe is the base frame O0.

    The transform world → O0 premultiplies the placement of every joint and frame attached
    to the universe: Pinocchio's placements of the copy are those of ``model`` in O0 (the
    product a pose in O0 needs, made once here instead of once per call).
    """
    folded = pin.Model(model)
    base = layout.base_inverse
    for j in range(1, folded.njoints):
        if folded.parents[j] == 0:
            folded.jointPlacements[j] = base * folded.jointPlacements[j]
    for f in range(folded.nframes):
        frame = folded.frames[f]
        if frame.parentJoint == 0:
            frame.placement = base * frame.placement
            folded.frames[f] = frame
    return folded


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


class ArmModel:
    """A serial robot whose links bend, as a Pinocchio model with virtual deflection joints.

    The core of :class:`semiflex_pin.FlexibleArm` (which adds batches, Jacobians, IK and the
    viewer on top): names, frames, the configuration, single forward kinematics and the
    attached deflection model. The layers below the façade take an ``ArmModel``.

    Attributes:
        model: Pinocchio model of the extended robot (actuated plus virtual joints).
        data: Pinocchio data of :attr:`model` (a property, made on first use): the Data of
            the thread that built (or unpickled) the arm (:meth:`thread_data`), holding the
            last exact forward kinematics made in that thread (its placements in O0:
            :meth:`forward_kinematics` runs the model with the base transform folded into
            the placements on the universe) or the last Jacobian (in the world); other
            threads use their own. A Data costs about 33 B·nv³: the arm's own calls on a
            model above :data:`~semiflex_pin.core.pinocchio_data.DATA_LIMIT` (128 MiB, nv
            > 159) run without one, and reading ``data`` on such a model allocates it,
            after the memory budget's check.
        extended: The extended URDF and where each deflection block sits.
        layout: Index maps, frame ids, base transform, chains and the per-arm cache
            (:class:`~semiflex_pin.core.ArmLayout`).
        independent_mimic_joints: Mimic joints off the chain built as independent joints
            (held at their neutral value like every joint off the chain): Pinocchio couples
            a mimic joint only to a joint that comes before it in its own joint order, and
            where that fails for a joint off the chain, all mimic joints off the chain are
            built uncoupled.
        deflection_model: Deflection model ε = E(F, q) used by :meth:`deflection` (see
            :meth:`set_deflection_model`), or None.
    """

    def __init__(
        self, extended: ExtendedURDF, package_dirs: Sequence[str | os.PathLike[str]] | None = None
    ) -> None:
        """Build the Pinocchio model of an extended URDF.

        Args:
            extended: Output of :func:`semiflex_pin.urdf.extend_urdf`.
            package_dirs: Folders where ``package://`` mesh paths are looked up. Default:
                the URDF's folder and its parents, then ``ROS_PACKAGE_PATH``.

        Raises:
            ModelLoadError: Pinocchio cannot build the model.
            TopologyError: The base frame is moved by a joint.
        """
        self.extended = extended
        self._xml = extended.to_xml_string()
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
        self._data: pin.Data | None = None  # made on first use (the data property)
        #: The model's Data is small enough for the arm's calls to use (uses_data).
        self._uses_data = uses_data(self.model)
        self._package_dirs = (
            [str(p) for p in package_dirs]
            if package_dirs is not None
            else default_package_dirs(extended.source)
        )
        self._frame_ids: dict[str, int] = {}  # names resolved by frame_id
        self._frame_index: dict[str, tuple[int, ...]] | None = None  # frame ids by name
        self.layout: ArmLayout = ArmLayout.build(self.model, extended, self.frame_id)
        self.deflection_model: DeflectionProvider | None = None
        #: A deflection model and whether its joints give (:meth:`_compliant`).
        self._compliance: tuple[object, bool] = (None, False)
        # the cheap validator of forward_kinematics (_placement); deflection reads the shapes
        layout = self.layout
        self._shapes = ((len(extended.actuated_joints),), layout.deflection_shape)
        self._qbuf = layout.neutral.copy()
        self._plain = self._plain_inputs(self._qbuf)
        #: The model of the single exact FK: :attr:`model` with the base transform folded
        #: into the placements on the universe, so that Pinocchio gives poses in O0.
        self._fk_model = self.model if layout.base_is_world else _in_base_frame(self.model, layout)
        self._own_thread()

    def _own_thread(self) -> None:
        """Make the calling thread the owner of :attr:`data` and the q buffer.

        The single FK writes into a Pinocchio ``Data`` and a ``q`` buffer: the thread that
        built (or unpickled) the arm uses :attr:`data` and :attr:`_qbuf`, any other thread
        its own pair, made at its first call (:meth:`_thread_buffers`), so that no two
        threads share one and no lock is taken (semiflex_pin.threads).
        """
        self._owner = _get_ident()
        self._local = threading.local()
        self._lock = new_lock()  # held while the owner's Data is made

    @property
    def data(self) -> pin.Data:
        """The Pinocchio data of :attr:`model` of the thread that built the arm.

        Made on first use, after the memory budget's check (see the class docstring).

        Raises:
            MemoryBudgetError: A Data of this model above the memory budget.
        """
        data = self._data
        if data is None:
            with self._lock:
                data = self._data
                if data is None:
                    data = self._data = new_data(self.model, "arm.data")
        return data

    def thread_data(self) -> pin.Data | None:
        """The calling thread's Pinocchio data of :attr:`model`, None for a large model.

        The one Data per model and thread that the arm's calls share (the single FK, the
        Jacobians, the IK, the set-up of the deflection models): :attr:`data` in the thread
        that built the arm, a Data of its own in any other thread (made at its first use).
        None when the model's Data would exceed
        :data:`~semiflex_pin.core.pinocchio_data.DATA_LIMIT`: the calls then run without
        one (:mod:`semiflex_pin.core.pinocchio_data`). A call that reads the Data after a
        Pinocchio call of its own reads it before any other call of this thread writes it.

        Returns:
            The Data, or None.

        Raises:
            MemoryBudgetError: A Data of this model above the memory budget.
        """
        if not self._uses_data:
            return None
        if _get_ident() == self._owner:
            return self.data
        return self._thread_buffers()[1]

    def _plain_inputs(self, q: NDArray[np.float64]) -> _Plain | None:
        """What _placement needs of plain inputs; None when θ is not in q as is (continuous joints).

        The shapes of θ and ε, the q buffer ``q``, where θ and ε go in it, ``q`` as floats.
        """
        layout = self.layout
        if not layout.plain_q:
            return None
        return (*self._shapes, q, layout.theta_q_indices, layout.deflection_q_indices, q.data)

    def _thread_buffers(self) -> tuple[_Plain | None, pin.Data | None]:
        """The calling thread's q buffer inputs and Data (:meth:`_own_thread`).

        The Data is None in the owner thread before its first use, and in every thread for
        a model that runs without one (:meth:`thread_data`).
        """
        if _get_ident() == self._owner:
            return self._plain, self._data
        local = self._local  # another thread: its own pair
        try:
            found: tuple[_Plain | None, pin.Data | None] = local.buffers
        except AttributeError:
            q = self.layout.neutral.copy()
            data = new_data(self.model, "a thread's Data") if self._uses_data else None
            found = local.buffers = (self._plain_inputs(q), data)
        return found

    # ------------------------------------------------------------------ pickling
    def __getstate__(self) -> dict[str, object]:
        """The state to pickle: the URDF text and gravity instead of the Pinocchio model.

        No Data, thread buffers, float view, geometry or model dispatch either (made anew,
        or on use). Pinocchio 4.1 pickles a mimic joint wrongly (its ``nvExtended`` comes
        back as −1, and the model's kinematics then crash): the model is built again from
        the URDF text it was built from, with the gravity of :attr:`model` (as a beam
        model's captured data, other edits of :attr:`model` are not carried over).
        """
        state = state_without(
            self,
            "_owner",
            "_local",
            "_lock",
            "_data",
            "_plain",
            "visual_model",
            "collision_model",
            "model",
            "_fk_model",
            "_compliance",
            "_tip_linear",
        )
        state["gravity"] = self.model.gravity.vector.copy()
        return state

    def __setstate__(self, state: dict[str, object]) -> None:
        """Restore a pickled arm: its Pinocchio model built again (its Data on first use).

        Only this object's own state is used here (its deflection model may not be
        restored yet when a pickle holds both).
        """
        gravity = state.pop("gravity")
        restore_state(self, state)
        self.model = pin.buildModelFromXML(self._xml, mimic=True)
        self.model.gravity = pin.Motion(np.asarray(gravity))
        layout = self.layout
        self._fk_model = self.model if layout.base_is_world else _in_base_frame(self.model, layout)
        self._data = None
        self._plain = self._plain_inputs(self._qbuf)
        self._compliance = (None, False)
        self._own_thread()

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_urdf(
        cls,
        path: str | os.PathLike[str],
        flexible_links: Sequence[str] | None = None,
        dofs: str = "planar",
        tip_frame: str | None = None,
        package_dirs: Sequence[str | os.PathLike[str]] | None = None,
        base_frame: str | None = None,
    ) -> Self:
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
            package_dirs: Folders for ``package://`` mesh paths (see :meth:`__init__`).
            base_frame: Name of the base frame O0 in which poses are expressed: the root
                link or a link fixed to it (along the chain, or a marker beside it), not
                below a flexible link. None: the link on which the chain's first moving
                joint is mounted (the root when the chain starts with a moving joint); no
                name (``base_link``) is special.

        Returns:
            The flexible arm.

        Raises:
            ModelLoadError: Missing file or malformed URDF.
            UnknownNameError: A link name the URDF does not have.
            TopologyError: A kinematic loop, a link with no distal frame, a branch and no
                tip named, no link that can bend, or a base frame that a joint or a
                deflection moves.
            InvalidOptionError: ``dofs`` not planar or spatial; ``flexible_links`` not a
                sequence of link names.
            UnsupportedJointError: A floating or planar joint.
        """
        extended = extend_urdf(
            path,
            flexible_links=flexible_links,
            dofs=dofs,
            tip_frame=tip_frame,
            base_frame=base_frame,
        )
        return cls(extended, package_dirs=package_dirs)

    @classmethod
    def from_model(
        cls,
        model: pin.Model,
        flexible_links: Sequence[str] | None = None,
        dofs: str = "planar",
        tip_frame: str | None = None,
        base_frame: str | None = None,
        visual_model: pin.GeometryModel | None = None,
        collision_model: pin.GeometryModel | None = None,
    ) -> Self:
        """Make the chosen links of an existing Pinocchio model flexible.

        For a ``pin.Model`` built in code or by another parser (``pin.buildModelFromMJCF``,
        SDF): it is written as a URDF (:func:`~semiflex_pin.urdf.urdf_from_model`: every
        frame a link, inertias, limits, mimic joints, the geometry given) and goes through
        :meth:`from_urdf`'s pipeline, so the arm equals the one :meth:`from_urdf` builds
        from the same robot. The model's gravity is kept; ``model`` is not modified.

        Args:
            model: The Pinocchio model (revolute, continuous, prismatic joints and frames).
            flexible_links: Links (frame names) that bend; None: as :meth:`from_urdf`.
            dofs: ``"planar"`` or ``"spatial"``.
            tip_frame: Name of the tip frame; None: as :meth:`from_urdf`.
            base_frame: Name of the base frame O0; None: as :meth:`from_urdf`.
            visual_model: Its visual geometry (meshes, boxes, spheres, cylinders), for
                :attr:`visual_model` and the viewer; None: none.
            collision_model: Its collision geometry likewise; None: none.

        Returns:
            The flexible arm.

        Raises:
            UnsupportedJointError: Joints that a URDF cannot describe (floating, planar,
                spherical, composite, ...), all named.
            ModelLoadError: Frames that share a link name, a geometry that is not a mesh,
                box, sphere or cylinder.
            UnknownNameError, TopologyError, InvalidOptionError: As :meth:`from_urdf`.
        """
        if not isinstance(model, pin.Model):
            raise InvalidOptionError(f"model must be a pinocchio.Model, got {model!r}")
        xml = urdf_from_model(model, visual_model, collision_model)
        arm = cls.from_urdf(
            xml,
            flexible_links=flexible_links,
            dofs=dofs,
            tip_frame=tip_frame,
            base_frame=base_frame,
        )
        arm.model.gravity = pin.Motion(model.gravity)
        arm._fk_model.gravity = pin.Motion(model.gravity)  # the same object when O0 is the world
        return arm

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
        return self.layout.deflection_shape

    @property
    def link_lengths(self) -> NDArray[np.float64]:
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

    def save_urdf(
        self, path: str | os.PathLike[str], *, tiny_mass: float = 0.0, meshes: str = "keep"
    ) -> Path:
        """Write the extended URDF, loadable by any URDF tool.

        Args:
            path: The URDF file to write.
            tiny_mass: Mass [kg] written on every massless link (the virtual bodies among
                them; :meth:`~semiflex_pin.urdf.ExtendedURDF.massless_links`), for MuJoCo,
                PyBullet and Gazebo (:data:`~semiflex_pin.urdf.SIMULATOR_MASS` suits all
                three); the file's robot weighs that much more per link. 0: the model's
                exact copy.
            meshes: ``"keep"`` (relative names rewritten for the new folder, ``package://``
                kept), ``"absolute"`` (absolute paths, ``package://`` resolved in the arm's
                package folders) or ``"copy"`` (copies in ``<stem>_meshes`` beside the file).

        Returns:
            Its path.

        Raises:
            OutputError: The file cannot be written.
            ParameterError: ``tiny_mass`` not a finite number >= 0.
            InvalidOptionError: ``meshes`` not keep, absolute or copy.
            ModelLoadError: A mesh file that cannot be found (absolute, copy).
        """
        return self.extended.save(
            path, tiny_mass=tiny_mass, meshes=meshes, package_dirs=self._package_dirs
        )

    def frame_id(self, name: str) -> int:
        """Pinocchio frame index of a frame name: the one resolver of every name given.

        A link name gives the link's body frame, also where a joint has the same name
        (see :func:`~semiflex_pin.core.find_frame`).

        Args:
            name: A frame name (link, joint or added frame, e.g. ``link1_actual``).

        Returns:
            The index in ``model.frames``.

        Raises:
            UnknownNameError: No such frame (the message lists them), or a name that
                several frames share and none or several of them a link's.
        """
        fid = self._frame_ids.get(name)
        if fid is None:
            index = self._frame_index
            if index is None:  # one pass over the frames for every name to come
                index = self._frame_index = frame_index(self.model)
            fid = self._frame_ids[name] = find_frame(self.model, name, index)
        return fid

    @cached_attribute
    def load_plane(self) -> LoadPlane | None:
        """The plane a planar arm's loads must lie in (:func:`~semiflex_pin.core.load_plane`).

        None when there is nothing to check (a spatial arm, no flexible link, links that
        do not all bend in one plane). Built on first use, from ``model`` at θ = 0.
        """
        return load_plane(self)

    @cached_attribute
    def visual_model(self) -> pin.GeometryModel:
        """Visual geometry of the extended model (built on first use).

        Raises:
            ModelLoadError: A mesh cannot be found.
        """
        return self._geometry(pin.GeometryType.VISUAL)

    @cached_attribute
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
    def check_theta(self, theta: ArrayLike) -> NDArray[np.float64]:
        """``theta`` as a float array of shape (n,), or a clear error.

        Args:
            theta: Joint angles, one per joint of :attr:`joint_names` [rad].

        Returns:
            The angles as a float64 array (n,): ``theta`` itself when it is one.

        Raises:
            ShapeError: Not numeric, or not of shape (n,).
            NonFiniteError: A NaN or inf.
        """
        shape = self._shapes[0]
        if is_plain(theta, shape):  # what as_array returns, one call sooner (the hot path)
            return theta
        return as_array(
            theta, shape, "theta", lambda: f" [rad], one per joint of {self.joint_names}"
        )

    def check_joint_deflection(self, joint_deflection: ArrayLike) -> NDArray[np.float64]:
        """``joint_deflection`` as a float array of shape (n,), or a clear error.

        Args:
            joint_deflection: Deflection Δθ of each joint, in :attr:`joint_names` order
                [rad, m for prismatic joints].

        Returns:
            Δθ as a float64 array (n,).

        Raises:
            ShapeError: Not numeric, or not of shape (n,).
            NonFiniteError: A NaN or inf.
        """
        n = len(self.joint_names)
        return as_array(
            joint_deflection,
            (n,),
            "joint_deflection",
            lambda: f" [rad, m], one per joint of {self.joint_names}",
        )

    def check_deflection(self, deflection: ArrayLike | None) -> NDArray[np.float64]:
        """``deflection`` as a float array of shape (m, k) (None: zeros), or a clear error.

        Args:
            deflection: Deflection array, one row per flexible link [m, rad], or None.

        Returns:
            The deflection as a float64 array (m, k).

        Raises:
            ShapeError: Not numeric, or not of shape (m, k).
            NonFiniteError: A NaN or inf.
        """
        if deflection is None:
            return np.zeros(self.deflection_shape)
        return as_array(deflection, self.deflection_shape, "deflection", self._rows_text)

    def _rows_text(self) -> str:
        """The words after a deflection array's shape in a message: its rows and links."""
        rows = ", ".join(ROW_ORDER[self.dofs])
        return f" (rows ({rows}) [m, rad] for links {self.flexible_links})"

    def _warn_large(self, deflection: NDArray[np.float64]) -> None:
        """The linearisation warning of :meth:`forward_kinematics`, naming its caller's line."""
        cols = list(self.layout.rotation_columns)
        if deflection.size and cols:
            worst = np.abs(deflection[:, cols]).max()
            if worst > LINEARIZATION_WARN_ANGLE:
                warn_linearization(worst, stacklevel=4)  # via _linear_pose

    def configuration(
        self, theta: ArrayLike, deflection: ArrayLike | None = None
    ) -> NDArray[np.float64]:
        """The full Pinocchio configuration ``q`` of the extended model.

        Args:
            theta: Joint angles, shape (n,) [rad] (prismatic joints: [m]).
            deflection: Deflection array (m, k) [m, rad]; None for zero deflection.

        Returns:
            ``q`` of shape (model.nq,); joints off the chain stay at their neutral value.
        """
        return self.layout.configuration(self.check_theta(theta), self.check_deflection(deflection))

    # ------------------------------------------------------------------ q and v of other tools
    @property
    def joint_indices(self) -> dict[str, tuple[int, int]]:
        """Where each joint angle θ sits in Pinocchio's ``q`` and ``v`` of :attr:`model`.

        Returns:
            Joint name → (idx_q, idx_v), in :attr:`joint_names` order. A continuous joint
            holds (cos θ, sin θ) at idx_q and idx_q + 1 (one velocity at idx_v).
        """
        layout = self.layout
        return {
            name: (int(iq), int(iv))
            for name, iq, iv in zip(
                self.joint_names, layout.theta_q_indices, layout.theta_v_indices
            )
        }

    @property
    def deflection_indices(self) -> dict[str, dict[str, tuple[int, int]]]:
        """Where the virtual joints sit in Pinocchio's ``q`` and ``v`` of :attr:`model`.

        Returns:
            Flexible link → deflection parameter (``dx``, ``dy``, ``dphi`` planar; ``dx``,
            ``dy``, ``dz``, ``dpsi``, ``dbeta``, ``dphi`` spatial, the row order of a
            deflection array) → (idx_q, idx_v); the joint is ``<link>_<parameter>``.
            Every virtual joint has one coordinate and one velocity, [m] or [rad].
        """
        layout = self.layout
        names = ROW_ORDER[self.dofs]
        return {
            link: {
                name: (int(iq), int(iv)) for name, iq, iv in zip(names, q_row, v_row, strict=True)
            }
            for link, q_row, v_row in zip(
                self.flexible_links, layout.deflection_q_indices, layout.deflection_v_indices
            )
        }

    def _rigid_q_indices(self) -> NDArray[np.intp]:
        """Indices in ``q`` of :attr:`model` of the rigid robot's coordinates, in order."""
        keep = np.ones(self.model.nq, dtype=bool)
        keep[self.layout.deflection_q_indices] = False
        return np.flatnonzero(keep)

    def embed(self, q: ArrayLike, deflection: ArrayLike | None = None) -> NDArray[np.float64]:
        """Write a deflection into a configuration: the ``q`` of :attr:`model`.

        The configuration of another tool (a planner, a controller) of the rigid robot
        becomes the configuration of the extended model, its joints off the chain (e.g. a
        gripper's fingers) kept as they are (:meth:`configuration` sets them neutral). The
        rigid robot's ``q`` is :attr:`model`'s without the virtual joints' entries, which
        is Pinocchio's ``q`` of the source URDF (the joints of the same names in the same
        order); for an arm whose joints are all on the chain and not continuous, it is θ
        itself. The inverse is :meth:`split` (θ and ε) or :meth:`rigid_configuration`.

        Args:
            q: The rigid robot's configuration, shape (model.nq − m·k,) [rad, m]; or a
                ``q`` of :attr:`model`, shape (model.nq,), whose deflection entries are
                replaced.
            deflection: Deflection array (m, k) [m, rad] (see :meth:`forward_kinematics`);
                None: zero deflection.

        Returns:
            A new ``q`` of shape (model.nq,).

        Raises:
            ShapeError: ``q`` of neither length, or a wrong ``deflection``.
            NonFiniteError: A NaN or inf in ``q`` or ``deflection``.
        """
        eps = self.check_deflection(deflection)
        nq = self.model.nq
        rigid = self._rigid_q_indices()
        shape = np.shape(q) if is_numeric(q) else None
        what = (
            f" [rad, m] (the rigid robot's configuration, or ({nq},) for a q of arm.model "
            f"with its {eps.size} deflection entries)"
        )
        if shape == (nq,):
            full = as_array(q, (nq,), "q", what).copy()
        else:
            full = self.layout.neutral.copy()
            full[rigid] = as_array(q, (rigid.size,), "q", what)
        full[self.layout.deflection_q_indices] = eps
        return full

    def split(self, q: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The joint angles θ and the deflection ε held in a ``q`` of :attr:`model`.

        The inverse of :meth:`configuration` (and of :meth:`embed`, with
        :meth:`rigid_configuration` for the joints off the chain).

        Args:
            q: A configuration of :attr:`model`, shape (model.nq,).

        Returns:
            θ (n,) [rad] in :attr:`joint_names` order (a continuous joint's angle from its
            (cos, sin), in (−π, π]), and the deflection array (m, k) [m, rad].

        Raises:
            ShapeError: ``q`` not of shape (model.nq,).
            NonFiniteError: A NaN or inf in ``q``.
        """
        layout = self.layout
        full = as_array(q, (self.model.nq,), "q", " [rad, m] (a configuration of arm.model)")
        idx = layout.theta_q_indices
        theta = full[idx]
        if not layout.plain_q:
            c = layout.continuous_joints
            theta[c] = np.arctan2(full[idx[c] + 1], full[idx[c]])
        return theta, full[layout.deflection_q_indices]

    def rigid_configuration(self, q: ArrayLike) -> NDArray[np.float64]:
        """The rigid robot's configuration in a ``q`` of :attr:`model` (see :meth:`embed`).

        Args:
            q: A configuration of :attr:`model`, shape (model.nq,).

        Returns:
            ``q`` without the virtual joints' entries, shape (model.nq − m·k,).

        Raises:
            ShapeError: ``q`` not of shape (model.nq,).
            NonFiniteError: A NaN or inf in ``q``.
        """
        full = as_array(q, (self.model.nq,), "q", " [rad, m] (a configuration of arm.model)")
        return full[self._rigid_q_indices()]

    # ------------------------------------------------------------------ kinematics
    def forward_kinematics(
        self,
        theta: ArrayLike,
        deflection: ArrayLike | None = None,
        linearized: bool = False,
        frame: str | None = None,
        joint_deflection: ArrayLike | None = None,
    ) -> NDArray[np.float64]:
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
            joint_deflection: Deflection Δθ of the compliant joints, shape (n,) [rad, m]
                (:meth:`joint_deflection`): the joints sit at θ + Δθ. None: rigid joints.

        Returns:
            The (4, 4) homogeneous matrix of the frame in O0.

        Raises:
            ShapeError: ``theta`` or ``deflection`` of the wrong shape.
            NonFiniteError: A NaN or inf in the inputs.
            UnknownNameError: An unknown frame name.

        Warns:
            LinearizationWarning: ``linearized`` and a deflection angle above 0.1 rad.
        """
        if joint_deflection is not None:
            theta = self.check_theta(theta) + self.check_joint_deflection(joint_deflection)
        if linearized:
            return self._linear_pose(theta, deflection, frame)
        H: NDArray[np.float64] = self._placement(theta, deflection, frame).homogeneous
        return H

    def _linear_pose(
        self, theta: ArrayLike, deflection: ArrayLike | None, frame: str | None
    ) -> NDArray[np.float64]:
        """The linearised pose of :meth:`forward_kinematics` (its arguments, checked here).

        Plain inputs (float64 arrays of the right shapes, finite: :meth:`_placement`'s
        checks, on a list: no q buffer, the same on any thread) go to the generated code as
        they are; it checks the deflection angles' bound (:data:`LINEARIZATION_WARN_ANGLE`)
        and returns None beyond it. The others go through the checks, which raise, warn, or
        return the inputs.
        """
        run = self._tip_linear if frame is None else self._linear_single(frame)
        if (
            type(theta) is _NDARRAY
            and type(deflection) is _NDARRAY
            and theta.dtype is _FLOAT64
            and deflection.dtype is _FLOAT64
            and (theta.shape, deflection.shape) == self._shapes
        ):
            values: list[float] = theta.tolist() + deflection.ravel().tolist()
            if math.isfinite(sum(values)):  # a NaN or inf makes the sum NaN or inf
                pose = run(values)
                if pose is not None:
                    return pose
        theta = self.check_theta(theta)
        deflection = self.check_deflection(deflection)
        self._warn_large(deflection)
        pose = run(theta.tolist() + deflection.ravel().tolist(), False)  # not checked: any angle
        assert pose is not None
        return pose

    @cached_attribute
    def _tip_linear(self) -> Callable[..., NDArray[np.float64] | None]:
        """:meth:`_linear_single` of the tip frame, kept at hand (not pickled)."""
        return self._linear_single(None)

    def _linear_single(self, frame: str | None) -> Callable[..., NDArray[np.float64] | None]:
        """The generated single linearised FK of a frame (:func:`~.chain.single_function`)."""
        layout = self.layout
        fid = layout.tip_frame_id if frame is None else self.frame_id(frame)
        key = ("chain", fid, True, "single")
        run: Callable[..., NDArray[np.float64] | None] = layout.memo(
            key, single_function, self.model, layout, fid, True
        )
        return run

    def _placement(
        self, theta: ArrayLike, deflection: ArrayLike | None, frame: str | None
    ) -> pin.SE3:
        """The exact pose of a frame (None: the tip's) in O0, as Pinocchio's SE3.

        Plain inputs go into the calling thread's q buffer as they are (:attr:`_plain`, or
        :meth:`_thread_buffers` in another thread): float64 arrays of the right shapes,
        finite (a NaN or inf makes the sum of the buffer NaN or inf), no continuous joint
        (the linearised FK has its own, :meth:`_linear_pose`). The others go through the
        checks, which raise or convert. The pose is this thread's Data's (valid until its next
        call); a model without a Data (:func:`~semiflex_pin.core.pinocchio_data.uses_data`)
        gives the pose of :meth:`_pose_without_data`.
        """
        if _get_ident() == self._owner:  # this thread's q buffer and Data: no lock
            plain, data = self._plain, self._data
        else:
            plain, data = self._thread_buffers()
        q = None
        if plain is not None and type(theta) is _NDARRAY and type(deflection) is _NDARRAY:
            theta_shape, deflection_shape, buffer, theta_q, deflection_q, floats = plain
            if (
                theta.dtype is _FLOAT64
                and deflection.dtype is _FLOAT64
                and theta.shape == theta_shape
                and deflection.shape == deflection_shape
            ):
                buffer[theta_q] = theta
                buffer[deflection_q] = deflection
                if math.isfinite(sum(floats)):
                    q = buffer
        if q is None:  # the checks: they raise, or return what the inputs hold
            theta = self.check_theta(theta)
            deflection = self.check_deflection(deflection)
            q = self.layout.configuration(theta, deflection)
        fid = self.layout.tip_frame_id if frame is None else self.frame_id(frame)
        if data is None:  # the owner's first call, or a model without a Data
            data = self.thread_data()
            if data is None:
                return pin.SE3(self._pose_without_data(q, theta, deflection, fid))
        model = self._fk_model
        _forward_kinematics(model, data, q)
        placement: pin.SE3 = _update_frame_placement(model, data, fid)
        return placement

    def _exact_chain(self, fid: int) -> tuple[ChainProgram | None]:
        """The exact compiled chain of frame ``fid``, in a tuple; (None,) where it has none.

        A chain with a joint the compiled chain does not take (a mimic joint on it) has none.
        """
        try:
            return (ChainProgram(self.model, self.layout, fid, False),)
        except UnsupportedJointError:
            return (None,)

    def _pose_without_data(
        self, q: NDArray[np.float64], theta: object, deflection: object, fid: int
    ) -> NDArray[np.float64]:
        """The exact pose of frame ``fid`` in O0 of a model that runs without a Data.

        Its exact compiled chain (``core.chain``, equal to
        Pinocchio's forward kinematics to round-off), or where it has none the recursion of
        :func:`~semiflex_pin.core.pinocchio_data.frame_placement` on the model in O0.
        Arguments as in :meth:`forward_kinematics` once checked: ``q`` the configuration,
        θ and ε the checked inputs where ``q`` is not plain.
        """
        layout = self.layout
        (prog,) = layout.memo(("chain", fid, "exact pose"), self._exact_chain, fid)
        if prog is None:
            return frame_placement(self._fk_model, q, fid).homogeneous.copy()
        if layout.plain_q:
            return prog.pose_scalar(q.tolist(), by_q=True)
        values = np.asarray(theta).tolist() + np.asarray(deflection).ravel().tolist()
        return prog.pose_scalar(values)

    # ------------------------------------------------------------------ deflection from load
    def set_deflection_model(self, model: DeflectionProvider | None) -> None:
        """Attach the deflection model used by :meth:`deflection` and :meth:`tip_position`.

        Args:
            model: A deflection model (a :class:`~semiflex_pin.deflection.DeflectionModel`,
                e.g. ``BeamModel``), or None to detach.

        Raises:
            InvalidOptionError: Not a deflection model (callable, with ``batch`` and
                ``jacobian``) nor None, or a model built for another arm (its ``arm`` is
                another object: a model of another arm, even of an equal one or of a copy,
                has that arm's indices, gravity and loads; a model whose ``arm`` is None,
                e.g. a plain ``CallableDeflection``, fits any arm of its shape).
        """
        if model is not None and not isinstance(model, DeflectionProvider):
            raise InvalidOptionError(
                f"deflection model must be a DeflectionModel (callable as f(theta, payload), "
                f"with batch and jacobian) or None, got {model!r}"
            )
        owner = getattr(model, "arm", None)
        if owner is not None and owner is not self:
            same = (
                " (another object with the same description)" if repr(owner) == repr(self) else ""
            )
            raise InvalidOptionError(
                f"deflection model {model!r} was built for arm {owner!r}, not for this arm "
                f"{self!r}{same}: build the model with this arm (e.g. BeamModel(arm, ...))"
            )
        self.deflection_model = model

    def attached_model(self) -> DeflectionProvider:
        """The attached deflection model, or an InvalidOptionError saying how to attach one.

        The calls below read ``self.deflection_model or self.attached_model()``: the
        attribute when a model is attached (any model object is true, or this returns
        it anyway), this call's error when none is.

        Returns:
            The model of :meth:`set_deflection_model`.

        Raises:
            InvalidOptionError: No deflection model attached.
        """
        model = self.deflection_model
        if model is None:
            raise InvalidOptionError(
                "no deflection model attached: call arm.set_deflection_model(...)"
            )
        return model

    def deflection(
        self, theta: ArrayLike, payload: float | Payload = 0.0, loads: Sequence[Wrench] = ()
    ) -> NDArray[np.float64]:
        """Deflection of every flexible link at θ under the loads, from the attached model.

        Args:
            theta: Joint angles, shape (n,) [rad].
            payload: Mass hanging at the tip frame [kg], >= 0, or a :class:`Payload`
                (a rigid body held at the tip frame).
            loads: External wrenches (:class:`Wrench`) at frames of the arm.

        Returns:
            The deflection array (m, k) [m, rad] (see :meth:`forward_kinematics`).

        Raises:
            InvalidOptionError: No deflection model attached, or one that cannot take the
                loads given.
            ShapeError: A wrong ``theta``, or a model output of the wrong shape.
            NonFiniteError: A NaN or inf in the inputs or the model output.
            ParameterError: A negative payload.
        """
        model = self.deflection_model or self.attached_model()  # attached_model: the error
        theta_shape, rows_shape = self._shapes
        if not is_plain(theta, theta_shape):  # the check's fast path, one call sooner
            theta = self.check_theta(theta)
        if loads:
            check_takes_loads(model)
            out = model(theta, payload, loads)  # type: ignore[call-arg]
        else:
            out = model(theta, payload)
        if is_plain(out, rows_shape):  # likewise for the output
            return out
        return self._checked_rows(out, model)

    def joint_deflection(
        self, theta: ArrayLike, payload: float | Payload = 0.0, loads: Sequence[Wrench] = ()
    ) -> NDArray[np.float64]:
        """Deflection Δθ of the compliant joints at θ under the loads, from the attached model.

        Δθ = K⁻¹·τ, τ the static torque that gravity, the payload and the wrenches exert
        about each joint: the joint's link side sits at θ + Δθ while its motor holds θ
        (:meth:`forward_kinematics` with ``joint_deflection=``). Zeros for a model without
        compliant joints.

        Args:
            theta: Joint angles, shape (n,) [rad].
            payload: Mass [kg] or :class:`Payload` at the tip frame.
            loads: External wrenches (:class:`Wrench`).

        Returns:
            Δθ, shape (n,) [rad, m for prismatic joints], in :attr:`joint_names` order.

        Raises:
            InvalidOptionError: No deflection model attached.
        """
        model = self.deflection_model or self.attached_model()  # attached_model: the error
        theta = self.check_theta(theta)
        joint = getattr(model, "joint_deflection", None)
        if joint is None:  # a model of the bare protocol: no compliant joints
            return np.zeros(theta.shape[0])
        out = joint(theta, payload, loads) if loads else joint(theta, payload)
        return self._checked_joints(out, model)

    def deformation(
        self, theta: ArrayLike, payload: float | Payload = 0.0, loads: Sequence[Wrench] = ()
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The links' deflection ε and the joints' Δθ at θ together, from one solve.

        The pair (:meth:`deflection`, :meth:`joint_deflection`), bit for bit.

        A model with compliant joints gives both from the same statics (one evaluation of
        the linear model, one equilibrium of the nonlinear one) through its own
        ``deformation``; a model without it is called twice.

        Args:
            theta: Joint angles, shape (n,) [rad].
            payload: Mass [kg] or :class:`Payload` at the tip frame.
            loads: External wrenches (:class:`Wrench`).

        Returns:
            (ε (m, k) [m, rad], Δθ (n,) [rad, m]): ``forward_kinematics(theta, ε,
            joint_deflection=Δθ)`` is the deformed arm (Δθ zeros without compliant joints).

        Raises:
            InvalidOptionError, ShapeError, NonFiniteError, ParameterError: As
                :meth:`deflection`.
        """
        model = self.deflection_model or self.attached_model()  # attached_model: the error
        both = getattr(model, "deformation", None)
        if both is None or not self._compliant(model):
            return self.deflection(theta, payload, loads), self.joint_deflection(
                theta, payload, loads
            )
        theta = self.check_theta(theta)
        if loads:
            check_takes_loads(model)
            eps, dtheta = both(theta, payload, loads)
        else:
            eps, dtheta = both(theta, payload)
        return self._checked_rows(eps, model), self._checked_joints(dtheta, model)

    def _compliant(self, model: DeflectionProvider) -> bool:
        """Whether ``model`` has compliant joints (a ``joint_stiffness`` that is not None).

        A model's ``joint_stiffness`` is set when it is built (a BeamModel's is): it is read
        once per attached model, and the answer kept with the model it is about in
        ``_compliance`` (a property read per call costs about 4 % of :meth:`tip_position`).
        """
        known, compliant = self._compliance
        if known is not model:
            compliant = getattr(model, "joint_stiffness", None) is not None
            self._compliance = (model, compliant)
        return compliant

    def _checked_rows(self, out: object, model: object) -> NDArray[np.float64]:
        """A deflection model's output as the (m, k) rows, or the error naming the model."""
        if is_plain(out, self._shapes[1]):  # as as_array returns it, without the message
            return out
        name = f"output of deflection model {model!r}"
        return as_array(out, self.deflection_shape, name, self._rows_text)

    def _checked_joints(self, out: object, model: object) -> NDArray[np.float64]:
        """A deflection model's joint deflection as (n,), or the error naming the model."""
        if is_plain(out, self._shapes[0]):  # as as_array returns it, without the message
            return out
        return as_array(
            out,
            self._shapes[0],
            f"joint deflection of deflection model {model!r}",
            lambda: f" [rad, m], one per joint of {self.joint_names}",
        )

    def tip_position(
        self,
        theta: ArrayLike,
        payload: float | Payload = 0.0,
        linearized: bool = False,
        loads: Sequence[Wrench] = (),
    ) -> NDArray[np.float64]:
        """Tip position in O0 with the deflections of the attached model at θ and the loads.

        The links bend by :meth:`deflection` and the compliant joints give by
        :meth:`joint_deflection` (when the model has any; both from one solve,
        :meth:`deformation`).

        Args:
            theta: Joint angles, shape (n,) [rad].
            payload: Mass [kg] or :class:`Payload` at the tip frame.
            linearized: Use the first-order deflection block (eq 19), as eq (57, 58).
            loads: External wrenches (:class:`Wrench`).

        Returns:
            (px, py, pz) [m] in O0.

        Raises:
            InvalidOptionError: No deflection model attached.
        """
        model = self.deflection_model or self.attached_model()  # attached_model: the error
        known, compliant = self._compliance  # _compliant's answer, read here without a call
        if known is not model:
            compliant = self._compliant(model)
        if compliant:
            eps, dtheta = self.deformation(theta, payload, loads)
        else:
            eps, dtheta = self.deflection(theta, payload, loads), None
        if linearized or dtheta is not None:
            pose = self.forward_kinematics(theta, eps, linearized, None, dtheta)
            return pose[:3, 3].copy()
        return self._placement(theta, eps, None).translation.copy()  # one numpy copy

    def __repr__(self) -> str:
        skipped = f", skipped={list(self.extended.skipped)}" if self.extended.skipped else ""
        return (
            f"{type(self).__name__}(joints={list(self.joint_names)}, flexible_links="
            f"{list(self.flexible_links)}{skipped}, dofs={self.dofs!r}, tip={self.tip_frame!r})"
        )
