"""The dynamic model of the segmented arm: mass, springs, equilibria and energy.

The segmented links of :class:`~semiflex_pin.deflection.nonlinear.SegmentedBeams` (each
flexible link as k co-rotating linear beam segments, springs on the virtual joints) become a
dynamic model: :class:`SegmentedDynamics` builds it with the sections' rotary inertia on the
statics' point masses (so that gravity and the static equilibria are exactly those of the
statics), so that Pinocchio's CRBA, RNEA and ABA on that model are the arm's dynamics; the
springs (and dampers) of the virtual joints enter as generalised forces. Its modes are in
:mod:`.modal`, its simulation in :mod:`.simulation` (integrator: :mod:`.integrator`).
"""

from __future__ import annotations

import threading
import warnings

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ..core import ArmModel
from ..deflection.beam import BeamModel
from ..deflection.nonlinear import Equilibrium, SegmentedBeams, check_segments
from ..exceptions import DynamicsWarning, InvalidOptionError, ParameterError, SingularityError
from ..threads import new_lock
from ..validation import outside_stacklevel

__all__ = ["KEPT_DYNAMICS", "SegmentedDynamics", "dynamics_of"]


# ---------------------------------------------------------------------- the model
class SegmentedDynamics:
    """The dynamic model of a beam model's arm with k segments per flexible link.

    **Mass.** The model is that of :class:`SegmentedBeams` (built here with the sections'
    rotary inertia): its point masses are the statics' own
    (:meth:`SegmentedBeams.mass_points`, the link's URDF mass spread as the beam model's
    :class:`~semiflex_pin.deflection.LinkWeight` and lumped two per segment), so gravity,
    its derivatives and the equilibria are the statics'. Every lump carrying a share w of
    the link's mass also carries w·I_s, the rotary inertia of the link's cross-sections,
    I_s = I_c − I_w: I_c the URDF inertia about the centre of mass, I_w the inertia of the
    continuous distribution about it (:meth:`~semiflex_pin.deflection.LinkWeight.inertia`,
    its spread along the axis). Preserved exactly: the total mass and the centre of mass
    (the URDF's, with the default ``weight_placement="com"``). The inertia about the
    centre of mass is I_c plus the lumping's own excess,
    Δ = :meth:`SegmentedBeams.lumped_inertia` − I_w
    = f·m·(h²/36·(1 − u·uᵀ) + (g_k/k)·(|e|²·1 − e·eᵀ)) (f the uniform fraction, e the
    centre of mass's lateral offset, g_k of the moment weights, see
    :meth:`SegmentedBeams.lumped_inertia`): relative 1/(3k²) of a slender link's
    transverse inertia (0.5 % at k = 8), and O(e²/k) from an offset, both → 0 as k → ∞.
    Where I_s is not positive definite (a URDF inertia smaller than the spread of its mass
    along the axis, e.g. a placeholder), I_s is taken from the beam section instead,
    m/A·(I_y + I_z, I_y, I_z) in the beam frame, with a :class:`DynamicsWarning`. The
    payload is a point mass at the tip frame (:meth:`SegmentedBeams.set_payload`).

    **Conditioning.** The virtual joints of one block (δx, δy, dφ or the six spatial ones)
    sit at one point with massless bodies between them, and the body after each block
    carries point masses and rotary inertia: its spatial inertia is positive definite, so
    the joint-space inertia of the block is too (its conditioning is that of the
    physical masses and inertias: the rotary inertia of thin sections is small, which
    makes some modes very high, but nothing singular). No armature is added: an armature
    is an inertia with no body, it would change the kinetic energy of relative motions
    that the beam does not have.

    **Springs.** The virtual joints of each segment carry the segment's stiffness
    (``SegmentedBeams.stiffness``, on :meth:`SegmentedBeams.strain`) as the generalised
    force −∂U/∂z (:meth:`SegmentedBeams.springs`); optional viscous damping −D·ż (modal
    or Rayleigh, see :meth:`simulate`).

    Attributes:
        beam: The beam model.
        segmented: The :class:`SegmentedBeams` (its own instance, with the rotary inertia)
            giving the model, the equilibria, the springs and the deflection rows.
        model: ``segmented.model``, the dynamic Pinocchio model.
        data: ``segmented.data``.
        coordinates: Names of the virtual joints, in the order of ``segmented.z_v``.
        section_inertia: (m, 3, 3) rotary inertia I_s of each link's cross-sections in
            O_i^I axes [kg·m²].
        z_q, z_v: Indices of the virtual joints in ``q`` and in ``v`` of :attr:`model`.
        theta_v: Indices of the actuated joints in ``v``.
        tip_frame_id: The arm's tip frame in :attr:`model`.
        base_inverse: The world → O0 placement (O0 is fixed).
        linear_stiffness: (d, d) the springs' constant stiffness for planar arms (their
            springs are linear in z), None for spatial arms (use :meth:`springs`).
    """

    def __init__(self, beam: BeamModel, segments: int = 8) -> None:
        """Build the dynamic model.

        Args:
            beam: The beam model of the arm (its sections, materials and options).
            segments: Segments per flexible link, an integer >= 1.

        Raises:
            InvalidOptionError: ``beam`` is not a BeamModel, or leaves the links' own
                weight out (``include_self_weight=False``: the links would have no mass).
            ParameterError: ``segments`` not an integer >= 1, a flexible link without
                an inertial (or of zero mass) in the URDF, or with its centre of mass
                beyond its ends.
            SingularityError: A joint-space inertia of the segments that is singular.
        """
        if not isinstance(beam, BeamModel):
            raise InvalidOptionError(
                f"vibration needs a BeamModel (sections and materials of the links), got {beam!r}"
            )
        if not beam.include_self_weight:
            raise InvalidOptionError(
                "vibration needs the links' mass on their segments: build the BeamModel "
                "with include_self_weight=True"
            )
        k = check_segments(segments)
        arm = beam.arm
        if arm is None:  # a BeamModel unpickled without its arm
            raise InvalidOptionError(f"vibration needs a BeamModel with its arm, got {beam!r}")
        self._arm = arm
        links = {link.name: link for link in arm.extended.urdf.robot.links}
        infos = arm.extended.flexible
        for i, info in enumerate(infos):
            inertial = links[info.link].inertial
            if inertial is None or not inertial.mass or float(inertial.mass) <= 0:
                raise ParameterError(
                    f"flexible link {info.link!r} has no <inertial> with a mass > 0 in the "
                    "URDF: its vibration needs its mass [kg] and inertia [kg·m²]"
                )
            if beam.link_weights[i].uniform == 0.0:
                raise ParameterError(
                    f"flexible link {info.link!r} has its centre of mass beyond its ends "
                    "(its whole mass sits rigidly at one end): its segments carry no mass, "
                    "so its vibration cannot be modelled"
                )
        self.beam = beam
        inertias = [
            self._section_inertia(i, info.link, links[info.link].inertial)
            for i, info in enumerate(infos)
        ]
        self.section_inertia = np.array(inertias).reshape(len(infos), 3, 3)
        self.segmented = seg = SegmentedBeams(beam, k, section_inertia=self.section_inertia)
        self.model = model = seg.model
        self.data = seg.data
        self.coordinates = tuple(model.names[int(j)] for j in seg.segment_joints.ravel())
        self.z_q, self.z_v = seg.z_q, seg.z_v
        theta_joints = [model.getJointId(name) for name in arm.joint_names]
        self.theta_v = np.array([model.joints[j].idx_v for j in theta_joints], dtype=int)
        self.tip_frame_id = model.getFrameId(arm.tip_frame)
        base_frame = model.frames[model.getFrameId(arm.base_frame)]
        self.base_inverse = base_frame.placement.inverse()  # world → O0 (O0 is fixed)
        self._planar = arm.dofs == "planar"
        self.linear_stiffness = seg.springs(np.zeros(self.z_v.size))[1] if self._planar else None
        both = np.concatenate([self.theta_v, self.z_v])
        self._blocks = {False: np.ix_(self.z_v, self.z_v), True: np.ix_(both, both)}
        # (min, max) index pairs: CRBA fills the upper triangle of the whole matrix
        self._upper = {
            joints: (np.minimum.outer(r, r), np.maximum.outer(r, r))
            for joints, r in ((False, self.z_v), (True, both))
        }
        M = self.inertia(seg.configuration(np.zeros(len(theta_joints))))
        if np.linalg.eigvalsh(M).min() <= 1e-14 * np.abs(M).max():
            raise SingularityError(
                "the joint-space inertia of the segments is singular (a segment without "
                "mass or rotary inertia): vibration cannot be modelled"
            )

    # ------------------------------------------------------------------ set-up helpers
    def _section_inertia(self, i: int, link: str, inertial: object) -> np.ndarray:
        """Rotary inertia I_s of link i's cross-sections in O_i^I axes (class docstring)."""
        arm, beam = self._arm, self.beam
        src = arm.model
        info = arm.extended.flexible[i]
        weight = beam.link_weights[i]
        ideal = src.jointPlacements[src.getJointId(info.joints[0])]  # O_i^I, parent frame
        placement = src.frames[arm.frame_id(link)].placement  # the link frame, same joint
        origin = getattr(inertial, "origin", None)
        inertia = getattr(inertial, "inertia", None)
        origin = np.asarray(origin if origin is not None else np.eye(4))
        inertia = np.asarray(inertia if inertia is not None else np.zeros((3, 3)))
        R = ideal.rotation.T @ placement.rotation @ origin[:3, :3]
        I_c = R @ inertia @ R.T
        I_w = weight.inertia()
        I_s = I_c - I_w
        I_s = 0.5 * (I_s + I_s.T)
        L, mass = weight.length, weight.mass
        if np.linalg.eigvalsh(I_s).min() > 1e-9 * mass * L * L:
            return I_s
        section = beam.sections[link]
        Rb = beam.beam_rotations[i]
        iy, iz = section.iy, section.iz
        I_b = mass / section.area * np.diag([iy + iz, iy, iz])
        spread = float(np.linalg.eigvalsh(I_w).max())
        warnings.warn(
            f"link {link!r}: its URDF inertia about the centre of mass (principal moments "
            f"{np.round(np.linalg.eigvalsh(I_c), 12).tolist()} kg·m²) is not larger than the "
            f"spread of its mass along its axis ({spread:.6g} kg·m² about the transverse "
            "axes), which leaves its cross-sections no rotary inertia; taking it from the "
            f"beam section instead (m/A·(Iy + Iz, Iy, Iz) = "
            f"{np.round(np.diag(I_b), 12).tolist()} kg·m²)",
            DynamicsWarning,
            stacklevel=outside_stacklevel(),
        )
        return np.asarray(Rb @ I_b @ Rb.T)

    # ------------------------------------------------------------------ state
    @property
    def arm(self) -> ArmModel:
        """The arm."""
        return self._arm

    @property
    def lock(self) -> threading.RLock:
        """The lock of :attr:`segmented`, held while :attr:`data` and the load are in use.

        :func:`~semiflex_pin.dynamics.modal.natural_modes` and
        :func:`~semiflex_pin.dynamics.simulation.run_simulation` hold it for their whole
        run; code of its own that calls :meth:`set_load` and Pinocchio on :attr:`model`
        from several threads holds it likewise (:mod:`semiflex_pin.threads`).
        """
        return self.segmented.lock

    def set_load(self, payload: float) -> None:
        """Gravity of ``arm.model`` and the payload on the model (both read at each call).

        Args:
            payload: Mass at the tip frame [kg] (checked by the caller).
        """
        self.model.gravity = self._arm.model.gravity
        self.segmented.set_payload(payload)

    def configuration(self, theta: np.ndarray, z: np.ndarray) -> np.ndarray:
        """``q`` of :attr:`model` from joint angles θ (n,) [rad] and coordinates z (d,)."""
        return self.segmented.configuration(theta, z)

    def equilibrium(self, theta: ArrayLike, payload: object = 0.0) -> Equilibrium:
        """The static equilibrium (:meth:`SegmentedBeams.equilibrium`), the load set here too.

        Args:
            theta: Joint angles, shape (n,) [rad].
            payload: Mass at the tip frame [kg], >= 0.
        """
        theta, payload = self.beam.check_inputs(theta, payload)
        eq = self.segmented.equilibrium(theta, payload)
        self.set_load(payload)
        return eq

    # ------------------------------------------------------------------ matrices
    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """Joint-space inertia M(q) of :attr:`model`, (nv, nv) [kg, kg·m, kg·m²] (CRBA)."""
        M = pin.crba(self.model, self.data, q)
        return np.triu(M) + np.triu(M, 1).T

    def inertia(self, q: np.ndarray, joints: bool = False) -> np.ndarray:
        """The rows and columns of :meth:`mass_matrix` of :meth:`coordinate_rows`.

        Returns:
            (d, d) on the virtual joints, or (n + d, n + d) with ``joints``.
        """
        return np.asarray(pin.crba(self.model, self.data, q)[self._upper[joints]])

    def springs(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Spring force ∂U/∂z (d,) and stiffness ∂²U/∂z² (d, d): :meth:`SegmentedBeams.springs`."""
        return self.segmented.springs(np.asarray(z, dtype=float).ravel())

    def tangent(self, q: np.ndarray, joints: bool = False) -> np.ndarray:
        """Tangent stiffness at q [N/m, N, N·m/rad]: springs' Hessian + ∂g/∂q.

        The geometric stiffness of gravity ∂g/∂q is Pinocchio's
        ``computeGeneralizedGravityDerivatives`` at q (load as set).

        Args:
            q: Configuration of :attr:`model`.
            joints: Include the actuated joints' rows and columns (first).

        Returns:
            (d, d) on the virtual joints, or (n + d, n + d) with ``joints``.
        """
        rows = self.coordinate_rows(joints)
        dg = pin.computeGeneralizedGravityDerivatives(self.model, self.data, q)
        K = dg[self._blocks[joints]]
        n = rows.size - self.z_v.size
        K[n:, n:] += self.springs(q[self.z_q])[1]
        return 0.5 * (K + K.T)

    def coordinate_rows(self, joints: bool) -> np.ndarray:
        """Indices in ``v`` of the virtual joints, after the actuated ones with ``joints``."""
        return np.concatenate([self.theta_v, self.z_v]) if joints else self.z_v

    def energy(
        self, theta: np.ndarray, z: np.ndarray, theta_dot: np.ndarray, z_dot: np.ndarray
    ) -> float:
        """Kinetic + gravity + spring energy at a state [J] (load as set)."""
        q = self.configuration(theta, z)
        v = np.zeros(self.model.nv)
        v[self.theta_v] = theta_dot
        v[self.z_v] = z_dot
        T = pin.computeKineticEnergy(self.model, self.data, q, v)
        V = pin.computePotentialEnergy(self.model, self.data, q)
        return float(T + V + self.segmented.spring_energy(z))


# ---------------------------------------------------------------------- the cache
#: Dynamic models kept per arm (in its layout's cache): the last few beam models' ones.
KEPT_DYNAMICS = 4


class _Kept:
    """The dynamic models of an arm's beam models, the last :data:`KEPT_DYNAMICS` built.

    Keyed on the beam model object itself (held here, so it cannot be freed and its id
    reused while its entry lives) and the number of segments.
    """

    def __init__(self) -> None:
        self.entries: list[tuple[BeamModel, int, SegmentedDynamics]] = []
        self.lock = new_lock()

    def get(self, beam: BeamModel, k: int) -> SegmentedDynamics:
        with self.lock:  # one build per beam model and k, whichever thread asks first
            for entry in self.entries:
                if entry[0] is beam and entry[1] == k:
                    return entry[2]
            dyn = SegmentedDynamics(beam, k)
            self.entries = [*self.entries, (beam, k, dyn)][-KEPT_DYNAMICS:]
            return dyn


def beam_of(arm_or_beam: object) -> BeamModel:
    """The BeamModel of an arm (attached) or the BeamModel itself.

    Raises:
        InvalidOptionError: No beam model attached, or another deflection model.
    """
    if isinstance(arm_or_beam, BeamModel):
        return arm_or_beam
    if isinstance(arm_or_beam, ArmModel):
        model = arm_or_beam.deflection_model
        if model is None:
            raise InvalidOptionError(
                "no deflection model attached: call "
                "arm.set_deflection_model(sf.BeamModel(...)) first"
            )
        if not isinstance(model, BeamModel):
            raise InvalidOptionError(
                f"vibration needs a BeamModel attached to the arm (sections and materials "
                f"of the links), got {model!r}"
            )
        return model
    raise InvalidOptionError(f"expected a FlexibleArm or a BeamModel, got {arm_or_beam!r}")


def dynamics_of(arm_or_beam: object, segments: int | None = None) -> SegmentedDynamics:
    """The :class:`SegmentedDynamics` of an arm's beam model (the last few are kept).

    Kept in the arm's cache (``arm.layout.memo``), keyed on the beam model object and
    ``segments``: the last :data:`KEPT_DYNAMICS` built for the arm's beam models.

    Args:
        arm_or_beam: A :class:`~semiflex_pin.arm.FlexibleArm` with a BeamModel attached,
            or the BeamModel.
        segments: Segments per link; None: the beam model's ``segments`` (8 by default).

    Raises:
        InvalidOptionError: No beam model.
        ParameterError: A bad ``segments``, a flexible link without mass.
    """
    beam = beam_of(arm_or_beam)
    k = beam.segments if segments is None else check_segments(segments)
    return beam.arm.layout.memo(("dynamics",), _Kept).get(beam, k)
