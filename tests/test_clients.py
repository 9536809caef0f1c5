"""The written extended URDF in independent clients: MuJoCo, PyBullet, Gazebo's converter.

Issue 19, item 13. Each robot (example-robot-data's ur5 and panda, the reference arm) is
extended, written with the stand-in mass of massless links and absolute mesh paths, and
loaded by the client itself; the total mass is the source robot's (from a plain Pinocchio
model of the source URDF) plus the stated tiny mass, and the poses are the client's own
forward kinematics compared with :meth:`~semiflex_pin.arm.FlexibleArm.forward_kinematics`.
Gazebo's URDF-to-SDFormat conversion is libsdformat's, through a small C++ program built
with g++ when ``libsdformat-dev`` (Debian) is installed.
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from helpers import REFERENCE_URDF, assert_close, robot_urdf
from lxml import etree

import semiflex_pin as sf
from semiflex_pin.urdf import SIMULATOR_MASS

#: name -> (source URDF or example-robot-data name, from_urdf keywords, last moving link)
ROBOTS = {
    "ur5": (
        "ur5",
        {
            "flexible_links": ["upper_arm_link", "forearm_link"],
            "dofs": "spatial",
            "tip_frame": "tool0",
        },
        "wrist_3_link",
    ),
    "panda": (
        "panda",
        {
            "flexible_links": ["panda_link2", "panda_link4"],
            "dofs": "spatial",
            "tip_frame": "panda_hand",
        },
        "panda_link7",
    ),
    "reference": (REFERENCE_URDF, {"tip_frame": "tip"}, "link2"),
}


class Written:
    """An extended robot written for the clients, and what they must find in it."""

    def __init__(self, name: str, folder: Path) -> None:
        source, kw, self.last_link = ROBOTS[name]
        if isinstance(source, str):
            source = robot_urdf(source)
        self.source = Path(source)
        self.arm = sf.FlexibleArm.from_urdf(self.source, **kw)
        self.path = self.arm.save_urdf(
            folder / f"{name}.urdf", tiny_mass=SIMULATOR_MASS, meshes="absolute"
        )
        self.filled = self.arm.extended.massless_links()
        plain = pin.buildModelFromUrdf(str(self.source))
        self.source_mass = sum(inertia.mass for inertia in plain.inertias)
        self.mass = self.source_mass + SIMULATOR_MASS * len(self.filled)
        rng = np.random.default_rng(len(name))
        n, rows = len(self.arm.joint_names), len(self.arm.flexible_links)
        k = 6 if self.arm.dofs == "spatial" else 3
        self.samples = [
            (rng.uniform(-1.2, 1.2, n), rng.normal(0.0, 1e-2, (rows, k))) for _ in range(4)
        ]

    def joint_values(self, theta, deflection) -> dict[str, float]:
        """Every 1-DOF joint's value by name, from the arm's own configuration q."""
        model = self.arm.model
        q = self.arm.configuration(theta, deflection)
        return {model.names[j]: float(q[model.joints[j].idx_q]) for j in range(1, model.njoints)}


@pytest.fixture(scope="module", params=list(ROBOTS))
def written(request, tmp_path_factory) -> Written:
    return Written(request.param, tmp_path_factory.mktemp(request.param))


def test_the_file_has_mass_and_usable_limits_everywhere(written):
    root = etree.parse(str(written.path)).getroot()
    links = {link.get("name"): link for link in root.findall("link")}
    for name in written.filled:
        assert float(links[name].find("inertial/mass").get("value")) == SIMULATOR_MASS
    virtual = [j for info in written.arm.extended.flexible for j in info.joints]
    for joint in root.findall("joint"):
        if joint.get("name") in virtual:
            limit = joint.find("limit")
            assert float(limit.get("effort")) > 0 and float(limit.get("velocity")) > 0
    for mesh in root.iter("mesh"):
        assert Path(mesh.get("filename")).is_absolute() and Path(mesh.get("filename")).is_file()
    # the file is the model plus the stated masses: Pinocchio reads the same kinematics
    model = pin.buildModelFromUrdf(str(written.path))
    assert sum(i.mass for i in model.inertias) == pytest.approx(written.mass, rel=1e-12)


def test_yourdfpy_loads_it_with_its_meshes_and_poses(written, tmp_path):
    import yourdfpy

    urdf = yourdfpy.URDF.load(str(written.path))
    assert len(urdf.scene.geometry) > 0
    arm = written.arm
    for theta, eps in written.samples:
        values = written.joint_values(theta, eps)
        urdf.update_cfg({name: values[name] for name in urdf.actuated_joint_names})
        pose = urdf.get_transform(arm.tip_frame, arm.base_frame)
        assert_close(pose, arm.forward_kinematics(theta, eps), atol=1e-15)
    if written.source.suffix == ".urdf" and "package://" in written.source.read_text():
        # package:// names kept: yourdfpy loads the file without a mesh, and without a word
        kept = yourdfpy.URDF.load(str(arm.save_urdf(tmp_path / "kept.urdf")))
        assert len(kept.scene.geometry) == 0


def _mj_pose(mujoco, model, data, body: str) -> np.ndarray:
    b = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body)
    assert b >= 0, body
    T = np.eye(4)
    T[:3, :3] = data.xmat[b].reshape(3, 3)
    T[:3, 3] = data.xpos[b]
    return T


def test_mujoco_compiles_it_with_the_mass_and_poses(written):
    mujoco = pytest.importorskip("mujoco")
    mujoco.MjModel.from_xml_path(str(written.path))  # as a user loads it
    spec = mujoco.MjSpec.from_file(str(written.path))
    spec.compiler.fusestatic = False  # keep the fixed bodies (the base, the tip) as bodies
    model = spec.compile()
    assert model.body_mass.sum() == pytest.approx(written.mass, rel=1e-9)
    data = mujoco.MjData(model)
    arm = written.arm
    for theta, eps in written.samples:
        values = written.joint_values(theta, eps)
        for j in range(model.njnt):
            name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, j)
            data.qpos[model.jnt_qposadr[j]] = values[name]
        mujoco.mj_kinematics(model, data)
        base = _mj_pose(mujoco, model, data, arm.base_frame)
        tip = np.linalg.solve(base, _mj_pose(mujoco, model, data, arm.tip_frame))
        assert_close(tip, arm.forward_kinematics(theta, eps), atol=1e-13)


def test_mujoco_refuses_the_massless_file(written, tmp_path):
    mujoco = pytest.importorskip("mujoco")
    bare = written.arm.save_urdf(tmp_path / "bare.urdf", meshes="absolute")
    with pytest.raises(ValueError, match="mass and inertia of moving bodies must be larger"):
        mujoco.MjModel.from_xml_path(str(bare))


def _pb_pose(p, body: int, link: int, client: int) -> np.ndarray:
    if link == -1:  # the root: its link frame from its centre-of-mass frame
        com, orn = p.getBasePositionAndOrientation(body, physicsClientId=client)
        local_pos, local_orn = p.getDynamicsInfo(body, -1, physicsClientId=client)[3:5]
        inv = p.invertTransform(local_pos, local_orn)
        pos, orn = p.multiplyTransforms(com, orn, *inv)
    else:
        state = p.getLinkState(body, link, computeForwardKinematics=True, physicsClientId=client)
        pos, orn = state[4], state[5]
    T = np.eye(4)
    T[:3, :3] = np.reshape(p.getMatrixFromQuaternion(orn), (3, 3))
    T[:3, 3] = pos
    return T


def test_pybullet_loads_it_with_the_mass_and_poses(written):
    p = pytest.importorskip("pybullet")
    client = p.connect(p.DIRECT)
    try:
        body = p.loadURDF(str(written.path), physicsClientId=client)
        count = p.getNumJoints(body, physicsClientId=client)
        mass = sum(p.getDynamicsInfo(body, i, physicsClientId=client)[0] for i in range(-1, count))
        assert mass == pytest.approx(written.mass, rel=1e-9)
        index = {p.getBodyInfo(body, physicsClientId=client)[0].decode(): -1}
        joints = {}
        for i in range(count):
            info = p.getJointInfo(body, i, physicsClientId=client)
            index[info[12].decode()] = i
            joints[info[1].decode()] = i
            if info[2] != p.JOINT_FIXED:
                assert info[10] > 0 and info[11] > 0  # effort and velocity limits
        arm = written.arm
        for theta, eps in written.samples:
            for name, value in written.joint_values(theta, eps).items():
                p.resetJointState(body, joints[name], value, physicsClientId=client)
            base = _pb_pose(p, body, index[arm.base_frame], client)
            tip = np.linalg.solve(base, _pb_pose(p, body, index[arm.tip_frame], client))
            assert_close(tip, arm.forward_kinematics(theta, eps), atol=1e-6)
    finally:
        p.disconnect(client)


def test_copied_meshes_load_in_pybullet(tmp_path):
    p = pytest.importorskip("pybullet")
    written = Written("ur5", tmp_path)
    (tmp_path / "copy").mkdir()
    out = written.arm.save_urdf(
        tmp_path / "copy" / "ur5.urdf", tiny_mass=SIMULATOR_MASS, meshes="copy"
    )
    names = {m.get("filename") for m in etree.parse(str(out)).getroot().iter("mesh")}
    assert names and all(n.startswith("ur5_meshes/") and (out.parent / n).is_file() for n in names)
    client = p.connect(p.DIRECT)
    try:
        body = p.loadURDF(str(out), physicsClientId=client)
        assert p.getNumJoints(body, physicsClientId=client) > 0
    finally:
        p.disconnect(client)


# ---------------------------------------------------------------------- Gazebo (sdformat)
@pytest.fixture(scope="module")
def sdformat_probe(tmp_path_factory) -> Path:
    """The C++ probe of libsdformat's URDF conversion, built once (skip without the library)."""
    if shutil.which("g++") is None or shutil.which("pkg-config") is None:
        pytest.skip("needs g++ and pkg-config")
    flags = subprocess.run(
        ["pkg-config", "--cflags", "--libs", "sdformat12"], capture_output=True, text=True
    )
    if flags.returncode != 0:
        pytest.skip("needs libsdformat (Debian: apt-get install libsdformat-dev)")
    exe = tmp_path_factory.mktemp("sdformat") / "probe"
    source = Path(__file__).with_name("sdformat_probe.cc")
    subprocess.run(["g++", str(source), "-o", str(exe), *flags.stdout.split()], check=True)
    return exe


