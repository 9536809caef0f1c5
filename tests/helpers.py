"""Shared assertions and fixtures data for the semiflex_pin tests."""

from __future__ import annotations

import functools
import math
import re
import warnings
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import brentq
from scipy.special import ellipe, ellipeinc, ellipk, ellipkinc

import semiflex_pin as sf
from semiflex_pin.paper.rig import ReferenceRig

REPO = Path(__file__).resolve().parents[1]
REFERENCE_URDF = REPO / "urdf" / "semiflex_2dof.urdf"


def assert_close(actual, expected, atol: float = 1e-12, rtol: float = 0.0, what: str = "") -> None:
    """Arrays equal within tolerances, with the largest deviation in the message."""
    actual = np.asarray(actual, dtype=float)
    expected = np.asarray(expected, dtype=float)
    assert actual.shape == expected.shape, f"{what}: shape {actual.shape} != {expected.shape}"
    err = np.abs(actual - expected)
    tol = atol + rtol * np.abs(expected)
    worst = float(err.max()) if err.size else 0.0
    assert (err <= tol).all(), f"{what}: max deviation {worst:.3e} exceeds atol={atol}, rtol={rtol}"


def assert_rigid(T, atol: float = 1e-12) -> None:
    """A (4, 4) homogeneous matrix with an orthonormal, right-handed rotation."""
    T = np.asarray(T)
    R = T[:3, :3]
    assert_close(R.T @ R, np.eye(3), atol=atol, what="R^T R")
    assert abs(np.linalg.det(R) - 1.0) < atol
    assert_close(T[3], [0, 0, 0, 1], atol=0, what="last row")


def raises_exactly(exc_type: type[BaseException], message: str):
    """pytest.raises for exactly this class and exactly this message."""
    return pytest.raises(exc_type, match="^" + re.escape(message) + "$")


#: A number as the messages print it (``f"{x:.6g}"``: 0.780273, -0.000281845, 1e-06, 2).
_NUMBER = r"(-?\d+(?:\.\d*)?(?:e[-+]\d+)?)"


def message_numbers(message: str, template: str) -> list[float]:
    """The numbers of ``message`` where ``template`` has ``{}``, the rest matched exactly.

    For messages whose numbers a test computes itself: the wording is asserted word for
    word, the numbers are returned to compare with the test's own geometry.
    """
    pattern = "^" + re.escape(template).replace(r"\{\}", _NUMBER) + "$"
    match = re.match(pattern, message)
    assert match is not None, f"{message!r} does not match {template!r}"
    return [float(x) for x in match.groups()]


def chain_reach(model, data, q, joints, tip_frame: int) -> float:
    """Sum of the rigid segments from joint to joint of a chain, then to the tip [m].

    Pinocchio's placements of ``model`` at ``q``: the origins of the named ``joints`` in
    chain order, then of the frame ``tip_frame`` (an upper bound of the tip's distance
    from the first joint's origin when every joint is revolute).
    """
    import pinocchio as pin

    pin.framesForwardKinematics(model, data, q)
    points = [data.oMi[model.getJointId(j)].translation for j in joints]
    points.append(data.oMf[tip_frame].translation)
    return float(sum(np.linalg.norm(b - a) for a, b in zip(points[:-1], points[1:])))


def public_methods(cls: type):
    """(name, function) of every public method of ``cls``, the inherited ones included.

    Class methods and static methods as their functions; properties are left out.
    """
    import inspect

    for name, member in inspect.getmembers(cls):
        function = getattr(member, "__func__", member)
        if not name.startswith("_") and inspect.isfunction(function):
            yield name, function


def numerical_jacobian(f, x, eps: float = 1e-6) -> np.ndarray:
    """Central finite-difference Jacobian of f at x, shape f(x).shape + x.shape."""
    x = np.asarray(x, dtype=float)
    f0 = np.asarray(f(x))
    J = np.zeros(f0.shape + x.shape)
    for idx in np.ndindex(x.shape):
        dx = np.zeros_like(x)
        dx[idx] = eps
        J[(...,) + idx] = (np.asarray(f(x + dx)) - np.asarray(f(x - dx))) / (2 * eps)
    return J


@functools.cache
def erd_urdf(name: str) -> str:
    """``example_robot_data.load(name).urdf``, loaded once per process.

    A load builds the robot's models and meshes (about 0.4 s) only to give this path, the
    same every time; the tests that use the loaded models load them themselves.
    """
    import example_robot_data

    return example_robot_data.load(name).urdf


def ur5_arm(beam: bool = False, dofs: str = "spatial"):
    """example-robot-data's UR5 with flexible upper arm and forearm (tip tool0).

    Args:
        beam: Attach a BeamModel of aluminium tubes (60×3 mm upper arm, 50×3 mm forearm).
        dofs: The deflection blocks, "spatial" or "planar".
    """
    import semiflex_pin as sf

    arm = sf.FlexibleArm.from_urdf(
        erd_urdf("ur5"),
        flexible_links=["upper_arm_link", "forearm_link"],
        dofs=dofs,
        tip_frame="tool0",
    )
    if beam:
        arm.set_deflection_model(sf.BeamModel(arm, UR5_SECTIONS, sf.Material.aluminium()))
    return arm


