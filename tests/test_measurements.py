"""sf.Measurements: the arrays, the CSV columns, and the refusals (issue 18, item 1)."""

from __future__ import annotations

import numpy as np
import pytest

import semiflex_pin as sf
from semiflex_pin.exceptions import MeasurementError, NonFiniteError, ShapeError


def rows(count=4, n=2):
    rng = np.random.default_rng(0)
    return rng.uniform(-1, 1, (count, n)), rng.uniform(0, 1, (count, 3))


def test_arrays_are_checked_and_kept():
    thetas, tips = rows()
    thetas[2:] = thetas[:2]  # rows 2 and 3: the references of rows 0 and 1
    body = sf.Payload(2.0, com=(0.01, 0.0, 0.05), inertia=np.diag([0.01, 0.02, 0.03]))
    wrench = sf.Wrench("tip", force=np.ones((4, 3)), torque=(0, 0, 1.0), expressed="local")
    m = sf.Measurements(
        thetas, tips, [1.0, body, 0.0, 0.0], [wrench], sigma=1e-5, reference=[2, 3, -1, None]
    )
    assert m.count == 4 and m.differential
    np.testing.assert_array_equal(m.reference, [2, 3, -1, -1])
    np.testing.assert_array_equal(m.sigma, np.full((4, 3), 1e-5))
    assert m.payloads == (1.0, body, 0.0, 0.0)
    assert [m.load_at(a) for a in range(4)] == [True, True, True, True]  # the wrench rows
    assert repr(m) == "Measurements(4 rows, differential, sigma given)"


def test_csv_round_trip(tmp_path):
    thetas, tips = rows()
    body = sf.Payload(2.0, com=(0.01, 0.0, 0.05), inertia=np.diag([0.01, 0.02, 0.03]))
    wrenches = [
        sf.Wrench("tip", force=np.arange(12.0).reshape(4, 3), torque=np.ones((4, 3))),
        sf.Wrench("link2", force=(0.0, -3.0, 0.0), expressed="local"),
    ]
    sigma = np.full((4, 3), 2e-5)
    sigma[1, 2] = 5e-5
    rot = np.repeat(np.eye(3)[None], 4, axis=0)
    thetas[2:] = thetas[:2]
    m = sf.Measurements(thetas, tips, [1.0, body, 0.0, 0.0], wrenches, sigma, rot, [2, 3, -1, -1])
    path = m.to_csv(tmp_path / "m.csv", joint_names=["joint1", "joint2"])
    header = path.read_text().splitlines()[0].split(",")
    assert header[:5] == ["theta_joint1", "theta_joint2", "x", "y", "z"]
    assert "wrench_tip_fx" in header and "wrench_link2@local_tz" in header
    back = sf.Measurements.from_csv(path)
    assert back.joint_names == ("joint1", "joint2")
    np.testing.assert_array_equal(back.thetas, thetas)
    np.testing.assert_array_equal(back.tips, tips)
    np.testing.assert_array_equal(back.sigma, sigma)
    np.testing.assert_array_equal(back.orientations, rot)
    np.testing.assert_array_equal(back.reference, [2, 3, -1, -1])
    assert back.payloads[1] == body and back.payloads[0] == sf.Payload(1.0)
    assert back.loads[0].frame == "tip" and back.loads[0].expressed == "world"
    np.testing.assert_array_equal(back.loads[0].force, wrenches[0].force)
    assert back.loads[1].frame == "link2" and back.loads[1].expressed == "local"
    np.testing.assert_array_equal(back.loads[1].force, np.tile([0.0, -3.0, 0.0], (4, 1)))


def test_minimal_csv(tmp_path):
    path = tmp_path / "m.csv"
    path.write_text("theta_joint1,theta_joint2,x,y,z,payload,sigma\n0.1,0.2,1,2,3,1.5,1e-5\n")
    m = sf.Measurements.from_csv(path)
    np.testing.assert_array_equal(m.thetas, [[0.1, 0.2]])
    assert m.payloads == (1.5,) and m.reference is None
    np.testing.assert_array_equal(m.sigma, [[1e-5] * 3])


def test_to_csv_needs_joint_names(tmp_path):
    thetas, tips = rows()
    with pytest.raises(MeasurementError) as err:
        sf.Measurements(thetas, tips, 1.0).to_csv(tmp_path / "m.csv")
    assert str(err.value) == (
        "to_csv needs the 2 joint names of the theta columns (joint_names=arm.joint_names), "
        "got None"
    )
    assert not (tmp_path / "m.csv").exists()


