"""The meshcat scene of an arm: its visuals twice (rigid ghost, deflected), triads, payload.

:class:`ArmScene` loads the arm into a meshcat viewer and draws one pose: every node's
transform for joint angles and a displayed deflection (:meth:`ArmScene.pose`), the bent
links as segment boxes, tip traces, the legend and the camera; it writes the static page.
:class:`~.viewer.ArmViewer` builds the views and animations from these parts.
"""

from __future__ import annotations

import base64
import contextlib
import io
import os
import re
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import coal
import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ..core import placements
from ..dynamics import Modes
from ..exceptions import LinearizationWarning
from ..files import atomic_write_text
from .animation import Frames
from .scene import (
    Pose,
    arm_reach,
    check_html_path,
    exaggerate_centreline,
    frame_camera,
    js_array,
    legend_panel,
    meshcat_modules,
    nice,
    payload_radius,
    section_size,
    segment_boxes,
    sweep_grid,
    view_direction,
)

if TYPE_CHECKING:  # pragma: no cover
    from ..core import ArmModel, Payload, Wrench

__all__ = ["ArmScene"]

#: Colour (r, g, b, alpha) of the rigid ghost arm.
GHOST_RGBA = (0.55, 0.58, 0.62, 0.3)
#: Colours of the tip traces of the sweep animation (exact, linearised).
EXACT_TRACE_COLOR = 0xD62728
LINEARIZED_TRACE_COLOR = 0x2CA02C
#: Port meshcat's web server tries first; it takes the next free one when busy.
DEFAULT_PORT = 7000

ROOT = "semiflex"
RIGID_NODE = f"{ROOT}/rigid"
DEFLECTED_NODE = f"{ROOT}/deflected"
FRAMES_NODE = f"{ROOT}/frames"
PAYLOAD_NODE = f"{ROOT}/payload"
GRAVITY_NODE = f"{ROOT}/gravity"
TRACES_NODE = f"{ROOT}/traces"
BENT_NODE = f"{ROOT}/bent"
#: Colour of the bent links drawn along the nonlinear model's centreline.
BENT_COLOR = 0x1F77B4
CAMERA_NODE = "/Cameras/default/rotated/<object>"
LEGEND_NODE = f"{CAMERA_NODE}/semiflex_legend"
FETCH_PREFIX = "data:application/octet-binary;base64,"


def model_source(model: object, joints: NDArray[np.float64]) -> str:
    """What a view's deflection comes from: the arm's model (and its compliant joints)."""
    source = f"deflection from {type(model).__name__}"
    if joints.any():
        source += ", compliant joints at theta + dtheta"
    return source


def _moved_joints(arm: ArmModel) -> set[int]:
    """The joints of the arm's model that a deflection moves (at or below a virtual joint)."""
    model = arm.model
    virtual = {model.getJointId(n) for row in arm.deflection_names for n in row}
    moved = set()
    for j in range(1, model.njoints):
        k = j
        while k > 0 and k not in virtual:
            k = model.parents[k]
        if k > 0:
            moved.add(j)
    return moved


def _ghost_model(visual: pin.GeometryModel, moved: set[int]) -> pin.GeometryModel:
    """The ghost of the rigid arm: the visuals on ``moved`` joints, in the ghost colour."""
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
    return ghost


