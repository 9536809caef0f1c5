"""Tests of semiflex_pin.rig: the rig data file and the URDF generated from it."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
from helpers import REFERENCE_URDF, raises_exactly

import semiflex_pin as sf
from semiflex_pin.paper.rig import REFERENCE_RIG, ReferenceRig, data_path, main, reference_urdf


def test_committed_urdf_is_generated_from_the_rig_file():
    assert REFERENCE_URDF.read_text() == reference_urdf(ReferenceRig.from_json())


def test_check_command(tmp_path, capsys):
    assert main(["--check"]) == 0
    stale = tmp_path / "stale.urdf"
    stale.write_text("<robot/>")
    assert main(["--check", "-o", str(stale)]) == 1
    assert "is out of date" in capsys.readouterr().out
    out = tmp_path / "fresh.urdf"
    assert main(["-o", str(out)]) == 0
    assert main(["--check", "-o", str(out)]) == 0


def test_rig_values_and_masses():
    rig = ReferenceRig.from_json()
    assert rig.link_names == ("link1", "link2")
    assert rig.lengths == (0.5, 0.4)
    assert (rig.width, rig.youngs_modulus, rig.density) == (0.04, 69e9, 2700.0)
    assert rig.link_mass(0) == pytest.approx(2700.0 * 0.04 * rig.height * 0.5)
    arm = sf.load_reference_arm()
    model = arm.model
    masses = [model.inertias[model.getJointId(j)].mass for j in arm.joint_names]
    assert masses == pytest.approx([rig.link_mass(0), rig.link_mass(1)], rel=1e-15)


def test_the_base_plate_has_mass_and_changes_nothing_of_the_arm():
    """No massless body above the arm (Gazebo's converter refused the file with one)."""
    rig = ReferenceRig.from_json()
    side = 3 * rig.height + 0.04
    assert rig.base_mass() == pytest.approx(2700.0 * side * side * 0.04, rel=1e-15)
    arm = sf.load_reference_arm()
    model = arm.model
    # fixed to the world: Pinocchio puts it on the universe, its weight is no joint's load
    assert model.frames[model.getFrameId("base_link")].parentJoint == 0
    assert model.inertias[0].mass == pytest.approx(rig.base_mass(), rel=1e-15)
    bare = sf.FlexibleArm.from_urdf(
        REFERENCE_URDF.read_text().replace(
            f'<mass value="{rig.base_mass()!r}"/>', '<mass value="0"/>', 1
        ),
        tip_frame="tip",
    )
    bare.set_deflection_model(rig.beam_model(bare))
    theta = [0.4, -0.7]
    assert (arm.deflection(theta, 1.0) == bare.deflection(theta, 1.0)).all()


def test_section_material_and_beam_model_come_from_the_file():
    rig = ReferenceRig.from_json()
    assert rig.section() == sf.RectangularSection(width=rig.width, height=rig.height)
    assert rig.material() == sf.Material(rig.youngs_modulus, rig.density, rig.poissons_ratio)
    arm = sf.load_reference_arm()
    beam = rig.beam_model(arm, timoshenko=True)
    assert beam.timoshenko and beam.sections["link2"] == rig.section()
    nonlinear = rig.beam_model(arm, nonlinear=True, segments=4)
    assert nonlinear.nonlinear and nonlinear.segments == 4
    assert nonlinear.segmented.model.nv == 2 + 2 * 4 * 3


def write_rig(tmp_path, **section):
    raw = json.loads(data_path(REFERENCE_RIG).read_text())
    raw["section"].update(section)
    path = tmp_path / "rig.json"
    path.write_text(json.dumps(raw))
    return path


def test_bad_rig_files(tmp_path):
    with raises_exactly(sf.ParameterError, "rig height must be > 0, got -0.01"):
        ReferenceRig.from_json(write_rig(tmp_path, height=-0.01))
    missing = tmp_path / "missing.json"
    with raises_exactly(sf.ModelLoadError, f"rig file not found: {str(missing)!r}"):
        ReferenceRig.from_json(missing)
    raw = json.loads(data_path(REFERENCE_RIG).read_text())
    del raw["section"]
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(raw))
    with raises_exactly(
        sf.ModelLoadError, f"rig file {str(bad)!r} is malformed: KeyError('section')"
    ):
        ReferenceRig.from_json(bad)


def test_python_dash_m_runs_without_a_runpy_warning():
    """``python -m semiflex_pin.paper.rig``: the package does not import the module first."""
    done = subprocess.run(
        [sys.executable, "-m", "semiflex_pin.paper.rig", "--check"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    assert done.stderr == ""
    assert done.stdout.endswith("is up to date\n")
