"""Tests of semiflex_pin.viz: the meshcat scene, its errors, ``semiflex view``, and a browser."""

from __future__ import annotations

import math
import os
import re
import shutil
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import pytest
from helpers import REFERENCE_URDF, assert_close, raises_exactly, ur5_arm
from helpers import page_commands as scene

import semiflex_pin as sf
from semiflex_pin.cli import SAMPLE_DEFLECTION, main
from semiflex_pin.paper.rig import ReferenceRig
from semiflex_pin.paper.sweep import paper_sweep_grid
from semiflex_pin.viz import drawing
from semiflex_pin.viz import scene as viz_scene
from semiflex_pin.viz import viewer as viz

umsgpack = pytest.importorskip("umsgpack")

THETA = np.radians([20.0, 30.0])
EPS = np.array(SAMPLE_DEFLECTION)
FETCH = re.compile(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]*)")
CHROMIUM_FLAGS = (
    "--headless --no-sandbox --disable-gpu --use-gl=swiftshader --enable-unsafe-swiftshader "
    "--disable-quic --no-first-run --disable-background-networking --disable-component-update "
    "--disable-sync"
).split()


# ---------------------------------------------------------------------- helpers
def transform(cmds, path: str) -> np.ndarray:
    (cmd,) = cmds[("set_transform", "/meshcat/" + path)]
    return np.asarray(cmd["matrix"], dtype=float).reshape(4, 4).T


def world(arm: sf.FlexibleArm, T: np.ndarray) -> np.ndarray:
    """A pose in O0 expressed in the model's world frame (what the viewer draws in)."""
    base = arm.model.frames[arm.frame_id(arm.base_frame)].placement.homogeneous
    return base @ T


def geometry(arm: sf.FlexibleArm, name: str):
    gm = arm.visual_model
    return gm.geometryObjects[gm.getGeometryId(name)]


def expected_mesh_pose(arm, theta, deflection, name, linearized=False) -> np.ndarray:
    obj = geometry(arm, name)
    joint = arm.model.names[obj.parentJoint]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", sf.LinearizationWarning)
        T = arm.forward_kinematics(theta, deflection, linearized=linearized, frame=joint)
    return world(arm, T) @ obj.placement.homogeneous


@pytest.fixture(scope="module")
def view(arm):
    """One viewer (one meshcat server) of the reference arm for the module, the paper's sweep."""
    v = viz.ArmViewer(arm, sweep=paper_sweep_grid())
    yield v
    v.close()


@pytest.fixture
def no_meshcat(monkeypatch):
    """meshcat made unimportable (and the lazy import forgotten before and after)."""
    viz_scene.meshcat_modules.cache_clear()
    monkeypatch.setitem(sys.modules, "meshcat", None)
    try:
        import meshcat  # noqa: F401
    except ImportError as err:
        reason = str(err)
    yield (
        f"the meshcat viewer needs the meshcat package ({reason}): "
        "pip install meshcat (it comes with pip install semiflex_pin)"
    )
    monkeypatch.undo()
    viz_scene.meshcat_modules.cache_clear()


