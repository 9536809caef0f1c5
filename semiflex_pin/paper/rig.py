"""The reference rig: its data file, and the URDF generated from it."""

from __future__ import annotations

import argparse
import json
import os
from collections.abc import Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..exceptions import ModelLoadError, ParameterError

if TYPE_CHECKING:
    from ..core import ArmModel
    from ..deflection import Material, RectangularSection
    from ..deflection.beams import BeamsModel

#: File names of the bundled reference arm, inside the ``urdf/`` folder.
REFERENCE_URDF = "semiflex_2dof.urdf"
REFERENCE_RIG = "semiflex_2dof_rig.json"


def data_path(name: str) -> Path:
    """Path of a file of the bundled ``urdf/`` folder.

    Args:
        name: File name, e.g. ``"semiflex_2dof.urdf"``.

    Returns:
        The absolute path (in a source checkout: ``<repo>/urdf/<name>``).
    """
    return Path(str(resources.files("semiflex_pin.models").joinpath(name)))


@dataclass(frozen=True)
class ReferenceRig:
    """Dimensions and material of the reference rig (solid rectangular aluminium bars).

    Attributes:
        link_names: Names of the links, base to tip.
        lengths: Link lengths a_i [m].
        width: Bar width, out of the plane of motion [m].
        height: Bar height, in the plane of motion (bending direction) [m].
        youngs_modulus: E [Pa].
        density: ρ [kg/m³].
        poissons_ratio: ν [-].
        payload_frame: Frame where the payload hangs.
        joint_limit: Symmetric joint limit [rad].
    """

    link_names: tuple[str, ...]
    lengths: tuple[float, ...]
    width: float
    height: float
    youngs_modulus: float
    density: float
    poissons_ratio: float
    payload_frame: str
    joint_limit: float

    def __post_init__(self) -> None:
        checks = {
            "width": self.width,
            "height": self.height,
            "youngs_modulus": self.youngs_modulus,
            "density": self.density,
        }
        checks.update({f"length of {n}": v for n, v in zip(self.link_names, self.lengths)})
        for what, value in checks.items():
            if not value > 0:
                raise ParameterError(f"rig {what} must be > 0, got {value!r}")

    @property
    def area(self) -> float:
        """Cross-section area A = w·h [m²]."""
        return self.width * self.height

    def link_mass(self, i: int) -> float:
        """Mass of bar i, ρ·A·L [kg]."""
        return self.density * self.area * self.lengths[i]

    @property
    def base_side(self) -> float:
        """Side of the square base plate [m]: 3·h + 0.04, its thickness the bars' width."""
        return 3 * self.height + 0.04

    def base_mass(self) -> float:
        """Mass of the base plate, ρ·side²·w [kg] (fixed: it loads no joint and no link)."""
        return self.density * self.base_side**2 * self.width

    def section(self) -> RectangularSection:
        """The bars' cross-section: height in the plane of motion (the link's y), width along z."""
        from ..deflection import RectangularSection

        return RectangularSection(width=self.width, height=self.height)

    def material(self) -> Material:
        """The bars' material (E, ρ, ν of the rig file)."""
        from ..deflection import Material

        return Material(
            youngs_modulus=self.youngs_modulus,
            density=self.density,
            poissons_ratio=self.poissons_ratio,
        )

    def beam_model(self, arm: ArmModel, **options: Any) -> BeamsModel:
        """The beam model of the rig's bars on ``arm`` (the reference arm, planar or spatial).

        Args:
            arm: The arm built from the rig's URDF.
            **options: ``timoshenko``, ``include_self_weight``, ``nonlinear``, ``segments``,
                ``weight_placement`` of :class:`BeamModel`.

        Returns:
            A :class:`~semiflex_pin.deflection.BeamModel` (with ``nonlinear=True`` a
            :class:`~semiflex_pin.deflection.NonlinearBeamModel`) with :meth:`section`
            and :meth:`material` for every flexible link.
        """
        from ..deflection import BeamModel

        return BeamModel(arm, sections=self.section(), material=self.material(), **options)

    @classmethod
    def from_json(cls, path: str | os.PathLike | None = None) -> ReferenceRig:
        """Read the rig from its JSON file (default: the bundled one).

        Raises:
            ModelLoadError: The file is missing or lacks a field.
        """
        path = Path(path) if path is not None else data_path(REFERENCE_RIG)
        try:
            raw = json.loads(path.read_text())
            return cls(
                link_names=tuple(link["name"] for link in raw["links"]),
                lengths=tuple(float(link["length"]) for link in raw["links"]),
                width=float(raw["section"]["width"]),
                height=float(raw["section"]["height"]),
                youngs_modulus=float(raw["material"]["youngs_modulus"]),
                density=float(raw["material"]["density"]),
                poissons_ratio=float(raw["material"].get("poissons_ratio", 0.33)),
                payload_frame=str(raw.get("payload_frame", "tip")),
                joint_limit=float(raw.get("joint_limit", 3.141592653589793)),
            )
        except ParameterError:
            raise
        except FileNotFoundError as err:
            raise ModelLoadError(f"rig file not found: {str(path)!r}") from err
        except (KeyError, TypeError, ValueError) as err:
            raise ModelLoadError(f"rig file {str(path)!r} is malformed: {err!r}") from err


