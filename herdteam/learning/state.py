"""State abstractor (Fig. 3): Eq. 3 for a solo agent, Eq. 4 for a group.

A state is the triple of bins

    ( floor(D_at / d), floor(D_ac / d), floor(alpha / a) )                 (Eq. 3)
    ( floor(sum D_at / (M d)), floor(sum D_ac / (M d)), floor(sum alpha / (M a)) )  (Eq. 4)

with D_at the agent-target distance, D_ac the agent-GCM distance (GCM: the herd's centre
of mass) and alpha the angle *at the GCM* between the agent and the target (180 degrees:
the agent is right behind the herd, opposite the target). The paper's text says "the angle
between agent, GCM and target" (vertex in the middle); that reading also matches the
behaviour rule, where a large angle means "behind the herd" (herding).

Bin counts: ``floor(R * sqrt(2) / d)`` per distance (R = the grid's longer side; a
distance can reach about R * sqrt(2)) and ``ceil(180 / a)`` for the angle; out-of-range
values are clipped into the last bin. A 100 x 100 grid gives 14 * 14 * 36 = 7056 states
for d=10, a=5 and 7 * 7 * 18 = 882 for d=20, a=10, the paper's figures (its 80000 is the
unabstracted size).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

from herdteam import numerics
from herdteam.errors import ConfigError


def distance(p: tuple[float, float], q: tuple[float, float]) -> float:
    return numerics.hypot(p[0] - q[0], p[1] - q[1])


def angle_at(vertex: tuple[float, float], p: tuple[float, float], q: tuple[float, float]) -> float:
    """Angle p-vertex-q in degrees, in [0, 180]; 0 if p or q coincides with the vertex."""
    ax, ay = p[0] - vertex[0], p[1] - vertex[1]
    bx, by = q[0] - vertex[0], q[1] - vertex[1]
    if (ax == 0.0 and ay == 0.0) or (bx == 0.0 and by == 0.0):
        return 0.0
    return numerics.angle_between(ax, ay, bx, by)


@dataclass(frozen=True, slots=True)
class Features:
    """The continuous quantities behind a state: D_at, D_ac (cells) and alpha (degrees)."""

    d_target: float
    d_herd: float
    angle: float


def features(
    agent: tuple[float, float], gcm: tuple[float, float], target: tuple[float, float]
) -> Features:
    return Features(distance(agent, target), distance(agent, gcm), angle_at(gcm, agent, target))


@dataclass(frozen=True, slots=True)
class StateSpace:
    """The abstract state space for one grid size and the factors d, a."""

    d: int
    a: int
    grid_side: int
    # bin counts, fixed by the three above (worked out once: the agents ask every step)
    n_dist: int = field(init=False, repr=False, compare=False)
    n_angle: int = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.grid_side < 1:
            raise ConfigError(f"grid side must be positive, got {self.grid_side}")
        if self.grid_side * math.sqrt(2.0) < self.d:
            raise ConfigError(
                f"policy.d: {self.d} exceeds the grid diagonal {self.grid_side * math.sqrt(2):.1f}"
            )
        object.__setattr__(self, "n_dist", math.floor(self.grid_side * math.sqrt(2.0) / self.d))
        object.__setattr__(self, "n_angle", math.ceil(180 / self.a))

    @property
    def size(self) -> int:
        return self.n_dist * self.n_dist * self.n_angle

    def bins(self, f: Features) -> tuple[int, int, int]:
        """Eq. 3 as bin indices (clipped to the last bin)."""
        return self._bins(f.d_target, f.d_herd, f.angle, 1)

    def index(self, f: Features) -> int:
        """The flat state index of Eq. 3 (row-major over the three bins)."""
        return self.flat(*self._bins(f.d_target, f.d_herd, f.angle, 1))

    def group_index(self, members: Sequence[Features]) -> int:
        """Eq. 4: the sums over the M members divided by M*d and M*a, then floored."""
        m = len(members)
        if m == 0:
            raise ValueError("a group needs at least one member")
        st = math.fsum(f.d_target for f in members)
        sc = math.fsum(f.d_herd for f in members)
        sa = math.fsum(f.angle for f in members)
        return self.flat(*self._bins(st, sc, sa, m))

    def flat(self, bt: int, bc: int, ba: int) -> int:
        return (bt * self.n_dist + bc) * self.n_angle + ba

    def unflat(self, index: int) -> tuple[int, int, int]:
        rest, ba = divmod(index, self.n_angle)
        bt, bc = divmod(rest, self.n_dist)
        return bt, bc, ba

    def _bins(self, t: float, c: float, ang: float, m: int) -> tuple[int, int, int]:
        """floor(t / (m d)), floor(c / (m d)), floor(ang / (m a)), clipped, in fixed point
        (:func:`herdteam.numerics.fixed`): a distance or angle on a bin edge in exact
        arithmetic (20 cells, 90 degrees) falls in the same bin on every machine."""
        top_d, top_a = self.n_dist - 1, self.n_angle - 1
        dd = m * self.d * numerics.FIXED_UNITS
        da = m * self.a * numerics.FIXED_UNITS
        return (
            min(top_d, max(0, numerics.fixed(t) // dd)),
            min(top_d, max(0, numerics.fixed(c) // dd)),
            min(top_a, max(0, numerics.fixed(ang) // da)),
        )


def state_space_for(d: int, a: int, width: int, height: int) -> StateSpace:
    """The state space of a grid (R = the longer side, as the sim-start gives it)."""
    return StateSpace(d, a, max(width, height))