# ---------------------------------------------------------------------- lazy import
def test_importing_the_package_does_not_import_meshcat():
    code = (
        "import sys, semiflex_pin, semiflex_pin.cli\n"
        "arm = semiflex_pin.load_reference_arm()\n"
        "arm.forward_kinematics([0.1, 0.2], arm.deflection([0.1, 0.2], 1.0))\n"
        "semiflex_pin.cli.build_parser()\n"
        "print(sorted(m for m in sys.modules if m.split('.')[0] in "
        "('meshcat', 'umsgpack', 'zmq', 'tornado') or 'meshcat' in m))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_missing_meshcat_says_how_to_install(no_meshcat, arm, tmp_path, capsys):
    with raises_exactly(sf.MissingDependencyError, no_meshcat):
        arm.show(THETA)
    assert main(["view", "--html", str(tmp_path / "a.html")]) == 2
    assert capsys.readouterr().err == f"semiflex: error: {no_meshcat}\n"
    assert not (tmp_path / "a.html").exists()


# ---------------------------------------------------------------------- bad input
@pytest.mark.parametrize("value", [-1.0, -1e-9, math.nan, math.inf, -math.inf, "big", True])
def test_bad_exaggeration(arm, view, value):
    msg = f"exaggerate must be a finite factor >= 0 (None: automatic), got {value!r}"
    with raises_exactly(sf.ParameterError, msg):
        arm.show(THETA, exaggerate=value)
    with raises_exactly(sf.ParameterError, msg):
        view.update(THETA, exaggerate=value)
    with raises_exactly(sf.ParameterError, msg):
        view.animate_sweep(exaggerate=value)


def test_bad_theta_payload_and_deflection(arm, view):
    msg = "theta must have shape (2,) [rad], one per joint of ('joint1', 'joint2'), got shape (1,)"
    with raises_exactly(sf.ShapeError, msg):
        arm.show([0.1])
    with raises_exactly(sf.ShapeError, msg):
        view.update([0.1])
    with raises_exactly(sf.ParameterError, "payload must be >= 0 kg, got -1.0"):
        arm.show(THETA, payload=-1.0)
    with raises_exactly(
        sf.ShapeError,
        "deflection must have shape (2, 3) (rows (dx, dy, dphi) [m, rad] for links "
        "('link1', 'link2')), got shape (3,)",
    ):
        view.update(THETA, deflection=[0.0, 0.0, 0.0])


def test_bad_sweep_shapes(view):
    with raises_exactly(
        sf.ShapeError,
        "thetas must have shape (4, 2) [rad], one column per joint of ('joint1', 'joint2'), "
        "got shape (4, 3)",
    ):
        view.animate_sweep(np.zeros((4, 3)))
    with raises_exactly(
        sf.ShapeError, "deflections must have shape (4, 2, 3) [m, rad], got shape (2, 3)"
    ):
        view.animate_sweep(np.zeros((4, 2)), deflections=EPS)
    with raises_exactly(sf.ParameterError, "fps must be a finite number > 0, got 0"):
        view.animate_sweep(np.zeros((4, 2)), fps=0)


def test_unwritable_html_path(view, tmp_path, capsys):
    missing = tmp_path / "missing" / "a.html"
    msg = f"cannot write the HTML page {str(missing)!r}: no folder {str(missing.parent)!r}"
    with raises_exactly(sf.OutputError, msg):
        view.save_html(missing)
    with raises_exactly(
        sf.OutputError, f"cannot write the HTML page {str(tmp_path)!r}: it is a folder"
    ):
        view.save_html(tmp_path)
    assert main(["view", "--html", str(missing)]) == 2
    assert capsys.readouterr().err == f"semiflex: error: {msg}\n"
    assert list(tmp_path.iterdir()) == []


# ---------------------------------------------------------------------- exaggeration


# ---------------------------------------------------------------------- the scene
def test_two_arms_frames_payload_gravity(arm, view):
    f = 120.0
    v = view.update(THETA, payload=1.0, exaggerate=f, deflection=EPS, frames=True)
    assert v is view and view.exaggeration == f
    html = view.static_html()
    assert "<title>semiflex_pin: semiflex_2dof, deflection x120</title>" in html
    cmds = scene(html)
    ghost = [p for t, p in cmds if t == "set_object" and "/semiflex/rigid/visuals/" in p]
    solid = [p for t, p in cmds if t == "set_object" and "/semiflex/deflected/visuals/" in p]
    # the ghost holds what a deflection moves: link2 (link1 hangs from joint1, not a block)
    assert [p.rsplit("/", 1)[1] for p in ghost] == ["link2_0"]
    assert sorted(p.rsplit("/", 1)[1] for p in solid) == ["base_link_0", "link1_0", "link2_0"]
    (g,) = cmds[("set_object", ghost[0])]
    (material,) = g["object"]["materials"]
    assert material["transparent"] and material["opacity"] == pytest.approx(0.3)
    # every deflection parameter scaled by the factor; the ghost is the rigid arm
    for name in ("link1_0", "link2_0"):
        assert_close(
            transform(cmds, f"semiflex/deflected/visuals/{name}"),
            expected_mesh_pose(arm, THETA, f * EPS, name),
            atol=2e-6,
        )
    assert_close(
        transform(cmds, "semiflex/rigid/visuals/link2_0"),
        expected_mesh_pose(arm, THETA, None, "link2_0"),
        atol=2e-6,
    )
    for frame in ("link1_ideal", "link1_actual", "link2_ideal", "link2_actual"):
        assert_close(
            transform(cmds, f"semiflex/frames/{frame}"),
            world(arm, arm.forward_kinematics(THETA, f * EPS, frame=frame)),
            atol=2e-6,
        )
    tip = world(arm, arm.forward_kinematics(THETA, f * EPS))[:3, 3]
    assert_close(transform(cmds, "semiflex/payload")[:3, 3], tip, atol=2e-6)
    (sphere,) = cmds[("set_object", "/meshcat/semiflex/payload")]
    radius = sphere["object"]["geometries"][0]["radius"]
    assert radius == pytest.approx((3 / (4 * math.pi * viz.PAYLOAD_DENSITY)) ** (1 / 3))
    G = transform(cmds, "semiflex/gravity")  # the arrow points along its local +y
    assert_close(G[:3, 1], [0.0, 0.0, -1.0], atol=1e-6)
    assert_close(G[:3, 3], tip + [0.0, 0.0, -radius], atol=2e-6)
    assert cmds[("set_property", "/meshcat/semiflex/frames")][-1]["value"] is True
    assert ("set_object", "/meshcat" + drawing.LEGEND_NODE) in cmds or (
        "set_object",
        drawing.LEGEND_NODE,
    ) in cmds

    cmds = scene(
        view.update(THETA, payload=8.0, exaggerate=f, deflection=EPS, frames=False).static_html()
    )
    assert cmds[("set_property", "/meshcat/semiflex/frames")][-1]["value"] is False
    (sphere,) = cmds[("set_object", "/meshcat/semiflex/payload")]
    assert sphere["object"]["geometries"][0]["radius"] == pytest.approx(2 * radius)
    cmds = scene(view.update(THETA, payload=0.0, deflection=EPS).static_html())
    assert ("set_object", "/meshcat/semiflex/payload") not in cmds


def test_linearized_arm_uses_eq19_blocks(arm, view):
    f = 2000.0  # large enough that the first-order blocks visibly shear the link
    cmds = scene(view.update(THETA, exaggerate=f, deflection=EPS, linearized=True).static_html())
    drawn = transform(cmds, "semiflex/deflected/visuals/link2_0")
    lin = expected_mesh_pose(arm, THETA, f * EPS, "link2_0", linearized=True)
    exact = expected_mesh_pose(arm, THETA, f * EPS, "link2_0")
    assert_close(drawn, lin, atol=2e-6)
    assert np.abs(lin - exact).max() > 1e-4


def test_auto_factor_moves_the_tip_five_percent_of_the_reach(arm, view):
    view.update(THETA, deflection=EPS)
    d = np.linalg.norm(
        arm.forward_kinematics(THETA, EPS)[:3, 3] - arm.forward_kinematics(THETA)[:3, 3]
    )
    assert view.exaggeration == viz.auto_exaggeration(d, 0.9) > 1
    cmds = scene(view.static_html())
    shown = transform(cmds, "semiflex/payload")[:3, 3]
    rigid = world(arm, arm.forward_kinematics(THETA))[:3, 3]
    assert 0.02 * 0.9 < np.linalg.norm(shown - rigid) <= 0.05 * 0.9
    assert f"deflection x{view.exaggeration:g}</title>" in view.static_html()


def test_deflection_from_the_arms_model(arm, view):
    view.update(THETA, payload=2.0, exaggerate=100.0)
    eps = arm.deflection(THETA, 2.0)
    cmds = scene(view.static_html())
    tip = world(arm, arm.forward_kinematics(THETA, 100.0 * eps))[:3, 3]
    assert_close(transform(cmds, "semiflex/payload")[:3, 3], tip, atol=2e-6)


def test_camera_frames_the_rigid_arm_whatever_the_factor(view):
    view.update(THETA, deflection=EPS, exaggerate=10.0)
    first = view.camera
    view.update(THETA, deflection=EPS, exaggerate=1000.0)
    assert_close(np.array(view.camera), np.array(first), atol=1e-12)


def test_sweep_animation_and_traces(arm, view):
    f = 50.0
    view.animate_sweep(payload=1.0, exaggerate=f)
    html = view.static_html()
    assert "<title>semiflex_pin: semiflex_2dof sweep, deflection x50</title>" in html
    cmds = scene(html)
    (anim,) = cmds[("set_animation", "")]
    clips = {a["path"]: a["clip"] for a in anim["animations"]}
    assert "/meshcat/semiflex/deflected/visuals/link2_0" in clips
    assert "/meshcat/semiflex/rigid/visuals/link2_0" in clips
    assert "/meshcat/semiflex/payload" in clips
    thetas = paper_sweep_grid().reshape(-1, 2)
    eps = arm.deflection_model.batch(thetas, np.full(len(thetas), 1.0))
    clip = clips["/meshcat/semiflex/payload"]
    (position,) = [t for t in clip["tracks"] if t["name"] == ".position"]
    assert len(position["keys"]) == 120
    for i in (0, 57, 119):
        tip = world(arm, arm.forward_kinematics(thetas[i], f * eps[i]))[:3, 3]
        assert position["keys"][i]["time"] == i
        assert_close(position["keys"][i]["value"], tip, atol=1e-9)
    colours = {}
    for name in ("exact", "linearized"):
        (line,) = cmds[("set_object", f"/meshcat/semiflex/traces/{name}")]
        obj = line["object"]
        assert obj["object"]["type"] == "LineSegments"
        colours[name] = obj["materials"][0]["color"]
        pos = obj["geometries"][0]["data"]["attributes"]["position"]
        pts = np.frombuffer(pos["array"].data, dtype=np.float32).reshape(-1, 3)
        assert len(pts) == 6 * 19 * 2  # one stroke per theta1 row, no return strokes
        lin = name == "linearized"
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", sf.LinearizationWarning)
            tip = world(arm, arm.forward_kinematics(thetas[1], f * eps[1], linearized=lin))
        assert_close(pts[1], tip[:3, 3], atol=2e-6)  # end of the first segment
    assert colours == {"exact": viz.EXACT_TRACE_COLOR, "linearized": viz.LINEARIZED_TRACE_COLOR}
    gaps = [
        np.linalg.norm(
            arm.forward_kinematics(t, e, linearized=True)[:3, 3]
            - arm.forward_kinematics(t, e)[:3, 3]
        )
        for t, e in zip(thetas, eps)
    ]
    assert view.sweep_gap == pytest.approx(max(gaps), rel=1e-12) and view.sweep_gap > 0
    # a later static view stops the animation and removes the traces
    cmds = scene(view.update(THETA, deflection=EPS).static_html())
    assert cmds[("set_animation", "")][-1]["animations"] == []
    assert not [p for t, p in cmds if "/semiflex/traces" in p]


def test_a_nonlinear_model_draws_the_links_bent_along_its_centreline():
    arm = sf.load_reference_arm()
    rig = ReferenceRig.from_json()
    k, f, payload = 4, 300.0, 3.0
    arm.set_deflection_model(rig.beam_model(arm, nonlinear=True, segments=k))
    v = viz.ArmViewer(arm)
    try:
        v.update(THETA, payload=payload, exaggerate=f)
        cmds = scene(v.static_html())
        eps = arm.deflection(THETA, payload)
        shape = arm.deflection_model.shape(THETA, payload)
        for link in ("link1", "link2"):
            # the straight visual is hidden, k boxes of the rig's bar section are drawn
            node = f"/meshcat/semiflex/deflected/visuals/{link}_0"
            assert cmds[("set_property", node)][-1] == {
                "type": "set_property", "path": node, "property": "visible", "value": False
            }  # fmt: skip
            frames = v.centrelines[link]
            assert frames.shape == (k + 1, 4, 4)
            # ends: the link's start and its end as the exaggerated rows put them
            end = world(arm, arm.forward_kinematics(THETA, f * eps, frame=f"{link}_actual"))
            assert_close(frames[-1], end, atol=1e-12)
            length = arm.link_lengths[int(link[-1]) - 1]
            ideal = world(arm, arm.forward_kinematics(THETA, f * eps, frame=f"{link}_ideal"))
            assert_close(frames[0][:3, 3], ideal[:3, 3] - length * ideal[:3, 0], atol=1e-12)
            # the middle frames leave the straight link f times as far as the real ones
            real_ideal = world(arm, arm.forward_kinematics(THETA, eps, frame=f"{link}_ideal"))
            for j in range(1, k):
                real = np.linalg.inv(real_ideal) @ world(arm, shape[link][j])
                shown = np.linalg.inv(ideal) @ frames[j]
                straight = np.array([-(1 - j / k) * length, 0.0, 0.0])
                assert_close(shown[:3, 3] - straight, f * (real[:3, 3] - straight), atol=1e-12)
            for j in range(k):
                (box,) = cmds[("set_object", f"/meshcat/semiflex/bent/{link}/{j}")]
                size = [box["object"]["geometries"][0][d] for d in ("width", "height", "depth")]
                assert_close(size, [1.0, rig.height, rig.width], atol=1e-15)
                T = transform(cmds, f"semiflex/bent/{link}/{j}")
                chord = frames[j + 1, :3, 3] - frames[j, :3, 3]
                assert_close(T[:3, 0], chord, atol=1e-12)  # along the chord, its length
                assert_close(T[:3, 3], (frames[j, :3, 3] + frames[j + 1, :3, 3]) / 2, atol=1e-12)
                assert abs(T[:3, 1] @ chord) < 1e-12 and np.linalg.norm(T[:3, 1]) == (
                    pytest.approx(1.0)
                )
        # at f = 1 the centreline is the model's shape itself
        v.update(THETA, payload=payload, exaggerate=1.0)
        for link in ("link1", "link2"):
            assert_close(v.centrelines[link], world(arm, shape[link]), atol=1e-14)
        # a given deflection draws straight links again
        cmds = scene(v.update(THETA, deflection=EPS).static_html())
        assert not [p for t, p in cmds if "/semiflex/bent" in p] and v.centrelines == {}
        node = "/meshcat/semiflex/deflected/visuals/link2_0"
        assert cmds[("set_property", node)][-1]["value"] is True
        # the sweep animation moves the boxes too
        v.animate_sweep(THETA[None], payload=payload, exaggerate=f)
        cmds = scene(v.static_html())
        (anim,) = cmds[("set_animation", "")]
        assert "/meshcat/semiflex/bent/link2/3" in {a["path"] for a in anim["animations"]}
    finally:
        v.close()


def test_the_callers_sweep_is_the_default_of_animate_sweep(arm):
    """A sweep given to the viewer is data: the viewer knows no paper's sweep."""
    grid = np.radians([[[10.0, 20.0], [15.0, 25.0]], [[30.0, -10.0], [35.0, -5.0]]])
    v = viz.show(arm, THETA, payload=1.0, sweep=grid.tolist())
    try:
        assert isinstance(v.sweep, np.ndarray) and np.array_equal(v.sweep, grid)
        v.animate_sweep(payload=1.0, exaggerate=20.0)
        cmds = scene(v.static_html())
        (anim,) = cmds[("set_animation", "")]
        clips = {a["path"]: a["clip"] for a in anim["animations"]}
        tracks = clips["/meshcat/semiflex/payload"]["tracks"]
        (position,) = [t for t in tracks if t["name"] == ".position"]
        assert len(position["keys"]) == 4
        eps = arm.deflection(grid[1, 0], 1.0)
        tip = world(arm, arm.forward_kinematics(grid[1, 0], 20.0 * eps))[:3, 3]
        assert_close(position["keys"][2]["value"], tip, atol=1e-9)
        (line,) = cmds[("set_object", "/meshcat/semiflex/traces/exact")]
        pos = line["object"]["geometries"][0]["data"]["attributes"]["position"]
        assert len(np.frombuffer(pos["array"].data, dtype=np.float32)) == 2 * 1 * 2 * 3
    finally:
        v.close()
    with raises_exactly(
        sf.ShapeError,
        "sweep must have shape (3, 2) [rad], one column per joint of ('joint1', 'joint2'), "
        "got shape (3, 1)",
    ):
        viz.show(arm, THETA, sweep=np.zeros((3, 1)))
    with raises_exactly(
        sf.ShapeError, "sweep must hold at least one configuration, got shape (0, 2)"
    ):
        viz.ArmViewer(arm, sweep=np.zeros((0, 2)))


def test_no_sweep_no_animation_and_the_facade_gives_the_papers(arm):
    """viz does not import the paper: FlexibleArm.show passes its sweep for two joints."""
    bare = viz.show(arm, THETA)
    try:
        assert bare.sweep is None
        with raises_exactly(
            sf.InvalidOptionError,
            "no sweep to play: pass thetas=(N, n) or (rows, N, n) [rad], or give the viewer "
            "a sweep (show(..., sweep=...), ArmViewer(arm, sweep=...))",
        ):
            bare.animate_sweep(payload=1.0)
    finally:
        bare.close()
    shown = arm.show(THETA)
    try:
        assert np.array_equal(shown.sweep, paper_sweep_grid())
    finally:
        shown.close()


def test_ur5_meshes(tmp_path):
    ur5 = ur5_arm()
    theta = np.array([0.3, -1.0, 1.2, -1.5, -1.57, 0.0])
    eps = np.zeros(ur5.deflection_shape)
    eps[:, 1], eps[:, 2], eps[:, 5] = -1e-4, 5e-5, -3e-4
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # Pinocchio warns about a geometry it cannot show
        v = ur5.show(theta, payload=2.0, deflection=eps, frames=False)
    try:
        assert len(v.deflected.visual_model.geometryObjects) == 7
        ghost = v.rigid.visual_model.geometryObjects
        assert [g.name for g in ghost] == [
            "forearm_link_0",
            "wrist_1_link_0",
            "wrist_2_link_0",
            "wrist_3_link_0",
        ]
        # ghost meshes go as triangles (a mesh file would keep its own opaque material)
        assert all(g.meshPath == "" and g.meshColor[3] == pytest.approx(0.3) for g in ghost)
        cmds = scene(v.static_html())
        f = v.exaggeration
        assert f == viz.auto_exaggeration(
            np.linalg.norm(
                ur5.forward_kinematics(theta, eps)[:3, 3] - ur5.forward_kinematics(theta)[:3, 3]
            ),
            viz.arm_reach(ur5),
        )
        (mesh,) = cmds[("set_object", "/meshcat/semiflex/rigid/visuals/forearm_link_0")]
        assert mesh["object"]["geometries"][0]["type"] == "BufferGeometry"
        assert_close(
            transform(cmds, "semiflex/deflected/visuals/forearm_link_0"),
            expected_mesh_pose(ur5, theta, f * eps, "forearm_link_0"),
            atol=5e-6,
        )
    finally:
        v.close()


# ---------------------------------------------------------------------- in a real browser
def _chromium(which=shutil.which, candidates=("/usr/bin/chromium",)) -> str:
    """The Chromium binary; skip without it, but fail under CI (CI=true)."""
    path = which("chromium") or next((c for c in candidates if os.path.exists(c)), None)
    if path is None:
        why = f"chromium is not installed (PATH, {', '.join(candidates)}): apt-get install chromium"
        if os.environ.get("CI") == "true":
            pytest.fail(f"{why}; CI=true needs the browser test")
        pytest.skip(why)
    return path


def test_missing_chromium_skips_locally_and_fails_under_ci(monkeypatch):
    gone = {"which": lambda name: None, "candidates": ("/nonexistent/chromium",)}
    monkeypatch.delenv("CI", raising=False)
    with pytest.raises(pytest.skip.Exception, match="chromium is not installed"):
        _chromium(**gone)
    monkeypatch.setenv("CI", "true")
    with pytest.raises(pytest.fail.Exception, match="CI=true needs the browser test"):
        _chromium(**gone)


def _screenshots(
    pages: list[Path], size=(800, 600), budgets: list[int] | None = None
) -> list[np.ndarray]:
    """RGB screenshots of static pages, rendered by concurrent headless Chromiums.

    ``budgets``: virtual time [ms] each page runs before its screenshot (default 5000).
    """
    import matplotlib.image

    chromium = _chromium()
    procs = []
    for i, page in enumerate(pages):
        png = page.with_suffix(".png")
        args = [
            chromium,
            *CHROMIUM_FLAGS,
            f"--virtual-time-budget={5000 if budgets is None else budgets[i]}",
            f"--user-data-dir={page.parent / (page.stem + '-ud')}",
            f"--window-size={size[0]},{size[1]}",
            f"--screenshot={png}",
            page.as_uri(),
        ]
        procs.append((png, subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE)))
    images = []
    for png, proc in procs:
        out, err = proc.communicate(timeout=120)
        assert png.exists(), f"chromium wrote no screenshot: {err.decode()[-2000:]}"
        images.append(matplotlib.image.imread(png)[..., :3])
    return images


