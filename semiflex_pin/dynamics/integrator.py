"""The implicit integrator of the simulation: Gauss–Legendre collocation on the segments.

With the actuated coordinates prescribed (the motor side of compliant joints), the
coordinates x of :class:`~.model.SegmentedDynamics` (the compliant joints' deflection
Δθ, then the virtual coordinates z; written z below) obey r(t, z, ż, z̈) = 0, r their rows
of the RNEA (the model's engine's, with the external wrenches as its ``fext``) plus the
springs and the dampers. :class:`Collocation` integrates it with the
s-stage Gauss–Legendre collocation method (s = 1: the implicit midpoint rule; s = 2: the
fourth-order method), solving each step's stage equations by a simplified Newton
iteration.

**Why Gauss–Legendre.** The arm is stiff: its axial and high bending modes are at kHz (the
reference arm at k = 4: up to 1e5 rad/s), so explicit or semi-implicit schemes need a step
below 2/ω_max, 1e-5 s. Gauss–Legendre methods are A-stable (no step limit from the stiff
modes), symplectic and conserve quadratic invariants (a linear undamped system's energy
exactly, no numerical damping of the modes that matter); the step is then set by the
accuracy of the lowest modes alone. Their frequency error is
1 − arg R(iω·dt)/(ω·dt), R the stability function: x²/12 for the midpoint rule and
x⁴/720 for two stages (x = ω·dt), so for 0.1 % on the first mode the two-stage method
takes steps 8× longer (ω₁·dt = 0.93 instead of 0.11) for two RNEA calls per iteration
instead of one: about 4× fewer calls per simulated second. The price: at such steps the
modes above the first are not resolved, and two stages fold them to low numerical
frequencies (R(ix) → +1 as x → ∞; the midpoint rule's → −1, the Nyquist frequency), where
the nonlinear terms let them exchange a little energy with the first mode (see
:func:`~.simulation.run_simulation`).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from functools import cache

import numpy as np
import pinocchio as pin
from scipy.optimize import brentq

from ..deflection.nonlinear import SegmentLoad
from ..exceptions import ConvergenceError, DynamicsWarning, ParameterError
from ..validation import outside_stacklevel
from .model import SegmentedDynamics

__all__ = [
    "Collocation",
    "collocation_step",
    "frequency_error",
    "gauss_legendre",
]

#: Iterations per step before the iteration matrix is refreshed, then the step halved.
MAX_ITERATIONS = 8

#: Contraction rate of the simplified Newton iteration above which the iteration matrix is
#: rebuilt at the current configuration (it was built at another one).
RHO_REFRESH = 1e-3

#: A step may stop after one iteration on the contraction measured on a recent step, at
#: most this many steps in a row (then one step measures it again).
CHECK_EVERY = 16

#: Smallest contraction estimate kept (a step that converged to rounding measures ~0).
RHO_FLOOR = 1e-6

#: Step halvings allowed inside one step before giving up.
MAX_HALVINGS = 8

#: The stage counts available (1: implicit midpoint, 2: fourth order).
STAGES = (1, 2)

Motion = Callable[[float], tuple[np.ndarray, np.ndarray, np.ndarray]]

#: The external wrenches at a time t [s]: bound to the dynamic model (constant wrenches: a
#: function returning the same tuple).
LoadsAt = Callable[[float], tuple[SegmentLoad, ...]]


@cache
def gauss_legendre(stages: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The Butcher tableau (A, b, c) of the s-stage Gauss–Legendre method.

    Args:
        stages: 1 or 2.

    Raises:
        ParameterError: Another stage count.
    """
    if stages == 1:
        return np.array([[0.5]]), np.array([1.0]), np.array([0.5])
    if stages == 2:
        r = math.sqrt(3.0) / 6.0
        A = np.array([[0.25, 0.25 - r], [0.25 + r, 0.25]])
        return A, np.array([0.5, 0.5]), np.array([0.5 - r, 0.5 + r])
    raise ParameterError(f"stages must be 1 or 2, got {stages!r}")


