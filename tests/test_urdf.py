"""Tests of semiflex_pin.urdf: inserting virtual deflection joints, and URDFs from DH tables."""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from helpers import REFERENCE_URDF, assert_close, raises_exactly, robot_urdf, run_isolated
from lxml import etree

import semiflex_pin as sf
from semiflex_pin.urdf import extend_urdf, load_urdf

LINKS = "world, base_link, link1, link2, tip"


def test_planar_insertion_layout():
    ext = extend_urdf(REFERENCE_URDF)
    assert ext.base_link == "base_link" and ext.tip_link == "tip"
    assert ext.actuated_joints == ("joint1", "joint2")
    info = ext.flexible[0]
    assert (info.link, info.distal_joint, info.ideal_frame, info.actual_frame) == (
        "link1",
        "joint2",
        "link1_ideal",
        "link1_actual",
    )
    assert info.joints == ("link1_dx", "link1_dy", "link1_dphi")
    assert ext.flexible[1].distal_joint == "tip_joint"
    joints = ext.urdf.joint_map
    assert joints["joint2"].parent == "link1_actual"
    assert_close(joints["joint2"].origin, np.eye(4), atol=0)
    assert_close(joints["link1_ideal_joint"].origin[:3, 3], [0.5, 0, 0], atol=0)
    assert [joints[j].type for j in info.joints] == ["prismatic", "prismatic", "revolute"]
    assert [tuple(joints[j].axis) for j in info.joints] == [(1, 0, 0), (0, 1, 0), (0, 0, 1)]
    assert ext.urdf.link_map["link1_dx_link"].inertial is None


def test_spatial_insertion_order():
    ext = extend_urdf(REFERENCE_URDF, dofs="spatial")
    info = ext.flexible[1]
    assert info.joints == tuple(f"link2_{s}" for s in ("dx", "dy", "dz", "dphi", "dbeta", "dpsi"))
    assert info.rows == tuple(f"link2_{s}" for s in ("dx", "dy", "dz", "dpsi", "dbeta", "dphi"))
    axes = [tuple(ext.urdf.joint_map[j].axis) for j in info.joints]
    assert axes == [(1, 0, 0), (0, 1, 0), (0, 0, 1), (0, 0, 1), (0, 1, 0), (1, 0, 0)]


def test_source_is_not_modified():
    urdf, _ = load_urdf(REFERENCE_URDF)
    n = len(urdf.robot.joints)
    extend_urdf(urdf)
    assert len(urdf.robot.joints) == n


def test_choose_one_link():
    ext = extend_urdf(REFERENCE_URDF, flexible_links=["link2"])
    assert [i.link for i in ext.flexible] == ["link2"]
    assert ext.urdf.joint_map["joint2"].parent == "link1"


def test_links_are_sorted_in_chain_order():
    ext = extend_urdf(REFERENCE_URDF, flexible_links=["link2", "link1"])
    assert [i.link for i in ext.flexible] == ["link1", "link2"]


def test_saved_urdf_loads_in_pinocchio_and_yourdfpy(tmp_path):
    import yourdfpy

    path = extend_urdf(REFERENCE_URDF, dofs="spatial").save(tmp_path / "out.urdf")
    model = pin.buildModelFromUrdf(str(path))
    assert model.nq == 14
    robot = yourdfpy.URDF.load(str(path), build_scene_graph=True, load_meshes=False)
    assert robot.num_actuated_joints == 14


def test_urdf_from_dh_layout():
    xml = sf.urdf_from_dh([(0.0, 0.0, 0.5, 0.0), (0.1, 0.0, 0.4, 0.0)])
    urdf, _ = load_urdf(xml)
    assert [link.name for link in urdf.robot.links] == [
        "base_link",
        "link1",
        "frame1",
        "link2",
        "tip",
    ]
    arm = sf.FlexibleArm.from_urdf(xml)
    assert arm.flexible_links == ("link1", "link2")
    assert_close(arm.link_lengths, [0.5, 0.4], atol=1e-15)
    # offset of joint 2 rotates link 2 after link 1's deflection block
    T = arm.forward_kinematics([0.0, -0.1])
    assert_close(T[:3, 3], [0.9, 0, 0], atol=1e-15)


def test_package_mesh_paths_are_kept(tmp_path):
    src = str(robot_urdf("ur5"))
    path = extend_urdf(src, flexible_links=["forearm_link"], tip_frame="tool0").save(
        tmp_path / "ur5_flex.urdf"
    )
    text = path.read_text()
    assert "package://example-robot-data/robots/ur_description/meshes/ur5/visual/" in text


# ---------------------------------------------------------------- bad input
def test_missing_file(tmp_path):
    missing = tmp_path / "nope.urdf"
    with raises_exactly(sf.ModelLoadError, f"URDF file not found: '{missing}'"):
        sf.FlexibleArm.from_urdf(missing)


def test_malformed_xml(tmp_path):
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'></robot>")
    with pytest.raises(sf.ModelLoadError, match=f"^malformed URDF '{bad}': Opening and ending tag"):
        sf.FlexibleArm.from_urdf(bad)


def test_not_a_robot(tmp_path):
    bad = tmp_path / "bad.urdf"
    bad.write_text("<sdf/>")
    with raises_exactly(
        sf.ModelLoadError, f"malformed URDF '{bad}': root element is <sdf>, expected <robot>"
    ):
        extend_urdf(bad)


