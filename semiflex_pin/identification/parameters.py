"""The stiffness parameters of a beam model: their names, values and the models they build.

A parameter is named ``"<joint>.k"`` (a joint's stiffness [N·m/rad, N/m prismatic]) or
``"<link>.EA"``, ``"<link>.EIy"``, ``"<link>.EIz"``, ``"<link>.GJ"`` (a flexible link's
axial [N], bending [N·m²] and torsional [N·m²] stiffness, in its beam frame: ``EIz``
bends it in its beam frame's x-y plane). A link has only those its deflection rows see
(planar arms: the in-plane ones). The fit runs on the compliances c = 1/value, in which
the linear model's deflection is linear.
"""

from __future__ import annotations

import difflib
import math
import threading
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ..deflection import BeamModel, Material, Section, ShortForm
from ..deflection.beams import BeamsModel
from ..exceptions import InvalidOptionError, ParameterError, UnknownNameError
from ..threads import restore_state

__all__ = [
    "KINDS",
    "ParameterSet",
    "StiffnessSection",
    "check_beam_model",
    "parameter_names",
]

#: The link stiffnesses and, per kind, the entries of the beam-frame tip compliance
#: (Euler–Bernoulli, :func:`~semiflex_pin.deflection.beam_compliance`) proportional to it.
KINDS: dict[str, tuple[tuple[int, int], ...]] = {
    "EA": ((0, 0),),
    "EIy": ((2, 2), (2, 4), (4, 2), (4, 4)),
    "EIz": ((1, 1), (1, 5), (5, 1), (5, 5)),
    "GJ": ((3, 3),),
}

_ROWS = {"planar": [0, 1, 5], "spatial": list(range(6))}


@dataclass(frozen=True)
class StiffnessSection(
    Section,
    short_form=ShortForm(
        "props", ("a", "second_moment_y", "second_moment_z", "torsion"), (), ("properties",)
    ),
):
    """A section given by its properties, as the identification builds it.

    With the link's material (E, G) it has the stiffnesses E·A, E·Iy, E·Iz and G·J
    asked for. ``kappa`` is the shear factor of the section it replaces (the
    identification refuses Timoshenko models, so it is kept only for completeness).

    Attributes:
        a: Area A [m²].
        second_moment_y: Iy [m⁴].
        second_moment_z: Iz [m⁴].
        torsion: J [m⁴].
        kappa: Timoshenko shear factor κ [-].
    """

    a: float
    second_moment_y: float
    second_moment_z: float
    torsion: float
    kappa: float = 5.0 / 6.0

    def __post_init__(self) -> None:
        self.check_properties()

    @property
    def area(self) -> float:
        """A [m²]."""
        return self.a

    @property
    def iy(self) -> float:
        """Iy [m⁴]."""
        return self.second_moment_y

    @property
    def iz(self) -> float:
        """Iz [m⁴]."""
        return self.second_moment_z

    @property
    def torsion_constant(self) -> float:
        """J [m⁴]."""
        return self.torsion

    def shear_factor(self, poissons_ratio: float = 0.0) -> float:
        """κ of the section it replaces [-]."""
        return self.kappa


def check_beam_model(model: object, what: str) -> BeamsModel:
    """A beam model the identification can use (not Timoshenko), or a clear error.

    Either beam model (:class:`~semiflex_pin.deflection.beams.BeamsModel`, their common
    base: the identification rebuilds models from its beams' values and evaluates them).
    """
    if not isinstance(model, BeamsModel):
        raise InvalidOptionError(
            f"{what} needs a BeamModel attached to the arm (arm.set_deflection_model("
            f"sf.BeamModel(...))), got {model!r}"
        )
    if model.timoshenko:
        raise InvalidOptionError(
            f"{what}: the identification fits Euler–Bernoulli compliances; the attached "
            "BeamModel has timoshenko=True (build it with timoshenko=False)"
        )
    return model


def _visible(model: BeamsModel, i: int, kind: str) -> bool:
    """Whether link i's deflection rows see its ``kind`` stiffness (its beam frame's axes)."""
    R = model.beam_rotations[i]
    B = np.zeros((6, 6))
    B[:3, :3] = B[3:, 3:] = R
    mask = np.zeros((6, 6))
    for r, c in KINDS[kind]:
        mask[r, c] = 1.0
    rows = _ROWS[model.arm.dofs]
    seen = (B @ mask @ B.T)[np.ix_(rows, rows)]
    return bool(np.abs(seen).max() > 1e-9)