def frequency_error(x: float, stages: int) -> float:
    """Relative frequency error of a mode ω stepped at x = ω·dt [-]: 1 − arg R(ix)/x.

    R(w) = 1 + w·bᵀ(1 − w·A)⁻¹·1 is the method's stability function (|R(ix)| = 1: no
    numerical damping); the numerical oscillation is slower than the mode by this
    fraction, x²/12 (midpoint) or x⁴/720 (two stages) for small x.
    """
    A, b, _ = gauss_legendre(stages)
    w = 1j * x
    R = 1 + w * b @ np.linalg.solve(np.eye(len(b)) - w * A, np.ones(len(b)))
    return float(1.0 - np.angle(R) / x)


@cache
def collocation_step(error: float, stages: int) -> float:
    """The ω·dt at which :func:`frequency_error` is ``error`` (below π for both methods)."""
    return float(brentq(lambda x: frequency_error(x, stages) - error, 1e-6, 3.0))


@dataclass(slots=True)
class _Step:
    """The values of one collocation step's iteration (:meth:`Collocation.solve`).

    Made once per step (slots, not frozen: a frozen dataclass sets each field through
    ``object.__setattr__``, a few microseconds a step).

    Attributes:
        inv_dt: 1/dt [1/s].
        quarter: dt/4 [s].
        zd: The velocity at the step's start.
        zh: z_n + dt/2·ż_n.
        base: The stage positions without U, z_n + dt·c_i·ż_n (s > 1; zh for s = 1).
        dtA2: dt·A².
    """

    inv_dt: float
    quarter: float
    zd: np.ndarray
    zh: np.ndarray
    base: np.ndarray
    dtA2: np.ndarray