class ArmScene:
    """The drawing parts of :class:`~semiflex_pin.viz.ArmViewer` (see there).

    Attributes:
        arm: The arm shown.
        viewer: The ``meshcat.Visualizer`` drawn into.
        mc: The meshcat modules (:func:`~.scene.meshcat_modules`).
        rigid, deflected: Pinocchio's ``MeshcatVisualizer`` of the ghost and the
            deflected arm.
        base: (4, 4) the arm's base frame O0 in the model's world frame.
        show_frames: Whether the ideal and actual frame triads are shown.
        title: Title of the static page.
        camera: Camera position and orbit target of the static page (three.js
            coordinates), None before a view.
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
        self.sweep = None if sweep is None else sweep_grid(sweep, arm, "sweep")
        mc = meshcat_modules()
        self.mc = mc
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
        self.modes: Modes | None = None
        self.frames: Frames | None = None
        self.show_frames = bool(frames)
        self.title = "semiflex_pin"
        self.camera: tuple[list[float], list[float]] | None = None
        model = arm.model
        self.base = model.frames[arm.frame_id(arm.base_frame)].placement.homogeneous
        self._tip_id = arm.frame_id(arm.tip_frame)
        self._gravity = np.asarray(model.gravity.linear, dtype=float).copy()

        visual = arm.visual_model
        ghost = _ghost_model(visual, _moved_joints(arm))
        # the visualisers only load and name the scene's nodes (the transforms come from
        # the arm's placements): they share the arm's Data instead of one each (33 B·nv³;
        # a model without one gives them the empty model's)
        unused = arm.thread_data() or pin.Data(pin.Model())
        self.rigid = mc.MeshcatVisualizer(model, None, ghost, data=unused)
        self.deflected = mc.MeshcatVisualizer(model, None, visual, data=unused)
        for viz, root in ((self.rigid, RIGID_NODE), (self.deflected, DEFLECTED_NODE)):
            viz.initViewer(viewer=viewer)
            viz.loadViewerModel(rootNodeName=root)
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
        #: (segments, sections) of the bent links' boxes drawn, None before any: the
        #: sections object itself is kept (compared with ``is``; an id could be reused).
        self._bent_drawn: tuple[int | None, Any] | None = None

        self._frame_names = [
            name for link in arm.flexible_links for name in (f"{link}_ideal", f"{link}_actual")
        ]
        self._draw_fixed_parts()
        if open:
            viewer.open()

    def _draw_fixed_parts(self) -> None:
        """The frame triads, the gravity arrow and the background of the scene."""
        viewer, mg = self.viewer, self.mc.mg
        for name in self._frame_names:
            viewer[f"{FRAMES_NODE}/{name}"].set_object(mg.triad(0.07 * self.reach))
        viewer[FRAMES_NODE].set_property("visible", self.show_frames)
        self._draw_gravity()
        viewer["/Background"].set_property("top_color", [1.0, 1.0, 1.0])
        viewer["/Background"].set_property("bottom_color", [0.86, 0.88, 0.91])
        viewer["/Axes"].set_property("visible", False)
        viewer["/Grid"].set_property("visible", False)

    # ------------------------------------------------------------------ scene parts
    def _draw_gravity(self) -> None:
        mg = self.mc.mg
        L = 0.12 * self.reach
        head = 0.35 * L
        mat = mg.MeshLambertMaterial(color=0x404040)
        # meshcat cylinders lie along their local y axis: the arrow points along +y
        shaft = mg.Cylinder(L - head, radius=0.05 * L)
        cone = mg.Cylinder(head, radiusTop=0.0, radiusBottom=0.11 * L)
        self.viewer[f"{GRAVITY_NODE}/shaft"].set_object(shaft, mat)
        self.viewer[f"{GRAVITY_NODE}/head"].set_object(cone, mat)
        Ts = np.eye(4)
        Ts[1, 3] = (L - head) / 2
        Th = np.eye(4)
        Th[1, 3] = L - head / 2
        Th[:3, :3] = np.diag([1.0, -1.0, -1.0])  # cone tip towards +y
        self.viewer[f"{GRAVITY_NODE}/shaft"].set_transform(Ts)
        self.viewer[f"{GRAVITY_NODE}/head"].set_transform(Th)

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

    def pose(
        self,
        theta: NDArray[np.float64],
        shown: NDArray[np.float64],
        linearized: bool,
        bent: tuple[dict[str, NDArray[np.float64]], NDArray[np.float64], float, NDArray[np.float64]]
        | None = None,
        joints: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None,
    ) -> Pose:
        """Transforms of every scene node for joint angles and a displayed deflection.

        ``bent``: (segment frames per link in O0, the real deflection, the factor, the beam
        frames (m, 3, 3) of the links) of a nonlinear beam model, to draw each flexible link
        along its centreline. ``joints``: (the real joint deflection Δθ, the displayed
        one) of compliant joints [rad, m]: the deflected arm is drawn at θ + the displayed
        Δθ; None: rigid joints.
        """
        arm, model = self.arm, self.arm.model
        out: dict[str, NDArray[np.float64]] = {}
        points: list[NDArray[np.float64]] = []
        zero = np.zeros_like(shown)
        real_theta = theta if joints is None else theta + joints[0]
        rigid_theta, theta = theta, (theta if joints is None else theta + joints[1])
        for viz, defl, angles in ((self.rigid, zero, rigid_theta), (self.deflected, shown, theta)):
            data = placements(model, arm.configuration(angles, defl), arm.thread_data())
            if viz is self.rigid:  # the camera frames the rigid arm: it stays put
                points += [data.oMi[j].translation.copy() for j in range(model.njoints)]
                points.append(data.oMf[self._tip_id].translation.copy())
            if viz is self.deflected and linearized:
                joint_poses = self._linearized_joints(theta, shown)
            else:
                joint_poses = {j: data.oMi[j].homogeneous for j in range(model.njoints)}
            for obj in viz.visual_model.geometryObjects:
                T = joint_poses[obj.parentJoint] @ obj.placement.homogeneous
                if obj.meshPath:  # meshcat scales a mesh file itself, not a shape
                    T = T @ np.diag([*np.asarray(obj.meshScale, dtype=float), 1.0])
                out[viz.getViewerNodeName(obj, pin.GeometryType.VISUAL)] = T
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", LinearizationWarning)
            tip_lin = self.base @ arm.forward_kinematics(theta, shown, linearized=True)
            for name in self._frame_names:
                if linearized:
                    T = self.base @ arm.forward_kinematics(theta, shown, True, frame=name)
                else:
                    T = data.oMf[arm.frame_id(name)].homogeneous
                out[f"{FRAMES_NODE}/{name}"] = T
        tip = data.oMf[self._tip_id].translation.copy()
        boxes: dict[str, NDArray[np.float64]] = {}
        if bent is not None:
            shapes, real, factor, rotations = bent
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", LinearizationWarning)
                for i, (link, frames) in enumerate(shapes.items()):
                    ideal = arm.forward_kinematics(real_theta, real, frame=f"{link}_ideal")
                    local = exaggerate_centreline(frames, ideal, factor)
                    shown_ideal = data.oMf[arm.frame_id(f"{link}_ideal")].homogeneous
                    world = shown_ideal @ local
                    for j, T in enumerate(segment_boxes(world, rotations[i])):
                        out[f"{BENT_NODE}/{link}/{j}"] = T
                    boxes[link] = world
        return Pose(out, tip, tip_lin[:3, 3].copy(), points, boxes)

    def bent_model(self, deflection: ArrayLike | None, linearized: bool) -> Any | None:
        """The arm's nonlinear beam model when the view draws its centreline, else None.

        The links are drawn bent with the arm's own model (``deflection`` None) and the
        exact kinematics; a given deflection or the linearised view keeps straight links.
        """
        model = getattr(self.arm, "deflection_model", None)
        if deflection is not None or linearized or not getattr(model, "nonlinear", False):
            return None
        return model

    def draw_bent(self, segments: int | None, sections: Any = None) -> None:
        """Create (or remove) the boxes of the bent links and hide (or show) the straight ones.

        Args:
            segments: Segments per link (k boxes each); None: straight links, no boxes.
            sections: Link name → beam section (its size sets the boxes').
        """
        vis, mg = self.viewer, self.mc.mg
        drawn = self._bent_drawn
        if drawn is None or drawn[0] != segments or drawn[1] is not sections:
            vis[BENT_NODE].delete()
            if segments is not None:
                material = mg.MeshLambertMaterial(color=BENT_COLOR)
                for link in self.arm.flexible_links:
                    h, w = section_size(sections[link], 0.02 * self.reach)
                    for j in range(segments):
                        vis[f"{BENT_NODE}/{link}/{j}"].set_object(mg.Box([1.0, h, w]), material)
            self._bent_drawn = (segments, sections)
        for nodes in self._link_nodes.values():
            for node in nodes:
                vis[node].set_property("visible", segments is None)

    def draw_pose(self, segments: int | None, sections: Any, payload: float, pose: Pose) -> None:
        """Draw a pose in the scene: no traces, the bent links' boxes, the triads, the payload.

        Args:
            segments: Segments per link of the bent links (None: straight), see
                :meth:`draw_bent`.
            sections: Link name → beam section of the bent links.
            payload: Mass at the tip [kg] (its sphere).
            pose: The pose placed (:meth:`pose`).
        """
        vis = self.viewer
        vis[TRACES_NODE].delete()
        self.draw_bent(segments, sections)
        vis[FRAMES_NODE].set_property("visible", self.show_frames)
        self.draw_payload(payload)
        self.place(vis, pose, payload)

    def set_animation(
        self, poses: Sequence[Pose], payload: float, fps: float, play: bool, repetitions: int
    ) -> None:
        """Make the poses, one per frame, the scene's animation.

        Args:
            poses: The pose of each frame (:meth:`pose`).
            payload: Mass at the tip [kg].
            fps: Frames per second.
            play: Start playing when the page opens.
            repetitions: How many times the animation loops.
        """
        vis = self.viewer
        anim = self.mc.Animation(default_framerate=fps)
        for i, pose in enumerate(poses):
            with anim.at_frame(vis, i) as frame:
                self.place(frame, pose, payload, animated=True)
        vis.set_animation(anim, play=bool(play), repetitions=int(repetitions))

    @staticmethod
    def bent_of(model: Any | None) -> tuple[int | None, Any]:
        """(segments, sections) of :meth:`draw_bent` for a nonlinear beam model or None."""
        return (None, None) if model is None else (int(model.segments), model.sections)

    def _linearized_joints(
        self, theta: NDArray[np.float64], shown: NDArray[np.float64]
    ) -> dict[int, NDArray[np.float64]]:
        arm, model = self.arm, self.arm.model
        out = {}
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", LinearizationWarning)
            for j in range(model.njoints):
                T = arm.forward_kinematics(theta, shown, linearized=True, frame=model.names[j])
                out[j] = self.base @ T
        return out

    def deflection_of(
        self,
        theta: NDArray[np.float64],
        payload: float | Payload,
        deflection: ArrayLike | None,
        loads: Sequence[Wrench] = (),
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], str]:
        """The deflection to show (given, from the arm's model, or zero) and what it is.

        Returns:
            The links' deflection (m, k), the joints' Δθ (n,) (zeros unless the arm's
            model has compliant joints and no deflection is given), and its source.
        """
        arm = self.arm
        zero = np.zeros(len(arm.joint_names))
        if deflection is not None:
            return arm.check_deflection(deflection), zero, "given deflection"
        model = getattr(arm, "deflection_model", None)
        if model is None:
            return np.zeros(arm.deflection_shape), zero, "no deflection model: shown rigid"
        eps = arm.deflection(theta, payload, loads)
        joints = arm.joint_deflection(theta, payload, loads)
        return eps, joints, model_source(model, joints)

    def tip_displacement(
        self,
        theta: NDArray[np.float64],
        deflection: NDArray[np.float64],
        joints: NDArray[np.float64] | None = None,
    ) -> float:
        """Distance of the exact deflected tip (joints at θ + Δθ) from the rigid tip [m]."""
        arm = self.arm
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", LinearizationWarning)
            p = arm.forward_kinematics(theta if joints is None else theta + joints, deflection)[
                :3, 3
            ]
        p0 = arm.forward_kinematics(theta)[:3, 3]
        return float(np.linalg.norm(p - p0))

    def draw_trace(self, name: str, colour: int, strokes: NDArray[np.float64], size: float) -> None:
        """A tip trace: strokes (rows, C, 3) of points as lines, and each point as a dot.

        Args:
            name: Scene node under ``semiflex/traces``.
            colour: 0xRRGGBB.
            strokes: Points of each stroke [m] in the scene (no line between strokes).
            size: Dot size, a fraction of the reach.
        """
        mg = self.mc.mg
        rows, C = strokes.shape[:2]
        pts = strokes.reshape(-1, 3)
        pairs = [(r * C + c, r * C + c + 1) for r in range(rows) for c in range(C - 1)]
        if pairs:
            seg = pts[np.array(pairs).ravel()].T.astype(np.float32)
            self.viewer[f"{TRACES_NODE}/{name}"].set_object(
                mg.LineSegments(mg.PointsGeometry(seg), mg.LineBasicMaterial(color=colour))
            )
        rgb = np.array([(colour >> 16) & 255, (colour >> 8) & 255, colour & 255]) / 255
        vertex_colours = np.tile(rgb, (len(pts), 1)).T.astype(np.float32)
        self.viewer[f"{TRACES_NODE}/{name}_samples"].set_object(
            mg.Points(
                mg.PointsGeometry(pts.T.astype(np.float32), color=vertex_colours),
                mg.PointsMaterial(size=size * self.reach),
            )
        )

    def place(self, sink: Any, pose: Pose, payload: float, animated: bool = False) -> None:
        """Set every node's transform of a pose, in the scene or in an animation frame.

        An animation key holds a position and a quaternion, no scale: a scaled transform
        (a segment box, a mesh's scale) goes as its rotation plus a ``scale`` key.
        """
        for path, T in pose.transforms.items():
            if animated:
                scale = np.linalg.norm(T[:3, :3], axis=0)
                if np.abs(scale - 1.0).max() > 1e-9:
                    R = T.copy()
                    R[:3, :3] /= scale
                    sink[path].set_transform(R)
                    sink[path].set_property("scale", "vector3", scale.tolist())
                    continue
            sink[path].set_transform(T)
        r = payload_radius(payload)
        T = np.eye(4)
        T[:3, 3] = pose.tip_exact
        sink[PAYLOAD_NODE].set_transform(T)
        sink[GRAVITY_NODE].set_transform(self._gravity_transform(pose.tip_exact, r))

    def draw_payload(self, payload: float) -> None:
        """The payload's steel sphere (none for 0 kg)."""
        mg = self.mc.mg
        if payload > 0:
            self.viewer[PAYLOAD_NODE].set_object(
                mg.Sphere(payload_radius(payload)), mg.MeshLambertMaterial(color=0x8C564B)
            )
        else:
            self.viewer[PAYLOAD_NODE].delete()

    def frame_view(
        self, points: NDArray[np.float64], theta: NDArray[np.float64], top: float, payload: float
    ) -> None:
        """Frame the points, leaving the top fraction ``top`` of the view to the legend.

        The margin holds a deflection shown at a few times the automatic factor, the
        payload sphere and the gravity arrow.
        """
        pad = 0.12 * self.reach + payload_radius(payload)
        position, target, live = frame_camera(points, view_direction(self.arm, theta), top, pad)
        self.camera = (position, target)
        self.viewer[CAMERA_NODE].set_property("position", live)

    def draw_legend(self, lines: Sequence[str], colours: Sequence[tuple[str, int]] = ()) -> float:
        """The legend panel fixed to the camera at the top of the view (:func:`legend_panel`).

        Returns:
            The fraction of the view height it covers.
        """
        mesh, T, fraction = legend_panel(self.mc, lines, colours)
        self.viewer[LEGEND_NODE].set_object(mesh)
        self.viewer[LEGEND_NODE].set_transform(T)
        return fraction

    def legend_lines(
        self, factor: float, linearized: bool, payload: float, source: str
    ) -> list[str]:
        """The legend of a static view or sweep: factor, model, payload, what is drawn."""
        name = self.arm.model.name or "arm"
        if factor == 0.0:
            head = f"{name}: deflection not shown (x0)"
        elif factor == 1.0:
            head = f"{name}: deflection to scale (x1)"
        else:
            head = f"{name}: deflection exaggerated x{nice(factor)}, not to scale"
        model = "linearised model, eq 19" if linearized else "exact model"
        parts = [f"payload {payload:g} kg (sphere)" if payload > 0 else "no payload"]
        parts.append("arrow: gravity")
        if self.show_frames:
            parts.append("triads: ideal and actual link frames")
        return [
            head,
            f"solid: deflected arm ({model}; {source}); translucent: rigid arm",
            "; ".join(parts),
        ]

    def static_html(self) -> str:
        """The self-contained meshcat page of the scene (animation included), framed on the arm.

        The page opens offline. Its title names the exaggeration factor. meshcat's live
        viewer always orbits the world origin; the page orbits the middle of the arm.
        """
        html = self.viewer.static_html()
        html = html.replace("<title>MeshCat</title>", f"<title>{self.title}</title>", 1)
        if self.camera is None:
            return html
        position, target = self.camera
        umsgpack = self.mc.umsgpack

        def reframe(match: re.Match) -> str:
            blob = match.group(1)
            if len(blob) > 400:  # not a camera property
                return match.group(0)
            cmd = umsgpack.unpackb(base64.b64decode(blob))
            if (
                cmd.get("type") == "set_property"
                and cmd.get("path") == CAMERA_NODE
                and cmd.get("property") == "position"
            ):
                cmd["value"] = position
                blob = base64.b64encode(umsgpack.packb(cmd)).decode("ascii")
            return f"{FETCH_PREFIX}{blob}"

        html = re.sub(re.escape(FETCH_PREFIX) + r"([A-Za-z0-9+/=]*)", reframe, html)
        # the commands run asynchronously; the orbit target is not one of them
        script = f"<script>viewer.controls.target.set({js_array(target)[1:-1]});</script>"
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