def _blue(img: np.ndarray) -> np.ndarray:
    """Pixels of the deflected arm's blue link2 (URDF colour 0.35 0.55 0.85, shaded)."""
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    return (b - r > 0.25) & (b > 0.45) & (g > r)


def test_browser_renders_the_deflected_arm_and_its_exaggeration(view, tmp_path, request):
    f = 50.0  # the automatic factor for EPS: the tip moves 4 % of the reach, then 12 %
    pages = []
    for factor in (f, 3 * f):
        view.update(THETA, payload=1.0, exaggerate=factor, deflection=EPS, frames=False)
        pages.append(view.save_html(tmp_path / f"x{factor:g}.html"))
    start = time.perf_counter()
    a, b = _screenshots(pages)
    request.node.user_properties.append(("render_seconds", time.perf_counter() - start))
    h, w, _ = a.shape
    assert (h, w) == (600, 800)
    # not blank: many colours, a good share of pixels unlike the background
    colours = len(np.unique((a * 255).astype(np.uint8).reshape(-1, 3), axis=0))
    assert colours > 500
    background = np.median(a[-20:, :, :], axis=(0, 1))  # bottom rows: the gradient only
    assert (np.abs(a - background).sum(axis=-1) > 0.15).mean() > 0.03
    # the arm is in view: its blue link shows and does not touch the edges
    for img in (a, b):
        ys, xs = np.nonzero(_blue(img))
        assert len(xs) > 300
        assert xs.min() > 5 and xs.max() < w - 5 and ys.min() > 5 and ys.max() < h - 5
    # upright: with theta = (20, 30) deg link2 rises to the right (image y grows downward)
    ys, xs = np.nonzero(_blue(a))
    assert np.corrcoef(xs, ys)[0, 1] < -0.5
    # the deflected arm moves with the factor, downwards (gravity), the camera stays put
    ya, yb = np.nonzero(_blue(a))[0].mean(), np.nonzero(_blue(b))[0].mean()
    assert yb - ya > 5
    overlap = (_blue(a) & _blue(b)).sum() / (_blue(a) | _blue(b)).sum()
    assert overlap < 0.8