def _convert(probe: Path, urdf: Path, *poses: str) -> dict:
    out = subprocess.run(
        [str(probe), str(urdf), *poses], capture_output=True, text=True, check=False
    ).stdout
    found: dict = {"errors": [], "links": {}, "poses": {}}
    for line in out.splitlines():
        kind, _, rest = line.partition(" ")
        if kind == "error":
            found["errors"].append(rest)
        elif kind == "link":
            name, mass = rest.rsplit(" ", 1)
            found["links"][name] = float(mass)
        elif kind == "pose":
            name, *values = rest.split()
            found["poses"][name] = [float(v) for v in values]
    return found


def test_gazebo_converts_it_whole(written, sdformat_probe):
    arm = written.arm
    found = _convert(sdformat_probe, written.path, written.last_link, arm.base_frame)
    assert found["errors"] == []
    moving = [
        j.find("child").get("link")
        for j in etree.parse(str(written.path)).getroot().findall("joint")
        if j.get("type") != "fixed"
    ]
    assert set(moving) <= set(found["links"])  # no link below a virtual one is dropped
    assert sum(found["links"].values()) == pytest.approx(written.mass, rel=1e-9)
    x, y, z, w, qx, qy, qz = found["poses"][written.last_link]
    pose = pin.XYZQUATToSE3(np.array([x, y, z, qx, qy, qz, w])).homogeneous
    zero = np.zeros(len(arm.joint_names))
    # sdformat composes the poses through quaternions: ur5's pitch of pi/2 costs 1e-11
    assert_close(pose, arm.forward_kinematics(zero, frame=written.last_link), atol=1e-10)


def test_gazebo_cuts_the_massless_file(sdformat_probe, tmp_path):
    arm = sf.FlexibleArm.from_urdf(REFERENCE_URDF, tip_frame="tip")
    found = _convert(sdformat_probe, arm.save_urdf(tmp_path / "bare.urdf"))
    assert "link2" not in found["links"]  # cut at link1_ideal, which has no inertia
    assert "link2" in _convert(sdformat_probe, REFERENCE_URDF)["links"]  # the bundled file