def parameter_names(model: BeamsModel) -> tuple[str, ...]:
    """Every parameter name of a beam model: its actuated joints', then its links'.

    Joints: ``"<joint>.k"`` for each actuated joint (a mimic joint follows its leader
    and has none). Links: ``"<link>.EA"``, ``".EIy"``, ``".EIz"``, ``".GJ"``, those its
    deflection rows see.
    """
    arm = model.arm
    names = [f"{joint}.k" for joint in arm.joint_names]
    for i, link in enumerate(arm.flexible_links):
        names += [f"{link}.{kind}" for kind in KINDS if _visible(model, i, kind)]
    return tuple(names)


class ParameterSet:
    """The parameters being identified, their nominal values, and the models they build.

    Attributes:
        model: The nominal beam model (never modified).
        names: The parameter names, in the order given.
        nominal: (p,) their nominal values [SI]; inf for a rigid joint.
        joints: Per parameter, the joint's index in θ, or -1 for a link parameter.
        links: Per parameter, the flexible link's index, or -1 for a joint parameter.
        kinds: Per parameter, ``"k"`` or one of :data:`KINDS`.
    """

    def __init__(self, model: BeamsModel, parameters: Sequence[str]) -> None:
        """Check the names against the model.

        Raises:
            ParameterError: ``parameters`` not a non-empty list of strings, or a name
                given twice.
            UnknownNameError: A name the model does not have (the message lists the
                valid ones and the closest).
        """
        self.model = model
        valid = parameter_names(model)
        if isinstance(parameters, str) or not isinstance(parameters, Sequence) or not parameters:
            raise ParameterError(
                f"parameters must be a non-empty list of parameter names, got {parameters!r}; "
                f"valid names are: {', '.join(valid)}"
            )
        seen: set[str] = set()
        for name in parameters:
            if not isinstance(name, str):
                raise ParameterError(f"parameter names must be strings, got {name!r}")
            if name not in valid:
                close = difflib.get_close_matches(name, valid, n=3, cutoff=0.5)
                hint = f" (the closest: {', '.join(map(repr, close))})" if close else ""
                raise UnknownNameError(
                    f"unknown parameter {name!r}{hint}; valid names are: {', '.join(valid)}",
                    name=name,
                    candidates=close or valid,
                )
            if name in seen:
                raise ParameterError(f"parameter {name!r} is given twice")
            seen.add(name)
        self.names = tuple(parameters)
        arm = model.arm
        links = list(arm.flexible_links)
        self.joints = np.full(len(self.names), -1)
        self.links = np.full(len(self.names), -1)
        self.kinds: list[str] = []
        stiffness = model.joint_stiffness
        nominal = []
        for a, name in enumerate(self.names):
            owner, kind = name.rsplit(".", 1)
            self.kinds.append(kind)
            if kind == "k":
                j = arm.joint_names.index(owner)
                self.joints[a] = j
                nominal.append(math.inf if stiffness is None else float(stiffness[j]))
            else:
                self.links[a] = links.index(owner)
                nominal.append(_link_values(model, owner)[kind])
        self.nominal = np.array(nominal)
        self._lock = threading.RLock()
        self._linear: tuple[BeamModel, BeamModel | None, dict[str, BeamModel]] | None = None
        self._nonlinear: tuple[np.ndarray, BeamsModel] | None = None

    def linear_models(self) -> tuple[BeamModel, BeamModel | None, dict[str, BeamModel]]:
        """The linear models the sensitivities need, built once (thread-safe).

        Returns:
            (the nominal model made linear; the same with unit stiffness on every joint,
            whose Δθ is the static joint torque, or None without joint parameters; per
            link kind listed, the nominal with that stiffness of the listed links halved).
        """
        with self._lock:
            if self._linear is None:
                model = self.model
                joints = _joint_values(model)
                base = self._linear_model(model.sections, joints)
                unit = self._linear_model(model.sections, 1.0) if (self.joints >= 0).any() else None
                halved = {
                    kind: self._linear_model(self.scaled_sections(kind, 0.5), joints)
                    for kind in KINDS
                    if kind in self.kinds
                }
                self._linear = (base, unit, halved)
            return self._linear

    def _linear_model(
        self, sections: Mapping[str, Section], joint_stiffness: float | Mapping[str, float] | None
    ) -> BeamModel:
        """:meth:`make` of the linear model."""
        model = self.make(sections, joint_stiffness, nonlinear=False)
        assert isinstance(model, BeamModel)  # nonlinear=False
        return model

    def nonlinear_model(self, values: np.ndarray) -> BeamsModel:
        """:meth:`build` with ``nonlinear=True``, the last one kept (thread-safe)."""
        with self._lock:
            last = self._nonlinear
            if last is not None and np.array_equal(last[0], values):
                return last[1]
            model = self.build(values, nonlinear=True)
            self._nonlinear = (np.array(values, dtype=float), model)
            return model

    def __getstate__(self) -> dict[str, object]:
        """Pickle without the lock and the cached models."""
        state = self.__dict__.copy()
        del state["_lock"]
        state["_linear"] = state["_nonlinear"] = None
        return state

    def __setstate__(self, state: dict[str, object]) -> None:
        """Restore, with a new lock."""
        restore_state(self, state)
        self._lock = threading.RLock()

    @property
    def count(self) -> int:
        """p, the number of parameters."""
        return len(self.names)

    def build(self, values: np.ndarray, nonlinear: bool | None = None) -> BeamsModel:
        """A new beam model with these parameters at ``values`` (the rest nominal).

        Args:
            values: (p,) stiffnesses [SI], each > 0 (inf: a rigid joint).
            nonlinear: The model's ``nonlinear`` (None: the nominal model's).

        Returns:
            A new :class:`BeamModel` on the same arm (the nominal one is not touched).
        """
        model = self.model
        by_link: dict[str, dict[str, float]] = {}
        joint_values = _joint_values(model) or {}
        for a, name in enumerate(self.names):
            owner, kind = name.rsplit(".", 1)
            if kind == "k":
                if math.isfinite(values[a]):
                    joint_values[owner] = float(values[a])
                else:
                    joint_values.pop(owner, None)
            else:
                by_link.setdefault(owner, {})[kind] = float(values[a])
        sections: dict[str, Section] = dict(model.sections)
        for link, changed in by_link.items():
            sections[link] = _section(model, link, changed)
        return self.make(sections, joint_values or None, nonlinear)

    def make(
        self,
        sections: Mapping[str, Section],
        joint_stiffness: float | Mapping[str, float] | None,
        nonlinear: bool | None = False,
    ) -> BeamsModel:
        """A new beam model like the nominal one with these sections and joint stiffness."""
        model = self.model
        return BeamModel(
            model.arm,
            dict(sections) or None,
            dict(model.materials) or None,
            timoshenko=model.timoshenko,
            include_self_weight=model.include_self_weight,
            nonlinear=model.nonlinear if nonlinear is None else nonlinear,
            segments=model.segments,
            weight_placement=model.weight_placement,
            joint_stiffness=joint_stiffness,
        )

    def scaled_sections(self, kind: str, factor: float) -> dict[str, Section]:
        """The nominal sections with the ``kind`` stiffness of the listed links times ``factor``."""
        model = self.model
        sections: dict[str, Section] = dict(model.sections)
        links = list(model.arm.flexible_links)
        for a, k in enumerate(self.kinds):
            if k == kind:
                link = links[self.links[a]]
                value = _link_values(model, link)[kind] * factor
                sections[link] = _section(model, link, {kind: value})
        return sections

    def values_of(self, model: BeamsModel) -> dict[str, float]:
        """The values of these parameters in another model of the same arm [SI]."""
        out = {}
        stiffness = model.joint_stiffness
        for name in self.names:
            owner, kind = name.rsplit(".", 1)
            if kind == "k":
                j = model.arm.joint_names.index(owner)
                out[name] = math.inf if stiffness is None else float(stiffness[j])
            else:
                out[name] = _link_values(model, owner)[kind]
        return out