def test_joint_naming_a_missing_link():
    xml = REFERENCE_URDF.read_text().replace('<child link="link2"/>', '<child link="link9"/>')
    with raises_exactly(
        sf.ModelLoadError,
        "malformed URDF <string>: joint 'joint2' names child link 'link9', which does not exist",
    ):
        extend_urdf(xml)


def test_unknown_link():
    with raises_exactly(sf.UnknownNameError, f"unknown link 'link3'; links are: {LINKS}"):
        extend_urdf(REFERENCE_URDF, flexible_links=["link1", "link3"])


def test_unknown_tip_frame():
    with raises_exactly(
        sf.UnknownNameError, f"tip frame 'tool0' is not a link of this URDF; links are: {LINKS}"
    ):
        sf.FlexibleArm.from_urdf(REFERENCE_URDF, tip_frame="tool0")


def test_link_without_distal_frame():
    with raises_exactly(
        sf.TopologyError,
        "link 'tip' has no distal frame on the chain from 'world' to 'tip': it must be a link "
        "of that chain other than the tip",
    ):
        extend_urdf(REFERENCE_URDF, flexible_links=["tip"])


def test_branch_without_tip_frame():
    with raises_exactly(
        sf.TopologyError,
        "the chain branches at link 'wrist_3_link' into joints ee_fixed_joint, "
        "wrist_3_link-tool0_fixed_joint: name the tip frame (tip_frame= in Python, --tip on the "
        "command line); candidate tip frames: ee_link, tool0 (or a link of the chain up to "
        "'wrist_3_link')",
    ):
        sf.FlexibleArm.from_urdf(robot_urdf("ur5"), tip_frame=None)


def test_bad_dofs():
    with raises_exactly(sf.InvalidOptionError, "dofs must be 'planar' or 'spatial', got 'full'"):
        sf.FlexibleArm.from_urdf(REFERENCE_URDF, dofs="full")


def test_link_named_twice():
    with raises_exactly(
        sf.InvalidOptionError, "flexible_links names a link twice: ['link1', 'link1']"
    ):
        extend_urdf(REFERENCE_URDF, flexible_links=["link1", "link1"])


def test_extending_twice_is_refused(tmp_path):
    path = extend_urdf(REFERENCE_URDF).save(tmp_path / "ext.urdf")
    with pytest.raises(
        sf.TopologyError, match=r"^link 'link1' cannot be extended: the URDF already has \["
    ):
        extend_urdf(path, flexible_links=["link1"])


@pytest.mark.parametrize("jtype", ["floating", "planar"])
def test_unsupported_joint_types(jtype):
    xml = REFERENCE_URDF.read_text().replace(
        'name="world_to_base" type="fixed"', f'name="world_to_base" type="{jtype}"'
    )
    with raises_exactly(
        sf.UnsupportedJointError,
        f"joint 'world_to_base' is of type '{jtype}'; semiflex_pin supports revolute, "
        "continuous, prismatic and fixed joints (a floating base is not supported: remove the "
        "world joint or fix it)",
    ):
        sf.FlexibleArm.from_urdf(xml)


def test_bad_dh_tables():
    with raises_exactly(
        sf.ShapeError,
        "DH table must have shape (n, 4) with rows (theta_offset, d, a, alpha), got shape (2, 3)",
    ):
        sf.urdf_from_dh([[0, 0, 1], [0, 0, 1]])
    with raises_exactly(sf.NonFiniteError, "DH table row 1 is not finite: [0.0, nan, 1.0, 0.0]"):
        sf.urdf_from_dh([[0, 0, 1, 0], [0, np.nan, 1, 0]])


# ---------------------------------------------------------------- kinematic loops (issue 9, 1)
BACK_JOINT = '<joint name="back" type="fixed"><parent link="link2"/><child link="link1"/></joint>\n'
LOOP_MESSAGE = (
    "the URDF has a kinematic loop through joints 'joint2' (link1 -> link2), 'back' "
    "(link2 -> link1): semiflex_pin needs a tree (every link reached from the root by one "
    "path); remove one of these joints"
)
CYCLE_MESSAGE = (
    "the URDF has a kinematic loop through joints 'joint1' (link2 -> link1), 'joint2' "
    "(link1 -> link2): semiflex_pin needs a tree (every link reached from the root by one "
    "path); remove one of these joints"
)


def looped_reference() -> str:
    return REFERENCE_URDF.read_text().replace("</robot>", BACK_JOINT + "</robot>")


def cycled_reference() -> str:
    xml = REFERENCE_URDF.read_text()
    return xml.replace(
        '<parent link="base_link"/><child link="link1"/>',
        '<parent link="link2"/><child link="link1"/>',
    )


def diamond_reference() -> str:
    # a four-bar written as a diamond: link2 hangs from link1 and from base_link
    return REFERENCE_URDF.read_text().replace(
        "</robot>",
        '<joint name="strut" type="revolute"><parent link="base_link"/><child link="link2"/>'
        '<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>'
        "</robot>",
    )


def self_looped_reference() -> str:
    return REFERENCE_URDF.read_text().replace(
        "</robot>",
        '<joint name="self" type="fixed"><parent link="tip"/><child link="tip"/></joint></robot>',
    )


def two_parents_reference() -> str:
    return REFERENCE_URDF.read_text().replace(
        "</robot>",
        '<link name="stand"/><joint name="stand_joint" type="fixed"><parent link="stand"/>'
        '<child link="link2"/></joint></robot>',
    )


