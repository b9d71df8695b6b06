"""A simple, honest rule-based team (the match command's "rule-based opponent").

Per agent, every step:

1. cows it sees outside its own corral are clustered (Chebyshev <= 3, as the learning
   team's herd detector) and the most populous cluster is its herd;
2. with a herd, Strömbom et al.'s shepherding rule (peer-teams.md): if every cow lies
   within ``f_N = r_a * N^(2/3)`` of the herd's centre (GCM), *drive*: go to
   ``GCM + (r_a * sqrt(N) + 2) * unit(GCM - goal)``, behind the herd opposite the corral's
   centre; otherwise *collect*: go to ``A + r_a * unit(A - GCM)`` behind the cow A farthest
   from the GCM. When already at the driving point, step towards the goal (push);
3. without a herd, head for the nearest cow the team remembers (TeamView) or the block of
   the map seen least recently (the learning team's explorer).

Moves are greedy with a random escape (``herdteam.learning.navigation``); no learning.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from herdteam.learning.entrances import Corral
from herdteam.learning.explore import Explorer
from herdteam.learning.herd import detect_herd
from herdteam.learning.navigation import greedy_step
from herdteam.protocol.messages import Direction, Perception, SimStart
from herdteam.teamview import TeamView

R_A = 2.0  # Strömbom's cow-cow interaction range, in cells


def strombom_point(
    cows: np.ndarray, gcm: tuple[float, float], goal: tuple[float, float]
) -> tuple[tuple[float, float], bool]:
    """The point to go to and whether it is the driving (True) or collecting point."""
    n = len(cows)
    gx, gy = gcm
    d = np.hypot(cows[:, 0] - gx, cows[:, 1] - gy)
    away_x, away_y = gx - goal[0], gy - goal[1]
    norm = math.hypot(away_x, away_y) or 1.0
    if d.max() <= R_A * n ** (2.0 / 3.0):
        back = R_A * math.sqrt(n) + 2.0
        return (gx + back * away_x / norm, gy + back * away_y / norm), True
    far = cows[int(np.argmax(d))]
    fx, fy = float(far[0]) - gx, float(far[1]) - gy
    fn = math.hypot(fx, fy) or 1.0
    # Behind the stray cow as seen from the GCM, nudged away from the goal as well.
    return (float(far[0]) + R_A * fx / fn, float(far[1]) + R_A * fy / fn), False


class BaselinePolicy:
    """Rule-based shepherding team (Strömbom driving/collecting); implements TeamPolicy."""

    name = "baseline"

    def __init__(self, cluster_threshold: int = 3) -> None:
        self.cluster_threshold = cluster_threshold
        self._rng = np.random.default_rng(0)

    def start(self, sim: SimStart, agents: Sequence[str], rng: np.random.Generator) -> None:
        self._rng = rng
        self.corral = Corral.of(sim)
        self.goal = self.corral.center
        self.width, self.height = sim.gsizex, sim.gsizey
        self.explorers = {name: Explorer() for name in agents}

    def act(self, view: TeamView, perceptions: Mapping[str, Perception]) -> dict[str, Direction]:
        occupied: set[tuple[int, int]] = {p.position for p in perceptions.values()}
        for p in perceptions.values():
            occupied.update((x, y) for _, x, y in p.cows)
        occupied.update(view.enemies)

        def blocked(x: int, y: int) -> bool:
            if not (0 <= x < self.width and 0 <= y < self.height):
                return True
            return bool(view.obstacles[x, y]) or (x, y) in occupied

        holders: list[tuple[int, int]] = []
        herds = {}
        c = self.corral
        for name, p in perceptions.items():
            cows = [cw for cw in p.cows if not c.contains(cw[1], cw[2])]
            herd = detect_herd(cows, self.cluster_threshold, p.position)
            herds[name] = herd
            if herd is not None:
                holders.append(p.position)
        actions: dict[str, Direction] = {}
        for name in sorted(perceptions):
            p = perceptions[name]
            herd = herds[name]
            if herd is None:
                explorer = self.explorers.setdefault(name, Explorer())
                actions[name] = explorer.action(view, p.position, c, holders, blocked, self._rng)
                continue
            point, driving = strombom_point(herd.positions, herd.gcm, self.goal)
            here = p.position
            if driving and math.dist(here, point) <= 1.5:
                point = (
                    here[0] + (self.goal[0] - herd.gcm[0]),
                    here[1] + (self.goal[1] - herd.gcm[1]),
                )
            actions[name] = greedy_step(here, point, blocked, self._rng)
        return actions

    def end(self, score: int | None) -> None:
        return None