@pytest.mark.parametrize(
    ("header", "message"),
    [
        (
            "theta_joint1,theta_joint2,x,y",
            "missing column(s) 'z'",
        ),
        (
            "x,y,z,payload",
            "missing column(s) 'theta_<joint>'",
        ),
        (
            "theta_joint1,x,y,z,payload,colour",
            "unknown column 'colour'; columns are theta_<joint>, x, y, z, sigma, sigma_x, "
            "sigma_y, sigma_z, payload, payload_com_x, payload_com_y, payload_com_z, "
            "payload_ixx, payload_iyy, payload_izz, payload_ixy, payload_ixz, payload_iyz, "
            "r11, r12, r13, r21, r22, r23, r31, r32, r33, reference and "
            "wrench_<frame>_<fx|fy|fz|tx|ty|tz>",
        ),
        (
            "theta_joint1,x,y,z,payload,sigm_x,sigma_y,sigma_z",
            "unknown column 'sigm_x' (did you mean 'sigma_x'?); columns are theta_<joint>,",
        ),
        (
            "theta_joint1,x,y,z,payload,sigma_x",
            "missing column(s) 'sigma_y', 'sigma_z'",
        ),
        (
            "theta_joint1,x,y,z,payload,wrench_tip_fx,wrench_tip_fy",
            "missing column(s) 'wrench_tip_fz'",
        ),
        (
            "theta_joint1,x,y,z,payload,sigma,sigma_x,sigma_y,sigma_z",
            "give either 'sigma' or 'sigma_x', 'sigma_y', 'sigma_z'",
        ),
        (
            "theta_joint1,x,y,z,payload_com_x,payload_com_y,payload_com_z",
            "missing column 'payload' (the payload body's mass)",
        ),
        (
            "theta_joint1,x,y,x,payload",
            "column 'x' appears twice",
        ),
    ],
)
def test_bad_csv_columns_are_named(tmp_path, header, message):
    path = tmp_path / "m.csv"
    width = len(header.split(","))
    path.write_text(header + "\n" + ",".join(["1"] * width) + "\n")
    with pytest.raises(MeasurementError) as err:
        sf.Measurements.from_csv(path)
    assert str(err.value).startswith(f"{path}: {message}")


def test_bad_csv_cells(tmp_path):
    path = tmp_path / "m.csv"
    path.write_text("theta_joint1,x,y,z,payload\n0.1,1,2,oops,1\n")
    with pytest.raises(MeasurementError) as err:
        sf.Measurements.from_csv(path)
    assert str(err.value) == f"{path}: row 1, column 'z': 'oops' is not a number"
    path.write_text("theta_joint1,x,y,z,payload\n")
    with pytest.raises(MeasurementError, match="no data row below the header$"):
        sf.Measurements.from_csv(path)
    path.write_text("theta_joint1,x,y,z,payload\n0.1,1,2,nan,1\n")
    with pytest.raises(NonFiniteError) as err:
        sf.Measurements.from_csv(path)
    assert str(err.value) == "tips has nan at index (0, 2): a measurement must be finite"


def test_non_finite_values_are_refused():
    thetas, tips = rows()
    bad = tips.copy()
    bad[2, 1] = np.inf
    with pytest.raises(NonFiniteError) as err:
        sf.Measurements(thetas, bad, 1.0)
    assert str(err.value) == "tips has inf at index (2, 1): a measurement must be finite"
    bad = thetas.copy()
    bad[0, 0] = np.nan
    with pytest.raises(NonFiniteError) as err:
        sf.Measurements(bad, tips, 1.0)
    assert str(err.value) == "thetas has nan at index (0, 0): a measurement must be finite"
    with pytest.raises(NonFiniteError) as err:
        sf.Measurements(thetas, tips, [1.0, np.nan, 1.0, 1.0])
    assert str(err.value) == "payloads[1] is nan: a payload mass must be finite [kg]"


def test_shapes_that_disagree():
    thetas, tips = rows()
    with pytest.raises(ShapeError) as err:
        sf.Measurements(thetas, tips[:3], 1.0)
    assert str(err.value) == (
        "tips must have shape (4, 3) [m] (one row per row of thetas), got (3, 3)"
    )
    with pytest.raises(ShapeError) as err:
        sf.Measurements(thetas, tips, [1.0, 2.0])
    assert str(err.value) == (
        "payloads must be one mass or Payload, or 4 of them (one per row), got 2"
    )
    with pytest.raises(ShapeError) as err:
        sf.Measurements(thetas, tips, 1.0, sigma=np.ones((4, 2)))
    assert str(err.value) == "sigma must be one value or shape (4, 3) [m], got (4, 2)"
    with pytest.raises(ShapeError) as err:
        sf.Measurements(thetas, tips, 1.0, [sf.Wrench("tip", force=np.ones((3, 3)))])
    assert str(err.value) == (
        "wrench at 'tip' has 3 rows for 4 measurements; give (3,) for every row or (4, 3)"
    )
    with pytest.raises(ShapeError) as err:
        sf.Measurements(thetas, tips, 1.0, orientations=np.ones((4, 3)))
    assert str(err.value) == "orientations must have shape (4, 3, 3), got (4, 3)"
    with pytest.raises(ShapeError) as err:
        sf.Measurements(thetas[0], tips, 1.0)
    assert str(err.value) == "thetas must have shape (N, n) [rad], got (2,)"


