"""The player agent (Fig. 3) and its Algorithm 2.

Units of Fig. 3 and where they live:

- percept analysis: :meth:`PlayerAgent.perceive` (own cows outside the corral, position);
- herd detector: :func:`herdteam.tactics.herd.detect_herd`, called in :meth:`detect`;
- herd aggregator: :meth:`PlayerAgent.get_message` on cooperation messages +
  :func:`herdteam.tactics.herd.aggregate_herds`;
- behavioural decomposer: :func:`herdteam.learning.behaviours.decompose`;
- state abstractor: :class:`herdteam.learning.state.StateSpace` (Eq. 3 / Eq. 4);
- action selection: :meth:`PlayerAgent._herd_step` (IsExploring, drawn in
  :meth:`PlayerAgent.perceive`, then the Q-table or the heuristics);
- action mapper: :func:`herdteam.learning.actionmap.map_actions`, batched over the team
  by the team policy (one :class:`~herdteam.learning.actionmap.MapRequest` per player);
- reward calculation: :meth:`PlayerAgent._learn` (Algorithm 2 line 23);
- communication unit: :meth:`PlayerAgent.send` / :meth:`PlayerAgent.get_message`.

The team policy drives the phases of a step in this order: :meth:`perceive` (lines 5-10),
bus delivery (closer, entrances), :meth:`detect`, cooperation (:meth:`join`,
:meth:`publish_group`, deliveries), :meth:`decide` (lines 11-31), :meth:`report` (the
end-of-step Q-table message), delivery of the merged tables (lines 40-41).
"""

from __future__ import annotations

import functools
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from herdteam import numerics
from herdteam.learning.actionmap import MapRequest, frame_for
from herdteam.learning.behaviours import Behaviour, decompose
from herdteam.learning.config import CreditKind, RewardKind
from herdteam.learning.context import StepContext
from herdteam.learning.heuristics import exploration_action, heuristic_action
from herdteam.learning.messages import (
    COORDINATOR,
    AnyMessage,
    Closer,
    Cooperation,
    CooperationKind,
    Coordinate,
    Entrances,
    MergedQTable,
    MessageBus,
    QTableReport,
)
from herdteam.learning.qlearning import CellUpdate, QTables, is_exploring
from herdteam.learning.state import features
from herdteam.protocol.messages import Direction, Perception
from herdteam.tactics.corral import (
    Corral,
    Entrance,
    EntranceScout,
    zone_of,
)
from herdteam.tactics.explore import Explorer
from herdteam.tactics.herd import Herd, aggregate_herds
from herdteam.tactics.navigation import random_direction


@dataclass(frozen=True, slots=True)
class Pending:
    """The last step's (behaviour, state, action), to be updated at this step, and the
    herd it acted on (its cows and target, for own-herd credit and progress shaping)."""

    behaviour: Behaviour
    state: int
    action: int
    herd: Herd
    target: tuple[float, float]
    potential: float


