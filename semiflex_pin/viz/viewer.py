"""Meshcat views of a flexible arm: its rigid ghost and its exaggerated deflected shape."""

from __future__ import annotations

import base64
import contextlib
import functools
import io
import math
import os
import re
import types
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import coal
import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ..exceptions import (
    InvalidOptionError,
    LinearizationWarning,
    MissingDependencyError,
    OutputError,
    ParameterError,
    ShapeError,
)
from ..files import atomic_write_text
from ..validation import as_array, check_payload

if TYPE_CHECKING:  # pragma: no cover
    from ..core import ArmModel

#: Automatic exaggeration: the largest tip displacement is shown as this fraction of the reach.
TIP_FRACTION = 0.05
#: Density of the payload sphere [kg/m³] (steel): its radius grows as mass^(1/3).
PAYLOAD_DENSITY = 7850.0
#: Colour (r, g, b, alpha) of the rigid ghost arm.
GHOST_RGBA = (0.55, 0.58, 0.62, 0.3)
#: Colours of the tip traces of the sweep animation (exact, linearised).
EXACT_TRACE_COLOR = 0xD62728
LINEARIZED_TRACE_COLOR = 0x2CA02C
#: Port meshcat's web server tries first; it takes the next free one when busy.
DEFAULT_PORT = 7000
#: Vertical field of view of meshcat's default camera [deg].
CAMERA_FOV = 75.0
#: Width over height of the view the camera is framed for (wider windows show more).
ASPECT = 4.0 / 3.0

ROOT = "semiflex"
_RIGID = f"{ROOT}/rigid"
_DEFLECTED = f"{ROOT}/deflected"
_FRAMES = f"{ROOT}/frames"
_PAYLOAD = f"{ROOT}/payload"
_GRAVITY = f"{ROOT}/gravity"
_TRACES = f"{ROOT}/traces"
_BENT = f"{ROOT}/bent"
#: Colour of the bent links drawn along the nonlinear model's centreline.
BENT_COLOR = 0x1F77B4
_CAMERA = "/Cameras/default/rotated/<object>"
_LEGEND = f"{_CAMERA}/semiflex_legend"
_FETCH = "data:application/octet-binary;base64,"
_INSTALL_HINT = "pip install meshcat (it comes with pip install semiflex_pin)"


@functools.cache
def _meshcat() -> Any:
    """The meshcat modules and Pinocchio's visualiser, imported on first use.

    Raises:
        MissingDependencyError: meshcat is not installed.
    """
    try:
        with warnings.catch_warnings():  # meshcat 0.3 imports a deprecated pyzmq module
            warnings.simplefilter("ignore", DeprecationWarning)
            import meshcat
            import meshcat.animation
            import meshcat.geometry
            import umsgpack
            from pinocchio.visualize import MeshcatVisualizer
    except ImportError as err:
        raise MissingDependencyError(
            f"the meshcat viewer needs the meshcat package ({err}): {_INSTALL_HINT}"
        ) from err

    mg = meshcat.geometry
    Geometry: Any = mg.Geometry

    class PlaneGeometry(Geometry):
        """A rectangle in the local xy plane, facing +z [m]."""

        def __init__(self, width: float, height: float) -> None:
            super().__init__()
            self.width, self.height = width, height

        def lower(self, object_data: Any) -> dict:
            return {
                "uuid": self.uuid,
                "type": "PlaneGeometry",
                "width": self.width,
                "height": self.height,
                "widthSegments": 1,
                "heightSegments": 1,
            }

    return types.SimpleNamespace(
        meshcat=meshcat,
        mg=mg,
        Animation=meshcat.animation.Animation,
        MeshcatVisualizer=MeshcatVisualizer,
        PlaneGeometry=PlaneGeometry,
        umsgpack=umsgpack,
    )


# ---------------------------------------------------------------------- input checks
def check_exaggeration(value: object) -> float | None:
    """``exaggerate`` as a float >= 0, None for automatic, or a clear error.

    Raises:
        ParameterError: Negative, non-finite or not a number.
    """
    if value is None:
        return None
    try:
        f = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        f = math.nan
    if isinstance(value, bool) or not math.isfinite(f) or f < 0.0:
        raise ParameterError(
            f"exaggerate must be a finite factor >= 0 (None: automatic), got {value!r}"
        )
    return f


def check_html_path(path: str | os.PathLike) -> Path:
    """A path where an HTML page can be written (its folder exists and is writable).

    Raises:
        OutputError: The folder is missing or read-only, or the path is a folder.
    """
    path = Path(path)
    folder = path.parent
    if path.is_dir():
        reason = "it is a folder"
    elif not folder.is_dir():
        reason = f"no folder {str(folder)!r}"
    elif not os.access(folder, os.W_OK | os.X_OK):
        reason = f"folder {str(folder)!r} is not writable"
    else:
        return path
    raise OutputError(f"cannot write the HTML page {str(path)!r}: {reason}")


def auto_exaggeration(
    tip_displacement: float, reach: float, fraction: float = TIP_FRACTION
) -> float:
    """The display factor that shows a tip displacement as about ``fraction`` of the reach.

    The factor is rounded down to 1, 2 or 5 times a power of ten, and is never below 1
    (a deflection already larger than ``fraction`` of the reach is shown to scale).

    Args:
        tip_displacement: Largest real tip displacement [m].
        reach: Reach of the arm [m].
        fraction: Wanted displayed displacement over reach.

    Returns:
        The factor (1 when there is no displacement).
    """
    if not tip_displacement > 0.0 or not reach > 0.0:
        return 1.0
    raw = fraction * reach / tip_displacement
    if raw <= 1.0:
        return 1.0
    power = 10.0 ** math.floor(math.log10(raw))
    mantissa = max(m for m in (1.0, 2.0, 5.0, 10.0) if m * power <= raw * (1 + 1e-12))
    return mantissa * power