def test_sigma_must_be_positive():
    thetas, tips = rows()
    with pytest.raises(MeasurementError) as err:
        sf.Measurements(thetas, tips, 1.0, sigma=0.0)
    assert str(err.value) == "sigma must be > 0 [m], got 0.0 at row 0, axis x"
    sigma = np.full((4, 3), 1e-5)
    sigma[3, 2] = -1e-5
    with pytest.raises(MeasurementError) as err:
        sf.Measurements(thetas, tips, 1.0, sigma=sigma)
    assert str(err.value) == "sigma must be > 0 [m], got -1e-05 at row 3, axis z"


def test_all_zero_loads_are_refused():
    thetas, tips = rows()
    message = (
        "the loads are all zero (no payload and no wrench in any row): the measurements "
        "must be taken under known loads"
    )
    with pytest.raises(MeasurementError) as err:
        sf.Measurements(thetas, tips, 0.0)
    assert str(err.value) == message
    with pytest.raises(MeasurementError) as err:
        sf.Measurements(thetas, tips, 0.0, [sf.Wrench("tip", force=np.zeros((4, 3)))])
    assert str(err.value) == message
    with pytest.raises(MeasurementError) as err:
        sf.Measurements(thetas, tips, -1.0)
    assert str(err.value) == "payloads[0] is -1.0 kg: a payload mass must be >= 0"


def test_bad_references():
    thetas, tips = rows()
    same = np.vstack([thetas[:2], thetas[:2]])
    with pytest.raises(MeasurementError) as err:
        sf.Measurements(thetas, tips, 1.0, reference=[1, -1, -1, -1])
    assert str(err.value).startswith("row 0 and its reference row 1 are at different poses")
    with pytest.raises(MeasurementError) as err:
        sf.Measurements(same, tips, 1.0, reference=[2, -1, 0, -1])
    assert str(err.value) == (
        "row 0's reference row 2 has a reference of its own (row 0); a reference row is an "
        "unloaded measurement (reference -1)"
    )
    with pytest.raises(MeasurementError) as err:
        sf.Measurements(same, tips, 1.0, reference=[7, -1, -1, -1])
    assert str(err.value) == "reference[0] = 7 is not another row (0 to 3, -1 for none)"
    with pytest.raises(MeasurementError) as err:
        sf.Measurements(same, tips, 1.0, reference=[-1, -1, -1, -1])
    assert str(err.value) == "reference names no row: give at least one loaded row's reference"
    with pytest.raises(ShapeError) as err:
        sf.Measurements(same, tips, 1.0, reference=[2, 3])
    assert str(err.value) == "reference must have 4 entries (one per row), got 2"


def test_csv_theta_columns_are_checked_against_the_arm(tmp_path):
    arm = sf.load_reference_arm("planar")
    arm.set_deflection_model(
        sf.BeamModel(arm, sf.RectangularSection(0.03, 0.006), sf.Material.aluminium())
    )
    path = tmp_path / "m.csv"
    path.write_text("theta_joint1,x,y,z,payload\n0.1,1,2,3,1\n0.2,1,2,3,1\n")
    with pytest.raises(MeasurementError) as err:
        sf.identify(arm, sf.Measurements.from_csv(path), ["link1.EIz"])
    assert str(err.value) == "missing column(s) 'theta_joint2'"


def test_take_keeps_the_rows():
    thetas, tips = rows()
    wrench = sf.Wrench("tip", force=np.arange(12.0).reshape(4, 3))
    m = sf.Measurements(thetas, tips, [1.0, 2.0, 3.0, 4.0], [wrench], sigma=1e-5)
    part = m.take([3, 1])
    np.testing.assert_array_equal(part.thetas, thetas[[3, 1]])
    np.testing.assert_array_equal(part.tips, tips[[3, 1]])
    assert part.payloads == (4.0, 2.0)
    np.testing.assert_array_equal(part.loads[0].force, wrench.force[[3, 1]])
    np.testing.assert_array_equal(part.sigma, np.full((2, 3), 1e-5))