LOOPS = (
    (looped_reference, LOOP_MESSAGE),
    (cycled_reference, CYCLE_MESSAGE),
    (
        diamond_reference,
        "the URDF has a kinematic loop through joints 'joint1' (base_link -> link1), 'joint2' "
        "(link1 -> link2), 'strut' (base_link -> link2): semiflex_pin needs a tree (every link "
        "reached from the root by one path); remove one of these joints",
    ),
    (
        self_looped_reference,
        "the URDF has a kinematic loop through joints 'self' (tip -> tip): semiflex_pin needs a "
        "tree (every link reached from the root by one path); remove one of these joints",
    ),
    (
        two_parents_reference,
        "link 'link2' has 2 parent joints (joint2, stand_joint): in a URDF every link but the "
        "root has exactly one",
    ),
)


def test_kinematic_loops_are_refused_at_once(tmp_path):
    # loops hung with memory growing past 1 GB: run capped, in a fresh interpreter
    paths = []
    for k, (make, _) in enumerate(LOOPS):
        paths.append(tmp_path / f"loop{k}.urdf")
        paths[-1].write_text(make())
    out = tmp_path / "out.urdf"
    code = (
        "import semiflex_pin as sf\n"
        "from semiflex_pin.cli import main\n"
        f"for path in {[str(p) for p in paths]!r}:\n"
        "    try:\n"
        "        sf.FlexibleArm.from_urdf(path)\n"
        "    except sf.TopologyError as err:\n"
        "        print(err)\n"
        f"    print(main(['extend', path, '-o', {str(out)!r}, '--tip', 'tip']))\n"
    )
    proc = run_isolated(code)
    messages = [message for _, message in LOOPS]
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.splitlines() == [line for m in messages for line in (m, "2")]
    assert proc.stderr.splitlines() == [f"semiflex: error: {m}" for m in messages]
    assert not out.exists()


def test_loops_never_reach_yourdfpy_or_pinocchio(monkeypatch):
    import yourdfpy

    def refuse(*args, **kwargs):
        raise AssertionError("reached")

    monkeypatch.setattr(yourdfpy.URDF, "load", refuse)
    monkeypatch.setattr(pin, "buildModelFromXML", refuse)
    for make, message in LOOPS[:2]:
        with raises_exactly(sf.TopologyError, message):
            sf.FlexibleArm.from_urdf(make())


# ---------------------------------------------------------------- everything else kept (3)
def _canonical(root) -> bytes:
    """C14N of a tree (comments kept) with whitespace-only text and tails dropped."""
    root = copy.deepcopy(root)
    for el in root.iter():
        if el.text is not None and not el.text.strip():
            el.text = None
        if el.tail is not None and not el.tail.strip():
            el.tail = None
    return etree.tostring(root, method="c14n", with_comments=True)


def assert_only_blocks_inserted(source: Path | str, ext) -> None:
    """The extended URDF is the source plus the inserted blocks, with the distal joints'
    <parent> and <origin> as the only edits: compared as XML trees, element by element."""
    text = source.read_bytes() if isinstance(source, Path) else source.encode()
    original = etree.fromstring(text)
    extended = etree.fromstring(ext.to_xml_string().encode())
    names = {el.get("name") for el in original if el.tag in ("link", "joint")}
    inserted = {el.get("name") for el in extended if el.tag in ("link", "joint")} - names
    expected = set()
    for info in ext.flexible:
        bodies = [f"{j}_link" for j in info.joints[:-1]]
        expected |= {info.ideal_frame, f"{info.link}_ideal_joint", *info.joints, *bodies}
        expected.add(info.actual_frame)
    assert inserted == expected
    for el in list(extended):
        if el.tag in ("link", "joint") and el.get("name") in inserted:
            extended.remove(el)
    for info in ext.flexible:
        (new,) = extended.xpath("joint[@name=$n]", n=info.distal_joint)
        (old,) = original.xpath("joint[@name=$n]", n=info.distal_joint)
        assert new.find("parent").get("link") == info.actual_frame
        (ideal,) = etree.fromstring(ext.to_xml_string().encode()).xpath(
            "joint[@name=$n]", n=f"{info.link}_ideal_joint"
        )
        if old.find("origin") is None:
            assert new.find("origin") is None and ideal.find("origin") is None
        else:  # the origin moved to the fixed joint of O_i^I as written; identity left
            assert dict(ideal.find("origin").attrib) == dict(old.find("origin").attrib)
            assert dict(new.find("origin").attrib) == {"xyz": "0 0 0", "rpy": "0 0 0"}
            new.replace(new.find("origin"), copy.deepcopy(old.find("origin")))
        new.find("parent").set("link", old.find("parent").get("link"))
    assert _canonical(extended) == _canonical(original)


@pytest.mark.parametrize(
    ("robot", "tip", "dofs"),
    [
        ("panda", "panda_hand", "planar"),
        ("ur5", "tool0", "spatial"),
        ("tiago", "arm_7_link", "planar"),
    ],
)
def test_extend_keeps_every_element_of_real_robots(robot, tip, dofs, tmp_path):
    path = robot_urdf(robot)
    ext = extend_urdf(path, dofs=dofs, tip_frame=tip)
    assert_only_blocks_inserted(path, ext)
    # and the saved file (package:// mesh paths untouched) is that same tree
    saved = ext.save(tmp_path / "out.urdf")
    assert_only_blocks_inserted(path, extend_urdf(path, dofs=dofs, tip_frame=tip))
    assert saved.read_text() == ext.to_xml_string()


