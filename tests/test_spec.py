"""Tests of semiflex_pin.spec: arm specs, their JSON files, short forms, robot names."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest
from helpers import REFERENCE_URDF, assert_close, erd_urdf, raises_exactly

import semiflex_pin as sf
from semiflex_pin.paper.rig import ReferenceRig
from semiflex_pin.spec import (
    DEFAULT_MATERIAL,
    DEFAULT_SECTION,
    ArmSpec,
    format_material,
    format_section,
    load_arm_spec,
    parse_material,
    parse_section,
    robot_urdf,
)

example_robot_data = pytest.importorskip("example_robot_data")
from example_robot_data.robots_loader import ROBOTS  # noqa: E402

UR5_LINKS = ("upper_arm_link", "forearm_link")


# ---------------------------------------------------------------------- robot names
@pytest.mark.parametrize("name", ["ur5", "panda", "double_pendulum", "so100"])
def test_robot_urdf_is_the_file_example_robot_data_loads(name):
    assert robot_urdf(name) == Path(example_robot_data.load(name).urdf)
    assert robot_urdf(name).is_file()


def test_robot_urdf_loads_no_model(monkeypatch):
    import pinocchio as pin

    def refuse(*args, **kwargs):
        raise AssertionError("a model was built")

    monkeypatch.setattr(pin.RobotWrapper, "BuildFromURDF", refuse)
    monkeypatch.setattr(pin, "buildModelFromUrdf", refuse)
    assert robot_urdf("ur5").name == "ur5_robot.urdf"


def test_unknown_robot_lists_the_closest_names():
    with raises_exactly(
        sf.UnknownNameError,
        f"example-robot-data has no robot 'ur6' (closest: ur5, ur3, ur10; {len(ROBOTS)} robots "
        "in all)",
    ):
        robot_urdf("ur6")
    first = ", ".join(sorted(ROBOTS)[:8])
    with raises_exactly(
        sf.UnknownNameError,
        f"example-robot-data has no robot 'qqq' (e.g. {first}; {len(ROBOTS)} robots in all)",
    ):
        robot_urdf("qqq")


def test_a_robot_without_urdf():
    with raises_exactly(
        sf.ModelLoadError, "robot 'cassie' of example-robot-data has no URDF (an SDF model)"
    ):
        robot_urdf("cassie")


# ---------------------------------------------------------------------- short forms
@pytest.mark.parametrize(
    ("text", "expected", "canonical"),
    [
        ("tube:0.05,0.003", sf.TubeSection(0.05, 0.003), "tube:0.05,0.003"),
        ("rect:0.04,0.04631", sf.RectangularSection(0.04, 0.04631), "rect:0.04,0.04631"),
        (" Rectangular: 4e-2 , 5e-2 ", sf.RectangularSection(0.04, 0.05), "rect:0.04,0.05"),
        ("circle:0.03", sf.CircularSection(0.03), "circle:0.03"),
        ("circular:3e-2", sf.CircularSection(0.03), "circle:0.03"),
    ],
)
def test_sections_from_their_short_form_and_back(text, expected, canonical):
    section = parse_section(text)
    assert section == expected and type(section) is type(expected)
    assert format_section(section) == canonical
    assert parse_section(format_section(section)) == section


@pytest.mark.parametrize(
    ("text", "exc", "message"),
    [
        ("tub:1", sf.InvalidOptionError, "section 'tub:1': unknown shape 'tub'; expected "
         "tube:D,T, rect:W,H or circle:D [m]"),
        ("tube", sf.InvalidOptionError, "section 'tube': no shape; expected tube:D,T, rect:W,H "
         "or circle:D [m]"),
        ("tube:0.05", sf.InvalidOptionError, "section 'tube:0.05': tube takes 2 numbers "
         "(outer_diameter, wall_thickness [m]), got 1"),
        ("circle:1,2", sf.InvalidOptionError, "section 'circle:1,2': circle takes 1 number "
         "(diameter [m]), got 2"),
        ("rect:0.04,x", sf.InvalidOptionError, "section 'rect:0.04,x': 'x' is not a number"),
        ("tube:0.05,0.03", sf.ParameterError, "section 'tube:0.05,0.03': wall_thickness must be "
         "< outer_diameter/2 = 0.025 m, got 0.03"),
        ("circle:-0.03", sf.ParameterError, "section 'circle:-0.03': diameter must be a finite "
         "number > 0 [m], got -0.03"),
        ("rect:0.04,nan", sf.ParameterError, "section 'rect:0.04,nan': height must be a finite "
         "number > 0 [m], got nan"),
    ],
)  # fmt: skip
def test_bad_sections(text, exc, message):
    with raises_exactly(exc, message):
        parse_section(text)


def test_materials_from_their_short_form_and_back():
    assert parse_material("aluminium") == sf.Material.aluminium()
    assert parse_material(" Steel ") == sf.Material.steel()
    assert format_material(sf.Material.aluminium()) == "aluminium"
    custom = parse_material("70e9,2710")
    assert custom == sf.Material(youngs_modulus=70e9, density=2710.0)  # nu 0.33 by default
    assert format_material(custom) == "70000000000.0,2710.0,0.33"
    titanium = parse_material("114e9,4430,0.34")
    assert titanium.shear_modulus == 114e9 / (2 * 1.34)
    own_g = parse_material("114e9,4430,0.34,40e9")
    assert own_g.shear_modulus == 40e9
    assert format_material(own_g) == "114000000000.0,4430.0,0.34,40000000000.0"
    for material in (custom, titanium, own_g):
        assert parse_material(format_material(material)) == material


@pytest.mark.parametrize(
    ("text", "exc", "message"),
    [
        ("gold", sf.InvalidOptionError, "material 'gold': expected aluminium, steel or "
         "E,RHO[,NU[,G]] [Pa, kg/m^3, -, Pa]"),
        ("1,2,3,4,5", sf.InvalidOptionError, "material '1,2,3,4,5': expected aluminium, steel or "
         "E,RHO[,NU[,G]] [Pa, kg/m^3, -, Pa]"),
        ("69e9,", sf.InvalidOptionError, "material '69e9,': expected aluminium, steel or "
         "E,RHO[,NU[,G]] [Pa, kg/m^3, -, Pa]"),
        ("69e9,heavy", sf.InvalidOptionError, "material '69e9,heavy': 'heavy' is not a number"),
        ("69e9,-1", sf.ParameterError, "material '69e9,-1': density must be a finite number "
         "> 0 [kg/m^3], got -1.0"),
        ("69e9,2700,0.5", sf.ParameterError, "material '69e9,2700,0.5': poissons_ratio must be "
         "in (-1, 0.5), got 0.5"),
    ],
)  # fmt: skip
def test_bad_materials(text, exc, message):
    with raises_exactly(exc, message):
        parse_material(text)


# ---------------------------------------------------------------------- building
def test_the_empty_spec_is_the_reference_arm():
    spec = ArmSpec()
    assert spec.is_reference and spec.label == "reference arm"
    arm, ref = spec.build(), sf.load_reference_arm()
    assert (arm.joint_names, arm.flexible_links, arm.tip_frame, arm.dofs) == (
        ref.joint_names,
        ref.flexible_links,
        ref.tip_frame,
        ref.dofs,
    )
    rig = ReferenceRig.from_json()
    assert spec.section_of("link1") == rig.section() and spec.material_of("link2") == rig.material()
    for theta in np.random.default_rng(0).uniform(-3, 3, (20, 2)):
        assert np.array_equal(arm.deflection(theta, 2.5), ref.deflection(theta, 2.5))
        assert np.array_equal(arm.tip_position(theta, 2.5), ref.tip_position(theta, 2.5))


def test_a_robot_spec_equals_the_api_calls():
    spec = ArmSpec(
        robot="ur5",
        links=UR5_LINKS,
        tip="tool0",
        dofs="spatial",
        sections={"upper_arm_link": sf.TubeSection(0.06, 0.003)},
        materials={"forearm_link": sf.Material.steel()},
        timoshenko=True,
    )
    arm = spec.build()
    ur5 = sf.FlexibleArm.from_urdf(
        erd_urdf("ur5"), flexible_links=UR5_LINKS, dofs="spatial",
        tip_frame="tool0",
    )  # fmt: skip
    beam = sf.BeamModel(
        ur5,
        {"upper_arm_link": sf.TubeSection(0.06, 0.003), "forearm_link": DEFAULT_SECTION},
        {"upper_arm_link": DEFAULT_MATERIAL, "forearm_link": sf.Material.steel()},
        timoshenko=True,
    )
    assert arm.deflection_model.sections == beam.sections
    assert arm.deflection_model.materials == beam.materials and arm.deflection_model.timoshenko
    for theta in np.random.default_rng(1).uniform(-3, 3, (10, 6)):
        assert np.array_equal(arm.deflection(theta, 1.0), beam(theta, 1.0))


def test_the_section_and_material_reach_the_beam():
    """Reference arm stretched out along x of O0, gravity along -y: link 2 is a cantilever
    under the payload at its tip and its own weight (Euler-Bernoulli, by hand)."""
    d, payload, g = 0.03, 2.0, 9.81
    arm = ArmSpec(section=sf.CircularSection(d), material=parse_material("steel")).build()
    eps = arm.deflection(np.zeros(2), payload)
    rig = ReferenceRig.from_json()
    length, mass = rig.lengths[1], rig.link_mass(1)
    ei = 200e9 * math.pi * d**4 / 64
    w = mass * g / length
    dy = -(payload * g * length**3 / (3 * ei) + w * length**4 / (8 * ei))
    dphi = -(payload * g * length**2 / (2 * ei) + w * length**3 / (6 * ei))
    assert_close(eps[1], [0.0, dy, dphi], atol=1e-15, rtol=1e-9)


def test_a_default_beam_for_robots():
    spec = ArmSpec(robot="ur5", links=UR5_LINKS, tip="tool0")
    assert spec.section_of("forearm_link") == DEFAULT_SECTION == sf.TubeSection(0.05, 0.003)
    assert spec.material_of("forearm_link") == DEFAULT_MATERIAL == sf.Material.aluminium()
    eps = spec.build().deflection(np.zeros(6), 1.0)
    assert np.isfinite(eps).all() and np.abs(eps).max() > 1e-5  # it bends, by a finite amount


@pytest.mark.parametrize(
    ("fields", "exc", "message"),
    [
        ({"urdf": "a.urdf", "robot": "ur5"}, sf.InvalidOptionError,
         "an arm spec names a URDF or a robot, not both: got urdf 'a.urdf' and robot 'ur5'"),
        ({"links": "forearm_link"}, sf.InvalidOptionError,
         "links must be a sequence of link names, got 'forearm_link'"),
        ({"section": "tube:0.05,0.003"}, sf.ParameterError,
         "section must be a Section or None, got 'tube:0.05,0.003'"),
        ({"materials": {"link1": "steel"}}, sf.ParameterError,
         "materials['link1'] must be a Material, got 'steel'"),
        ({"nonlinear": "yes"}, sf.InvalidOptionError,
         "nonlinear must be True or False, got 'yes'"),
        ({"segments": 4}, sf.InvalidOptionError,
         "segments=4 needs nonlinear beams: nonlinear=True (on the command line: --nonlinear)"),
        ({"nonlinear": True, "segments": 0}, sf.ParameterError,
         "segments must be an integer >= 1, got 0"),
    ],
)  # fmt: skip
def test_bad_specs(fields, exc, message):
    with raises_exactly(exc, message):
        ArmSpec(**fields)


def test_nonlinear_beams_from_a_spec():
    arm = ArmSpec(nonlinear=True, segments=3).build()
    beam = arm.deflection_model
    assert beam.nonlinear and beam.segments == 3
    assert ArmSpec(nonlinear=True).build().deflection_model.segments == 8
    ref = sf.load_reference_arm()
    rig = ReferenceRig.from_json()
    expected = rig.beam_model(ref, nonlinear=True, segments=3)(np.radians([20, 30]), 2.0)
    assert np.array_equal(beam(np.radians([20, 30]), 2.0), expected)
    assert not ArmSpec().build().deflection_model.nonlinear


def test_beams_for_links_that_do_not_bend_are_refused():
    with raises_exactly(
        sf.UnknownNameError,
        "sections names 'link3', which is not a flexible link; flexible links are: link1, link2",
    ):
        ArmSpec(sections={"link3": DEFAULT_SECTION}).build()


# ---------------------------------------------------------------------- JSON files
UR5_SPEC = {
    "description": "ur5 with a flexible upper arm and forearm",
    "robot": "ur5",
    "tip": "tool0",
    "dofs": "spatial",
    "links": [
        {"name": "upper_arm_link", "section": "tube:0.06,0.003"},
        {
            "name": "forearm_link",
            "section": {"shape": "tube", "outer_diameter": 0.05, "wall_thickness": 0.003},
            "material": {"youngs_modulus": 70e9, "density": 2700, "poissons_ratio": 0.33},
        },
    ],
    "material": "aluminium",
}


def _write(tmp_path, raw, name="arm.json"):
    path = tmp_path / name
    path.write_text(raw if isinstance(raw, str) else json.dumps(raw))
    return path


def test_a_spec_file(tmp_path):
    path = _write(tmp_path, UR5_SPEC)
    spec = ArmSpec.from_json(path)
    assert spec == ArmSpec(
        robot="ur5",
        links=UR5_LINKS,
        tip="tool0",
        dofs="spatial",
        material=sf.Material.aluminium(),
        sections={
            "upper_arm_link": sf.TubeSection(0.06, 0.003),
            "forearm_link": sf.TubeSection(0.05, 0.003),
        },
        materials={"forearm_link": sf.Material(70e9, 2700.0, 0.33)},
    )
    arm = load_arm_spec(path)
    theta = np.array([0.3, -1.0, 1.2, -1.5, -1.57, 0.0])
    assert np.array_equal(arm.deflection(theta, 2.0), spec.build().deflection(theta, 2.0))


def test_the_rig_file_material_and_a_relative_urdf(tmp_path, monkeypatch):
    (tmp_path / "robots").mkdir()
    shutil.copy(REFERENCE_URDF, tmp_path / "robots" / "arm.urdf")
    rig = json.loads((REFERENCE_URDF.parent / "semiflex_2dof_rig.json").read_text())
    (tmp_path / "specs").mkdir()
    path = _write(
        tmp_path / "specs",
        {"urdf": "../robots/arm.urdf", "links": ["link2"], "tip": "tip",
         "section": rig["section"], "material": rig["material"]},
    )  # fmt: skip
    monkeypatch.chdir(tmp_path / "robots")  # relative to the spec file, not to the working dir
    spec = ArmSpec.from_json(path)
    assert spec.urdf == tmp_path / "specs" / ".." / "robots" / "arm.urdf"
    assert spec.section == sf.RectangularSection(0.04, 0.04631)
    assert spec.material == ReferenceRig.from_json().material()
    arm = spec.build()
    ref = sf.load_reference_arm()
    theta = np.radians([50.0, -20.0])
    assert arm.flexible_links == ("link2",)
    assert_close(arm.deflection(theta, 1.0)[0], ref.deflection(theta, 1.0)[1], atol=0, rtol=1e-15)


@pytest.mark.parametrize(
    ("raw", "exc", "message"),
    [
        ("{", sf.ModelLoadError, "is not valid JSON: Expecting property name enclosed in double "
         "quotes (line 1, column 2)"),
        ([1], sf.ModelLoadError, ": expected a JSON object, got list"),
        ({"robot": "ur5", "lnks": []}, sf.ModelLoadError, ": unknown key 'lnks'; the keys are "
         "description, reference_arm, urdf, robot, tip, base, dofs, links, section, "
         "material, timoshenko, nonlinear, segments, payload, payload_com, payload_inertia, "
         "wrenches, joint_stiffness"),
        ({"robot": "ur5", "nonlinear": "yes"}, sf.ModelLoadError, ": 'nonlinear' must be true "
         "or false, got 'yes'"),
        ({"robot": "ur5", "nonlinear": True, "segments": 2.5}, sf.ModelLoadError,
         ": 'segments' must be an integer >= 1, got 2.5"),
        ({"tip": "tool0"}, sf.ModelLoadError, ': name the robot with "urdf": PATH or "robot": '
         "NAME (one of them)"),
        ({"robot": "ur5", "urdf": "x.urdf"}, sf.ModelLoadError, ': name the robot with "urdf": '
         'PATH or "robot": NAME (one of them)'),
        ({"robot": 5}, sf.ModelLoadError, ": 'robot' must be a string, got 5"),
        ({"robot": "ur5", "base": ["world"]}, sf.ModelLoadError, ": 'base' must be a string, "
         "got ['world']"),
        ({"robot": "ur5", "timoshenko": 1}, sf.ModelLoadError, ": 'timoshenko' must be true or "
         "false, got 1"),
        ({"robot": "ur5", "links": "forearm_link"}, sf.ModelLoadError, ": 'links' must be a "
         "list, got 'forearm_link'"),
        ({"robot": "ur5", "links": [{"section": "tube:0.05,0.003"}]}, sf.ModelLoadError,
         ': links[0]: expected a link name or {"name": ..., "section": ..., "material": ...}, '
         "got {'section': 'tube:0.05,0.003'}"),
        ({"robot": "ur5", "links": [{"name": "forearm_link", "sections": "x"}]},
         sf.ModelLoadError, ": links[0]: unknown key 'sections'; a link has name, section, "
         "material"),
        ({"robot": "ur5", "section": {"shape": "tube", "outer_diameter": 0.05}},
         sf.ModelLoadError, ": 'section': a tube section has outer_diameter, wall_thickness [m], "
         "got outer_diameter"),
        ({"robot": "ur5", "section": {"shape": "hexagon"}}, sf.ModelLoadError,
         ": 'section': expected a short form (tube:D,T, rect:W,H or circle:D [m]) or "
         '{"shape": "tube", "outer_diameter": ..., "wall_thickness": ...} (shapes tube, '
         "rectangular, circular), got {'shape': 'hexagon'}"),
        ({"robot": "ur5", "links": [{"name": "forearm_link", "section": "tube:0.05,-0.003"}]},
         sf.ParameterError, ": links[0].section: section 'tube:0.05,-0.003': wall_thickness "
         "must be a finite number > 0 [m], got -0.003"),
        ({"robot": "ur5", "section": {"shape": "circular", "diameter": 0}}, sf.ParameterError,
         ": 'section': diameter must be a finite number > 0 [m], got 0"),
        ({"robot": "ur5", "material": "gold"}, sf.InvalidOptionError, ": 'material': material "
         "'gold': expected aluminium, steel or E,RHO[,NU[,G]] [Pa, kg/m^3, -, Pa]"),
        ({"robot": "ur5", "material": {"youngs_modulus": 69e9}}, sf.ModelLoadError,
         ": 'material': a material has youngs_modulus [Pa], density [kg/m^3] and optionally "
         "poissons_ratio, shear_modulus [Pa] (and a name), got youngs_modulus"),
        ({"robot": "ur5", "material": {"youngs_modulus": -1, "density": 1}}, sf.ParameterError,
         ": 'material': youngs_modulus must be a finite number > 0 [Pa], got -1"),
        # issue 19: no silent last-wins, no numbers from strings or bools
        ('{"robot": "ur5", "tip": "tool0", "robot": "panda"}', sf.ModelLoadError,
         ': the key \'robot\' appears twice in one object (in {"robot", "tip", "robot"}); JSON '
         "would keep the last one silently: give it once"),
        ('{"robot": "ur5", "links": [{"name": "forearm_link", "section": "circle:0.05", '
         '"section": "circle:0.02"}]}', sf.ModelLoadError,
         ': the key \'section\' appears twice in one object (in {"name", "section", '
         '"section"}); JSON would keep the last one silently: give it once'),
        ({"robot": "ur5", "links": ["forearm_link", {"name": "forearm_link"}]},
         sf.ModelLoadError, ": links[1]: link 'forearm_link' is listed twice; list each link "
         "once"),
        ({"robot": "ur5", "links": ["upper_arm_link", "upper_arm_link"]},
         sf.ModelLoadError, ": links[1]: link 'upper_arm_link' is listed twice; list each link "
         "once"),
        ({"robot": "ur5", "material": {"youngs_modulus": "69e9", "density": 2700}},
         sf.ParameterError, ": 'material': youngs_modulus must be a finite number > 0 [Pa], "
         "got '69e9'"),
        ({"robot": "ur5", "section": {"shape": "circular", "diameter": True}}, sf.ParameterError,
         ": 'section': diameter must be a finite number > 0 [m], got True"),
    ],
)  # fmt: skip
def test_bad_spec_files(tmp_path, raw, exc, message):
    path = _write(tmp_path, raw)
    with raises_exactly(exc, f"arm spec '{path}'{'' if message[0] == ':' else ' '}{message}"):
        ArmSpec.from_json(path)


def test_missing_spec_file(tmp_path):
    with raises_exactly(sf.ModelLoadError, f"arm spec file not found: '{tmp_path / 'no.json'}'"):
        load_arm_spec(tmp_path / "no.json")


# ---------------------------------------------------------------------- writing (issue 18)
def test_to_json_round_trips_an_identified_arm(tmp_path):
    """A spec with identified link properties and joint stiffnesses writes and reads back."""
    from semiflex_pin.identification.parameters import StiffnessSection

    spec = ArmSpec(
        robot="ur5",
        links=("upper_arm_link", "forearm_link"),
        tip="tool0",
        dofs="spatial",
        sections={"forearm_link": StiffnessSection(4.4e-4, 1.3e-7, 1.25e-7, 2.6e-7)},
        materials={"upper_arm_link": sf.Material.steel()},
        joint_stiffness=2e4,
        joint_stiffnesses={"elbow_joint": 1.234567891234e4},
        wrenches=(sf.Wrench("tool0", [1.0, 2.0, 3.0], [0.0, 0.0, 0.5], "local"),),
        payload=2.0,
        payload_com=(0.1, 0.0, 0.02),
        nonlinear=True,
        segments=3,
    )
    arm = spec.build()
    path = spec.to_json(tmp_path / "arm.json", arm.joint_names)
    raw = json.loads(path.read_text())
    assert raw["links"][1] == {
        "name": "forearm_link",
        "section": "props:0.00044,1.3e-07,1.25e-07,2.6e-07",
    }
    back = ArmSpec.from_json(path)
    assert back.sections["forearm_link"] == spec.sections["forearm_link"]
    assert back.joint_stiffnesses["elbow_joint"] == 1.234567891234e4
    assert (
        back.replace(joint_stiffness=2e4, joint_stiffnesses={"elbow_joint": 1.234567891234e4})
        == spec
    )
    model = back.build().deflection_model
    assert model.joint_stiffness.tolist() == [2e4, 2e4, 1.234567891234e4, 2e4, 2e4, 2e4]
    with pytest.raises(sf.InvalidOptionError, match="^to_dict: joint_stiffness for every joint"):
        spec.to_dict()


def test_to_json_writes_the_reference_arm_as_itself(tmp_path):
    spec = ArmSpec(joint_stiffness=3e3, sections={"link1": sf.RectangularSection(0.03, 0.02)})
    spec = spec.replace(links=("link1", "link2"))
    path = spec.to_json(tmp_path / "ref.json")
    raw = json.loads(path.read_text())
    assert raw["reference_arm"] is True and "urdf" not in raw
    back = ArmSpec.from_json(path)
    assert back == spec and back.is_reference
    theta = np.radians([20.0, 30.0])
    np.testing.assert_array_equal(
        spec.build().tip_position(theta, 1.5), back.build().tip_position(theta, 1.5)
    )
    from semiflex_pin.identification.parameters import StiffnessSection

    assert parse_section("props:1e-4,2e-8,3e-8,4e-8") == StiffnessSection(1e-4, 2e-8, 3e-8, 4e-8)
    with raises_exactly(
        sf.ModelLoadError,
        'arm spec: "reference_arm": true is the bundled reference arm; give no "urdf" or '
        '"robot" with it',
    ):
        ArmSpec.from_dict({"reference_arm": True, "robot": "ur5"})
    with raises_exactly(
        sf.ModelLoadError, "arm spec: 'reference_arm' must be true or false, got 1"
    ):
        ArmSpec.from_dict({"reference_arm": 1, "robot": "ur5"})