def robot_urdf(name: str) -> Path:
    """Path of an example-robot-data robot's URDF (the test is skipped without the package)."""
    pytest.importorskip("example_robot_data")
    return Path(erd_urdf(name))


def run_isolated(code: str, timeout: float = 120.0, memory: int = 2 * 1024**3):
    """Run Python code in a fresh interpreter with its address space capped, and return it.

    For code that hung with growing memory before a fix: the cap turns that into a
    MemoryError within seconds instead of filling the machine.
    """
    import resource
    import subprocess
    import sys

    def cap() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (memory, memory))

    return subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        timeout=timeout,
        preexec_fn=cap,
    )


#: A 2R arm whose joint 2 axis is skewed off z: not planar (test_batch, test_chain).
SKEW_URDF = """<robot name="skew">
  <link name="base"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0.1" rpy="0.2 -0.1 0.3"/><axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <link name="l1"/>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="0.4 0.05 0" rpy="0 0.3 0"/><axis xyz="0.6 0 0.8"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <link name="l2"/>
  <joint name="j3" type="prismatic"><parent link="l2"/><child link="l3"/>
    <origin xyz="0.3 0 0.02" rpy="0 0 0"/><axis xyz="0 0.6 0.8"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <link name="l3"/>
  <joint name="tj" type="fixed"><parent link="l3"/><child link="tip"/>
    <origin xyz="0.2 0 0" rpy="0 0 0"/></joint>
  <link name="tip"/>
</robot>"""

#: A planar chain with a −z axis, a fixed rotation about z and an in-plane prismatic joint.
PLANAR_URDF = """<robot name="flat">
  <link name="base"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <origin xyz="0.05 0 0" rpy="0 0 0.4"/><axis xyz="0 0 -1"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
  <link name="l1"/>
  <joint name="j2" type="prismatic"><parent link="l1"/><child link="l2"/>
    <origin xyz="0.4 0 0" rpy="0 0 -0.2"/><axis xyz="0.6 0.8 0"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <link name="l2"/>
  <joint name="j3" type="continuous"><parent link="l2"/><child link="l3"/>
    <origin xyz="0.3 0.1 0" rpy="0 0 0"/><axis xyz="0 0 1"/></joint>
  <link name="l3"/>
  <joint name="tj" type="fixed"><parent link="l3"/><child link="tip"/>
    <origin xyz="0.25 0 0" rpy="0 0 0.1"/></joint>
  <link name="tip"/>
</robot>"""


def independent_linearised(arm, theta, eps):
    """base⁻¹·M_1·L_1·M_1⁻¹·M_2·L_2·M_2⁻¹·M_tip with Pinocchio placements at zero deflection.

    The linearised pose of the tip of a serial arm (every flexible link on its chain), from
    Pinocchio's frames and the eq (19) blocks, independent of the compiled chain.
    """
    import pinocchio as pin

    from semiflex_pin.core import linearized_block

    data = arm.model.createData()
    pin.framesForwardKinematics(arm.model, data, arm.configuration(theta))
    T = arm.layout.base_inverse_h
    prev_inv = np.eye(4)
    for i, info in enumerate(arm.extended.flexible):
        M = data.oMf[arm.frame_id(info.ideal_frame)].homogeneous
        T = T @ prev_inv @ M @ linearized_block(eps[i], arm.dofs)
        prev_inv = np.linalg.inv(M)
    return T @ prev_inv @ data.oMf[arm.frame_id(arm.tip_frame)].homogeneous


def skew_arm():
    """The skewed arm of :data:`SKEW_URDF`, spatial rows."""
    import semiflex_pin as sf

    return sf.FlexibleArm.from_urdf(SKEW_URDF, dofs="spatial")


def flat_arm():
    """The planar arm of :data:`PLANAR_URDF`."""
    import semiflex_pin as sf

    return sf.FlexibleArm.from_urdf(PLANAR_URDF)


def random_inputs(rng, arm, n: int = 60, scale: float = 2e-2):
    """n random joint angles in [-π, π] [rad] and deflections in [-scale, scale] [m, rad]."""
    thetas = rng.uniform(-np.pi, np.pi, (n, len(arm.joint_names)))
    return thetas, rng.uniform(-scale, scale, (n, *arm.deflection_shape))


def one_link(dh_row, gravity, dofs="planar"):
    """A massless one-link arm from a DH row, with its own gravity vector (world frame)."""
    import pinocchio as pin

    import semiflex_pin as sf

    arm = sf.FlexibleArm.from_urdf(sf.urdf_from_dh([dh_row]), dofs=dofs)
    arm.model.gravity = pin.Motion(np.array(gravity, dtype=float), np.zeros(3))
    return arm


