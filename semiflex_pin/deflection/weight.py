"""How a flexible link's own weight is spread along its beam (linear and nonlinear models)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..exceptions import InvalidOptionError

__all__ = [
    "WEIGHT_PLACEMENTS",
    "WEIGHT_ROUNDING",
    "LinkWeight",
    "check_weight_placement",
    "link_weight",
    "skew",
]

#: Where the beam model puts each flexible link's own weight (``weight_placement``): at
#: the URDF centre of mass (:func:`link_weight`), or as a uniform bar on the axis.
WEIGHT_PLACEMENTS = ("com", "uniform")

#: Axial distances of the centre of mass from mid-span and offsets from the axis below this
#: fraction of the link length are rounding of the frames (the uniform bar, bit for bit).
WEIGHT_ROUNDING = 1e-12


def skew(w: np.ndarray) -> np.ndarray:
    """The matrix [w]× with [w]×·v = w × v."""
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


@dataclass(frozen=True)
class LinkWeight:
    """How a flexible link's own weight is spread along its beam (linear and nonlinear).

    With m the link's URDF mass, L its length, a the axial position of its URDF centre of
    mass from the link's start and e the centre of mass's offset from the axis:

    * a fraction f = 2·min(a, L − a)/L of m is uniform along the axis (w = f·m·g/L);
    * the rest, (1 − f)·m, is a point mass at the end nearer to the centre of mass
      (x = L when a > L/2, else x = 0, where the clamp carries it);
    * all of it sits at the lateral offset e: the uniform part is then also a distributed
      moment e × w, the point mass a moment e × (1 − f)·m·g about the link's end;
    * a centre of mass beyond an end (a ≥ L or a ≤ 0) puts all of m rigidly at it.

    Mass and centre of mass stay the URDF's. With ``placement="uniform"`` (the uniform bar:
    a = L/2, e = 0 whatever the URDF says) f = 1. Within :data:`WEIGHT_ROUNDING`·L of
    mid-span and of the axis the centre of mass counts as there (the rig's bars).

    Attributes:
        mass: m [kg].
        length: L [m].
        axis: u, the unit vector along the link in O_i^I.
        axial: a [m].
        offset: e, shape (3,), in O_i^I, orthogonal to u [m].
        uniform: f [-].
        point: Axial position of the point mass (1 − f)·m [m]: L, 0, or a beyond an end;
            None when f = 1.
    """

    mass: float
    length: float
    axis: np.ndarray
    axial: float
    offset: np.ndarray
    uniform: float
    point: float | None

    def inertia(self) -> np.ndarray:
        """Inertia of this distribution about its centre of mass, in O_i^I axes [kg·m²].

        All of it lies on the line through the centre of mass along u, so it is
        S·(1 − u·uᵀ) with S = f·m·(L²/12 + (L/2 − a)²) + (1 − f)·m·(x_p − a)², x_p the
        point mass's position (:attr:`point`); 0 when all of m sits at one point.
        """
        if self.uniform == 0.0:
            return np.zeros((3, 3))
        L, a, m, f = self.length, self.axial, self.mass, self.uniform
        spread = f * m * (L * L / 12 + (L / 2 - a) ** 2)
        if self.point is not None:
            spread += (1.0 - f) * m * (self.point - a) ** 2
        return spread * (np.eye(3) - np.outer(self.axis, self.axis))

    def gravity_compliance(
        self, tip: np.ndarray, distributed: np.ndarray, moment: np.ndarray
    ) -> np.ndarray:
        """The (6, 3) map from gravity in O_i^I [m/s²] to the link's (δ, r) by this weight.

        Linear superposition: (f·m/L)·(D + Dμ·[e]×) for the uniform part and its moment,
        plus, for a point mass s·m at axial position x ≥ L, C·(I; [p]×)·s·m with
        p = (x − L)·u + e its position from the link's end.

        Args:
            tip: C (6, 6), the link's tip compliance in O_i^I (wrench about its end).
            distributed: D (6, 3), per uniform load [N/m] in O_i^I.
            moment: Dμ (6, 3), per uniform distributed moment [N·m/m] in O_i^I.
        """
        W = distributed * (self.uniform * self.mass / self.length)
        if self.uniform > 0 and self.offset.any():
            W = W + moment @ skew(self.offset) * (self.uniform * self.mass / self.length)
        if self.point is not None and self.point >= self.length:
            lever = (self.point - self.length) * self.axis + self.offset
            share = (1.0 - self.uniform) * self.mass
            W = W + (tip[:, :3] + tip[:, 3:] @ skew(lever)) * share
        return W


def check_weight_placement(placement: object) -> str:
    """``placement`` if it is one of :data:`WEIGHT_PLACEMENTS`, else an InvalidOptionError."""
    if not isinstance(placement, str) or placement not in WEIGHT_PLACEMENTS:
        raise InvalidOptionError(
            f"weight_placement must be one of {', '.join(map(repr, WEIGHT_PLACEMENTS))}, "
            f"got {placement!r}"
        )
    return placement


def link_weight(
    mass: float, com: np.ndarray, length: float, axis: np.ndarray, placement: str = "com"
) -> LinkWeight:
    """The :class:`LinkWeight` of a link (see there for the distribution).

    Args:
        mass: The link's mass m [kg].
        com: Its centre of mass from the link's start, in O_i^I [m].
        length: L [m], > 0.
        axis: Direction of the link in O_i^I (any length > 0).
        placement: ``"com"`` or ``"uniform"`` (:data:`WEIGHT_PLACEMENTS`).

    Raises:
        InvalidOptionError: An unknown ``placement``.
    """
    check_weight_placement(placement)
    u = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    L = float(length)
    if placement == "uniform":
        return LinkWeight(float(mass), L, u, L / 2, np.zeros(3), 1.0, None)
    c = np.asarray(com, dtype=float)
    a = float(c @ u)
    e = c - a * u
    if np.abs(e).max() <= WEIGHT_ROUNDING * L:
        e = np.zeros(3)
    if abs(a - L / 2) <= WEIGHT_ROUNDING * L:
        return LinkWeight(float(mass), L, u, L / 2, e, 1.0, None)
    if a >= L or a <= 0:
        return LinkWeight(float(mass), L, u, a, e, 0.0, a)
    f = 2.0 * min(a, L - a) / L
    return LinkWeight(float(mass), L, u, a, e, f, L if a > L / 2 else 0.0)