# ---------------------------------------------------------------------- vibration animations
def clips_of(html: str) -> dict[str, dict]:
    """The animation clips of a static page by scene path."""
    (anim,) = scene(html)[("set_animation", "")]
    return {a["path"]: a["clip"] for a in anim["animations"]}


def track(clip: dict, name: str) -> list[dict]:
    (found,) = [t for t in clip["tracks"] if t["name"] == name]
    return found["keys"]


def quaternion_matrix(q) -> np.ndarray:
    """three.js quaternion (x, y, z, w) as a rotation matrix."""
    x, y, z, w = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def test_the_mode_animation_moves_the_segment_boxes_by_the_mode_shape(arm, view):
    k, a, F = 4, 1e-4, 8  # a small amplitude: the shown shape is linear in it
    view.animate_modes(THETA, payload=3.0, count=2, segments=k, amplitude=a, frames_per_cycle=F)
    found = view.modes
    assert_close(found.frequencies, sf.dynamics.modes(arm, THETA, 3.0, 2, k).frequencies)
    html = view.static_html()
    assert "<title>semiflex_pin: semiflex_2dof modes, amplitude 0.0001 m</title>" in html
    clips = clips_of(html)
    base = world(arm, np.eye(4))
    for link in ("link1", "link2"):
        node = f"/meshcat/semiflex/deflected/visuals/{link}_0"  # drawn bent, not straight
        assert scene(html)[("set_property", node)][-1]["value"] is False
        for j in range(k):
            keys = track(clips[f"/meshcat/semiflex/bent/{link}/{j}"], ".position")
            assert len(keys) == 2 * 2 * F  # two modes, two cycles each
            for w in (1, 2):
                quarter = (w - 1) * 2 * F + F // 4
                mid = found.centreline[link][j : j + 2] + a * found.shapes[link][w - 1][j : j + 2]
                expected = (base @ np.append(mid.mean(axis=0), 1.0))[:3]
                assert_close(keys[quarter]["value"], expected, atol=5e-8)
                rest = (base @ np.append(found.centreline[link][j : j + 2].mean(axis=0), 1))[:3]
                assert_close(keys[quarter - F // 4]["value"], rest, atol=1e-9)
            # unit boxes: the scale key is the chord's length, the rotation is orthonormal
            scale = track(clips[f"/meshcat/semiflex/bent/{link}/{j}"], ".scale")
            chord = np.diff(found.centreline[link][j : j + 2], axis=0)
            assert scale[0]["value"] == pytest.approx([np.linalg.norm(chord), 1, 1], rel=1e-9)
            R = quaternion_matrix(
                track(clips[f"/meshcat/semiflex/bent/{link}/{j}"], ".quaternion")[0]["value"]
            )
            x = (base[:3, :3] @ chord.ravel()) / np.linalg.norm(chord)
            assert_close(R[:, 0], x, atol=1e-9)
    # the payload rides on the tip: at rest at phase 0, moved at the quarter period
    keys = track(clips["/meshcat/semiflex/payload"], ".position")
    tip = world(arm, arm.forward_kinematics(THETA, arm.deflection(THETA, 3.0)))
    assert np.linalg.norm(np.array(keys[0]["value"]) - tip[:3, 3]) < 1e-4  # k = 4 vs 8
    assert np.linalg.norm(np.subtract(keys[F // 4]["value"], keys[0]["value"])) > 0.5 * a


def test_the_mode_animation_legend_and_choice_of_modes(arm, view):
    view.animate_modes(THETA, count=3, segments=2, which=[3, 1], cycles=1, frames_per_cycle=4)
    assert view.frames.mode.tolist() == [3] * 4 + [1] * 4
    assert view.exaggeration == 1.0
    assert view.frames.fps == 4.0
    amplitude = 0.1 * viz.arm_reach(arm)
    assert f"amplitude {amplitude:.3g} m</title>" in view.static_html()
    with raises_exactly(
        sf.ParameterError, "which must list mode numbers from 1 to 2 (1 = lowest), got [3]"
    ):
        view.animate_modes(THETA, count=2, segments=2, which=[3])


def test_the_simulation_animation_plays_the_simulated_tip(arm, view):
    sim = arm.simulate(THETA, 0.02, payload=2.0, segments=2, dt=1e-3)
    view.animate_simulation(sim, exaggerate=1.0, slow_motion=40.0, fps=25.0)  # 1 ms a frame
    html = view.static_html()
    assert "<title>semiflex_pin: semiflex_2dof simulation, deflection x1</title>" in html
    keys = track(clips_of(html)["/meshcat/semiflex/payload"], ".position")
    assert len(keys) == len(view.frames.time) == 21
    for j, t in ((0, 0.0), (5, 0.005), (10, 0.01), (20, 0.02)):
        (a,) = np.nonzero(np.isclose(sim.time, t, atol=1e-12))[0]
        assert_close(keys[j]["value"], world(arm, np.eye(4))[:3, :3] @ sim.tip[a], atol=1e-9)
    (line,) = scene(html)[("set_object", "/meshcat/semiflex/traces/exact")]
    pos = line["object"]["geometries"][0]["data"]["attributes"]["position"]
    assert len(np.frombuffer(pos["array"].data, dtype=np.float32)) == 2 * 20 * 3
    # automatic factor: the largest tip displacement from the rigid arm as 5 % of the reach
    view.animate_simulation(sim)
    rigid = np.array([arm.forward_kinematics(t)[:3, 3] for t in sim.theta])
    worst = np.linalg.norm(sim.tip - rigid, axis=1).max()
    assert view.exaggeration == viz.auto_exaggeration(worst, viz.arm_reach(arm)) > 1
    assert_close(view.frames.z[-1], view.exaggeration * sim.z[-1], atol=1e-12)


@pytest.mark.filterwarnings("ignore:link 'upper_arm_link'")
def test_vibration_animation_errors(arm, view, ur5_beam):
    with raises_exactly(sf.InvalidOptionError, "expected a Simulation, got 1.0"):
        view.animate_simulation(1.0)
    sim = ur5_beam.simulate(np.zeros(6), 0.002, segments=1, dt=1e-3)
    with raises_exactly(
        sf.InvalidOptionError,
        "the simulation is of another arm ('ur5', joints ('shoulder_pan_joint', "
        "'shoulder_lift_joint', 'elbow_joint', 'wrist_1_joint', 'wrist_2_joint', "
        "'wrist_3_joint'), links ('upper_arm_link', 'forearm_link')), not of 'semiflex_2dof'",
    ):
        view.animate_simulation(sim)
    bare = sf.FlexibleArm.from_urdf(REFERENCE_URDF)
    with raises_exactly(
        sf.InvalidOptionError,
        "no deflection model attached: call arm.set_deflection_model(sf.BeamModel(...)) first",
    ):
        sf.viz.show_modes(bare, THETA)
    with raises_exactly(sf.ShapeError, "theta must have shape (2,) [rad], one per joint of "
                        "('joint1', 'joint2'), got shape (1,)"):  # fmt: skip
        arm.show_modes([0.1])


def test_show_modes_and_show_simulation_check_before_a_server_starts(arm, monkeypatch):
    def no_server(*args, **kwargs):
        raise AssertionError("a viewer was made before the inputs were checked")

    monkeypatch.setattr(viz, "ArmViewer", no_server)
    with raises_exactly(sf.ParameterError, "amplitude must be a finite number > 0 [m], got -1.0"):
        sf.viz.show_modes(arm, THETA, count=1, segments=2, amplitude=-1.0)
    with raises_exactly(
        sf.ParameterError, "which must list mode numbers from 1 to 1 (1 = lowest), got [2]"
    ):
        arm.show_modes(THETA, count=1, segments=2, which=[2])
    with raises_exactly(sf.InvalidOptionError, "expected a Simulation, got 1.0"):
        arm.show_simulation(1.0)


def test_show_modes_plays_modes_already_computed(arm):
    found = arm.modes(THETA, 1.0, 1, 2)
    v = arm.show_modes(THETA, 1.0, 1, 2, cycles=1, found=found)
    try:
        assert v.modes is found and v.frames.mode.tolist() == [1] * 24
    finally:
        v.close()


@pytest.fixture(scope="module")
def ur5_beam():
    return ur5_arm(beam=True)


def test_the_facade_one_liners(arm, tmp_path):
    v = arm.show_modes(THETA, payload=1.0, count=1, segments=2, cycles=1)
    try:
        assert v.frames.mode.tolist() == [1] * 24 and v.modes.frequencies.shape == (1,)
        assert ("set_animation", "") in scene(v.save_html(tmp_path / "m.html").read_text())
    finally:
        v.close()
    sim = arm.simulate(THETA, 0.01, segments=2, dt=1e-3)
    v = arm.show_simulation(sim, exaggerate=10.0, slow_motion=40.0)
    try:
        assert v.exaggeration == 10.0 and len(v.frames.time) == 11
    finally:
        v.close()


def test_browser_plays_the_mode_animation(view, tmp_path):
    # one page, three screenshots a third of the displayed period apart: the mode's
    # sin(phase) differs in at least two of them, so the blue bent links must move
    view.animate_modes(THETA, payload=1.0, count=1, segments=4, period=3.0, cycles=1)
    page = view.save_html(tmp_path / "modes.html")
    pages = [page.with_name(f"modes{i}.html") for i in range(3)]
    for p in pages:
        p.write_bytes(page.read_bytes())
    shots = _screenshots(pages, budgets=[4000, 5000, 6000])
    masks = [_bent_blue(img) for img in shots]
    for mask in masks:  # the arm is in view, drawn as the bent links' boxes
        ys, xs = np.nonzero(mask)
        assert len(xs) > 300
        assert xs.min() > 5 and xs.max() < 795 and ys.min() > 5 and ys.max() < 595
    moved = max(
        (masks[i] ^ masks[j]).sum() / (masks[i] | masks[j]).sum()
        for i in range(3)
        for j in range(i + 1, 3)
    )
    assert moved > 0.1


def _bent_blue(img: np.ndarray) -> np.ndarray:
    """Pixels of the bent links' boxes (0x1F77B4, shaded)."""
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    return (b - r > 0.3) & (b > 0.4) & (g > r)


def test_a_payload_body_wrenches_and_compliant_joints_are_drawn():
    # the deflected arm at theta + f·dtheta with the links at f·eps, both under the body and
    # the wrench; the ghost at theta
    arm = sf.load_reference_arm()
    rig = arm.deflection_model
    arm.set_deflection_model(sf.BeamModel(arm, rig.sections, rig.materials, joint_stiffness=2e4))
    body = sf.Payload(2.0, com=(0.05, 0.0, 0.0), inertia=np.diag([2e-3, 2e-3, 3e-3]))
    loads = [sf.Wrench("tip", (0.0, 0.0, -40.0))]
    eps = arm.deflection(THETA, body, loads)
    dtheta = arm.joint_deflection(THETA, body, loads)
    assert np.abs(dtheta).max() > 1e-4
    f = 50.0
    v = arm.show(THETA, body, exaggerate=f, loads=loads)
    try:
        cmds = scene(v.static_html())
    finally:
        v.close()
    tip = world(arm, arm.forward_kinematics(THETA + f * dtheta, f * eps))[:3, 3]
    assert_close(transform(cmds, "semiflex/payload")[:3, 3], tip, atol=2e-6)
    assert_close(
        transform(cmds, "semiflex/deflected/visuals/link2_0"),
        expected_mesh_pose(arm, THETA + f * dtheta, f * eps, "link2_0"),
        atol=2e-6,
    )
    assert_close(
        transform(cmds, "semiflex/rigid/visuals/link2_0"),
        expected_mesh_pose(arm, THETA, None, "link2_0"),
        atol=2e-6,
    )
    (sphere,) = cmds[("set_object", "/meshcat/semiflex/payload")]
    radius = sphere["object"]["geometries"][0]["radius"]
    assert radius == pytest.approx((3 * 2.0 / (4 * math.pi * viz.PAYLOAD_DENSITY)) ** (1 / 3))