def payload_model(arm, payload):
    """A copy of ``arm.model`` with the payload as a body at the tip frame.

    ``payload`` is a mass [kg] (a point at the tip frame's origin) or an ``sf.Payload``
    (its mass at its centre of mass in the tip frame).
    """
    import pinocchio as pin

    import semiflex_pin as sf

    body = payload if isinstance(payload, sf.Payload) else sf.Payload(payload)
    model = pin.Model(arm.model)
    tip = model.frames[arm.frame_id(arm.tip_frame)]
    model.appendBodyToJoint(
        tip.parentJoint,
        pin.Inertia(body.mass, tip.placement.act(body.com), np.zeros((3, 3))),
        pin.SE3.Identity(),
    )
    return model


def external_forces(arm, model, data, loads):
    """Pinocchio's ``fext`` of ``sf.Wrench`` loads: one force per joint, in its local frame.

    ``data`` holds the placements of ``pinocchio.framesForwardKinematics``. A wrench at a
    frame is its force at the frame's origin and its free torque, moved to the origin of
    the frame's parent joint, in the world (``expressed="world"``) or the frame's axes.
    """
    import pinocchio as pin

    fext = [pin.Force.Zero() for _ in range(model.njoints)]
    for w in loads:
        fid = arm.frame_id(w.frame)
        joint = model.frames[fid].parentJoint
        oMf, oMj = data.oMf[fid], data.oMi[joint]
        F, T = np.array(w.force, dtype=float), np.array(w.torque, dtype=float)
        if w.expressed == "local":
            F, T = oMf.rotation @ F, oMf.rotation @ T
        T = T + np.cross(oMf.translation - oMj.translation, F)
        fext[joint] += pin.Force(oMj.rotation.T @ F, oMj.rotation.T @ T)
    return fext


def random_wrenches(rng, arm, count: int = 3, scale: float = 20.0):
    """``count`` random ``sf.Wrench`` at random frames of the arm, world or local.

    On a planar arm (one with ``arm.load_plane``) they lie in its plane, as it requires:
    at frames on the plane, forces across its normal and torques about it.
    """
    import semiflex_pin as sf

    plane = arm.load_plane
    names = [f.name for f in arm.model.frames][1:]
    if plane is not None:
        names = [n for n in names if abs(plane.offsets[arm.frame_id(n)]) < 1e-12]
    out = []
    for _ in range(count):
        name = names[int(rng.integers(len(names)))]
        force, torque = rng.normal(size=3) * scale, rng.normal(size=3) * scale / 10
        expressed = "world" if rng.random() < 0.5 else "local"
        if plane is not None:
            n = plane.normals[arm.frame_id(name)] if expressed == "local" else plane.normal
            force, torque = force - (force @ n) * n, (torque @ n) * n
        out.append(sf.Wrench(name, force, torque, expressed))
    return out


def in_plane_payload(arm, payload):
    """A payload body moved into a planar arm's plane (its com's normal part removed)."""
    import semiflex_pin as sf

    plane = arm.load_plane
    if plane is None or not isinstance(payload, sf.Payload):
        return payload
    n = plane.normals[plane.tip_frame_id]
    return sf.Payload(payload.mass, payload.com - (payload.com @ n) * n, payload.inertia)


def panda_arm():
    """panda from example-robot-data, links 2 and 4 flexible, spatial, tip ``panda_hand``."""
    import semiflex_pin as sf

    return sf.FlexibleArm.from_urdf(
        erd_urdf("panda"),
        flexible_links=["panda_link2", "panda_link4"],
        dofs="spatial",
        tip_frame="panda_hand",
    )


# ----------------------------------------------------------------------------------------- the CLI
#: The arm options of ``semiflex`` for example-robot-data's UR5 with two flexible links.
UR5 = ["--robot", "ur5", "--links", "upper_arm_link", "forearm_link", "--tip", "tool0"]


#: What the CLI says of beams given no --section or --material.
DEFAULT_BEAMS = "(the default section and material: no --section or --material given)"


def pose_text(T) -> str:
    """A pose as the CLI prints it."""
    return "\n".join("  [" + "  ".join(f"{v: .12f}" for v in row) + "]" for row in T)


def vector_text(v) -> str:
    """A vector as the CLI prints it."""
    return "(" + ", ".join(f"{x:.3e}" for x in v) + ")"


def cli_ur5(dofs="spatial", section=None, material=None):
    """The UR5 that the options :data:`UR5` describe, built with the API (tube beams)."""
    import semiflex_pin as sf

    arm = ur5_arm(dofs=dofs)
    beam = sf.BeamModel(
        arm, section or sf.TubeSection(0.05, 0.003), material or sf.Material.aluminium()
    )
    arm.set_deflection_model(beam)
    return arm


