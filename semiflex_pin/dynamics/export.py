"""The dynamic model of the vibrating arm as a plain Pinocchio model, for other tools.

:func:`dynamics_model` hands out the model that :func:`~.modal.modes` and
:func:`~.simulation.simulate` integrate (:class:`~.model.SegmentedDynamics`: each flexible
link as k segments with their mass and rotary inertia, springs on the virtual joints; the
compliant joints of ``BeamModel(joint_stiffness=...)`` with their springs to the motors),
as a :class:`DynamicsModel`: a ``pin.Model`` of its own (the payload on it), the indices
of the joints and of the dynamic coordinates x = (Δθ of the compliant joints, z) in ``q``
and ``v``, and the springs and dampers as the generalised force τ_spring, which Pinocchio
has no field for. A simulator or an optimal-control library (crocoddyl, pink, ...) takes
the model with ``pin.aba(model, data, q, v, tau + dm.generalized_force(q, v, ...))``; the
model's joint-space inertia is positive definite (unlike that of ``arm.model``, whose
virtual joints carry no mass).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ..core import Payload
from ..deflection.nonlinear import SegmentedBeams
from ..exceptions import InvalidOptionError
from ..validation import as_array, non_negative
from .model import dynamics_of
from .simulation import damping_matrix, start_modes

__all__ = ["DynamicsModel", "dynamics_model"]


def _frozen(values: object) -> NDArray[np.intp]:
    arr: NDArray[np.intp] = np.array(values, dtype=np.intp)
    arr.flags.writeable = False
    return arr


@dataclass(frozen=True, eq=False)
class DynamicsModel:
    """The segmented arm's dynamics as a Pinocchio model, its springs and its damping.

    **Coordinates.** θ_m are the motors' angles (n,), one per joint of
    :attr:`joint_names`. The dynamic coordinates x (:attr:`coordinates`) are those of
    :func:`~semiflex_pin.dynamics.modes` and :func:`~semiflex_pin.dynamics.simulate`:
    the deflections Δθ of the compliant joints (``BeamModel(joint_stiffness=...)``,
    :attr:`compliant`), then the virtual coordinates z of the segments. In ``q`` of
    :attr:`model`:

    - ``q[theta_q[j]]`` is joint j's angle: the motor's θ_m,j for a rigid joint, the
      link side θ_m,j + Δθ_j for a compliant one (a continuous joint: its cos, the sin
      next);
    - ``q[z_q]`` are z; ``x_q`` = (``theta_q[compliant]``, ``z_q``), ``x_v`` likewise
      in ``v``.

    :meth:`configuration` builds ``q`` from θ_m and x, :meth:`state` reads x back.

    **Equations.** With the generalised force of the springs and dampers,

        M(q)·v̇ + h(q, v) = τ + τ_spring(q, v; θ_m, θ̇_m),
        τ_spring = −∂U/∂x − D·ẋ on the rows ``x_v``, 0 on the rigid joints' rows,

    M, h Pinocchio's (``crba``, ``nonLinearEffects``: inertia, Coriolis, centrifugal,
    gravity; ``aba`` solves them), U(x) the springs' energy (:meth:`spring_energy`: the
    segments' and ½·K_j·Δθ_j² of each compliant joint, Δθ_j = q_j − θ_m,j), D the
    damping on ẋ = (q̇_j − θ̇_m,j of the compliant joints, ż) (:attr:`damping`), and τ
    the motors' torques on the rigid joints' rows (0 elsewhere: a compliant joint's motor
    acts through its spring). These are the equations ``simulate`` integrates for x
    with θ_m(t) prescribed; the static equilibrium of the beam model at θ
    (``beam.joint_deflection(θ)``, ``beam.deflection(θ)``) is an equilibrium of this
    model with the motors at θ. With the motors held (θ̇_m = θ̈_m = 0, ``simulate`` for
    a fixed θ), lock the rigid joints (``pin.buildReducedModel(model, [joint ids of the
    rigid joints], q)``): what is left are the coordinates x (in the model's joint
    order).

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
        theta_q: (n,) index in ``q`` of each joint (a continuous joint: of its cos; its
            sin follows): the motor side of a rigid joint, the link side of a compliant one.
        theta_v: (n,) index in ``v`` of each joint.
        compliant: (c,) indices in θ of the compliant joints (empty: all rigid).
        coordinates: (c + d,) names of the coordinates x: the compliant joints, then the
            virtual joints, d = m·k·b (b = 3 planar, 6 spatial).
        x_q: (c + d,) index in ``q`` of each coordinate.
        x_v: (c + d,) index in ``v`` of each coordinate.
        z_q: (d,) index in ``q`` of each virtual coordinate [m, rad] (the last d of x).
        z_v: (d,) index in ``v`` of each.
        stiffness: (c + d, c + d) the springs' constant stiffness ∂²U/∂x² for planar arms
            (their springs are linear: ∂U/∂x = K·x) [N/m, N, N·m/rad]; None for spatial
            arms (strains of the Euler angles, nonlinear: :meth:`spring_stiffness`).
        damping: (c + d, c + d) viscous damping D on ẋ [N·s/m, N·s, N·m·s/rad], or None.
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
    compliant: NDArray[np.intp]
    coordinates: tuple[str, ...]
    x_q: NDArray[np.intp]
    x_v: NDArray[np.intp]
    z_q: NDArray[np.intp]
    z_v: NDArray[np.intp]
    stiffness: NDArray[np.float64] | None
    damping: NDArray[np.float64] | None
    damping_ratio: float
    joint_stiffness: NDArray[np.float64] | None
    _segmented: SegmentedBeams = field(repr=False)
    _continuous: NDArray[np.bool_] = field(repr=False)

    def configuration(self, theta: ArrayLike, x: ArrayLike | None = None) -> NDArray[np.float64]:
        """The ``q`` of :attr:`model` of the motors' angles θ_m and the coordinates x.

        Args:
            theta: The motors' angles θ_m, shape (n,) [rad, m].
            x: The coordinates, shape (c + d,) in :attr:`coordinates` order: Δθ of the
                compliant joints [rad, m], then z [m, rad]; None: zero (the undeformed
                arm, the link sides at the motors).

        Returns:
            ``q`` (model.nq,): a compliant joint at θ_m + Δθ, a rigid one at θ_m.

        Raises:
            ShapeError: A wrong shape.
            NonFiniteError: A NaN or inf.
        """
        n, d = len(self.joint_names), len(self.coordinates)
        th = as_array(theta, (n,), "theta", f" [rad, m], one per joint of {self.joint_names}")
        if x is None:
            return self._segmented.configuration(th)
        xx = as_array(x, (d,), "x", f" [rad, m], one per coordinate of {self.coordinates[:3]}...")
        link = th.copy()
        link[self.compliant] += xx[: self.compliant.size]
        return self._segmented.configuration(link, xx[self.compliant.size :])

    def state(self, q: ArrayLike, motor: ArrayLike | None = None) -> NDArray[np.float64]:
        """The coordinates x (c + d,) at ``q``: Δθ = q_j − θ_m,j of the compliant joints, z.

        Args:
            q: A configuration of :attr:`model`, shape (model.nq,).
            motor: The motors' angles θ_m (n,) [rad, m]: needed when joints are compliant
                (a continuous joint's Δθ wrapped to (−π, π]); checked and unused otherwise.

        Raises:
            ShapeError, NonFiniteError: A bad ``q`` or ``motor``.
            InvalidOptionError: Compliant joints and no ``motor``.
        """
        full = self._q(q)
        return np.concatenate([self._joint_stretch(full, motor), full[self.z_q]])

    def _q(self, q: ArrayLike) -> NDArray[np.float64]:
        return as_array(q, (self.model.nq,), "q", " (a configuration of the dynamics model)")

    def _joint_stretch(
        self, q: NDArray[np.float64], motor: ArrayLike | None
    ) -> NDArray[np.float64]:
        """The compliant joints' Δθ = q_j − θ_m,j (c,), in :attr:`compliant` order.

        A continuous joint's angle is read from its (cos, sin) and Δθ wrapped to (−π, π].
        Empty without compliant joints (``motor`` then only checked).
        """
        names = self.joint_names
        compliant = self.compliant
        if motor is None:
            if compliant.size:
                raise InvalidOptionError(
                    f"joints {[names[c] for c in compliant]} are compliant: give motor=, the "
                    f"motors' angles (n,) [rad, m], one per joint of {names}"
                )
            return np.zeros(0)
        th = as_array(motor, (len(names),), "motor", f" [rad, m], one per joint of {names}")
        cont = self._continuous[compliant]
        iq = self.theta_q[compliant]
        side = q[iq].copy()
        side[cont] = np.arctan2(q[iq[cont] + 1], q[iq[cont]])
        stretch = side - th[compliant]
        stretch[cont] = np.arctan2(np.sin(stretch[cont]), np.cos(stretch[cont]))
        return stretch

    def spring_energy(self, q: ArrayLike, motor: ArrayLike | None = None) -> float:
        """Elastic energy U(x) of the segments' and the compliant joints' springs [J].

        Args:
            q: A configuration of :attr:`model`, shape (model.nq,).
            motor: The motors' angles θ_m (n,) [rad, m]: needed when joints are compliant
                (their springs' energy ½·K_j·(q_j − θ_m,j)²); checked and unused otherwise.

        Raises:
            ShapeError, NonFiniteError: A bad ``q`` or ``motor``.
            InvalidOptionError: Compliant joints and no ``motor``.
        """
        return self._segmented.joint_spring_energy(self.state(q, motor))

    def generalized_force(
        self,
        q: ArrayLike,
        v: ArrayLike,
        motor: ArrayLike | None = None,
        motor_velocity: ArrayLike | None = None,
    ) -> NDArray[np.float64]:
        """τ_spring: the springs' and dampers' generalised force (model.nv,) [N, N·m].

        −∂U/∂x − D·ẋ on the rows :attr:`x_v` (a compliant joint's row: its spring
        −K_j·(q_j − θ_m,j) to the motor at θ_m,j, and its share of the damping), 0 on a
        rigid joint's row (its motor's torque is τ there). Add it to the motors' torques
        in ``pin.aba``, ``pin.rnea`` (subtract) or a simulator's dynamics.

        Args:
            q: A configuration of :attr:`model`, shape (model.nq,).
            v: A velocity, shape (model.nv,) [m/s, rad/s].
            motor: The motors' angles θ_m (n,) [rad, m], needed when joints are compliant;
                checked and unused otherwise.
            motor_velocity: The motors' rates θ̇_m (n,) [rad/s, m/s], needed when joints
                are compliant and damped (ẋ_j = q̇_j − θ̇_m,j; zeros for held motors);
                checked and unused otherwise.

        Raises:
            ShapeError: A wrong shape.
            NonFiniteError: A NaN or inf.
            InvalidOptionError: Compliant joints and no ``motor``, or compliant damped
                joints and no ``motor_velocity``.
        """
        x = self.state(q, motor)
        vel = as_array(v, (self.model.nv,), "v", " (a velocity of the dynamics model)")
        names, nc = self.joint_names, self.compliant.size
        rates = None
        if motor_velocity is not None:
            rates = as_array(
                motor_velocity,
                (len(names),),
                "motor_velocity",
                f" [rad/s, m/s], one per joint of {names}",
            )
        force = -self._segmented.joint_spring_force(x)
        if self.damping is not None:
            xd = vel[self.x_v]
            if nc:
                if rates is None:
                    raise InvalidOptionError(
                        f"joints {[names[c] for c in self.compliant]} are compliant and damped: "
                        f"give motor_velocity=, the motors' rates (n,) [rad/s, m/s], one per "
                        f"joint of {names} (zeros for held motors)"
                    )
                xd[:nc] -= rates[self.compliant]
            force -= self.damping @ xd
        tau = np.zeros(self.model.nv)
        tau[self.x_v] = force
        return tau

    def spring_stiffness(self, q: ArrayLike) -> NDArray[np.float64]:
        """The springs' stiffness ∂²U/∂x² (c + d, c + d) at ``q`` [N/m, N, N·m/rad].

        The derivatives of :meth:`generalized_force` that an optimal-control solver
        needs: ∂τ_x/∂x = −∂²U/∂x² and ∂τ_x/∂ẋ = −D; constant (:attr:`stiffness`) for
        planar arms. The compliant joints' block is diagonal, K_j (whatever the motors'
        angles); the rigid joints' rows of τ_spring are 0.

        Args:
            q: A configuration of :attr:`model`, shape (model.nq,).
        """
        x = np.concatenate([np.zeros(self.compliant.size), self._q(q)[self.z_q]])
        return self._segmented.joint_springs(x)[1]

    def deflection(self, q: ArrayLike) -> NDArray[np.float64]:
        """The arm's deflection array (m, k) at ``q``: each link's end relative to O_i^I.

        The rows (δx, δy, dφ) or (δx, δy, δz, dψ, dβ, dφ) of the exact transform from
        O_i^I to the end of the link's last segment [m, rad]: the ε of ``arm.model`` and
        ``arm.forward_kinematics`` for this state.

        Args:
            q: A configuration of :attr:`model`, shape (model.nq,).
        """
        return self._segmented.rows(self._q(q)[self.z_q])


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

    The compliant joints of the beam model (``BeamModel(joint_stiffness=...)``) are
    coordinates of x with their springs (:attr:`DynamicsModel.joint_stiffness`), damped
    with the segments as in ``simulate`` (D on ẋ = (Δθ̇, ż)).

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
    if theta is not None and zeta > 0:  # the damping of simulate started at θ
        eq = dyn.equilibrium(arm.check_theta(theta), body)
        M0, K0, Phi, omega = start_modes(dyn, eq)
        D = damping_matrix(M0, K0, Phi, omega, zeta, damping)
    else:
        dyn.set_load(body)
    model = pin.Model(dyn.model)  # the load as just set
    stiffness = dyn.linear_stiffness
    joints = [model.getJointId(j) for j in arm.joint_names]
    seg = dyn.segmented
    x_q = np.concatenate([dyn.theta_q[dyn.compliant], dyn.z_q])
    return DynamicsModel(
        model=model,
        segments=seg.segments,
        payload=body,
        joint_names=tuple(arm.joint_names),
        theta_q=_frozen(dyn.theta_q),
        theta_v=_frozen(dyn.theta_v),
        compliant=_frozen(dyn.compliant),
        coordinates=tuple(dyn.coordinates),
        x_q=_frozen(x_q),
        x_v=_frozen(dyn.x_v),
        z_q=_frozen(dyn.z_q),
        z_v=_frozen(dyn.z_v),
        stiffness=None if stiffness is None else np.array(stiffness),
        damping=D,
        damping_ratio=zeta,
        joint_stiffness=(
            None
            if not dyn.compliant.size or dyn.joint_stiffness is None
            else np.array(dyn.joint_stiffness)
        ),
        _segmented=seg,
        _continuous=np.array([model.joints[j].nq == 2 for j in joints], dtype=bool),
    )
