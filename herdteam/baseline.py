"""A simple, honest rule-based herding team (the match command's default opponent).

No learning; every step, for the whole team:

1. **Where cows should go.** A multi-source BFS distance field from the corral's cells over
   the cells not known to be obstacles (``TeamView.obstacles``; unknown counts as free) is
   kept up to date (recomputed when new obstacles have been seen). Following it downhill
   from a herd's centre gives the herd's *local goal*: a few cells along the shortest way
   into the corral, so a herd behind a fence (the 2008 map fences corral sides) is led
   round to the open side, the corral entrance, instead of against the fence.
2. **Herds.** The cows the agents see this step outside the corral are clustered
   (Chebyshev <= 3, as the learning team's detector); herds are ranked by size over
   distance-to-corral and each gets up to three of the nearest free agents (one for a
   lone cow or two, two for a small herd), so agents do not all chase one herd.
3. **Formation.** A herd's agents take slots on an arc behind it, opposite its local goal
   (Jason 2008 / Brainbug style, peer-teams.md): slot i lies in direction ``rot(-u, a_i)``
   from the herd's centre, just beyond the outermost cow in that direction
   (``STANDOFF`` cells, well inside the cows' 4-cell fear range, since cows flee agents
   with weight -200 and move only every third step). An agent on the wrong side of the
   herd first circles round it at a safe radius rather than running through it.
4. **Everyone else explores**: towards the nearest remembered cow nobody herds, else the
   least recently seen block of the map (the learning team's explorer).

Its notes (:meth:`BaselinePolicy.notes`, for viewers) give each agent's role: ``herding``
(behaviour ``solo_herding`` or ``group_herding`` by how many agents the herd got, target
the herd's local goal, herd its cows) or ``exploring`` (target where it explores).

Moves are greedy towards the target while that makes progress, with a BFS step on the
known map (cropped box) when greedy is stuck against an obstacle; agents never walk deep
into their own corral (that would scare the cows out again).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from herdteam import numerics
from herdteam.policy import AgentNote
from herdteam.protocol.messages import Direction, Perception, SimStart
from herdteam.tactics.corral import Corral, CorralField, corral_inside
from herdteam.tactics.explore import KEEP_TARGET_STEPS, BlockMap, nearest_unclaimed_cow
from herdteam.tactics.formation import arc_slots, detour, match_slots
from herdteam.tactics.herd import cluster_labels
from herdteam.tactics.navigation import Walker, descend, multi_source_field
from herdteam.tactics.occupancy import TeamStep
from herdteam.teamview import TeamView

BoolGrid = npt.NDArray[np.bool_]
IntGrid = npt.NDArray[np.int32]

CLUSTER = 3  # cows within this Chebyshev distance belong to one herd
STANDOFF = 2.0  # cells between a slot and the outermost cow in its direction
__all__ = ["BaselinePolicy", "descend", "detour", "formation_slots", "multi_source_field"]


@dataclass(slots=True)
class TeamHerd:
    positions: npt.NDArray[np.int64]
    gcm: tuple[float, float]
    goal: tuple[float, float]
    distance: int  # field distance of the centre to the corral
    ids: tuple[str, ...] = ()  # the cows' ids, in the order of ``positions``


def formation_slots(
    cows: npt.NDArray[np.int64], gcm: tuple[float, float], goal: tuple[float, float], n: int
) -> list[tuple[float, float]]:
    """``n`` points on an arc behind the herd (opposite ``goal``), just beyond its cows."""
    return arc_slots(cows, gcm, goal, n, STANDOFF)


class BaselinePolicy:
    """Rule-based herding team (corral field, arc formation, exploring); a TeamPolicy."""

    name = "baseline"

    def __init__(self, cluster_threshold: int = CLUSTER, max_per_herd: int = 3) -> None:
        self.cluster_threshold = cluster_threshold
        self.max_per_herd = max_per_herd
        self._rng = np.random.default_rng(0)

    def start(self, sim: SimStart, agents: Sequence[str], rng: np.random.Generator) -> None:
        self._rng = rng
        self.corral = c = Corral.of(sim)
        self.width, self.height = sim.gsizex, sim.gsizey
        self._explore: dict[str, tuple[float, float, int]] = {}
        self._blocks = BlockMap(self.width, self.height, c)
        # Agents may stand on the corral's border but not deeper inside.
        self._no_go = corral_inside(c, self.width, self.height)
        self._corral_field = CorralField(c, self.width, self.height)
        self._walker = Walker(self._no_go)
        self._notes: dict[str, AgentNote] = {}

    # --- one step -----------------------------------------------------------------------

    def act(self, view: TeamView, perceptions: Mapping[str, Perception]) -> dict[str, Direction]:
        field = self._corral_field.field(view.obstacles, view.step)
        now = TeamStep(view, perceptions, self._no_go)
        seen, blocked = now.cows, now.blocked
        herds = self._herds(field, seen)
        names, pos = now.names, now.positions
        targets: dict[str, tuple[float, float]] = {}
        self._notes = {}
        free = self._assign_herds(herds, list(names), pos, targets)
        claimed = [(round(hd.gcm[0]), round(hd.gcm[1])) for hd in herds]
        taken: list[tuple[float, float]] = []
        for a in free:
            t = self._explore.get(a)
            stale = t is None or view.step - t[2] >= KEEP_TARGET_STEPS
            if t is not None and numerics.fixed_dist(t[:2], pos[a]) <= numerics.fixed(2.0):
                stale = True
            if t is None or stale:
                t = (*self._explore_target(view, pos[a], claimed, taken), view.step)
                self._explore[a] = t
            taken.append((t[0], t[1]))
            targets[a] = (t[0], t[1])
            self._notes[a] = AgentNote(role="exploring", target=self._cell(t[:2]))
        walk = self._walker.step
        return {
            a: walk(a, pos[a], targets[a], view.obstacles, view.step, blocked, self._rng)
            for a in names
        }

    def notes(self) -> dict[str, AgentNote]:
        """What every agent was doing at the last step (module docstring)."""
        return dict(self._notes)

    def _assign_herds(
        self,
        herds: Sequence[TeamHerd],
        free: list[str],
        pos: Mapping[str, tuple[int, int]],
        targets: dict[str, tuple[float, float]],
    ) -> list[str]:
        """Give each herd, best first, its agents and their formation slots (into
        ``targets``, and their notes); the agents left free."""
        for herd in herds:
            if not free:
                break
            n = len(herd.positions)
            want = 1 if n <= 2 else (2 if n <= 6 else self.max_per_herd)
            want = min(want, len(free))
            gx, gy = herd.gcm
            free.sort(key=lambda a: (numerics.fixed_dist(pos[a], (gx, gy)), a))
            team = free[:want]
            free = free[want:]
            slots = formation_slots(herd.positions, herd.gcm, herd.goal, want)
            radius = float(numerics.hypot_np(*(herd.positions - np.asarray(herd.gcm)).T).max())
            behaviour = "solo_herding" if want == 1 else "group_herding"
            note = AgentNote(behaviour, "herding", self._cell(herd.goal), herd.ids)
            for a, slot in zip(match_slots(team, slots, pos, herd.gcm), slots, strict=True):
                targets[a] = detour(pos[a], herd.gcm, radius, slot)
                self._notes[a] = note
        return free

    def _cell(self, point: Sequence[float]) -> tuple[int, int]:
        """The grid cell nearest a point (for the notes)."""
        x = min(max(numerics.nearest_int(point[0]), 0), self.width - 1)
        y = min(max(numerics.nearest_int(point[1]), 0), self.height - 1)
        return (x, y)

    def _explore_target(
        self,
        view: TeamView,
        pos: tuple[int, int],
        claimed: Sequence[tuple[int, int]],
        taken: Sequence[tuple[float, float]],
    ) -> tuple[float, float]:
        """The nearest remembered cow outside the corral that no herd or explorer claims;
        else the centre of the block seen least recently that no explorer is heading for
        (the corral's inside counts as just seen: agents don't walk in there)."""
        cow = nearest_unclaimed_cow(view, pos, self.corral, [*claimed, *taken])
        if cow is not None:
            return cow
        return self._blocks.oldest(view, pos, taken)

    def _herds(self, field: IntGrid, seen: Mapping[str, tuple[int, int]]) -> list[TeamHerd]:
        c = self.corral
        outside = [(cow, xy) for cow, xy in sorted(seen.items()) if not c.contains(*xy)]
        if not outside:
            return []
        arr = np.asarray([xy for _, xy in outside], dtype=np.int64)
        labels = cluster_labels(arr, self.cluster_threshold)
        herds = []
        for lab in np.unique(labels).tolist():
            members = arr[labels == lab]
            ids = tuple(cow for (cow, _), got in zip(outside, labels == lab, strict=True) if got)
            mean = members.mean(axis=0)
            gcm = (float(mean[0]), float(mean[1]))
            gx = min(max(round(gcm[0]), 0), self.width - 1)
            gy = min(max(round(gcm[1]), 0), self.height - 1)
            goal = self._corral_field.herd_goal(field, gcm)
            herds.append(TeamHerd(members, gcm, goal, int(field[gx, gy]), ids))
        # Big herds near the corral first.
        herds.sort(key=lambda hd: (-len(hd.positions) / (hd.distance + 15.0), hd.gcm))
        return herds

    def end(self, score: int | None) -> None:
        return None