def expected_fk(arm, label, theta_deg, deflection, payload=None, beams=None):
    """What ``semiflex fk`` prints for a non-reference arm, computed with the API."""
    theta = np.radians(theta_deg)
    units = {"dx": "m", "dy": "m", "dz": "m", "dpsi": "rad", "dbeta": "rad", "dphi": "rad"}
    lines = [
        f"{label} {arm.joint_names}, links {arm.flexible_links}, a = {arm.link_lengths} m, "
        f"tip {arm.tip_frame!r}, {arm.dofs}",
        f"theta = {theta_deg} deg",
    ]
    if payload is not None:
        lines.append(f"deflection from the beam model, payload {payload:g} kg at {arm.tip_frame!r}")
        lines.append(beams)
    for link, names, row in zip(arm.flexible_links, arm.deflection_names, deflection):
        short = [n[len(link) + 1 :] for n in names]
        text = ", ".join(f"{n} = {v:.3e} {units[n]}" for n, v in zip(short, row))
        lines.append(f"deflection {link}: {text}")
    exact = arm.forward_kinematics(theta, deflection)
    lin = arm.forward_kinematics(theta, deflection, linearized=True)
    d = lin[:3, 3] - exact[:3, 3]
    lines += ["tip pose in O0, exact:", pose_text(exact)]
    lines += ["tip pose in O0, linearised (eq 19 blocks):", pose_text(lin)]
    lines.append(f"linearised - exact: dp = {vector_text(d)} m, |dp| = {np.linalg.norm(d):.3e} m")
    if payload is not None:
        moved = exact[:3, 3] - arm.forward_kinematics(theta)[:3, 3]
        lines.append(
            f"exact - rigid: dp = {vector_text(moved)} m, |dp| = {np.linalg.norm(moved):.3e} m"
        )
    return "\n".join(lines) + "\n"


def page_commands(html: str) -> dict[tuple[str, str], list[dict]]:
    """The drawing commands of a static meshcat page by (type, path), in order."""
    import base64

    import umsgpack

    out: dict[tuple[str, str], list[dict]] = {}
    for blob in re.findall(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]*)", html):
        cmd = umsgpack.unpackb(base64.b64decode(blob))
        out.setdefault((cmd["type"], cmd.get("path", "")), []).append(cmd)
    return out


#: The shipped SYNTHETIC raw readings of the paper's sweep.
SYNTHETIC_READINGS_CSV = REPO / "urdf" / "semiflex_2dof_synthetic_readings.csv"