class Collocation:
    """One simulation: Gauss–Legendre collocation on the virtual coordinates.

    **Step equations.** The unknowns are the stage velocity increments U_i = dt·z̈_i
    (i = 1..s): the stage states are ż_i = ż_n + Σ_j A_ij·U_j and
    z_i = z_n + dt·c_i·ż_n + dt·Σ_j (A²)_ij·U_j, and r(t_n + c_i·dt, z_i, ż_i, U_i/dt) = 0
    at every stage; then ż_{n+1} = ż_n + Σ_j b_j·U_j and
    z_{n+1} = z_n + dt·ż_n + dt·Σ_j b_j·(1 − c_j)·U_j.

    **Solve.** A simplified Newton iteration U ← U − W·r(U) with the fixed matrix
    W = (1⊗M/dt + A⊗D + dt·A²⊗K_t)⁻¹ (built at the start, rebuilt when the
    iteration's contraction ρ exceeds :data:`RHO_REFRESH`), from a predictor that solves
    the linear part exactly with the previous step's nonlinear remainder; it stops when
    the estimated error ρ·|Δ|/(1 − ρ) (ρ of this step, or of one of the last
    :data:`CHECK_EVERY` steps) is below the tolerance times the largest velocity so far:
    about one iteration (s RNEA calls) per step when the joints are held. Where it does
    not converge even with a fresh matrix, the step is halved there (a
    :class:`DynamicsWarning`).
    """

    def __init__(
        self,
        dyn: SegmentedDynamics,
        motion: Motion,
        held: bool,
        dt: float,
        damping: np.ndarray | None,
        tol: float,
        omega1: float,
        M0: np.ndarray,
        K0: np.ndarray,
        stages: int = 1,
        loads: LoadsAt | None = None,
        constant_loads: bool = True,
    ) -> None:
        """Set up a run.

        Args:
            dyn: The model (its load set).
            motion: t ↦ (θ, θ̇, θ̈) of the actuated joints [rad, rad/s, rad/s²].
            held: The joints are held (θ constant, θ̇ = θ̈ = 0).
            dt: The step [s].
            damping: (d, d) viscous damping D [N·s/m, ...], or None.
            tol: Relative tolerance of the solve on the velocity.
            omega1: The first mode's angular frequency [rad/s] (the first velocity scale).
            M0: (d, d) inertia of the first iteration matrix.
            K0: (d, d) tangent stiffness of the first iteration matrix.
            stages: Gauss–Legendre stages, 1 or 2.
            loads: t ↦ the bound external wrenches at t; None: no wrenches.
            constant_loads: ``loads`` returns the same wrenches at every t (they are then
                read once when the joints are held).
        """
        self.A, self.b, self.c = gauss_legendre(stages)
        self.A2 = self.A @ self.A
        self.bz = self.b * (1.0 - self.c)
        self.c_mid = self.c - 0.5
        self.s = stages
        self.dyn, self.motion, self.dt, self.D, self.tol = dyn, motion, dt, damping, tol
        nv = dyn.model.nv
        self.q = [pin.neutral(dyn.model) for _ in range(stages)]
        self.v = [np.zeros(nv) for _ in range(stages)]
        self.a = [np.zeros(nv) for _ in range(stages)]
        # the coordinates x: z alone, or (Δθ of the compliant joints, z); the compliant
        # joints' q, v and a are the prescribed motor side plus x (their offsets per stage)
        nc = dyn.compliant.size
        self.nc = nc
        self.x_q = np.concatenate([dyn.theta_q[dyn.compliant], dyn.z_q]).astype(int)
        self.x_v = dyn.x_v
        self.offsets = [np.zeros((3, nc)) for _ in range(stages)]  # θ, θ̇, θ̈ of x's joints
        self.loads = loads
        self.stage_loads: list[tuple[SegmentLoad, ...]] = [() for _ in range(stages)]
        self.fext: list[list[pin.Force] | None] = [None for _ in range(stages)]
        self.vscale = omega1 * dyn.length * 1e-6
        self.M, self.K = M0, K0
        self.ops: dict[float, tuple[np.ndarray, np.ndarray, np.ndarray | None]] = {}
        self.WN: np.ndarray | None = None
        self.held = held
        self.rho = 1.0  # contraction of the last step that took two iterations or more
        self.fresh = CHECK_EVERY  # steps accepted on that estimate since
        self.evaluations = 0
        self.warned = False
        if held:
            for i in range(stages):
                self.set_prescribed(i, 0.0)
        self.constant_loads = bool(constant_loads)
        # the run's constants of the residual: the fast path (Pinocchio's RNEA inline, no
        # Python frame) without compliant joints and wrenches, the springs' constant
        # stiffness on x (None: their force, spring_force)
        self.plain = not nc and loads is None
        self.rnea = dyn.engine.plain_rnea()
        self.linear_K = dyn.linear_stiffness
        self.spring_force = dyn.spring_force

    def operators(self, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """W, and W times the linear terms in z_n and ż_n, for a step dt (cached).

        Returns:
            W (s·d, s·d); Pz (s·d, d) = W·[K_t; …]; Pv (s·d, d) =
            W·[dt·(c_i − 1/2)·K_t + D; …] (None for the undamped midpoint rule, where it
            is 0), so that the linear part of r is solved by
            U = −(Pz·(z_n + dt/2·ż_n) + Pv·ż_n).
        """
        if dt not in self.ops:
            M, K, D = self.M, self.K, self.D
            S = np.kron(np.eye(self.s), M / dt) + dt * np.kron(self.A2, K)
            Lv = np.vstack([dt * (ci - 0.5) * K for ci in self.c])
            if D is not None:
                S += np.kron(self.A, D)
                Lv += np.vstack([D] * self.s)
            W = np.linalg.inv(S)
            Pv = None if self.s == 1 and D is None else W @ Lv
            self.ops[dt] = (W, W @ np.vstack([K] * self.s), Pv)
        return self.ops[dt]

    def refresh(self, t: float, z: np.ndarray) -> None:
        """Rebuild the iteration matrices at the configuration (θ(t), z)."""
        dyn = self.dyn
        q = dyn.place(self.motion(t)[0], z)
        self.M = dyn.dynamic_inertia(q)
        self.K = dyn.dynamic_tangent(q, self.loads(t) if self.loads is not None else ())
        self.ops.clear()
        self.WN = None

    def integrate(
        self, z: np.ndarray, zd: np.ndarray, steps: int
    ) -> tuple[np.ndarray, np.ndarray, int]:
        """``steps`` steps from (z, ż) at t = 0.

        Returns:
            Z and Ż, (steps + 1, d) each, and the residual evaluations (RNEA calls).
        """
        Z = np.empty((steps + 1, z.size))
        V = np.empty_like(Z)
        Z[0], V[0] = z, zd
        for n in range(steps):
            z, zd = self.advance(n * self.dt, self.dt, z, zd, 0)
            Z[n + 1], V[n + 1] = z, zd
        return Z, V, self.evaluations

    def set_prescribed(self, i: int, t: float) -> None:
        """θ, θ̇, θ̈ of the prescribed motion and the wrenches at t into stage i's buffers."""
        dyn = self.dyn
        theta, theta_dot, theta_ddot = self.motion(t)
        dyn.segmented.set_theta(self.q[i], theta)
        self.v[i][dyn.theta_v] = theta_dot
        self.a[i][dyn.theta_v] = theta_ddot
        if self.nc:
            c = dyn.compliant
            self.offsets[i] = np.array([theta[c], theta_dot[c], theta_ddot[c]])
        self.set_loads(i, t)

    def set_loads(self, i: int, t: float) -> None:
        """The wrenches at t for stage i; their ``fext`` too when all are local (constant)."""
        if self.loads is None:
            return
        loads = self.loads(t)
        self.stage_loads[i] = loads
        local = all(load.local for load in loads)
        self.fext[i] = self.dyn.external_forces(self.q[i], loads) if local else None

    def residual(self, i: int) -> np.ndarray:
        """RNEA of stage i's buffers (q, v, a set), with its wrenches, on the rows of x."""
        engine = self.dyn.engine
        q, v, a = self.q[i], self.v[i], self.a[i]
        if self.loads is None or not self.stage_loads[i]:
            return engine.rnea(q, v, a)[self.x_v]
        fext = self.fext[i]
        if fext is None:  # world wrenches turn in the joint frames as the arm moves
            fext = self.dyn.external_forces(q, self.stage_loads[i])
        return engine.rnea(q, v, a, fext)[self.x_v]

    def place(self, i: int, x: np.ndarray, xd: np.ndarray, xdd: np.ndarray) -> None:
        """The coordinates x, ẋ, ẍ into stage i's q, v, a (compliant joints: plus θ's)."""
        if self.nc:
            off = self.offsets[i]
            pad = np.zeros(x.size - self.nc)
            self.q[i][self.x_q] = x + np.concatenate([off[0], pad])
            self.v[i][self.x_v] = xd + np.concatenate([off[1], pad])
            self.a[i][self.x_v] = xdd + np.concatenate([off[2], pad])
        else:
            self.q[i][self.x_q] = x
            self.v[i][self.x_v] = xd
            self.a[i][self.x_v] = xdd

    def advance(
        self, t: float, dt: float, z: np.ndarray, zd: np.ndarray, depth: int
    ) -> tuple[np.ndarray, np.ndarray]:
        """One step of length dt from (z, ż) at t; halved where the solve fails."""
        for attempt in range(2):
            out = self.solve(t, dt, z, zd)
            if out is not None:
                return out
            if attempt == 0:
                self.refresh(t, z)
        if depth >= MAX_HALVINGS:
            raise ConvergenceError(
                f"the implicit step did not converge at t={t!r} s even with dt={dt!r} s "
                f"({MAX_HALVINGS} halvings)"
            )
        if not self.warned:
            warnings.warn(
                f"the implicit step did not converge at t={t:.6g} s with dt={dt:.6g} s: "
                "halving it where needed",
                DynamicsWarning,
                stacklevel=outside_stacklevel(),
            )
            self.warned = True
        half = 0.5 * dt
        self.WN = None  # the predictor's remainder belongs to the other step length
        z, zd = self.advance(t, half, z, zd, depth + 1)
        return self.advance(t + half, half, z, zd, depth + 1)

    def solve(
        self, t: float, dt: float, z: np.ndarray, zd: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray] | None:
        """The collocation step, or None when the iteration does not converge."""
        W, Pz, Pv = self.operators(dt)
        if not self.held:
            for i in range(self.s):
                self.set_prescribed(i, t + float(self.c[i]) * dt)
        elif self.loads is not None and not self.constant_loads:
            for i in range(self.s):
                self.set_loads(i, t + float(self.c[i]) * dt)
        step = self._step(dt, z, zd)
        P = Pz @ step.zh
        if Pv is not None:
            P += Pv @ zd
        U = -P if self.WN is None else -(P + self.WN)
        found = self._iterate(step, W, U)
        if found is None:
            return None
        U, c, evaluated, rho = found
        self.WN = c - evaluated - P  # W·(nonlinear remainder) for the next predictor
        if self.s == 1:
            zd_new = zd + U
            z_new = step.zh + (0.5 * dt) * zd_new
        else:
            Us = U.reshape(self.s, z.size)
            zd_new = zd + self.b @ Us
            z_new = z + dt * zd + (dt * self.bz) @ Us
        self.vscale = max(self.vscale, math.sqrt(float(zd_new @ zd_new)))
        if rho > RHO_REFRESH:
            self.refresh(t + dt, z_new)
        return z_new, zd_new

    def _step(self, dt: float, z: np.ndarray, zd: np.ndarray) -> _Step:
        """The values of one step's iteration (:class:`_Step`)."""
        zh = z + (0.5 * dt) * zd
        # the stage positions without U: z_n + dt·c_i·ż_n
        base = zh + np.multiply.outer(dt * self.c_mid, zd) if self.s > 1 else zh
        return _Step(1.0 / dt, 0.25 * dt, zd, zh, base, dt * self.A2)

    def _iterate(
        self, step: _Step, W: np.ndarray, U: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, float] | None:
        """Iterate on the stage accelerations' increments U from the predictor.

        Returns:
            (U, the last correction, the U it was evaluated at, the contraction ρ), or None
            when the iteration diverges or does not converge; counts :attr:`evaluations`.
        """
        s = self.s
        # sizes in the 2-norm, compared squared (dot products are the cheapest reductions)
        tol2 = self.tol * self.tol
        limit2 = tol2 * self.vscale * self.vscale
        prev2 = math.inf
        rho = 0.0
        for it in range(1, MAX_ITERATIONS + 1):
            r = self._midpoint_residual(step, U) if s == 1 else self._stages_residual(step, U)
            c = W @ r
            evaluated = U
            U = U - c
            size2 = float(c @ c)
            if not math.isfinite(size2):
                self.evaluations += it * s
                return None
            if it > 1:
                rho = math.sqrt(size2 / prev2)
                self.rho, self.fresh = max(rho, RHO_FLOOR), 0
                if rho >= 0.5 and size2 > limit2:
                    self.evaluations += it * s
                    return None
            if size2 <= limit2:  # the error left is below ρ/(1 − ρ)·|c| < |c|
                break
            limit2 = max(limit2, tol2 * float(U @ U) / s)  # this step's own velocity
            known = rho if it > 1 else self.rho
            if (it > 1 or self.fresh < CHECK_EVERY) and known < 1.0:
                # the contraction (of this step, or measured on a recent one) bounds the
                # error left by ρ/(1 − ρ)·|c|
                if known * known * size2 <= (1.0 - known) ** 2 * limit2:
                    self.fresh += it == 1
                    break
            prev2 = size2
        else:
            self.evaluations += it * s
            return None
        self.evaluations += it * s
        return U, c, evaluated, rho

    def _midpoint_residual(self, step: _Step, U: np.ndarray) -> np.ndarray:
        """The residual of the midpoint rule (A = [[1/2]]: its own few array operations)."""
        vm = step.zd + 0.5 * U
        zm = step.zh + step.quarter * U
        if self.plain:
            q, v, a = self.q[0], self.v[0], self.a[0]
            q[self.x_q] = zm
            v[self.x_v] = vm
            a[self.x_v] = U * step.inv_dt
            r = self.rnea(q, v, a)[self.x_v]
        else:
            self.place(0, zm, vm, U * step.inv_dt)
            r = self.residual(0)
        K = self.linear_K
        r += K @ zm if K is not None else self.spring_force(zm)
        if self.D is not None:
            r += self.D @ vm
        return r

    def _stages_residual(self, step: _Step, U: np.ndarray) -> np.ndarray:
        """The residuals of the s stages, raveled."""
        s = self.s
        Us = U.reshape(s, step.zd.size)
        Zs = step.base + step.dtA2 @ Us
        Vs = step.zd + self.A @ Us
        As = Us * step.inv_dt
        R = np.empty((s, step.zd.size))
        if self.plain:
            x_q, x_v, rnea = self.x_q, self.x_v, self.rnea
            for i, (q, v, a) in enumerate(zip(self.q, self.v, self.a)):
                q[x_q] = Zs[i]
                v[x_v] = Vs[i]
                a[x_v] = As[i]
                R[i] = rnea(q, v, a)[x_v]
        else:
            for i in range(s):
                self.place(i, Zs[i], Vs[i], As[i])
                R[i] = self.residual(i)
        if self.linear_K is not None:
            R += Zs @ self.linear_K  # K is symmetric
        else:
            R += np.array([self.spring_force(zi) for zi in Zs])
        if self.D is not None:
            R += Vs @ self.D.T
        return R.ravel()