def _sweep_grid(thetas: ArrayLike, arm: ArmModel, name: str) -> NDArray[np.float64]:
    """Joint angles of a sweep, shape (N, n) or (rows, N, n) [rad] with N >= 1, or a clear error.

    Args:
        thetas: The sweep.
        arm: The arm (n joints).
        name: Name of the argument, for the messages.

    Raises:
        ShapeError: Not numeric, not of either shape, or no configuration.
        NonFiniteError: A NaN or inf.
    """
    n = len(arm.joint_names)
    what = f" [rad], one column per joint of {arm.joint_names}"
    try:
        shape = np.shape(thetas)
    except ValueError:  # ragged
        shape = ()
    if len(shape) == 3:
        grid = as_array(thetas, shape[:2] + (n,), name, what)
    else:
        grid = as_array(thetas, (shape[0] if shape else 1, n), name, what)
    if grid.shape[-2] == 0:
        raise ShapeError(f"{name} must hold at least one configuration, got shape {shape}")
    return grid


def arm_reach(arm: ArmModel) -> float:
    """Length of the polyline base frame → joint origins → tip frame of the unbent arm [m].

    The farthest the tip can get from the base: a1 + a2 = 0.9 m for the reference arm.
    """
    model, layout = arm.model, arm.layout
    data = model.createData()
    pin.framesForwardKinematics(model, data, layout.neutral)
    tip = layout.tip_frame_id
    points = [data.oMf[layout.base_frame_id].translation]
    points += [data.oMi[j].translation for j in layout.chain(tip)]  # root → tip
    points.append(data.oMf[tip].translation)
    return float(np.linalg.norm(np.diff(np.array(points), axis=0), axis=1).sum())


def _payload_radius(mass: float) -> float:
    return (3.0 * mass / (4.0 * math.pi * PAYLOAD_DENSITY)) ** (1.0 / 3.0)


def _nice(f: float) -> str:
    return f"{f:.0f}" if f >= 1 and f == round(f) and f < 1e6 else f"{f:.3g}"


# ---------------------------------------------------------------------- scene geometry
@dataclass
class _Pose:
    """Everything drawn for one configuration: transforms by scene path, tip points."""

    transforms: dict[str, NDArray[np.float64]]
    tip_exact: NDArray[np.float64]
    tip_linearized: NDArray[np.float64]
    points: list[NDArray[np.float64]] = field(default_factory=list)
    bent: dict[str, NDArray[np.float64]] = field(default_factory=dict)


def exaggerate_centreline(
    frames: NDArray[np.float64], ideal: NDArray[np.float64], factor: float
) -> NDArray[np.float64]:
    """A link's segment frames with their departure from the straight link scaled.

    Each frame F_j (j = 0 … k) is written in the link's undeformed distal frame O_i^I,
    G_j = ideal⁻¹·F_j; the straight link would put it at s_j = (1 − j/k)·c (c the start,
    G_0's origin) with O_i^I's orientation. The shown frame keeps s_j + f·(t_j − s_j) and
    the rotation exp(f·log R_j): for the last frame, the link end, that is the deflection
    row scaled by f (planar rows exactly), as the deflected arm is drawn.

    Args:
        frames: (k + 1, 4, 4) segment frames, from ``BeamModel.shape`` (any one frame).
        ideal: (4, 4) the undeformed distal frame O_i^I in that same frame.
        factor: The display factor f.

    Returns:
        (k + 1, 4, 4) frames in O_i^I coordinates, exaggerated.
    """
    inv = np.linalg.inv(ideal)
    local = inv @ frames
    k = len(frames) - 1
    start = local[0, :3, 3]
    out = np.empty_like(local)
    for j, G in enumerate(local):
        straight = (1.0 - j / k) * start
        out[j] = np.eye(4)
        out[j, :3, 3] = straight + factor * (G[:3, 3] - straight)
        out[j, :3, :3] = pin.exp3(factor * pin.log3(G[:3, :3]))
    return out


def _section_size(section: object, fallback: float) -> tuple[float, float]:
    """Extent of a beam section along the beam's y and z [m] (a bar's height and width)."""
    for y, z in (("height", "width"), ("outer_diameter", "outer_diameter")):
        if hasattr(section, y) and hasattr(section, z):
            return float(getattr(section, y)), float(getattr(section, z))
    if hasattr(section, "diameter"):
        return float(section.diameter), float(section.diameter)
    return fallback, fallback


