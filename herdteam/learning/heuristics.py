"""Section 3.4 heuristics, used instead of uniform random actions when exploring.

- Middle action (herding behaviours): "an action whose direction is closer to the
  direction of the line between GCM and destination": in the herd frame that is exactly
  the relative action ``forward``.
- Rotational motion (following behaviours): "an action that puts them in the right
  position behind the herd": circle the GCM towards its back (the side opposite the
  target) at a stand-off radius (herd radius + 3 cells, outside the cows' 4-cell fear range
  for the nearest cows most of the time), correcting the radius as it goes.

Transferring has no heuristic in the paper: it explores uniformly.
"""

from __future__ import annotations

import numpy as np

from herdteam import numerics
from herdteam.learning.actionmap import N_ACTIONS, REL_FORWARD, Frame
from herdteam.learning.behaviours import Behaviour

STANDOFF = 3.0


def middle_action(frame: Frame) -> int:
    return REL_FORWARD


def rotational_motion(
    frame: Frame, agent: tuple[float, float], gcm: tuple[float, float], herd_radius: float
) -> int:
    vx, vy = agent[0] - gcm[0], agent[1] - gcm[1]
    dist = numerics.hypot(vx, vy)
    bx, by = -frame.forward[0], -frame.forward[1]  # the herd's back
    if dist == 0.0:
        return frame.relative_of(bx, by)
    ux, uy = vx / dist, vy / dist
    tx, ty = -uy, ux
    if tx * bx + ty * by < 0:
        tx, ty = -tx, -ty
    err = max(-2.0, min(2.0, herd_radius + STANDOFF - dist))
    return frame.relative_of(tx + 0.5 * err * ux, ty + 0.5 * err * uy)


def heuristic_action(
    behaviour: Behaviour,
    frame: Frame,
    agent: tuple[float, float],
    gcm: tuple[float, float],
    herd_radius: float,
) -> int:
    """The Section 3.4 heuristic's action (herding / following only; HAQL's H)."""
    if behaviour.is_herding:
        return middle_action(frame)
    return rotational_motion(frame, agent, gcm, herd_radius)


def exploration_action(
    behaviour: Behaviour,
    frame: Frame,
    agent: tuple[float, float],
    gcm: tuple[float, float],
    herd_radius: float,
    heuristics: bool,
    rng: np.random.Generator,
) -> int:
    """The relative action taken when IsExploring() says explore."""
    if heuristics and behaviour.is_herding:
        return middle_action(frame)
    if heuristics and behaviour.is_following:
        return rotational_motion(frame, agent, gcm, herd_radius)
    return int(rng.integers(N_ACTIONS))