def test_extend_keeps_unknown_elements_attributes_and_comments():
    xml = (
        REFERENCE_URDF.read_text()
        .replace(
            '<joint name="joint2" type="revolute">',
            '<joint name="joint2" type="revolute" vendor:id="7" xmlns:vendor="urn:x">\n'
            "    <!-- the elbow -->\n"
            '    <safety_controller k_position="100" soft_lower_limit="-2"/>\n'
            '    <calibration rising="0.1"/>\n'
            '    <dynamics damping="0.5" friction="0.1"/>',
        )
        .replace(
            "</robot>",
            '  <transmission name="t2"><type>SimpleTransmission</type>'
            '<joint name="joint2"><hardwareInterface>Effort</hardwareInterface></joint>'
            "</transmission>\n"
            '  <gazebo reference="link2"><material>Gazebo/Blue</material></gazebo>\n'
            "  <!-- end -->\n</robot>",
        )
    )
    ext = extend_urdf(xml, dofs="spatial")
    assert_only_blocks_inserted(xml, ext)
    text = ext.to_xml_string()
    assert "<!-- Generated by `python -m semiflex_pin.paper.rig`" in text.splitlines()[1]


def test_extended_urdf_stays_indented():
    lines = extend_urdf(REFERENCE_URDF, flexible_links=["link1"]).to_xml_string().splitlines()
    start = lines.index('  <link name="link1_ideal"/>')
    assert lines[start : start + 14] == [
        '  <link name="link1_ideal"/>',
        '  <joint name="link1_ideal_joint" type="fixed">',
        '    <parent link="link1"/>',
        '    <child link="link1_ideal"/>',
        '    <origin xyz="0.5 0 0" rpy="0 0 0"/>',
        "  </joint>",
        '  <link name="link1_dx_link"/>',
        '  <joint name="link1_dx" type="prismatic">',
        '    <parent link="link1_ideal"/>',
        '    <child link="link1_dx_link"/>',
        '    <origin xyz="0 0 0" rpy="0 0 0"/>',
        '    <axis xyz="1 0 0"/>',
        '    <limit effort="1000000.0" velocity="1000.0" lower="-10.0" upper="10.0"/>',
        "  </joint>",
    ]
    assert '  <joint name="joint2" type="revolute">' in lines
    # a source without any indentation comes out indented
    flat = extend_urdf(sf.urdf_from_dh([(0, 0, 0.5, 0)]).replace("\n", "").replace("  ", ""))
    assert '\n  <link name="link1_ideal"/>\n' in flat.to_xml_string()


# ---------------------------------------------------------------- mesh paths (4)
STL = "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\n"
STL += "endloop\nendfacet\nendsolid t\n"


def test_relative_mesh_paths_follow_the_saved_file(tmp_path):
    robot = tmp_path / "robot"
    (robot / "urdf").mkdir(parents=True)
    (robot / "meshes").mkdir()
    (robot / "meshes" / "bar.stl").write_text(STL)
    (robot / "meshes" / "skin.png").write_bytes(b"")
    absolute = robot / "meshes" / "bar.stl"
    xml = REFERENCE_URDF.read_text()
    visuals = (
        '<geometry><mesh filename="../meshes/bar.stl"/></geometry>',
        f'<geometry><mesh filename="file://{absolute}"/></geometry>',
    )
    xml = xml.replace('<geometry><box size="0.5 0.04631 0.04"/></geometry>', visuals[0], 1)
    xml = xml.replace('<geometry><box size="0.4 0.04631 0.04"/></geometry>', visuals[1], 1)
    xml = xml.replace(
        '<material name="link1_colour">',
        '<material name="link1_colour"><texture filename="../meshes/skin.png"/>',
    )
    xml = xml.replace(
        '<geometry><box size="0.5 0.04631 0.04"/></geometry>',
        '<geometry><mesh filename="package://robot/meshes/bar.stl"/></geometry>',
    )
    source = robot / "urdf" / "r.urdf"
    source.write_text(xml)
    arm = sf.FlexibleArm.from_urdf(source)
    (tmp_path / "elsewhere" / "deep").mkdir(parents=True)
    saved = arm.save_urdf(tmp_path / "elsewhere" / "deep" / "r_flex.urdf")

    def files(path: Path) -> list[str]:
        tree = etree.parse(str(path))
        return [el.get("filename") for el in tree.iter("mesh", "texture")]

    assert files(source) == [
        "../meshes/bar.stl",
        "../meshes/skin.png",
        "package://robot/meshes/bar.stl",
        f"file://{absolute}",
    ]
    assert files(saved) == [
        "../../robot/meshes/bar.stl",
        "../../robot/meshes/skin.png",
        "package://robot/meshes/bar.stl",
        f"file://{absolute}",
    ]
    for old, new in zip(files(source)[:2], files(saved)[:2]):
        assert (saved.parent / new).resolve() == (source.parent / old).resolve()
    # the saved file loads with its meshes from its own folder (package:// from tmp_path)
    model = pin.buildModelFromUrdf(str(saved))
    for kind, count in ((pin.GeometryType.VISUAL, 2), (pin.GeometryType.COLLISION, 1)):
        dirs = [str(saved.parent), str(tmp_path)]
        geoms = pin.buildGeomFromUrdf(model, str(saved), kind, package_dirs=dirs)
        meshes = [g.meshPath for g in geoms.geometryObjects if g.meshPath != "BOX"]
        assert [Path(m).resolve() for m in meshes] == [absolute.resolve()] * count
    in_memory = etree.fromstring(arm.extended.to_xml_string().encode())
    assert [el.get("filename") for el in in_memory.iter("mesh", "texture")] == files(source)