def reference_urdf(rig: ReferenceRig) -> str:
    """The URDF of the reference arm, inertias computed from the rig.

    The root link ``world`` has z up (URDF clients take a root of that name for the world
    itself); ``base_link`` is the paper's frame O0, rotated +90°
    about x so that its x is horizontal and its y points up: the arm moves in the
    vertical x-y plane of O0 and gravity acts along −y of O0. Each bar of length L, height
    h (along the link's y) and width w (along z, the joint axis) has its centre of mass at
    L/2 and the box inertia m/12·(h²+w², L²+w², L²+h²). ``base_link`` carries the base
    plate (:attr:`ReferenceRig.base_side` square, w thick, of the bars' material, centred
    w below O0), so that the file has no massless body for Gazebo's converter to cut; fixed
    to the world, it changes no deflection, pose or joint torque.

    Args:
        rig: The rig dimensions and material.

    Returns:
        The URDF as XML text.
    """
    r = repr
    out = _base_lines(rig)
    parent = "base_link"
    for i, (name, _) in enumerate(zip(rig.link_names, rig.lengths)):
        out += _bar_lines(rig, i, parent)
        parent = name
    out += [
        '  <joint name="tip_joint" type="fixed">',
        f'    <parent link="{parent}"/><child link="{rig.payload_frame}"/>',
        f'    <origin xyz="{r(rig.lengths[-1])} 0 0" rpy="0 0 0"/>',
        "  </joint>",
        f'  <link name="{rig.payload_frame}"/>',
        "</robot>",
        "",
    ]
    return "\n".join(out)


def _base_lines(rig: ReferenceRig) -> list[str]:
    """The URDF's head, its ``world`` link and ``base_link`` with the base plate."""
    r = repr
    w = rig.width
    side, base_mass = rig.base_side, rig.base_mass()
    base_ixx = base_mass / 12 * (side * side + w * w)  # = iyy; izz = m/12 (2 side²)
    base_izz = base_mass / 12 * (2 * side * side)
    return [
        '<?xml version="1.0"?>',
        "<!-- Generated by `python -m semiflex_pin.paper.rig` from semiflex_2dof_rig.json: "
        "do not edit by hand. -->",
        '<robot name="semiflex_2dof">',
        '  <link name="world"/>',
        '  <joint name="world_to_base" type="fixed">',
        '    <parent link="world"/><child link="base_link"/>',
        '    <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>',
        "  </joint>",
        '  <link name="base_link">',
        "    <inertial>",
        f'      <origin xyz="0 0 {r(-w)}" rpy="0 0 0"/>',
        f'      <mass value="{r(base_mass)}"/>',
        f'      <inertia ixx="{r(base_ixx)}" ixy="0" ixz="0" iyy="{r(base_ixx)}" iyz="0" '
        f'izz="{r(base_izz)}"/>',
        "    </inertial>",
        "    <visual>",
        f'      <origin xyz="0 0 {r(-w)}" rpy="0 0 0"/>',
        f'      <geometry><box size="{r(side)} {r(side)} {r(w)}"/></geometry>',
        '      <material name="base_grey"><color rgba="0.2 0.2 0.2 1"/></material>',
        "    </visual>",
        "  </link>",
    ]


def _bar_lines(rig: ReferenceRig, i: int, parent: str) -> list[str]:
    """Bar i's joint (on link ``parent``) and its link, with its box inertia."""
    r = repr
    h, w = rig.height, rig.width
    lim = rig.joint_limit
    colours = ("0.75 0.75 0.78 1", "0.35 0.55 0.85 1")
    name, length = rig.link_names[i], rig.lengths[i]
    m = rig.link_mass(i)
    ixx = m / 12 * (h * h + w * w)
    iyy = m / 12 * (length * length + w * w)
    izz = m / 12 * (length * length + h * h)
    joint_origin = "0 0 0" if i == 0 else f"{r(rig.lengths[i - 1])} 0 0"
    box = (
        f'      <origin xyz="{r(length / 2)} 0 0" rpy="0 0 0"/>\n'
        f'      <geometry><box size="{r(length)} {r(h)} {r(w)}"/></geometry>'
    )
    return [
        f'  <joint name="joint{i + 1}" type="revolute">',
        f'    <parent link="{parent}"/><child link="{name}"/>',
        f'    <origin xyz="{joint_origin}" rpy="0 0 0"/>',
        '    <axis xyz="0 0 1"/>',
        f'    <limit lower="{r(-lim)}" upper="{r(lim)}" effort="50" velocity="3"/>',
        "  </joint>",
        f'  <link name="{name}">',
        "    <inertial>",
        f'      <origin xyz="{r(length / 2)} 0 0" rpy="0 0 0"/>',
        f'      <mass value="{r(m)}"/>',
        f'      <inertia ixx="{r(ixx)}" ixy="0" ixz="0" iyy="{r(iyy)}" iyz="0" izz="{r(izz)}"/>',
        "    </inertial>",
        "    <visual>",
        box,
        f'      <material name="{name}_colour"><color rgba="{colours[i % 2]}"/></material>',
        "    </visual>",
        "    <collision>",
        box,
        "    </collision>",
        "  </link>",
    ]


def main(argv: Sequence[str] | None = None) -> int:
    """Regenerate the reference URDF from the rig file (``python -m semiflex_pin.paper.rig``)."""
    parser = argparse.ArgumentParser(description=main.__doc__)
    parser.add_argument("--rig", type=Path, default=None, help="rig JSON (default: bundled)")
    parser.add_argument("-o", "--out", type=Path, default=None, help="URDF to write")
    parser.add_argument("--check", action="store_true", help="fail if the URDF is out of date")
    args = parser.parse_args(argv)
    rig = ReferenceRig.from_json(args.rig)
    out = args.out or data_path(REFERENCE_URDF)
    text = reference_urdf(rig)
    if args.check:
        current = out.read_text() if out.exists() else ""
        if current != text:
            print(f"{out} is out of date: run python -m semiflex_pin.paper.rig")
            return 1
        print(f"{out} is up to date")
        return 0
    from ..files import atomic_write_text

    atomic_write_text(out, text)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