class PlayerAgent:
    def __init__(
        self,
        name: str,
        index: int,
        bus: MessageBus,
        tables: QTables,
        entrances: tuple[Entrance, ...],
    ) -> None:
        self.name = name
        self.index = index
        self.bus = bus
        self.q = tables
        # Algorithm 2 lines 1-6 (the six tables are the rows of ``q``).
        self.detector = 0
        self.entrances: tuple[Entrance, ...] = entrances
        self._entrance_xy = _positions(entrances)
        self.herd: Herd | None = None
        self.behaviour: Behaviour | None = None
        self.state: int | None = None
        self.exploration = False
        self.pos = (0, 0)
        self.perception: Perception | None = None
        self.scout: EntranceScout | None = None
        self.explorer = Explorer()
        self.pending: Pending | None = None
        self.changed: list[CellUpdate] = []
        # Cooperation state: the flag suppresses duplicate cooperation messages (Section 5).
        self.cooperating = False
        self.members: tuple[tuple[str, int, int], ...] = ()
        self._joins: list[Cooperation] = []
        self.last_action_rel: int | None = None
        # The contest mode (docs/contest.md): the team layer sets the herd and its local
        # goal (the target) every step, no scouting lap; None from decide() means "the
        # team layer walks this agent".
        self.contest = False
        self.goal: tuple[float, float] | None = None
        self.slot: tuple[float, float] | None = None  # where the team layer wants it

    # --- communication unit ---------------------------------------------------------

    def send(self, recipient: str, message: AnyMessage) -> None:
        self.bus.send(recipient, message)

    def get_message(self, message: AnyMessage) -> None:
        """Algorithm 2 lines 33-46."""
        if isinstance(message, Closer):  # line 34
            self.detector = 1  # line 35
        elif isinstance(message, Entrances):  # line 37
            if message.entrances:
                self.entrances = message.entrances  # line 38
                self._entrance_xy = _positions(message.entrances)
        elif isinstance(message, MergedQTable):  # line 40
            m = message
            self.q.assign(m.behaviours, m.states, m.actions, m.values, m.flat, m.gate)  # l. 41
        elif isinstance(message, Cooperation):  # line 43
            self._on_cooperation(message)  # line 44

    def _on_cooperation(self, message: Cooperation) -> None:
        if message.kind is CooperationKind.JOIN:
            self._joins.append(message)
        else:
            self.herd = message.herd  # line 44: the aggregated herd of the group
            self.members = message.members
            self.cooperating = True

    # --- per-step phases --------------------------------------------------------------

    def perceive(self, ctx: StepContext, perception: Perception) -> None:
        """Percept analysis and Algorithm 2 lines 5-10."""
        self.perception = perception
        self.pos = perception.position
        self.exploration = is_exploring(ctx.epsilon, ctx.rng)  # line 7
        self.herd = None
        self.goal = None
        self.slot = None
        self.members = ()
        self.cooperating = False
        self._joins.clear()
        if ctx.step == 1:  # line 8 (Step counts this team's steps from 1)
            self.send(COORDINATOR, Coordinate(self.name, self.pos[0], self.pos[1]))  # line 9

    def detect(self, ctx: StepContext) -> None:
        """Line 21, first half: herd <- detecting herd (own view, corral cows excluded)."""
        if self.detector or self.perception is None:
            return
        self.herd = ctx.herd_of(self.name)  # the team's detectors run as one batch

    def join(self, leader: str) -> None:
        """Ask ``leader`` to cooperate on our herd (once per step: the flag)."""
        if self.cooperating or self.herd is None:
            return
        self.cooperating = True
        me = ((self.name, self.pos[0], self.pos[1]),)
        self.send(leader, Cooperation(self.name, leader, CooperationKind.JOIN, self.herd, me))

    def publish_group(self) -> None:
        """Leader: aggregate the joiners' herds with ours, tell every member (line 44)."""
        if not self._joins or self.herd is None:
            return
        herd = aggregate_herds([self.herd, *(j.herd for j in self._joins)])
        members = ((self.name, self.pos[0], self.pos[1]), *(j.members[0] for j in self._joins))
        self.herd = herd
        self.members = members
        self.cooperating = True
        for j in self._joins:
            self.send(
                j.sender, Cooperation(self.name, j.sender, CooperationKind.GROUP, herd, members)
            )
        self._joins.clear()

    def decide(self, ctx: StepContext) -> Direction | MapRequest | None:
        """Algorithm 2 lines 8-31 for this step: the action to submit, or a request to
        map a Q-table action (the team maps all requests in one batch); in the contest
        mode None for an agent without a herd (the team layer walks it)."""
        if ctx.step <= 1:  # lines 8-10: step 1 only reports coordinates
            return random_direction(ctx.rng)  # line 5: Action <- RandomAction()
        if ctx.step >= ctx.settings.total_steps:  # line 11
            return Direction.SKIP
        if self.detector == 1 and not self.contest:  # line 12
            return self._scouting(ctx)
        if self.herd is None:
            self._learn(ctx, None, None, 0.0)
            self.behaviour = None
            if self.contest:
                return None
            return self.explorer.action(
                ctx.view, self.pos, ctx.settings.corral, ctx.herd_holders, ctx.is_blocked, ctx.rng
            )
        return self._herd_step(ctx, self.herd)

    def _scouting(self, ctx: StepContext) -> Direction:
        s = ctx.settings
        if self.scout is None:
            self.scout = EntranceScout(s.corral, s.width, s.height, self.pos, s.sight_radius)
        self._learn(ctx, None, None, 0.0)  # the scout does not learn while scouting
        if not self.scout.full_round():  # line 13
            return self.scout.action(
                self.pos, ctx.view.obstacles, ctx.is_blocked, ctx.rng
            )  # line 14
        self.detector = 0  # line 17
        seen = ctx.view.last_seen >= 0
        found = self.scout.entrances(ctx.view.obstacles, seen, self.pos)
        self.send(COORDINATOR, Entrances(self.name, found))  # line 17
        return random_direction(ctx.rng)  # line 5's random action (no submit in 16-18)

    def _herd_step(self, ctx: StepContext, herd: Herd) -> MapRequest:
        s = ctx.settings
        cfg = s.config
        gcm = herd.gcm
        target = self.entrances[ctx.nearest(self._entrance_xy, gcm)]
        # contest mode: the herd's local goal down the corral field is the target
        tpos = self.goal if self.goal is not None else (float(target.x), float(target.y))
        zone = zone_of(s.corral, target, gcm)
        group = len(self.members) >= 2
        mine = features(self.pos, gcm, tpos)
        if group:
            feats = [features((x, y), gcm, tpos) for _, x, y in self.members]
            angle = sum(f.angle for f in feats) / len(feats)
        else:
            feats, angle = [mine], mine.angle
        behaviour = decompose(
            zone, angle, group, self.behaviour, cfg.angle_threshold, cfg.angle_hysteresis
        )  # line 21
        state = s.space.group_index(feats) if group else s.space.index(mine)  # line 22
        radius = herd.radius
        if not cfg.shaping:
            potential = 0.0
        elif self.slot is not None:  # contest mode: the agent's slot in its herd's formation
            potential = -numerics.hypot(self.pos[0] - self.slot[0], self.pos[1] - self.slot[1])
        else:
            potential = push_potential(self.pos, gcm, radius, tpos)
        self._learn(ctx, behaviour, state, potential)  # line 23
        self.behaviour, self.state = behaviour, state
        frame = frame_for(self.pos, gcm, tpos)
        if self.exploration:  # lines 24-25
            rel = exploration_action(
                behaviour, frame, self.pos, gcm, radius, cfg.heuristics, ctx.rng
            )
        elif cfg.haql > 0.0 and not behaviour.is_transferring:  # HAQL (option, not paper)
            hint = heuristic_action(behaviour, frame, self.pos, gcm, radius)
            rel = self.q.greedy_with(behaviour.index, state, hint, cfg.haql, ctx.rng)
        else:  # lines 27-28
            rel = self.q.greedy(behaviour.index, state, ctx.rng)
        self.pending = Pending(behaviour, state, rel, herd, tpos, potential)
        self.last_action_rel = rel
        # Line 28's MapAction() runs batched over the team (actionmap.map_actions), which
        # also reads the feasible moves off the step's board for all agents at once.
        return MapRequest(rel, frame, self.pos, gcm, herd.positions, tpos)

    def _learn(
        self, ctx: StepContext, behaviour: Behaviour | None, state: int | None, potential: float
    ) -> None:
        """Reward calculation + line 23: update the *previous* behaviour's table."""
        p = self.pending
        self.pending = None
        cfg = ctx.settings.config
        if p is None or not cfg.learn:
            return
        reward = self.reward(ctx, p)
        if behaviour is None or state is None:
            next_value = 0.0  # the herd is gone (captured or lost): end of the episode
        else:
            next_value = self.q.value(behaviour.index, state)
            if cfg.shaping:
                # Potential-based (Ng et al. 1999) on the agent's distance to the push
                # point behind its herd; only between two herd states.
                weight = cfg.contest.slot_shaping if self.contest else cfg.shaping_weight
                scale = weight * ctx.reward_unit / ctx.settings.space.grid_side
                reward += scale * (cfg.gamma * potential - p.potential)
        cell = self.q.update(
            p.behaviour.index,
            p.state,
            p.action,
            reward,
            next_value,
            cfg.alpha,
            cfg.gamma,
        )
        self.changed.append(cell)

    def reward(self, ctx: StepContext, p: Pending) -> float:
        """The reward of the previous step's action (see docs/learning.md, "Reward").

        Paper (credit TEAM, no shaping): the team's reward. Credit OWN (GAIN only): 100 /
        total for each cow of the previous herd captured since. Shaping: plus
        ``shaping_weight * 100 / total`` times the summed progress (cells) of the previous
        herd's cows towards the previous target, over ``R``; a captured cow counts its
        whole remaining distance, cows out of sight count nothing.
        """
        cfg = ctx.settings.config
        own = cfg.credit is CreditKind.OWN and cfg.reward is RewardKind.GAIN
        if not own and not cfg.shaping:
            return ctx.reward
        captured, progress = herd_progress(p.herd, p.target, ctx.cows, ctx.settings.corral)
        reward = captured * ctx.reward_unit if own else ctx.reward
        if cfg.shaping:
            grid = ctx.settings.space.grid_side
            reward += cfg.shaping_weight * ctx.reward_unit * progress / grid
        return reward

    def report(self) -> None:
        """End of step: the changed Q-table cells to the coordinator (Fig. 2)."""
        self.send(COORDINATOR, QTableReport(self.name, tuple(self.changed)))
        self.changed = []