def test_relative_mesh_paths_of_an_xml_string_are_kept(tmp_path):
    xml = REFERENCE_URDF.read_text().replace(
        '<box size="0.5 0.04631 0.04"/>', '<mesh filename="../meshes/bar.stl"/>', 1
    )
    (tmp_path / "sub").mkdir()
    path = extend_urdf(xml).save(tmp_path / "sub" / "out.urdf")
    assert 'filename="../meshes/bar.stl"' in path.read_text()


def _meshed_robot(tmp_path: Path) -> Path:
    """The reference arm with meshes named three ways and a texture, in ``tmp_path/robot``."""
    robot = tmp_path / "robot"
    for folder in ("urdf", "meshes", "other"):
        (robot / folder).mkdir(parents=True)
    (robot / "meshes" / "bar.stl").write_text(STL)
    (robot / "other" / "bar.stl").write_text(STL.replace("solid", "solid other", 1))
    (robot / "meshes" / "skin.png").write_bytes(b"png")
    xml = REFERENCE_URDF.read_text()
    box1 = '<geometry><box size="0.5 0.04631 0.04"/></geometry>'
    box2 = '<geometry><box size="0.4 0.04631 0.04"/></geometry>'
    xml = xml.replace(box1, '<geometry><mesh filename="../meshes/bar.stl"/></geometry>', 1)
    xml = xml.replace(
        box1, '<geometry><mesh filename="package://robot/meshes/bar.stl"/></geometry>'
    )
    xml = xml.replace(box2, '<geometry><mesh filename="../other/bar.stl"/></geometry>', 1)
    xml = xml.replace(
        '<material name="link1_colour">',
        '<material name="link1_colour"><texture filename="../meshes/skin.png"/>',
    )
    source = robot / "urdf" / "r.urdf"
    source.write_text(xml)
    return source


def _files(path: Path) -> list[str]:
    return [el.get("filename") for el in etree.parse(str(path)).iter("mesh", "texture")]


def test_meshes_written_as_absolute_paths_or_copies(tmp_path):
    source = _meshed_robot(tmp_path)
    arm = sf.FlexibleArm.from_urdf(source)  # package:// found in a parent of the file
    robot = tmp_path / "robot"
    bar, other, skin = (
        robot / "meshes" / "bar.stl",
        robot / "other" / "bar.stl",
        robot / "meshes" / "skin.png",
    )
    out = tmp_path / "out"
    out.mkdir()
    absolute = arm.save_urdf(out / "abs.urdf", meshes="absolute")
    assert _files(absolute) == [str(p.resolve()) for p in (bar, skin, bar, other)]
    text = arm.extended.to_xml_string(meshes="absolute")
    assert _files(absolute) == [
        el.get("filename") for el in etree.fromstring(text.encode()).iter("mesh", "texture")
    ]
    copied = arm.save_urdf(out / "cp.urdf", meshes="copy")
    names = ["cp_meshes/bar.stl", "cp_meshes/skin.png", "cp_meshes/bar.stl", "cp_meshes/bar_2.stl"]
    assert _files(copied) == names
    for name, original in zip(names, (bar, skin, bar, other)):
        assert (out / name).read_bytes() == original.read_bytes()
    model = pin.buildModelFromUrdf(str(copied))
    # (Pinocchio looks relative names up in its package_dirs, not in the file's folder)
    geoms = pin.buildGeomFromUrdf(
        model, str(copied), pin.GeometryType.VISUAL, package_dirs=[str(out)]
    )
    assert len(geoms.geometryObjects) == 3


def test_bad_mesh_options_and_missing_meshes(tmp_path):
    source = _meshed_robot(tmp_path)
    arm = sf.FlexibleArm.from_urdf(source)
    with raises_exactly(
        sf.InvalidOptionError, "meshes must be 'keep', 'absolute' or 'copy', got 'zip'"
    ):
        arm.save_urdf(tmp_path / "x.urdf", meshes="zip")
    with raises_exactly(sf.InvalidOptionError, "meshes must be 'keep' or 'absolute', got 'copy'"):
        arm.extended.to_xml_string(meshes="copy")
    (tmp_path / "robot" / "other" / "bar.stl").unlink()
    folder = tmp_path / "robot" / "urdf"
    with pytest.raises(sf.ModelLoadError) as err:
        arm.save_urdf(tmp_path / "x.urdf", meshes="absolute")
    assert str(err.value).startswith(
        f"cannot find the mesh file '../other/bar.stl' of link 'link2': relative names are "
        f"looked up in {str(folder)!r}, package:// names in package_dirs ["
    )
    assert not (tmp_path / "x.urdf").exists()


