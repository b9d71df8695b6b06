"""The paper's per-agent units as pure functions over every agent of the team at once.

Rows are agents (any number: one game's six, or G games' G * 6); nothing here knows about
games. The reference version, one agent at a time, is :mod:`herdteam.learning.player`
with :mod:`herdteam.learning.state`, :mod:`herdteam.learning.behaviours`,
:mod:`herdteam.learning.heuristics` and :mod:`herdteam.learning.actionmap`; the two are
held to the same results (tests/test_learning_arrays.py).

- :func:`features`: D_at, D_ac and the angle at the GCM (Eq. 3's inputs);
- :func:`state_index`: Eq. 3 (an agent) and Eq. 4 (a group's sums over M members);
- :func:`behaviours`: the decomposer with its hysteresis (Section 3.2);
- :func:`frames` and :func:`relative_of`: the herd frame of the relative actions;
- :func:`rotational`: the rotational-motion heuristic (Section 3.4);
- :func:`greedy`: argmax over fixed-point action values, ties by one uniform draw.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from herdteam import kernels, numerics
from herdteam.learning.actionmap import REL_FORWARD, REL_SKIP
from herdteam.learning.heuristics import STANDOFF

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]

# Behaviour indices (herdteam.learning.behaviours.Behaviour): 2 * kind + group.
HERDING, FOLLOWING, TRANSFERRING = 0, 1, 2
NO_BEHAVIOUR = -1
# (cos, sin) of each relative heading 1..8, 45 degrees apart.
HEADINGS = np.array([numerics.sincos_deg(45.0 * k)[::-1] for k in range(8)])


def features(agent: FloatArray, gcm: FloatArray, target: FloatArray) -> FloatArray:
    """(n, 3): D_at, D_ac (cells) and the angle at the GCM between the agent and the
    target (degrees, 0 where either coincides with the GCM)."""
    at = agent - target
    ac = agent - gcm
    tc = target - gcm
    d_at = numerics.hypot_np(at[:, 0], at[:, 1])
    d_ac = numerics.hypot_np(ac[:, 0], ac[:, 1])
    angle = numerics.angle_at_np(ac[:, 0], ac[:, 1], tc[:, 0], tc[:, 1], kernels.atan2)
    degenerate = ((ac[:, 0] == 0) & (ac[:, 1] == 0)) | ((tc[:, 0] == 0) & (tc[:, 1] == 0))
    angle = np.where(degenerate, 0.0, angle * numerics.DEGREES_PER_RADIAN)
    return np.stack([d_at, d_ac, angle], axis=1)


def state_index(
    sums: FloatArray, members: IntArray, d: int, a: int, n_dist: int, n_angle: int
) -> IntArray:
    """Eq. 3 / Eq. 4: ``sums`` (n, 3) of the members' features over ``members`` (n,)
    agents (1 for Eq. 3), binned by M*d and M*a in fixed point, clipped, flattened
    row-major (the reference: :meth:`herdteam.learning.state.StateSpace._bins`)."""
    f = numerics.fixed_np(sums)
    unit = numerics.FIXED_UNITS * members
    bt = np.clip(f[:, 0] // (unit * d), 0, n_dist - 1)
    bc = np.clip(f[:, 1] // (unit * d), 0, n_dist - 1)
    ba = np.clip(f[:, 2] // (unit * a), 0, n_angle - 1)
    out: IntArray = (bt * n_dist + bc) * n_angle + ba
    return out


def behaviours(
    zone_b: BoolArray,
    angle: FloatArray,
    group: BoolArray,
    previous: IntArray,
    threshold: float,
    hysteresis: float,
) -> IntArray:
    """The behaviour index of each agent (0..5; :class:`~herdteam.learning.behaviours.
    Behaviour`): zone B transfers; in zone A an angle above the limit herds, where the
    limit is the threshold minus the hysteresis for an agent already herding, plus it for
    one following (an angle on the limit follows)."""
    kind_prev = np.where(previous >= 0, previous // 2, -1)
    limit = np.where(
        kind_prev == HERDING,
        threshold - hysteresis,
        np.where(kind_prev == FOLLOWING, threshold + hysteresis, threshold),
    )
    herding = numerics.fixed_np(angle) > numerics.fixed_np(limit)
    kind = np.where(zone_b, TRANSFERRING, np.where(herding, HERDING, FOLLOWING))
    out: IntArray = 2 * kind + group.astype(np.int64)
    return out


def frames(agent: FloatArray, gcm: FloatArray, target: FloatArray) -> tuple[FloatArray, FloatArray]:
    """The herd frame of every agent: unit ``forward`` (GCM to target; away from the
    agent when the herd is on the target) and unit ``inward`` (perpendicular, pointing
    back across the herd-target axis; an agent on the axis takes the + side)."""
    f = target - gcm
    n = numerics.hypot_np(f[:, 0], f[:, 1])
    away = gcm - agent
    n_away = numerics.hypot_np(away[:, 0], away[:, 1])
    on_target = n == 0.0
    f = np.where(on_target[:, None], away, f)
    n = np.where(on_target, n_away, n)
    lost = n == 0.0
    f = np.where(lost[:, None], np.array([1.0, 0.0]), f)
    n = np.where(lost, 1.0, n)
    side = (agent[:, 1] - gcm[:, 1]) * f[:, 0] - (agent[:, 0] - gcm[:, 0]) * f[:, 1]
    sign = np.where(numerics.fixed_np(side) > 0, -1.0, 1.0)
    forward = f / n[:, None]
    inward = np.stack([-sign * forward[:, 1], sign * forward[:, 0]], axis=1)
    return forward, inward


def world_heading(rel: IntArray, forward: FloatArray, inward: FloatArray) -> FloatArray:
    """(n, 2) world unit vector of each relative action (0, 0 for skip)."""
    cs = HEADINGS[np.maximum(rel, 1) - 1]
    out = cs[:, :1] * forward + cs[:, 1:] * inward
    out[rel == REL_SKIP] = 0.0
    return out


def relative_of(v: FloatArray, forward: FloatArray, inward: FloatArray) -> IntArray:
    """The relative heading (1..8) nearest each world vector (skip for zero)."""
    f = v[:, 0] * forward[:, 0] + v[:, 1] * forward[:, 1]
    i = v[:, 0] * inward[:, 0] + v[:, 1] * inward[:, 1]
    theta = np.mod(numerics.atan2_np(i, f, kernels.atan2) * numerics.DEGREES_PER_RADIAN, 360.0)
    rel = np.floor((theta + 22.5) / 45.0).astype(np.int64) % 8 + 1
    out: IntArray = np.where((f == 0.0) & (i == 0.0), REL_SKIP, rel)
    return out


def rotational(
    agent: FloatArray, gcm: FloatArray, radius: FloatArray, forward: FloatArray, inward: FloatArray
) -> IntArray:
    """Rotational motion (Section 3.4) for every agent: circle the GCM towards the herd's
    back at the stand-off radius (herd radius + 3), correcting the radius as it goes."""
    v = agent - gcm
    dist = numerics.hypot_np(v[:, 0], v[:, 1])
    back = -forward
    safe = np.where(dist > 0.0, dist, 1.0)
    u = v / safe[:, None]
    t = np.stack([-u[:, 1], u[:, 0]], axis=1)
    flip = (t[:, 0] * back[:, 0] + t[:, 1] * back[:, 1]) < 0
    t = np.where(flip[:, None], -t, t)
    err = np.clip(radius + STANDOFF - dist, -2.0, 2.0)
    way = t + (0.5 * err)[:, None] * u
    way = np.where((dist == 0.0)[:, None], back, way)
    return relative_of(way, forward, inward)


def greedy(rows: FloatArray, draw: FloatArray) -> IntArray:
    """argmax of each row of action values, compared in fixed point; among tied actions
    the draw (a uniform in [0, 1) per row) picks one uniformly."""
    f = numerics.fixed_np(rows)
    best = f == f.max(axis=1, keepdims=True)
    ties = best.sum(axis=1)
    pick = np.minimum((draw * ties).astype(np.int64), ties - 1)  # the pick-th tied action
    rank = np.cumsum(best, axis=1) - 1
    out: IntArray = np.argmax(best & (rank == pick[:, None]), axis=1)
    return out


def random_index(draw: FloatArray, n: int | IntArray) -> IntArray:
    """A uniform index below ``n`` from a uniform draw in [0, 1)."""
    out: IntArray = np.minimum((draw * n).astype(np.int64), np.asarray(n) - 1)
    return out


__all__ = [
    "FOLLOWING",
    "HEADINGS",
    "HERDING",
    "NO_BEHAVIOUR",
    "REL_FORWARD",
    "TRANSFERRING",
    "behaviours",
    "features",
    "frames",
    "greedy",
    "random_index",
    "relative_of",
    "rotational",
    "state_index",
    "world_heading",
]