PUSH_GAP = 2.0


def push_potential(
    agent: tuple[int, int],
    gcm: tuple[float, float],
    radius: float,
    target: tuple[float, float],
) -> float:
    """Phi of the positioning shaping: minus the agent's distance to the push point, the
    cell ``PUSH_GAP`` behind the herd's far edge on the target-GCM line."""
    gx, gy = gcm
    fx, fy = target[0] - gx, target[1] - gy
    n = numerics.hypot(fx, fy)
    if n == 0.0:
        return 0.0
    back = radius + PUSH_GAP
    px, py = gx - back * fx / n, gy - back * fy / n
    return -numerics.hypot(agent[0] - px, agent[1] - py)


def herd_progress(
    herd: Herd,
    target: tuple[float, float],
    now: Mapping[str, tuple[int, int]],
    corral: Corral,
) -> tuple[int, float]:
    """(captured cows, summed progress in cells) of ``herd``'s cows since it was seen.

    ``now``: this step's cows outside the own corral. A cow of the herd missing from it
    that stood next to (or in) the corral is taken as captured (a cow moves one cell per
    step at most; the agents next to it see it otherwise); it counts its whole remaining
    distance to the target as progress. Other missing cows (out of sight) count nothing.
    The team's version, over arrays: :func:`herdteam.learning.core.herd_progress`.
    """
    tx, ty = target
    captured = 0
    progress = 0.0
    x0, y0, x1, y1 = corral.x0 - 1, corral.y0 - 1, corral.x1 + 1, corral.y1 + 1
    hypot = numerics.hypot
    for cow, (ox, oy) in zip(herd.ids, herd.positions.tolist(), strict=True):
        before = hypot(ox - tx, oy - ty)
        cell = now.get(cow)
        if cell is None:
            if x0 <= ox <= x1 and y0 <= oy <= y1:
                captured += 1
                progress += before
            continue
        progress += before - hypot(cell[0] - tx, cell[1] - ty)
    return captured, progress


@functools.lru_cache(maxsize=16)
def _positions(entrances: tuple[Entrance, ...]) -> npt.NDArray[np.float64]:
    """The entrances as a (k, 2) array, one read-only array per entrance set (all agents
    get the coordinator's same set, so the step context's nearest-entrance cache is
    shared by them)."""
    xy = np.array([e.position for e in entrances], dtype=np.float64).reshape(-1, 2)
    xy.flags.writeable = False
    return xy