def test_tiny_mass_fills_exactly_the_massless_links():
    ext = extend_urdf(REFERENCE_URDF, dofs="spatial")
    filled = ext.massless_links()
    assert filled == (
        *(
            f"link1_{s}"
            for s in ("ideal", "dx_link", "dy_link", "dz_link", "dphi_link", "dbeta_link", "actual")
        ),
        *(
            f"link2_{s}"
            for s in ("ideal", "dx_link", "dy_link", "dz_link", "dphi_link", "dbeta_link", "actual")
        ),
        "tip",
    )  # not the root `world`, which clients take for the world itself
    plain = pin.buildModelFromXML(ext.to_xml_string())
    heavy = pin.buildModelFromXML(ext.to_xml_string(tiny_mass=2e-5))
    assert sum(i.mass for i in heavy.inertias) == pytest.approx(
        sum(i.mass for i in plain.inertias) + 2e-5 * len(filled), rel=1e-15
    )
    root = etree.fromstring(ext.to_xml_string(tiny_mass=2e-5).encode())
    for link in root.findall("link"):
        inertial = link.find("inertial")
        if link.get("name") in filled:
            assert inertial.find("mass").get("value") == "2e-05"
            assert inertial.find("inertia").get("ixx") == "2e-09"  # 2e-5 kg x (1 cm)^2
        elif link.get("name") == "world":
            assert inertial is None
    assert ext.to_xml_string() == extend_urdf(REFERENCE_URDF, dofs="spatial").to_xml_string()


@pytest.mark.parametrize("mass", [-1.0, float("nan"), float("inf"), True, "1e-5", None])
def test_bad_tiny_masses(mass):
    with raises_exactly(
        sf.ParameterError,
        "tiny_mass must be a finite number >= 0 [kg] (0: massless links stay massless), "
        f"got {mass!r}",
    ):
        extend_urdf(REFERENCE_URDF).to_xml_string(tiny_mass=mass)


# ---------------------------------------------------------------- icub_reduced (5)
def test_empty_texture_of_icub_reduced(tmp_path):
    path = robot_urdf("icub_reduced")
    arm = sf.FlexibleArm.from_urdf(path, tip_frame="r_hand")
    # its shoulder writes a zero offset as 4.33681e-19 m: no length to bend
    assert arm.skipped_links["r_shoulder_2"] == (
        "length 4.33681e-19 m: its distal frame (the origin of joint 'r_shoulder_yaw') is at "
        "its own frame"
    )
    saved = arm.save_urdf(tmp_path / "icub_flex.urdf")
    assert_only_blocks_inserted(path, arm.extended)
    empty = "count(//texture[not(@filename)])"
    assert etree.parse(str(saved)).xpath(empty) == etree.parse(str(path)).xpath(empty) > 0
    model = pin.buildModelFromUrdf(str(path))  # Pinocchio's own reading of the source
    data = model.createData()
    theta = np.linspace(-0.5, 0.5, len(arm.joint_names))
    q = pin.neutral(model)
    for name, value in zip(arm.joint_names, theta):
        q[model.joints[model.getJointId(name)].idx_q] = value
    pin.framesForwardKinematics(model, data, q)
    base = data.oMf[model.getFrameId(arm.base_frame, pin.BODY)]
    tip = data.oMf[model.getFrameId("r_hand", pin.BODY)]
    assert_close(arm.forward_kinematics(theta), (base.inverse() * tip).homogeneous)


# ---------------------------------------------------------------- bad values (9)
AXIS = '<axis xyz="0 0 1"/>'
MASS = '<mass value="2.50074"/>'


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        (
            AXIS,
            '<axis xyz="0 0 0"/>',
            "joint 'joint1' has <axis xyz=\"0 0 0\"/>: a revolute joint needs 3 finite numbers, "
            "not all zero",
        ),
        (
            AXIS,
            '<axis xyz="0 nan 1"/>',
            "joint 'joint1' has <axis xyz=\"0 nan 1\"/>: a revolute joint needs 3 finite "
            "numbers, not all zero",
        ),
        (
            MASS,
            '<mass value="-2.5"/>',
            "link 'link1' has mass '-2.5': a mass must be a finite number >= 0 [kg]",
        ),
        (
            MASS,
            '<mass value="inf"/>',
            "link 'link1' has mass 'inf': a mass must be a finite number >= 0 [kg]",
        ),
        (
            MASS,
            "",
            "link 'link1' has no <mass value=...>: a mass must be a finite number >= 0 [kg]",
        ),
        (
            'ixx="0.0007803592721594999"',
            'ixx="-0.01"',
            "link 'link1' has a negative moment of inertia ixx=-0.01: ixx, iyy and izz must be "
            ">= 0 [kg m^2]",
        ),
        (
            'ixx="0.0007803592721594999" ixy="0"',
            'ixx="0.0007803592721594999" ixy="nan"',
            "link 'link1' has inertia {'ixx': '0.0007803592721594999', 'ixy': 'nan', 'ixz': '0', "
            "'iyy': '0.052432181999999994', 'iyz': '0', 'izz': '0.052545677272159495'}: expected "
            "finite numbers ixx, iyy, izz, ixy, ixz, iyz [kg m^2]",
        ),
        (
            '<origin xyz="0.5 0 0" rpy="0 0 0"/>',
            '<origin xyz="0.5 0" rpy="0 0 0"/>',
            "joint 'joint2' has <origin xyz=\"0.5 0\">: expected 3 finite numbers",
        ),
        (
            '<origin xyz="0.25 0 0" rpy="0 0 0"/>',
            '<origin xyz="0.25 0 0" rpy="0 nan 0"/>',
            "link 'link1' has <origin rpy=\"0 nan 0\">: expected 3 finite numbers",
        ),
        (
            '<limit lower="-3.141592653589793" upper="3.141592653589793" effort="50" '
            'velocity="3"/>',
            "",
            "revolute joint 'joint1' has no <limit>: it needs <limit effort=... velocity=...> "
            "(and lower, upper) with finite numbers",
        ),
    ],
)
def test_bad_values_name_the_joint_or_link(old, new, message):
    xml = REFERENCE_URDF.read_text().replace(old, new, 1)
    with raises_exactly(sf.ModelLoadError, f"malformed URDF <string>: {message}"):
        sf.FlexibleArm.from_urdf(xml)


