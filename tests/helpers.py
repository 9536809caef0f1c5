"""Shared assertions and fixtures data for the semiflex_pin tests."""

from __future__ import annotations

import functools
import re
from pathlib import Path

import numpy as np
import pytest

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
        sections = {
            "upper_arm_link": sf.TubeSection(0.06, 0.003),
            "forearm_link": sf.TubeSection(0.05, 0.003),
        }
        arm.set_deflection_model(sf.BeamModel(arm, sections, sf.Material.aluminium()))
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


# ---------------------------------------------------------------------- the CLI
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