def _joint_values(model: BeamsModel) -> dict[str, float] | None:
    """The finite joint stiffnesses of a model by joint name, or None: all rigid."""
    stiffness = model.joint_stiffness
    if stiffness is None:
        return None
    names = model.arm.joint_names
    return {name: float(k) for name, k in zip(names, stiffness) if math.isfinite(k)} or None


def _link_values(model: BeamsModel, link: str) -> dict[str, float]:
    """EA [N], EIy, EIz, GJ [N·m²] of a flexible link of ``model``."""
    section, material = model.sections[link], model.materials[link]
    E, G = material.youngs_modulus, material.shear_modulus
    assert G is not None
    return {
        "EA": E * section.area,
        "EIy": E * section.iy,
        "EIz": E * section.iz,
        "GJ": G * section.torsion_constant,
    }


def _section(model: BeamsModel, link: str, changed: Mapping[str, float]) -> StiffnessSection:
    """The section of ``link`` with the stiffnesses ``changed``, with the link's material."""
    values = _link_values(model, link) | dict(changed)
    material: Material = model.materials[link]
    E, G = material.youngs_modulus, material.shear_modulus
    assert G is not None
    return StiffnessSection(
        values["EA"] / E,
        values["EIy"] / E,
        values["EIz"] / E,
        values["GJ"] / G,
        model.sections[link].shear_factor(material.poissons_ratio),
    )