def segment_boxes(
    frames: NDArray[np.float64], beam_rotation: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Transforms of k unit boxes, one along each chord of the centreline frames.

    Box j runs from frame j to frame j + 1: centred on the chord's midpoint, its x axis
    along the chord and scaled to its length (a box of unit length in x), its y axis the
    beam's y (the section's height) of the two frames' mean orientation, made
    perpendicular to the chord.

    Args:
        frames: (k + 1, 4, 4) frames of the centreline, oriented as O_i^I.
        beam_rotation: (3, 3) the beam frame in O_i^I (columns x, y, z), as
            ``BeamModel.beam_rotations[i]``.

    Returns:
        (k, 4, 4) transforms.
    """
    out = np.tile(np.eye(4), (len(frames) - 1, 1, 1))
    for j in range(len(frames) - 1):
        a, b = frames[j, :3, 3], frames[j + 1, :3, 3]
        chord = b - a
        length = float(np.linalg.norm(chord))
        x = chord / length if length > 0 else frames[j, :3, :3] @ beam_rotation[:, 0]
        y = (frames[j, :3, :3] + frames[j + 1, :3, :3]) @ beam_rotation[:, 1]
        y = y - (y @ x) * x
        y /= np.linalg.norm(y)
        out[j, :3, :3] = np.column_stack([x * length, y, np.cross(x, y)])
        out[j, :3, 3] = (a + b) / 2
    return out


def _js(values: ArrayLike) -> str:
    return "[" + ",".join(f"{float(v):.9g}" for v in np.ravel(values)) + "]"


def _three(p: NDArray[np.float64]) -> list[float]:
    """A point of the model's world (z up) in three.js coordinates (y up), as meshcat draws it.

    meshcat rotates its scene by −90° about x and its camera node by +90°, so the camera's
    local coordinates and the orbit controls' target are both in this frame.
    """
    return [float(p[0]), float(p[2]), float(-p[1])]


class ArmViewer:
    """A meshcat scene with the rigid arm as a ghost and the deflected arm, exaggerated.

    Made by :meth:`semiflex_pin.FlexibleArm.show` (or :func:`show`). The meshcat
    visualiser is :attr:`viewer`; Pinocchio's two ``MeshcatVisualizer`` objects (one per
    root node, ``semiflex/rigid`` and ``semiflex/deflected``) are :attr:`rigid` and
    :attr:`deflected`. Scene coordinates are the model's world frame (z up).

    Attributes:
        arm: The arm shown.
        viewer: The ``meshcat.Visualizer`` drawn into.
        exaggeration: The display factor of the last :meth:`update` or :meth:`animate_sweep`.
        reach: Reach of the arm [m], see :func:`arm_reach`.
        sweep_gap: Largest real (unexaggerated) distance between the exact and the
            linearised tip over the last :meth:`animate_sweep` [m]; None before one.
        centrelines: With a nonlinear beam model attached (``BeamModel(...,
            nonlinear=True)``): each flexible link's centreline as drawn by the last
            :meth:`update` (or the first sample of :meth:`animate_sweep`), link name →
            (k + 1, 4, 4) frames in the scene (the model's ``shape`` with its departure
            from the straight link exaggerated, see :func:`exaggerate_centreline`); the
            link is drawn as k boxes of its section along it (``semiflex/bent/LINK/j``)
            instead of its own visuals. Empty when the links are drawn straight (linear
            model, a given deflection, or the linearised view).
        sweep: The configurations :meth:`animate_sweep` plays when it is given none,
            shape (N, n) or (rows, N, n) [rad], as the caller passed them, or None
            (``FlexibleArm.show`` passes the paper's sweep for an arm of two joints).
    """

    def __init__(
        self,
        arm: ArmModel,
        viewer: Any | None = None,
        frames: bool = True,
        open: bool = False,
        sweep: ArrayLike | None = None,
    ) -> None:
        """Load the arm's visuals twice (ghost and deflected) into a meshcat viewer.

        Args:
            arm: The flexible arm.
            viewer: A ``meshcat.Visualizer`` to share; None starts a new meshcat server on
                localhost (port 7000, or the next free one).
            frames: Show triads at each flexible link's ideal and actual frames.
            open: Open the viewer in the web browser.
            sweep: Default configurations of :meth:`animate_sweep`, shape (N, n) or
                (rows, N, n) [rad] (e.g.
                :func:`semiflex_pin.paper.sweep.paper_sweep_grid` for the reference arm).

        Raises:
            MissingDependencyError: meshcat is not installed.
            ModelLoadError: A mesh of the URDF cannot be found.
            ShapeError: A ``sweep`` of the wrong shape.
        """
        self.sweep = None if sweep is None else _sweep_grid(sweep, arm, "sweep")
        mc = _meshcat()
        self._mc = mc
        self.arm = arm
        self.reach = arm_reach(arm)
        self._owns_server = viewer is None
        if viewer is None:
            with contextlib.redirect_stdout(io.StringIO()):
                viewer = mc.meshcat.Visualizer()
        self.viewer = viewer
        self.exaggeration = 1.0
        self.centrelines: dict[str, NDArray[np.float64]] = {}
        self.sweep_gap: float | None = None
        self._frames = bool(frames)
        self._title = "semiflex_pin"
        self._camera: tuple[list[float], list[float]] | None = None
        model = arm.model
        self._base = model.frames[arm.frame_id(arm.base_frame)].placement.homogeneous
        self._tip_id = arm.frame_id(arm.tip_frame)
        self._gravity = np.asarray(model.gravity.linear, dtype=float).copy()

        virtual = {model.getJointId(n) for row in arm.deflection_names for n in row}
        moved = set()
        for j in range(1, model.njoints):
            k = j
            while k > 0 and k not in virtual:
                k = model.parents[k]
            if k > 0:
                moved.add(j)
        visual = arm.visual_model
        ghost = pin.GeometryModel()
        for obj in visual.geometryObjects:
            if obj.parentJoint in moved:
                g = obj.copy()
                g.meshColor = np.array(GHOST_RGBA)
                g.overrideMaterial = True
                if g.meshPath and not isinstance(g.geometry, coal.ShapeBase):
                    # meshcat's mesh files keep their own materials: send the triangles
                    # Pinocchio loaded (scale included) so the ghost colour applies
                    g.meshPath = ""
                ghost.addGeometryObject(g)
        self.rigid = mc.MeshcatVisualizer(model, None, ghost)
        self.deflected = mc.MeshcatVisualizer(model, None, visual)
        for viz, root in ((self.rigid, _RIGID), (self.deflected, _DEFLECTED)):
            viz.initViewer(viewer=viewer)
            viz.loadViewerModel(rootNodeName=root)
        self._rigid_data = model.createData()
        self._defl_data = model.createData()
        #: Scene nodes of each flexible link's own visuals in the deflected arm (hidden
        #: while the link is drawn bent).
        self._link_nodes = {
            link: [
                self.deflected.getViewerNodeName(obj, pin.GeometryType.VISUAL)
                for obj in visual.geometryObjects
                if model.frames[obj.parentFrame].name == link
            ]
            for link in arm.flexible_links
        }
        self._bent_drawn: int | None = None

        self._frame_names = [
            name for link in arm.flexible_links for name in (f"{link}_ideal", f"{link}_actual")
        ]
        mg = mc.mg
        for name in self._frame_names:
            viewer[f"{_FRAMES}/{name}"].set_object(mg.triad(0.07 * self.reach))
        viewer[_FRAMES].set_property("visible", self._frames)
        self._draw_gravity()
        viewer["/Background"].set_property("top_color", [1.0, 1.0, 1.0])
        viewer["/Background"].set_property("bottom_color", [0.86, 0.88, 0.91])
        viewer["/Axes"].set_property("visible", False)
        viewer["/Grid"].set_property("visible", False)
        if open:
            viewer.open()

    # ------------------------------------------------------------------ scene parts
    def _draw_gravity(self) -> None:
        mg = self._mc.mg
        L = 0.12 * self.reach
        head = 0.35 * L
        mat = mg.MeshLambertMaterial(color=0x404040)
        # meshcat cylinders lie along their local y axis: the arrow points along +y
        shaft = mg.Cylinder(L - head, radius=0.05 * L)
        cone = mg.Cylinder(head, radiusTop=0.0, radiusBottom=0.11 * L)
        self.viewer[f"{_GRAVITY}/shaft"].set_object(shaft, mat)
        self.viewer[f"{_GRAVITY}/head"].set_object(cone, mat)
        Ts = np.eye(4)
        Ts[1, 3] = (L - head) / 2
        Th = np.eye(4)
        Th[1, 3] = L - head / 2
        Th[:3, :3] = np.diag([1.0, -1.0, -1.0])  # cone tip towards +y
        self.viewer[f"{_GRAVITY}/shaft"].set_transform(Ts)
        self.viewer[f"{_GRAVITY}/head"].set_transform(Th)

    def _gravity_transform(self, tip: NDArray[np.float64], radius: float) -> NDArray[np.float64]:
        g = self._gravity
        n = np.linalg.norm(g)
        y = g / n if n > 0 else np.array([0.0, 0.0, -1.0])
        helper = np.array([1.0, 0, 0]) if abs(y[0]) < 0.9 else np.array([0, 1.0, 0])
        x = np.cross(y, helper)
        x /= np.linalg.norm(x)
        z = np.cross(x, y)
        T = np.eye(4)
        T[:3, :3] = np.column_stack([x, y, z])
        T[:3, 3] = tip + y * radius
        return T

    def _pose(
        self,
        theta: NDArray[np.float64],
        shown: NDArray[np.float64],
        linearized: bool,
        bent: tuple[dict[str, NDArray[np.float64]], NDArray[np.float64], float, NDArray[np.float64]]
        | None = None,
    ) -> _Pose:
        """Transforms of every scene node for joint angles and a displayed deflection.

        ``bent``: (segment frames per link in O0, the real deflection, the factor, the beam
        frames (m, 3, 3) of the links) of a nonlinear beam model, to draw each flexible link
        along its centreline.
        """
        arm, model = self.arm, self.arm.model
        out: dict[str, NDArray[np.float64]] = {}
        points: list[NDArray[np.float64]] = []
        zero = np.zeros_like(shown)
        for viz, data, defl in (
            (self.rigid, self._rigid_data, zero),
            (self.deflected, self._defl_data, shown),
        ):
            q = arm.configuration(theta, defl)
            pin.forwardKinematics(model, data, q)
            pin.updateFramePlacements(model, data)
            if viz is self.rigid:  # the camera frames the rigid arm: it stays put
                points += [data.oMi[j].translation.copy() for j in range(model.njoints)]
                points.append(data.oMf[self._tip_id].translation.copy())
            if viz is self.deflected and linearized:
                placements = self._linearized_joints(theta, shown)
            else:
                placements = {j: data.oMi[j].homogeneous for j in range(model.njoints)}
            for obj in viz.visual_model.geometryObjects:
                T = placements[obj.parentJoint] @ obj.placement.homogeneous
                if obj.meshPath:  # meshcat scales a mesh file itself, not a shape
                    T = T @ np.diag([*np.asarray(obj.meshScale, dtype=float), 1.0])
                out[viz.getViewerNodeName(obj, pin.GeometryType.VISUAL)] = T
        data = self._defl_data
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", LinearizationWarning)
            tip_lin = self._base @ arm.forward_kinematics(theta, shown, linearized=True)
            for name in self._frame_names:
                if linearized:
                    T = self._base @ arm.forward_kinematics(theta, shown, True, frame=name)
                else:
                    T = data.oMf[arm.frame_id(name)].homogeneous
                out[f"{_FRAMES}/{name}"] = T
        tip = data.oMf[self._tip_id].translation.copy()
        boxes: dict[str, NDArray[np.float64]] = {}
        if bent is not None:
            shapes, real, factor, rotations = bent
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", LinearizationWarning)
                for i, (link, frames) in enumerate(shapes.items()):
                    ideal = arm.forward_kinematics(theta, real, frame=f"{link}_ideal")
                    local = exaggerate_centreline(frames, ideal, factor)
                    shown_ideal = data.oMf[arm.frame_id(f"{link}_ideal")].homogeneous
                    world = shown_ideal @ local
                    for j, T in enumerate(segment_boxes(world, rotations[i])):
                        out[f"{_BENT}/{link}/{j}"] = T
                    boxes[link] = world
        return _Pose(out, tip, tip_lin[:3, 3].copy(), points, boxes)

    def _bent_model(self, deflection: ArrayLike | None, linearized: bool) -> Any | None:
        """The arm's nonlinear beam model when the view draws its centreline, else None.

        The links are drawn bent with the arm's own model (``deflection`` None) and the
        exact kinematics; a given deflection or the linearised view keeps straight links.
        """
        model = getattr(self.arm, "deflection_model", None)
        if deflection is not None or linearized or not getattr(model, "nonlinear", False):
            return None
        return model

    def _draw_bent(self, model: Any | None) -> None:
        """Create (or remove) the boxes of the bent links and hide (or show) the straight ones."""
        vis, mg = self.viewer, self._mc.mg
        segments = None if model is None else int(model.segments)
        if segments != self._bent_drawn:
            vis[_BENT].delete()
            if model is not None:
                material = mg.MeshLambertMaterial(color=BENT_COLOR)
                for link in self.arm.flexible_links:
                    h, w = _section_size(model.sections[link], 0.02 * self.reach)
                    for j in range(int(model.segments)):
                        vis[f"{_BENT}/{link}/{j}"].set_object(mg.Box([1.0, h, w]), material)
            self._bent_drawn = segments
        for nodes in self._link_nodes.values():
            for node in nodes:
                vis[node].set_property("visible", model is None)

    def _linearized_joints(
        self, theta: NDArray[np.float64], shown: NDArray[np.float64]
    ) -> dict[int, NDArray[np.float64]]:
        arm, model = self.arm, self.arm.model
        out = {}
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", LinearizationWarning)
            for j in range(model.njoints):
                T = arm.forward_kinematics(theta, shown, linearized=True, frame=model.names[j])
                out[j] = self._base @ T
        return out

    def _deflection(
        self, theta: NDArray[np.float64], payload: float, deflection: ArrayLike | None
    ) -> tuple[NDArray[np.float64], str]:
        arm = self.arm
        if deflection is not None:
            return arm.check_deflection(deflection), "given deflection"
        model = getattr(arm, "deflection_model", None)
        if model is None:
            return np.zeros(arm.deflection_shape), "no deflection model: shown rigid"
        return arm.deflection(theta, payload), f"deflection from {type(model).__name__}"

    def _tip_displacement(
        self, theta: NDArray[np.float64], deflection: NDArray[np.float64]
    ) -> float:
        arm = self.arm
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", LinearizationWarning)
            p = arm.forward_kinematics(theta, deflection)[:3, 3]
        p0 = arm.forward_kinematics(theta)[:3, 3]
        return float(np.linalg.norm(p - p0))

    def _place(self, sink: Any, pose: _Pose, payload: float) -> None:
        for path, T in pose.transforms.items():
            sink[path].set_transform(T)
        r = _payload_radius(payload)
        T = np.eye(4)
        T[:3, 3] = pose.tip_exact
        sink[_PAYLOAD].set_transform(T)
        sink[_GRAVITY].set_transform(self._gravity_transform(pose.tip_exact, r))

    def _draw_payload(self, payload: float) -> None:
        mg = self._mc.mg
        if payload > 0:
            self.viewer[_PAYLOAD].set_object(
                mg.Sphere(_payload_radius(payload)), mg.MeshLambertMaterial(color=0x8C564B)
            )
        else:
            self.viewer[_PAYLOAD].delete()

    def _view_direction(self, theta: NDArray[np.float64]) -> NDArray[np.float64]:
        """Unit vector from the scene centre towards the camera."""
        arm, model = self.arm, self.arm.model
        data = model.createData()
        q = arm.configuration(theta, None)
        J = pin.computeJointJacobians(model, data, q)
        axes = []
        for name in arm.joint_names:
            jm = model.joints[model.getJointId(name)]
            w = J[3:, jm.idx_v]
            if np.linalg.norm(w) > 1e-9:
                axes.append(w / np.linalg.norm(w))
        up = np.array([0.0, 0.0, 1.0])
        if axes and all(np.linalg.norm(np.cross(axes[0], a)) < 1e-6 for a in axes):
            # planar motion: look along the joint axes, from the side where θ turns
            # counter-clockwise, raised and turned a little to show depth
            n = axes[0]
            if abs(n @ up) > 0.95:  # a horizontal plane: look down from above, tilted
                v = np.sign(n @ up) * up + 0.25 * np.array([1.0, -1.0, 0.0])
            else:
                side = np.cross(up, n)
                v = n + 0.3 * up + 0.3 * side / np.linalg.norm(side)
        else:
            v = np.array([1.0, -1.2, 0.7])
        return v / np.linalg.norm(v)

    def _set_camera(
        self, points: NDArray[np.float64], theta: NDArray[np.float64], top: float, payload: float
    ) -> None:
        """Frame the points, leaving the top fraction ``top`` of the view to the legend.

        The margin holds a deflection shown at a few times the automatic factor, the
        payload sphere and the gravity arrow.
        """
        pad = 0.12 * self.reach + _payload_radius(payload)
        v = self._view_direction(theta)
        right = np.cross(-v, [0.0, 0.0, 1.0])
        if np.linalg.norm(right) < 1e-9:
            right = np.array([1.0, 0.0, 0.0])
        right /= np.linalg.norm(right)
        up = np.cross(right, -v)
        tan_h = math.tan(math.radians(CAMERA_FOV / 2))
        frame = np.column_stack([right, up, v])
        local = points @ frame
        lo, hi = local.min(axis=0) - pad, local.max(axis=0) + pad
        centre = frame @ ((lo + hi) / 2)
        ex, ey, ez = (hi - lo) / 2
        d = ez + max(ex / (tan_h * ASPECT), ey / (tan_h * (1.0 - top)))
        # the static page looks at the centre of the scene, shifted so the legend is free
        target = centre + up * top * d * tan_h
        self._camera = (_three(target + v * d), _three(target))
        # the live viewer's orbit target is the world origin: frame everything from there
        reach = float(np.linalg.norm(points, axis=1).max()) + pad
        position = v * reach * (0.3 + 1.0 / (tan_h * (1.0 - top)))
        self.viewer[_CAMERA].set_property("position", _three(position))

    def _draw_legend(self, lines: Sequence[str], colours: Sequence[tuple[str, int]] = ()) -> float:
        """A text panel fixed to the camera at the top of the view, rendered with matplotlib.

        Returns:
            The fraction of the view height it covers.
        """
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
        from matplotlib.patches import FancyBboxPatch

        mg = self._mc.mg
        rows = len(lines) + len(colours)
        row_in, margin, dpi = 0.22, 0.1, 200  # [in]
        h_in = row_in * rows + 2 * margin
        fig = Figure(figsize=(8.0, h_in), dpi=dpi)
        canvas = FigureCanvasAgg(fig)
        fig.patch.set_alpha(0.0)
        ax = fig.add_axes((0, 0, 1, 1))
        ax.set_axis_off()
        ax.set_ylim(h_in, 0)
        texts = []
        y = margin + row_in / 2
        for i, text in enumerate(lines):
            style = {"fontsize": 11, "weight": "bold"} if i == 0 else {"fontsize": 9}
            texts.append((0.12, ax.text(0.12, y, text, va="center", color="#111111", **style)))
            y += row_in
        for text, colour in colours:
            ax.plot([0.12, 0.5], [y, y], color=f"#{colour:06x}", linewidth=2.5)
            texts.append((0.6, ax.text(0.6, y, text, va="center", fontsize=9, color="#111111")))
            y += row_in
        renderer = canvas.get_renderer()
        w_in = max(x + t.get_window_extent(renderer).width / dpi for x, t in texts) + 0.15
        fig.set_size_inches(w_in, h_in)
        ax.set_xlim(0, w_in)
        box = FancyBboxPatch(
            (0.02, 0.02),
            w_in - 0.04,
            h_in - 0.04,
            boxstyle="round,pad=0,rounding_size=0.05",
            facecolor="white",
            edgecolor="#999999",
            alpha=0.8,
            linewidth=0.8,
        )
        ax.add_patch(box)
        buf = io.BytesIO()
        fig.savefig(buf, format="png", transparent=True)
        texture = mg.ImageTexture(mg.PngImage(buf.getvalue()))
        view = 2 * math.tan(math.radians(CAMERA_FOV / 2))  # view height at distance 1
        height = view * 0.042 * (rows + 0.8)
        width = min(height * w_in / h_in, 0.96 * view * ASPECT)
        height = width * h_in / w_in
        material = mg.MeshBasicMaterial(
            map=texture, transparent=True, depthTest=False, depthWrite=False
        )
        self.viewer[_LEGEND].set_object(mg.Mesh(self._mc.PlaneGeometry(width, height), material))
        T = np.eye(4)  # camera frame: x right, y up, looking along −z
        T[:3, 3] = [0.0, view / 2 - height / 2 - 0.01 * view, -1.0]
        self.viewer[_LEGEND].set_transform(T)
        return height / view + 0.02

    def _legend_lines(
        self, factor: float, linearized: bool, payload: float, source: str
    ) -> list[str]:
        name = self.arm.model.name or "arm"
        if factor == 0.0:
            head = f"{name}: deflection not shown (x0)"
        elif factor == 1.0:
            head = f"{name}: deflection to scale (x1)"
        else:
            head = f"{name}: deflection exaggerated x{_nice(factor)}, not to scale"
        model = "linearised model, eq 19" if linearized else "exact model"
        parts = [f"payload {payload:g} kg (sphere)" if payload > 0 else "no payload"]
        parts.append("arrow: gravity")
        if self._frames:
            parts.append("triads: ideal and actual link frames")
        return [
            head,
            f"solid: deflected arm ({model}; {source}); translucent: rigid arm",
            "; ".join(parts),
        ]

    # ------------------------------------------------------------------ public API
    def update(
        self,
        theta: ArrayLike,
        payload: float = 0.0,
        exaggerate: float | None = None,
        linearized: bool = False,
        deflection: ArrayLike | None = None,
        frames: bool | None = None,
    ) -> ArmViewer:
        """Show the arm at one configuration (and stop any sweep animation).

        Args:
            theta: Joint angles, shape (n,) in ``arm.joint_names`` order [rad].
            payload: Mass hanging at the tip frame [kg]; drawn as a steel sphere.
            exaggerate: Factor applied to every deflection parameter before display; None
                chooses it so the tip moves by about 5 % of the reach (see
                :func:`auto_exaggeration`). It is written in the scene.
            linearized: Draw the deflected arm with the first-order blocks (eq 19).
            deflection: Deflection array (m, k) [m, rad]; None takes it from the arm's
                deflection model for this payload (zero if the arm has none).
            frames: Show the ideal and actual frame triads; None keeps the current choice.

        Returns:
            This viewer.

        Raises:
            ShapeError: ``theta`` or ``deflection`` of the wrong shape.
            ParameterError: A negative or non-finite exaggeration or payload.
        """
        theta = self.arm.check_theta(theta)
        factor = check_exaggeration(exaggerate)
        payload = check_payload(payload)
        eps, source = self._deflection(theta, payload, deflection)
        if factor is None:
            factor = auto_exaggeration(self._tip_displacement(theta, eps), self.reach)
        if frames is not None:
            self._frames = bool(frames)
        bent_model = self._bent_model(deflection, bool(linearized))
        bent = None
        if bent_model is not None:
            bent = (bent_model.shape(theta, payload), eps, factor, bent_model.beam_rotations)
            source += f", links bent along its centreline ({bent_model.segments} segments)"
        pose = self._pose(theta, factor * eps, bool(linearized), bent)
        self.exaggeration = factor
        self.centrelines = pose.bent
        vis = self.viewer
        vis.set_animation(self._mc.Animation(), play=False)
        vis[_TRACES].delete()
        self._draw_bent(bent_model)
        vis[_FRAMES].set_property("visible", self._frames)
        self._draw_payload(payload)
        self._place(vis, pose, payload)
        top = self._draw_legend(self._legend_lines(factor, bool(linearized), payload, source))
        self._set_camera(np.array(pose.points), theta, top, payload)
        self._title = f"semiflex_pin: {self.arm.model.name}, deflection x{_nice(factor)}"
        return self

    def animate_sweep(
        self,
        thetas: ArrayLike | None = None,
        payload: float = 0.0,
        deflections: ArrayLike | None = None,
        exaggerate: float | None = None,
        fps: float = 8.0,
        play: bool = True,
        repetitions: int = 1000,
    ) -> ArmViewer:
        """Play a sweep of configurations as a meshcat animation, with the tip traces.

        The exact and the linearised tip positions of every sample are drawn as two lines
        (red: exact, green: linearised). Both come from the same exaggerated deflection as
        the arm, so the exact trace passes through the displayed tip; the gap between them
        grows with the square of the factor.

        Args:
            thetas: Joint angles, shape (N, n) or (rows, N, n) [rad] (rows are drawn as
                separate strokes); None: :attr:`sweep`, the viewer's default.
            payload: Mass at the tip [kg].
            deflections: Deflections, shape ``thetas.shape[:-1] + (m, k)`` [m, rad]; None
                takes them from the arm's deflection model.
            exaggerate: One factor for the whole sweep; None: automatic, from the largest
                tip displacement of the sweep.
            fps: Samples per second of the animation.
            play: Start playing when the page opens.
            repetitions: How many times the animation loops.

        Returns:
            This viewer.

        Raises:
            InvalidOptionError: No ``thetas`` and no :attr:`sweep`.
            ShapeError: ``thetas`` or ``deflections`` of the wrong shape.
            ParameterError: A negative or non-finite exaggeration or payload, or fps <= 0.
        """
        arm = self.arm
        n = len(arm.joint_names)
        if thetas is not None:
            grid = _sweep_grid(thetas, arm, "thetas")
        elif self.sweep is not None:
            grid = self.sweep
        else:
            raise InvalidOptionError(
                "no sweep to play: pass thetas=(N, n) or (rows, N, n) [rad], or give the "
                "viewer a sweep (show(..., sweep=...), ArmViewer(arm, sweep=...))"
            )
        rows = grid if grid.ndim == 3 else grid[None]
        flat = rows.reshape(-1, n)
        factor = check_exaggeration(exaggerate)
        payload = check_payload(payload)
        if not (isinstance(fps, (int, float)) and math.isfinite(fps) and fps > 0):
            raise ParameterError(f"fps must be a finite number > 0, got {fps!r}")
        m, k = arm.deflection_shape
        if deflections is not None:
            eps = as_array(deflections, grid.shape[:-1] + (m, k), "deflections", " [m, rad]")
            eps = eps.reshape(-1, m, k)
            source = "given deflection"
        elif (model := getattr(arm, "deflection_model", None)) is None:
            eps = np.zeros((len(flat), m, k))
            source = "no deflection model: shown rigid"
        else:
            eps = np.asarray(model.batch(flat, np.full(len(flat), payload)), dtype=float)
            source = f"deflection from {type(model).__name__}"
        if factor is None:
            worst = max(self._tip_displacement(t, e) for t, e in zip(flat, eps))
            factor = auto_exaggeration(worst, self.reach)
        bent_model = self._bent_model(deflections, False)
        poses = [
            self._pose(
                t,
                factor * e,
                False,
                None
                if bent_model is None
                else (bent_model.shape(t, payload), e, factor, bent_model.beam_rotations),
            )
            for t, e in zip(flat, eps)
        ]
        self.exaggeration = factor
        self.centrelines = poses[0].bent
        if bent_model is not None:
            source += f", links bent along its centreline ({bent_model.segments} segments)"

        vis, mc = self.viewer, self._mc
        mg = mc.mg
        vis[_TRACES].delete()
        self._draw_bent(bent_model)
        vis[_FRAMES].set_property("visible", self._frames)
        self._draw_payload(payload)
        self._place(vis, poses[0], payload)
        C = rows.shape[1]
        for name, colour, attr, size in (
            ("linearized", LINEARIZED_TRACE_COLOR, "tip_linearized", 0.006),
            ("exact", EXACT_TRACE_COLOR, "tip_exact", 0.012),
        ):
            pts = np.array([getattr(p, attr) for p in poses])
            pairs = [(r * C + c, r * C + c + 1) for r in range(len(rows)) for c in range(C - 1)]
            if pairs:
                seg = pts[np.array(pairs).ravel()].T.astype(np.float32)
                vis[f"{_TRACES}/{name}"].set_object(
                    mg.LineSegments(mg.PointsGeometry(seg), mg.LineBasicMaterial(color=colour))
                )
            rgb = np.array([(colour >> 16) & 255, (colour >> 8) & 255, colour & 255]) / 255
            vertex_colours = np.tile(rgb, (len(pts), 1)).T.astype(np.float32)
            vis[f"{_TRACES}/{name}_samples"].set_object(
                mg.Points(
                    mg.PointsGeometry(pts.T.astype(np.float32), color=vertex_colours),
                    mg.PointsMaterial(size=size * self.reach),
                )
            )
        anim = mc.Animation(default_framerate=fps)
        for i, pose in enumerate(poses):
            with anim.at_frame(vis, i) as frame:
                self._place(frame, pose, payload)
        vis.set_animation(anim, play=bool(play), repetitions=int(repetitions))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", LinearizationWarning)
            gap = max(
                float(
                    np.linalg.norm(
                        arm.forward_kinematics(t, e, linearized=True)[:3, 3]
                        - arm.forward_kinematics(t, e)[:3, 3]
                    )
                )
                for t, e in zip(flat, eps)
            )
        self.sweep_gap = gap
        top = self._draw_legend(
            self._legend_lines(factor, False, payload, source),
            [
                (f"tip trace, exact model (deflection x{_nice(factor)})", EXACT_TRACE_COLOR),
                (
                    f"tip trace, linearised model eq 19 (same deflection); real gap <= {gap:.2g} m",
                    LINEARIZED_TRACE_COLOR,
                ),
            ],
        )
        points = [q for p in poses for q in p.points]
        points += [p.tip_exact for p in poses] + [p.tip_linearized for p in poses]
        self._set_camera(np.array(points), flat[0], top, payload)
        self._title = f"semiflex_pin: {arm.model.name} sweep, deflection x{_nice(factor)}"
        return self

    def static_html(self) -> str:
        """The self-contained meshcat page of the scene (animation included), framed on the arm.

        The page opens offline. Its title names the exaggeration factor. meshcat's live
        viewer always orbits the world origin; the page orbits the middle of the arm.
        """
        html = self.viewer.static_html()
        html = html.replace("<title>MeshCat</title>", f"<title>{self._title}</title>", 1)
        if self._camera is None:
            return html
        position, target = self._camera
        umsgpack = self._mc.umsgpack

        def reframe(match: re.Match) -> str:
            blob = match.group(1)
            if len(blob) > 400:  # not a camera property
                return match.group(0)
            cmd = umsgpack.unpackb(base64.b64decode(blob))
            if (
                cmd.get("type") == "set_property"
                and cmd.get("path") == _CAMERA
                and cmd.get("property") == "position"
            ):
                cmd["value"] = position
                blob = base64.b64encode(umsgpack.packb(cmd)).decode("ascii")
            return f"{_FETCH}{blob}"

        html = re.sub(re.escape(_FETCH) + r"([A-Za-z0-9+/=]*)", reframe, html)
        # the commands run asynchronously; the orbit target is not one of them
        script = f"<script>viewer.controls.target.set({_js(target)[1:-1]});</script>"
        marker = '<script id="embedded-json"></script>'
        return html.replace(marker, script + marker, 1)

    def save_html(self, path: str | os.PathLike) -> Path:
        """Write :meth:`static_html` to a file, atomically.

        Args:
            path: File to write.

        Returns:
            The path written.

        Raises:
            OutputError: The file cannot be written.
        """
        path = check_html_path(path)
        return atomic_write_text(path, self.static_html(), what="the HTML page ")

    def url(self) -> str:
        """The web address of the live viewer (meshcat's server on localhost)."""
        return str(self.viewer.url())

    def close(self) -> None:
        """Stop the meshcat server if this viewer started it."""
        if self._owns_server:
            proc = getattr(self.viewer.window, "server_proc", None)
            if proc is not None and proc.poll() is None:
                proc.kill()
                proc.wait()

    def __repr__(self) -> str:
        return f"ArmViewer({self.arm.model.name!r}, exaggeration={self.exaggeration:g})"


def show(
    arm: ArmModel,
    theta: ArrayLike,
    payload: float = 0.0,
    exaggerate: float | None = None,
    linearized: bool = False,
    deflection: ArrayLike | None = None,
    frames: bool = True,
    viewer: Any | None = None,
    open: bool = False,
    sweep: ArrayLike | None = None,
) -> ArmViewer:
    """Show the rigid arm as a ghost and the deflected arm, exaggerated, in meshcat.

    See :meth:`ArmViewer.update` for the arguments; ``viewer``, ``open`` and ``sweep`` (the
    default configurations of :meth:`ArmViewer.animate_sweep`) as in :class:`ArmViewer`.
    The inputs are checked before a meshcat server is started.
    """
    arm.check_theta(theta)
    check_exaggeration(exaggerate)
    check_payload(payload)
    if deflection is not None:
        arm.check_deflection(deflection)
    grid = None if sweep is None else _sweep_grid(sweep, arm, "sweep")
    v = ArmViewer(arm, viewer=viewer, frames=frames, open=open, sweep=grid)
    return v.update(theta, payload, exaggerate, linearized, deflection)