def load_script(path: Path):
    """A Python file (e.g. an example) imported as a module."""
    import importlib.util

    spec = importlib.util.spec_from_file_location(path.stem, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def write_file(tmp_path: Path, text: str, name: str = "r.csv") -> Path:
    """``text`` written to ``tmp_path / name``."""
    path = tmp_path / name
    path.write_text(text)
    return path


def small_readings_csv(
    loads=(0.0, 1.0, 2.0), thetas=((10.0, 0.0), (10.0, 20.0), (30.0, 0.0), (30.0, 20.0))
) -> str:
    """A tiny readings file: linear in the load, deflections known in closed form."""
    from semiflex_pin.paper.readings import READING_COLUMNS

    header = ["theta1_deg", "theta2_deg", *READING_COLUMNS]
    lines = ["# test readings", ",".join(header)]
    for t1, t2 in thetas:
        for load in loads:
            for link, length in (("link1", 0.5), ("link2", 0.4)):
                tip = -1e-4 * (1 + load) * (1 + t1 / 100 + t2 / 1000)
                g3 = 0.5 * tip
                strain = 1e-6 * (load + 1)
                row = [t1, t2, load, link, length, 0.25 * length, 0.75 * length, 0.8 * length]
                row += [strain + 5e-6, strain - 5e-6, strain + 2e-6, strain - 2e-6, g3, tip]
                lines.append(",".join(str(v) for v in row))
    return "\n".join(lines) + "\n"


#: Equations of the paper that the symbolic audit finds misprinted (any entry wrong).
AUDIT_WRONG = frozenset({"4", "13", "15", "18", "29", "35", "37", "45", "47", "48"})


def one_link_urdf(
    length: float,
    mass: float,
    com=None,
    inertia=(1e-9, 1e-9, 1e-9),
    *,
    inertial: bool = True,
    upright: bool = True,
    name: str = "cantilever",
) -> str:
    """A one-link arm: ``joint1`` about z of ``base_link``, ``link1`` along x to ``tip``.

    Args:
        length: The tip frame's distance along x [m].
        mass: link1's mass [kg].
        com: link1's centre of mass [m] (default: mid-span on the axis).
        inertia: link1's (ixx, iyy, izz) about its centre of mass [kg m²].
        inertial: False: link1 has no ``<inertial>``.
        upright: a ``world`` root with ``base_link`` turned +90° about x as in the reference
            rig (the link in the vertical plane of O0, gravity along −y of O0); False:
            ``base_link`` is the root.
        name: The robot's name.
    """
    x, y, z = (float(c) for c in (com if com is not None else (length / 2, 0.0, 0.0)))
    ixx, iyy, izz = (float(c) for c in inertia)
    body = (
        f'<inertial><origin xyz="{x!r} {y!r} {z!r}" rpy="0 0 0"/><mass value="{mass!r}"/>'
        f'<inertia ixx="{ixx!r}" ixy="0" ixz="0" iyy="{iyy!r}" iyz="0" izz="{izz!r}"/>'
        "</inertial>"
        if inertial
        else ""
    )
    root = (
        '<link name="world"/>\n  <joint name="world_to_base" type="fixed"><parent link="world"/>'
        '<child link="base_link"/>\n    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>'
        "</joint>\n  "
        if upright
        else ""
    )
    return f"""<?xml version="1.0"?>
<robot name="{name}">
  {root}<link name="base_link"/>
  <joint name="joint1" type="revolute"><parent link="base_link"/><child link="link1"/>
    <origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>
    <limit lower="-3.2" upper="3.2" effort="1" velocity="1"/></joint>
  <link name="link1">{body}</link>
  <joint name="tip_joint" type="fixed"><parent link="link1"/><child link="tip"/>
    <origin xyz="{length!r} 0 0" rpy="0 0 0"/></joint>
  <link name="tip"/>
</robot>
"""


def without_data(build):
    """What ``build()`` returns, its arm's calls run without a Pinocchio Data.

    As on a model whose Data exceeds ``semiflex_pin.core.pinocchio_data.DATA_LIMIT``
    (decided when the arm is built): the forward kinematics, placements and Jacobians of
    the seam's own recursion and of the compiled chains.
    """
    from unittest import mock

    from semiflex_pin.core import pinocchio_data

    with mock.patch.object(pinocchio_data, "DATA_LIMIT", -1):
        return build()


# ------------------------------- the linear beam's test arm (test_beam and the linear-model tests)
#: The paper's reference rig, from its JSON.
RIG = ReferenceRig.from_json()
#: A 40 × 12 mm bar, and aluminium.
SECTION = sf.RectangularSection(width=0.04, height=0.012)
ALU = sf.Material.aluminium()


def rel_err(a, b) -> float:
    """Largest deviation relative to the largest entry of b."""
    a, b = np.asarray(a), np.asarray(b)
    return float(np.abs(a - b).max() / np.abs(b).max())


def arm_urdf() -> Path:
    """Path of the reference arm's URDF (the rig's)."""
    from semiflex_pin.paper.rig import REFERENCE_URDF, data_path

    return data_path(REFERENCE_URDF)


#: The moving side branch of :func:`moving_branch_urdf`: its joint's origin on link1 [m],
#: its body's mass [kg] and centre of mass in its own frame [m], and the lens frame on it.
BRANCH_AT, BRANCH_MASS = np.array([0.2, 0.03, 0.01]), 0.8
BRANCH_COM, BRANCH_LENS = np.array([0.06, 0.0, 0.03]), np.array([0.1, 0.0, 0.02])


def moving_branch_urdf(leader: bool, prismatic: bool = False) -> str:
    """The reference arm with a side branch on link1 (before its end) that moves with θ.

    ``leader`` False: the branch's joint ``side_cam`` (about link1's y) is a mimic of
    joint2 (multiplier 0.5, offset 0.1 rad; ``prismatic``: sliding along link1's y,
    0.05 m/rad and 0.01 m); True: the branch's joint ``hand`` is a joint of θ, and joint2
    a mimic of it (romeo's hand: the chain's joints follow a joint off it).
    """
    text = arm_urdf().read_text()
    name = "hand" if leader else "side_cam"
    gain, offset = (0.05, 0.01) if prismatic else (0.5, 0.1)
    mimic = "" if leader else f'<mimic joint="joint2" multiplier="{gain}" offset="{offset}"/>'
    kind = "prismatic" if prismatic else "revolute"
    x, y, z = BRANCH_AT
    branch = (
        f'<joint name="{name}" type="{kind}"><parent link="link1"/><child link="side_arm"/>'
        f'<origin xyz="{x} {y} {z}"/><axis xyz="0 1 0"/>{mimic}'
        '<limit lower="-3" upper="3" effort="1" velocity="1"/></joint>'
        '<link name="side_arm"><inertial><origin xyz="{} {} {}"/><mass value="{}"/>'.format(
            *BRANCH_COM, BRANCH_MASS
        )
        + '<inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial></link>'
        '<joint name="lens_joint" type="fixed"><parent link="side_arm"/><child link="lens"/>'
        '<origin xyz="{} {} {}"/></joint><link name="lens"/>\n</robot>'.format(*BRANCH_LENS)
    )
    if leader:
        text = text.replace(
            '<axis xyz="0 0 1"/>\n    <limit lower="-3.141592653589793" upper="3.141592653589793" '
            'effort="50" velocity="3"/>\n  </joint>\n  <link name="link2">',
            '<axis xyz="0 0 1"/><mimic joint="hand"/>\n    <limit lower="-3.141592653589793" '
            'upper="3.141592653589793" effort="50" velocity="3"/>\n  </joint>\n'
            '  <link name="link2">',
        )
        assert '<mimic joint="hand"/>' in text
    return text.replace("</robot>", branch)


# ------------------------- the nonlinear cantilever (test_nonlinear and the segmented-model tests)
#: Gravity [m/s²], and the cantilever's length [m].
G = 9.81
L = 1.0
# a thin strip: axial stretch P/EA is alpha * h^2 / (12 L^2) = alpha * 8e-10 of L, far below
# the tolerances, so the inextensible elastica is the reference
STRIP = sf.RectangularSection(width=0.02, height=1e-4)
MATERIAL = sf.Material(youngs_modulus=70e9, density=2700.0)
EI = MATERIAL.youngs_modulus * STRIP.iz  # [N·m²]


#: The UR5's aluminium tubes of :func:`ur5_arm`: 60×3 mm upper arm, 50×3 mm forearm.
UR5_SECTIONS = {
    "upper_arm_link": sf.TubeSection(0.06, 0.003),
    "forearm_link": sf.TubeSection(0.05, 0.003),
}


UR5_THETA = np.array([0.3, -0.8, 1.2, -0.4, 0.7, 0.2])


def tip_elastica(alpha: float) -> tuple[float, float, float]:
    """Tip of a cantilever under a dead transverse tip load, α = P·L²/(E·I).

    Inextensible Euler elastica with the modulus m = k² = (1 + sin θ0)/2 (θ0 the tip
    slope) and φ1 = asin(1/√(2m)): √α = K(m) − F(φ1, m); tip x/L = √(2 sin θ0 / α),
    deflection v/L = 1 − 2 (E(m) − E(φ1, m))/√α.

    Returns:
        (x/L, v/L, θ0) [-, -, rad].
    """

    def residual(m: float) -> float:
        return ellipk(m) - ellipkinc(math.asin(1 / math.sqrt(2 * m)), m) - math.sqrt(alpha)

    m = brentq(residual, 0.5 + 1e-16, 1 - 1e-16, xtol=1e-16, rtol=1e-15)
    phi1 = math.asin(1 / math.sqrt(2 * m))
    v = 1 - 2 * (ellipe(m) - ellipeinc(phi1, m)) / math.sqrt(alpha)
    return math.sqrt(2 * (2 * m - 1) / alpha), v, math.asin(2 * m - 1)


def cantilever(k: int, mass: float = 0.0, dofs: str = "planar", section=STRIP):
    """The cantilever arm with a nonlinear beam model of k segments attached."""
    arm = sf.FlexibleArm.from_urdf(one_link_urdf(L, mass), dofs=dofs)
    beam = sf.BeamModel(arm, section, MATERIAL, nonlinear=True, segments=k)
    arm.set_deflection_model(beam)
    return arm, beam


def tip(arm, payload, theta=(0.0,), loads=()) -> np.ndarray:
    """Tip position in O0 by the arm's exact FK with the nonlinear rows."""
    with warnings.catch_warnings():  # large rotations: the eq (19) warning is not ours
        warnings.simplefilter("ignore", sf.LinearizationWarning)
        if loads:  # the arm's own tip_position takes loads with issue 17's arm API
            eps = arm.deflection_model(np.array(theta), payload, loads)
            return arm.forward_kinematics(np.array(theta), eps)[:3, 3]
        return arm.tip_position(np.array(theta), payload)


def motor_urdf(a: float, mass: float, inertia: float = 1e-12, branch: bool = False) -> str:
    """The massless horizontal cantilever with a motor of ``mass`` fixed at x = a on link1.

    ``branch``: the motor on a revolute side branch at a (held at neutral) instead of a
    fixed joint. Gravity of ``arm.model`` must be set along −y (the root is ``base_link``).
    """
    kind = "revolute" if branch else "fixed"
    limit = (
        '<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/>' if branch else ""
    )
    extra = f"""  <joint name="motor_joint" type="{kind}">
    <parent link="link1"/><child link="motor"/>
    <origin xyz="{a!r} 0 0" rpy="0 0 0"/>{limit}</joint>
  <link name="motor"><inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="{mass!r}"/>
    <inertia ixx="{inertia!r}" ixy="0" ixz="0" iyy="{inertia!r}" iyz="0" izz="{inertia!r}"/>
  </inertial></link>
</robot>"""
    return one_link_urdf(L, 1e-9 * mass, upright=False).replace("</robot>", extra)


# ---------------------------------- a chain with a mimic joint (test_arm, test_beam, test_statics)
MIMIC_CHAIN = """<?xml version="1.0"?>
<robot name="mimic_chain">
  <link name="base_link"/>
  <joint name="j1" type="revolute">
    <parent link="base_link"/><child link="l1"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/>
  </joint>
  <link name="l1"/>
  <joint name="j2" type="revolute">
    <parent link="l1"/><child link="l2"/><origin xyz="0.5 0 0"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/>
    <mimic joint="j1" multiplier="2.0" offset="0.1"/>
  </joint>
  <link name="l2"/>
  <joint name="j3" type="revolute">
    <parent link="l2"/><child link="l3"/><origin xyz="0.4 0 0"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1" velocity="1"/>
  </joint>
  <link name="l3"/>
  <joint name="tip_joint" type="fixed">
    <parent link="l3"/><child link="tip"/><origin xyz="0.3 0 0"/>
  </joint>
  <link name="tip"/>
</robot>
"""


# ------------ loads out of the reference arm's plane (test_loads and the modules that refuse them)
#: The advice that ends every refusal of a load out of a planar arm's plane.
OUT = (
    "which its in-plane rows (dx, dy, dphi) would drop; load the arm with dofs='spatial' to take it"
)


#: The reference arm's plane: its normal is world y (O0's z, each O_i^I's z).
WORLD = "is not in the plane of this planar arm (normal (0, -1, 0) in the world frame)"
LOCAL = "is not in the plane of this planar arm (normal (0, 0, 1) in the axes of frame 'tip')"
TIP_AXES = "is not in the plane of this planar arm (normal (0, 0, 1) in the tip frame's axes)"
#: The configuration of the refused calls [rad].
THETA = np.radians([20.0, 30.0])
PUSH_ALONG_NORMAL = sf.Wrench("tip", (0, 50, 0))
TWIST_IN_PLANE = sf.Wrench("tip", torque=(5, 0, 0))
TWIST_LOCAL = sf.Wrench("tip", torque=(5, 0, 0), expressed="local")
OFF_PLANE_BODY = sf.Payload(1.0, com=(0, 0, 0.1))
#: (payload, loads, message) of each load out of the reference arm's plane.
OUT_OF_PLANE = {
    "force along the normal": (
        1.0,
        [PUSH_ALONG_NORMAL],
        f"{PUSH_ALONG_NORMAL!r} {WORLD}: its force has -50 N along the normal, {OUT}",
    ),
    "torque about an in-plane axis": (
        1.0,
        [TWIST_IN_PLANE],
        f"{TWIST_IN_PLANE!r} {WORLD}: it has a moment (5, 0, 0) N·m about axes in the plane, {OUT}",
    ),
    "local torque about an in-plane axis": (
        1.0,
        [TWIST_LOCAL],
        f"{TWIST_LOCAL!r} {LOCAL}: it has a moment (5, 0, 0) N·m about axes in the plane, {OUT}",
    ),
    "payload com off the plane": (
        OFF_PLANE_BODY,
        [],
        f"Payload(1.0, com=(0.0, 0.0, 0.1)) {TIP_AXES}: its centre of mass is 0.1 m off the "
        f"plane (its weight's moment is out of the plane), {OUT}",
    ),
}


# -------------------------------- a section whose area underflows (test_sections, test_compliance)
class TinySection(sf.Section):
    """A section of the user's whose area underflows (as a too small shape would)."""

    area = 1e-320
    iy = iz = torsion_constant = 1e-12

    def shear_factor(self, poissons_ratio: float = 0.0) -> float:
        return 5.0 / 6.0

    def __repr__(self) -> str:
        return "TinySection()"


# --------------------------------- arms and the results a copy must give (test_threads, test_data)
def reference_arm(dofs: str = "planar", **options) -> sf.FlexibleArm:
    arm = sf.load_reference_arm(dofs)
    if options:
        arm.set_deflection_model(ReferenceRig.from_json().beam_model(arm, **options))
    return arm


def with_tubes(arm: sf.FlexibleArm, **options) -> sf.FlexibleArm:
    arm.set_deflection_model(
        sf.BeamModel(arm, sf.TubeSection(0.06, 0.003), sf.Material.aluminium(), **options)
    )
    return arm


#: Where :func:`copy_results` puts the IK's result: an iterate that stops at the IK's
#: tolerance (1e-10 m at the tip), so two computations that differ by round-off (with and
#: without a Pinocchio Data) may give iterates that differ within it.
COPY_IK = 11


def copy_results(arm: sf.FlexibleArm, modes: bool) -> list:
    """What a copy must give bit for bit: FK, deflections, Jacobians, IK, modes.

    A call the arm does not support (the compiled chain of a mimic joint on the chain)
    gives its error's message, which the copy must give too.
    """
    n = len(arm.joint_names)
    theta = np.radians(np.resize([50.0, -20.0, 20.0, 30.0], n))
    thetas = np.radians(np.resize([50.5, 12.25, 69.0, 60.0], (3, n)))
    payload, payloads = 1.3, np.array([0.0, 1.3, 3.0])
    eps = arm.deflection(theta, payload)
    body = sf.Payload(payload, com=(0.01, 0.02, 0.0), inertia=np.diag([1e-3, 2e-3, 3e-3]))
    loads = [sf.Wrench(arm.tip_frame, (1.0, -2.0, 0.0), (0.0, 0.0, 0.2), "local")]  # planar too
    direction = np.array([0.5, -1.0, 0.25])
    if arm.load_plane is not None:  # a planar arm takes forces in its plane only
        direction = direction - (direction @ arm.load_plane.normal) * arm.load_plane.normal
    row_loads = [sf.Wrench(arm.tip_frame, np.outer([1.0, -0.5, 2.0], direction))]
    target = arm.tip_position(theta, payload)  # (x, y, z): planar and spatial arms take it
    calls = [
        lambda: arm.forward_kinematics(theta, eps),
        lambda: arm.forward_kinematics(theta, eps, linearized=True),
        lambda: arm.forward_kinematics(theta, eps, frame=arm.joint_names[-1]),
        lambda: eps,
        lambda: arm.deflection_batch(thetas, payloads),
        lambda: arm.tip_position_batch(thetas, payloads, linearized=True),
        lambda: arm.forward_kinematics_batch(thetas, np.stack([eps] * 3)),
        lambda: arm.jacobian(theta, eps),
        lambda: arm.jacobian(theta, eps, linearized=True, wrt="deflection"),
        lambda: arm.total_jacobian(theta, payload),
        lambda: arm.deflection_model.jacobian(theta, payload),
        lambda: ik(arm.solve_ik(target, payload, theta0=theta + 0.05, raise_on_failure=False)),
        # issue 17: wrenches, payload bodies and compliant joints
        lambda: arm.deflection(theta, body, loads),
        lambda: arm.joint_deflection(theta, body, loads),
        lambda: arm.forward_kinematics(theta, eps, joint_deflection=arm.joint_deflection(theta)),
        lambda: arm.deflection_batch(thetas, body, loads=row_loads),
        lambda: arm.joint_deflection_batch(thetas, payloads, loads=row_loads),
        lambda: arm.tip_position_batch(thetas, payloads, loads=loads),
        lambda: arm.total_jacobian(theta, body, loads=loads),
    ]
    if modes:
        calls.append(lambda: ik(arm.modes(theta, payload, count=2, segments=2)))

    def ik(result: object) -> list:
        names = ("theta", "deflection", "iterations", "frequencies", "vectors")
        return [getattr(result, name) for name in names if hasattr(result, name)]

    out = []
    for call in calls:
        try:
            out.append(call())
        except (sf.UnsupportedJointError, sf.InvalidOptionError, TypeError) as err:
            out.append(f"{type(err).__name__}: {err}")  # what the model does not take
    return out


# ------------------------------------------- the five arms of the outputs kept (issue 20)
def chain20_arm() -> sf.FlexibleArm:
    """The generated 20-link spatial chain, every link a 50×4 mm aluminium tube."""
    arm = sf.FlexibleArm.from_urdf(sf.serial_chain_urdf(20), dofs="spatial")
    section, material = sf.TubeSection(0.05, 0.004), sf.Material.aluminium()
    arm.set_deflection_model(sf.BeamModel(arm, section, material))
    return arm


def mimic_arm() -> sf.FlexibleArm:
    """The reference arm with a side branch sliding on a prismatic mimic of joint2."""
    arm = sf.FlexibleArm.from_urdf(moving_branch_urdf(False, True), tip_frame="tip", dofs="spatial")
    return with_tubes(arm)


#: The five arms whose outputs the scale rewrite (issue 20) kept: with and without a
#: Pinocchio Data (tests/test_data.py), and against the stored outputs (tests/test_golden.py).
FIVE_ARMS = {
    "reference arm": reference_arm,
    "ur5": lambda: ur5_arm(beam=True),
    "panda": lambda: with_tubes(panda_arm()),
    "generated 20-link chain": chain20_arm,
    "prismatic mimic branch": mimic_arm,
}


def flat_results(value: object) -> list:
    """The leaves of :func:`copy_results`' nested lists, in order."""
    if isinstance(value, list):
        return [x for item in value for x in flat_results(item)]
    return [value]


def relative_error(a: object, b: object) -> float:
    """Largest deviation of ``a`` from ``b`` over the largest magnitude of ``b``."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    assert a.shape == b.shape, f"shape {a.shape} != {b.shape}"
    if not a.size:
        return 0.0
    return float(np.abs(a - b).max() / max(np.abs(b).max(), 1e-300))