def test_a_fixed_joint_may_have_a_zero_axis():
    xml = REFERENCE_URDF.read_text().replace(
        '<parent link="link2"/><child link="tip"/>',
        '<parent link="link2"/><child link="tip"/><axis xyz="0 0 0"/>',
    )
    assert sf.FlexibleArm.from_urdf(xml).tip_frame == "tip"


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        (
            '<parent link="link1"/><child link="link2"/>',
            '<child link="link2"/>',
            "joint 'joint2' has no <parent link=\"...\"/>",
        ),
        (
            '<parent link="link1"/><child link="link2"/>',
            '<parent link="link1"/><child/>',
            "joint 'joint2' has no <child link=\"...\"/>",
        ),
        (
            '<joint name="joint2" type="revolute">',
            '<joint type="revolute">',
            "<joint> number 3 has no name",
        ),
        (
            '<joint name="joint2" type="revolute">',
            '<joint name="joint2">',
            "joint 'joint2' has no type",
        ),
        ('<link name="tip"/>', '<link name="tip"/><link name="tip"/>', "two links are named 'tip'"),
        ('name="tip_joint"', 'name="joint2"', "two joints are named 'joint2'"),
        (
            AXIS,
            AXIS + '<mimic joint="elbow"/>',
            "joint 'joint1' mimics joint 'elbow', which does not exist",
        ),
        (AXIS, AXIS + '<mimic joint="joint1"/>', "joint 'joint1' mimics itself"),
        (
            AXIS,
            AXIS + '<mimic joint="joint2"/>',
            "joint 'joint1' mimics 'joint2', which it moves "
            "itself: the followed joint must not be below its mimic",
        ),
        (
            AXIS,
            AXIS + '<mimic joint="tip_joint"/>',
            "joint 'joint1' mimics 'tip_joint', which is a fixed joint: a mimic joint must "
            "follow a revolute, continuous or prismatic joint that is not a mimic joint itself",
        ),
        (
            '<joint name="joint2" type="revolute">',
            '<joint name="joint2" type="continuous"><mimic joint="joint1"/>',
            "continuous joint 'joint2' mimics revolute joint 'joint1': a continuous joint can only "
            "mimic or be mimicked by a continuous joint (their configurations differ in size)",
        ),
        (
            AXIS,
            AXIS + '<mimic joint="joint2" multiplier="x"/>',
            "joint 'joint1' has <mimic multiplier=\"x\">: expected a finite number",
        ),
    ],
)
def test_malformed_joints(old, new, message):
    xml = REFERENCE_URDF.read_text().replace(old, new, 1)
    with raises_exactly(sf.ModelLoadError, f"malformed URDF <string>: {message}"):
        extend_urdf(xml)


# ---------------------------------------------------------------- messages (12)
def test_flexible_links_given_as_a_string():
    with raises_exactly(
        sf.InvalidOptionError,
        "flexible_links must be a sequence of link names, got the string 'link1'",
    ):
        sf.FlexibleArm.from_urdf(REFERENCE_URDF, flexible_links="link1")
    with raises_exactly(
        sf.InvalidOptionError, "flexible_links must be a sequence of link names, got 3"
    ):
        extend_urdf(REFERENCE_URDF, flexible_links=3)
    with raises_exactly(
        sf.InvalidOptionError,
        "flexible_links must be a sequence of link names, got 1 in ['link1', 1]",
    ):
        extend_urdf(REFERENCE_URDF, flexible_links=["link1", 1])
    rigid = extend_urdf(REFERENCE_URDF, flexible_links=[])  # no link bends: a rigid arm
    assert rigid.flexible == () and rigid.actuated_joints == ("joint1", "joint2")


NO_BENDING = (
    "no link of the chain from 'base_link' to 'tip' can bend (link1: length 0 m: its distal "
    "frame (the origin of joint 'link1_to_tip') is at its own frame); name the links that bend "
    "(flexible_links= in Python, --links on the command line)"
)


def test_no_link_can_bend(tmp_path, capsys):
    from semiflex_pin.cli import main

    path = tmp_path / "point.urdf"
    path.write_text(sf.urdf_from_dh([(0.0, 0.0, 0.0, 0.3)]))
    with raises_exactly(sf.TopologyError, NO_BENDING):
        extend_urdf(path)
    out = tmp_path / "out.urdf"
    assert main(["extend", str(path), "-o", str(out)]) == 2
    assert capsys.readouterr().err == f"semiflex: error: {NO_BENDING}\n"
    assert not out.exists()
    # named, a zero-length link still gets its block (kinematics do not need a length)
    assert extend_urdf(path, flexible_links=["link1"]).flexible[0].length == 0.0
    fixed_only = REFERENCE_URDF.read_text().replace('type="revolute"', 'type="fixed"')
    with raises_exactly(
        sf.TopologyError,
        "no link of the chain from 'world' to 'tip' can bend (no link of it is moved by a "
        "joint and followed by another joint); name the links that bend (flexible_links= in "
        "Python, --links on the command line)",
    ):
        extend_urdf(fixed_only)


