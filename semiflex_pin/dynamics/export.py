"""The dynamic model of the vibrating arm as a plain Pinocchio model, for other tools.

:func:`dynamics_model` hands out the model that :func:`~.modal.modes` and
:func:`~.simulation.simulate` integrate (:class:`~.model.SegmentedDynamics`: each flexible
link as k segments with their mass and rotary inertia, springs on the virtual joints), as
a :class:`DynamicsModel`: a ``pin.Model`` of its own (the payload on it), the indices of θ
and of the virtual coordinates z in ``q`` and ``v``, and the springs and dampers as the
generalised force τ_spring(q, v), which Pinocchio has no field for; with a beam model
of compliant joints (``BeamModel(joint_stiffness=...)``) the joints' springs too, about the
motors' angles. A simulator or an optimal-control library (crocoddyl, pink, ...) takes the
model with ``pin.aba(model, data, q, v, tau + dm.generalized_force(q, v))``; the model's
joint-space inertia is positive definite (unlike that of ``arm.model``, whose virtual joints
carry no mass).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin
import scipy.linalg
from numpy.typing import ArrayLike, NDArray

from ..core import Payload
from ..deflection.nonlinear import SegmentedBeams
from ..exceptions import InvalidOptionError
from ..validation import as_array, non_negative
from .model import dynamics_of
from .simulation import damping_matrix

__all__ = ["DynamicsModel", "dynamics_model"]


def _frozen(values: object) -> NDArray[np.intp]:
    arr: NDArray[np.intp] = np.array(values, dtype=np.intp)
    arr.flags.writeable = False
    return arr


@dataclass(frozen=True, eq=False)
class DynamicsModel:
    """The segmented arm's dynamics as a Pinocchio model, its springs and its damping.

    The equations of motion of :attr:`model` with the generalised force of the springs
    and dampers are

        M(q)·v̇ + h(q, v) = τ + τ_spring(q, v),   τ_spring = (0 on θ; −∂U/∂z − D·ż on z),

    M, h Pinocchio's (``crba``, ``nonLinearEffects``: inertia, Coriolis, centrifugal,
    gravity; ``aba`` solves them), U the springs' energy (:meth:`spring_energy`), D the
    damping (:attr:`damping`) and τ the motors' torques on θ (0 on z).

    **Compliant joints.** When the beam model has ``joint_stiffness``, a compliant joint j
    of :attr:`model` is its link side, at θ_j + Δθ_j, and its spring K_j (between the
    motor, held at the motor angle θ_m,j, and the link side) adds −K_j·(q_j − θ_m,j) to
    row ``theta_v[j]`` of τ_spring and ½·K_j·(q_j − θ_m,j)² to U (:attr:`joint_stiffness`;
    ``motor=`` of :meth:`generalized_force` and :meth:`spring_energy`); a rigid joint's
    row stays 0 (its motor torque is τ). The joints are undamped. The static equilibrium
    of the beam model at θ (``beam.joint_deflection(θ)``, ``beam.deflection(θ)``) is an
    equilibrium of this model with the motors at θ. With the joints
    held (θ̇ = θ̈ = 0, what :func:`~semiflex_pin.dynamics.simulate` integrates for a
    fixed θ), the z rows alone: lock the joints with ``pin.buildReducedModel(model,
    [joint ids of θ], q)``.

    Attributes:
        model: The Pinocchio model, a copy owned by this object: the arm's joints and
            frames (same names; gravity of ``arm.model``), each flexible link as
            :attr:`segments` segments of virtual joints (``<link>_seg<s>_dx``, ...), the
            payload on the tip frame's body (a point mass at the tip frame, or a
            :class:`~semiflex_pin.Payload` at its centre of mass with its inertia).
        segments: Segments per flexible link, k.
        payload: The payload on the model: a mass [kg] at the tip frame, or a
            :class:`~semiflex_pin.Payload` with a centre of mass or an inertia.
        joint_names: The actuated joints, θ's order.
        theta_q: (n,) index in ``q`` of each θ (a continuous joint: of its cos; its sin
            follows).
        theta_v: (n,) index in ``v`` of each θ.
        coordinates: (d,) names of the virtual joints, d = m·k·b (b = 3 planar, 6 spatial).
        z_q: (d,) index in ``q`` of each virtual coordinate [m, rad].
        z_v: (d,) index in ``v`` of each.
        stiffness: (d, d) the springs' constant stiffness on z for planar arms (their
            springs are linear: ∂U/∂z = K·z) [N/m, N, N·m/rad]; None for spatial arms
            (strains of the Euler angles, nonlinear: use :meth:`generalized_force`).
        damping: (d, d) viscous damping D on ż [N·s/m, N·s, N·m·s/rad], or None.
        damping_ratio: ζ of :attr:`damping` (0: none).
        joint_stiffness: (n,) stiffness K_j of each joint's spring [N·m/rad, N/m for
            prismatic joints], inf where the joint is rigid; None without compliant joints.
    """

    model: pin.Model
    segments: int
    payload: float | Payload
    joint_names: tuple[str, ...]
    theta_q: NDArray[np.intp]
    theta_v: NDArray[np.intp]
    coordinates: tuple[str, ...]
    z_q: NDArray[np.intp]
    z_v: NDArray[np.intp]
    stiffness: NDArray[np.float64] | None
    damping: NDArray[np.float64] | None
    damping_ratio: float
    joint_stiffness: NDArray[np.float64] | None
    _segmented: SegmentedBeams = field(repr=False)
    _continuous: NDArray[np.bool_] = field(repr=False)

    def configuration(self, theta: ArrayLike, z: ArrayLike | None = None) -> NDArray[np.float64]:
        """The ``q`` of :attr:`model` of joint angles θ and virtual coordinates z.

        Args:
            theta: Joint angles, shape (n,) [rad].
            z: Virtual coordinates, shape (d,) in :attr:`coordinates` order [m, rad];
                None: zero (the undeformed arm).

        Returns:
            ``q`` (model.nq,).

        Raises:
            ShapeError: A wrong shape.
            NonFiniteError: A NaN or inf.
        """
        n, d = len(self.joint_names), len(self.coordinates)
        th = as_array(theta, (n,), "theta", f" [rad], one per joint of {self.joint_names}")
        zz = None if z is None else as_array(z, (d,), "z", " [m, rad], one per coordinate")
        return self._segmented.configuration(th, zz)

    def _q(self, q: ArrayLike) -> NDArray[np.float64]:
        return as_array(q, (self.model.nq,), "q", " (a configuration of the dynamics model)")

    def _z(self, q: ArrayLike) -> NDArray[np.float64]:
        return self._q(q)[self.z_q]

    def _joint_stretch(
        self, q: NDArray[np.float64], motor: ArrayLike | None
    ) -> tuple[NDArray[np.intp], NDArray[np.float64]]:
        """The compliant joints (indices into θ) and their springs' stretch q_j − θ_m,j.

        A continuous joint's angle is read from its (cos, sin) and the stretch wrapped
        to (−π, π]. Empty without compliant joints (``motor`` then only checked).
        """
        names = self.joint_names
        compliant = self._segmented.compliant
        if motor is None:
            if compliant.size:
                raise InvalidOptionError(
                    f"joints {[names[c] for c in compliant]} are compliant: give motor=, the "
                    f"motors' angles (n,) [rad, m], one per joint of {names}"
                )
            return compliant, np.zeros(0)
        th = as_array(motor, (len(names),), "motor", f" [rad, m], one per joint of {names}")
        cont = self._continuous[compliant]
        iq = self.theta_q[compliant]
        side = q[iq].copy()
        side[cont] = np.arctan2(q[iq[cont] + 1], q[iq[cont]])
        stretch = side - th[compliant]
        stretch[cont] = np.arctan2(np.sin(stretch[cont]), np.cos(stretch[cont]))
        return compliant, stretch

    def spring_energy(self, q: ArrayLike, motor: ArrayLike | None = None) -> float:
        """Elastic energy U of the segments' springs (and the joints') at ``q`` [J].

        Args:
            q: A configuration of :attr:`model`, shape (model.nq,).
            motor: The motors' angles θ_m (n,) [rad, m]: needed when the joints are
                compliant (:attr:`joint_stiffness`), whose springs' energy
                ½·K_j·(q_j − θ_m,j)² is added; checked and unused otherwise.

        Raises:
            ShapeError, NonFiniteError: A bad ``q`` or ``motor``.
            InvalidOptionError: Compliant joints and no ``motor``.
        """
        full = self._q(q)
        compliant, stretch = self._joint_stretch(full, motor)
        energy = self._segmented.spring_energy(full[self.z_q])
        if compliant.size:
            assert self.joint_stiffness is not None
            energy += 0.5 * float(np.sum(self.joint_stiffness[compliant] * stretch**2))
        return energy

    def generalized_force(
        self, q: ArrayLike, v: ArrayLike, motor: ArrayLike | None = None
    ) -> NDArray[np.float64]:
        """τ_spring(q, v): the springs' and dampers' generalised force (model.nv,).

        −∂U/∂z − D·ż on the virtual coordinates' rows; −K_j·(q_j − θ_m,j) on a compliant
        joint's row (its spring to the motor at θ_m,j); 0 on a rigid joint's row. Add it
        to the motors' torques in ``pin.aba``, ``pin.rnea`` (subtract) or a simulator's
        dynamics.

        Args:
            q: A configuration of :attr:`model`, shape (model.nq,).
            v: A velocity, shape (model.nv,) [m/s, rad/s].
            motor: The motors' angles θ_m (n,) [rad, m], needed when the joints are
                compliant (:attr:`joint_stiffness`); checked and unused otherwise.

        Returns:
            [N, N·m] per velocity coordinate.

        Raises:
            ShapeError: A wrong shape.
            NonFiniteError: A NaN or inf.
            InvalidOptionError: Compliant joints and no ``motor``.
        """
        full = self._q(q)
        compliant, stretch = self._joint_stretch(full, motor)
        vel = as_array(v, (self.model.nv,), "v", " (a velocity of the dynamics model)")
        tau = np.zeros(self.model.nv)
        force = -self._segmented.spring_force(full[self.z_q])
        if self.damping is not None:
            force -= self.damping @ vel[self.z_v]
        tau[self.z_v] = force
        if compliant.size:
            assert self.joint_stiffness is not None
            tau[self.theta_v[compliant]] = -self.joint_stiffness[compliant] * stretch
        return tau

    def spring_stiffness(self, q: ArrayLike) -> NDArray[np.float64]:
        """The springs' stiffness ∂²U/∂z² (d, d) at ``q`` [N/m, N, N·m/rad].

        The derivatives of :meth:`generalized_force` that an optimal-control solver
        needs: ∂τ_z/∂z = −∂²U/∂z² and ∂τ_z/∂ż = −D; constant (:attr:`stiffness`) for
        planar arms. The joints' rows are uncoupled from z: a compliant joint's
        ∂τ_j/∂q_j = −K_j (:attr:`joint_stiffness`), 0 for a rigid one.

        Args:
            q: A configuration of :attr:`model`, shape (model.nq,).
        """
        return self._segmented.springs(self._z(q))[1]

    def deflection(self, q: ArrayLike) -> NDArray[np.float64]:
        """The arm's deflection array (m, k) at ``q``: each link's end relative to O_i^I.

        The rows (δx, δy, dφ) or (δx, δy, δz, dψ, dβ, dφ) of the exact transform from
        O_i^I to the end of the link's last segment [m, rad]: the ε of ``arm.model`` and
        ``arm.forward_kinematics`` for this state.

        Args:
            q: A configuration of :attr:`model`, shape (model.nq,).
        """
        return self._segmented.rows(self._z(q))


def dynamics_model(
    arm_or_beam: object,
    segments: int | None = None,
    payload: object = 0.0,
    damping_ratio: float = 0.0,
    theta: ArrayLike | None = None,
    damping: str = "modal",
) -> DynamicsModel:
    """The dynamic model that ``modes`` and ``simulate`` use, as a Pinocchio model.

    The damping is that of :func:`~semiflex_pin.dynamics.simulate` started at θ:
    ``"modal"`` gives every mode of the static equilibrium at θ the ratio ζ,
    ``"rayleigh"`` is α·M + β·K with ratio ζ at the two lowest modes (see
    :func:`~.simulation.damping_matrix`); it is built once, at θ.

    The compliant joints of the beam model (``BeamModel(joint_stiffness=...)``) keep
    their springs (:attr:`DynamicsModel.joint_stiffness`); the damping acts on z only.

    Args:
        arm_or_beam: A :class:`~semiflex_pin.arm.FlexibleArm` with a BeamModel attached,
            or the BeamModel.
        segments: Segments per flexible link (None: the beam model's, 8 by default).
        payload: Mass at the tip frame [kg], >= 0, a point mass on the model; or a
            :class:`~semiflex_pin.Payload` (its mass at its centre of mass in the tip
            frame, with its inertia).
        damping_ratio: ζ >= 0 (0: no damping).
        theta: Joint angles (n,) [rad] of the configuration whose modes set the damping;
            needed when ``damping_ratio`` > 0, unused otherwise.
        damping: ``"modal"`` or ``"rayleigh"``.

    Returns:
        The :class:`DynamicsModel`, its Pinocchio model a new copy.

    Raises:
        InvalidOptionError: No beam model, ``damping`` not one of its values, or a
            damping ratio > 0 without ``theta``.
        ParameterError: A bad ``segments``, payload or damping ratio; a flexible link
            without mass.
        ShapeError, NonFiniteError: A bad ``theta``.
        ConvergenceError: No static equilibrium at θ.
    """
    zeta = non_negative(damping_ratio, "damping_ratio", "-")
    if damping not in ("modal", "rayleigh"):
        raise InvalidOptionError(f"damping must be 'modal' or 'rayleigh', got {damping!r}")
    if zeta > 0 and theta is None:
        raise InvalidOptionError(
            f"damping_ratio={damping_ratio!r} needs theta, the joint angles [rad] whose "
            "modes set the damping"
        )
    dyn = dynamics_of(arm_or_beam, segments)
    arm = dyn.arm
    D = None
    body = dyn.segmented.check_payload(payload)
    if theta is not None and zeta > 0:
        eq = dyn.segmented.equilibrium(arm.check_theta(theta), body)
        dyn.set_load(body)
        M0, K0 = dyn.inertia(eq.q), dyn.tangent(eq.q)
        w2, Phi = scipy.linalg.eigh(K0, M0)
        D = damping_matrix(M0, K0, Phi, np.sqrt(np.maximum(w2, 0.0)), zeta, damping)
    else:
        dyn.set_load(body)
    model = pin.Model(dyn.model)  # the load as just set
    stiffness = dyn.linear_stiffness
    joints = [model.getJointId(j) for j in arm.joint_names]
    seg = dyn.segmented
    return DynamicsModel(
        model=model,
        segments=dyn.segmented.segments,
        payload=body,
        joint_names=tuple(arm.joint_names),
        theta_q=_frozen([model.joints[j].idx_q for j in joints]),
        theta_v=_frozen(dyn.theta_v),
        coordinates=tuple(dyn.coordinates),
        z_q=_frozen(dyn.z_q),
        z_v=_frozen(dyn.z_v),
        stiffness=None if stiffness is None else np.array(stiffness),
        damping=D,
        damping_ratio=zeta,
        joint_stiffness=(
            None
            if not seg.compliant.size or seg.joint_stiffness is None
            else np.array(seg.joint_stiffness)
        ),
        _segmented=seg,
        _continuous=np.array([model.joints[j].nq == 2 for j in joints], dtype=bool),
    )