# ---------------------------------------------------------------- defaults
def test_default_tip_is_the_only_leaf_and_markers_are_left_aside():
    markers = (
        '<link name="marker"/><joint name="marker_joint" type="fixed"><parent link="base_link"/>'
        '<child link="marker"/></joint><link name="led"/><joint name="led_joint" type="fixed">'
        '<parent link="link1"/><child link="led"/></joint></robot>'
    )
    xml = REFERENCE_URDF.read_text().replace("</robot>", markers)
    ext = extend_urdf(xml)
    assert (ext.tip_link, ext.chain) == ("tip", ("world_to_base", "joint1", "joint2", "tip_joint"))
    assert ext.skipped == {}
    ext = extend_urdf(robot_urdf("so100"))
    assert ext.tip_link == "jaw"
    assert ext.actuated_joints == (
        "shoulder_pan",
        "shoulder_lift",
        "elbow_flex",
        "wrist_flex",
        "wrist_roll",
        "gripper",
    )


def test_default_tip_where_the_chain_branches():
    with raises_exactly(
        sf.TopologyError,
        "the chain branches at link 'panda_hand' into joints panda_finger_joint1, "
        "panda_finger_joint2: name the tip frame (tip_frame= in Python, --tip on the command "
        "line); candidate tip frames: panda_leftfinger, panda_rightfinger (or a link of the "
        "chain up to 'panda_hand')",
    ):
        extend_urdf(robot_urdf("panda"))


def test_default_links_have_a_length_and_the_others_are_reported():
    ext = extend_urdf(robot_urdf("panda"), tip_frame="panda_hand")
    links = [info.link for info in ext.flexible]
    assert links == ["panda_link2", "panda_link3", "panda_link4", "panda_link6", "panda_link7"]
    assert ext.skipped == {
        "panda_link1": "length 0 m: its distal frame (the origin of joint 'panda_joint2') is at "
        "its own frame",
        "panda_link5": "length 0 m: its distal frame (the origin of joint 'panda_joint6') is at "
        "its own frame",
    }
    assert all(info.length > 0 for info in ext.flexible)
    # the reference arm: both links, nothing skipped, as before
    assert [i.link for i in extend_urdf(REFERENCE_URDF).flexible] == ["link1", "link2"]


# ---------------------------------------------------------------------- the generated chain
def test_serial_chain_urdf_is_a_chain_of_bars_turning_about_its_axes_in_turn():
    # independent: the pose of each joint by the product of its origin and axis rotations
    xml = sf.serial_chain_urdf(5, length=0.3, mass=2.0, axes="zyx")
    model = pin.buildModelFromXML(xml)
    assert [model.names[j] for j in range(1, model.njoints)] == [f"joint{i}" for i in range(1, 6)]
    theta = np.array([0.3, -0.7, 1.1, 0.2, -0.4])
    data = model.createData()
    pin.framesForwardKinematics(model, data, theta)

    def turn(axis: str, a: float) -> np.ndarray:
        c, s = np.cos(a), np.sin(a)
        return {
            "x": np.array([[1, 0, 0], [0, c, -s], [0, s, c]]),
            "y": np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]]),
            "z": np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]),
        }[axis]

    R, p = np.eye(3), np.zeros(3)
    for i, axis in enumerate("zyxzy"):
        p = p + (R @ [0.3, 0.0, 0.0] if i else 0.0)
        R = R @ turn(axis, theta[i])
        assert_close(data.oMi[i + 1].translation, p, atol=1e-15)
        assert_close(data.oMi[i + 1].rotation, R, atol=1e-15)
        inertia = model.inertias[i + 1]
        assert inertia.mass == 2.0 and np.array_equal(inertia.lever, [0.15, 0.0, 0.0])
        # a thin rod about its middle, across it: m L²/12
        assert_close(np.diag(inertia.inertia), [0.0, 2.0 * 0.09 / 12, 2.0 * 0.09 / 12], atol=1e-15)
    assert_close(data.oMf[model.getFrameId("tip")].translation, p + R @ [0.3, 0, 0], atol=1e-15)
    arm = sf.FlexibleArm.from_urdf(sf.serial_chain_urdf(20), dofs="spatial")
    assert arm.flexible_links == tuple(f"link{i}" for i in range(1, 21))
    assert arm.model.nv == 140 and arm.tip_frame == "tip"


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"links": 0}, "links must be an integer >= 1, got 0"),
        ({"links": 2.0}, "links must be an integer >= 1, got 2.0"),
        ({"links": True}, "links must be an integer >= 1, got True"),
        ({"links": 2, "length": 0.0}, "length must be a finite number > 0 [m], got 0.0"),
        ({"links": 2, "length": np.inf}, "length must be a finite number > 0 [m], got inf"),
        ({"links": 2, "mass": -1.0}, "mass must be a finite number >= 0 [kg], got -1.0"),
        ({"links": 2, "axes": ""}, "axes must be a non-empty string of x, y and z, got ''"),
        ({"links": 2, "axes": "zw"}, "axes must be a non-empty string of x, y and z, got 'zw'"),
    ],
)
def test_serial_chain_urdf_refuses_bad_arguments(kwargs, message):
    with raises_exactly(sf.ParameterError, message):
        sf.serial_chain_urdf(**kwargs)
