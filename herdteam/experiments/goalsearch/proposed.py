"""The paper's method for goal search: polar state, per-area Q-tables, Eq. 5 merge.

State (paper, Section 4, second objective): ``(floor(D / d), floor(theta / a))`` with D
the distance from the agent to the goal (the goal region's centre) and theta the angle
between the direction agent -> goal and the positive x-axis, in [0, 360) degrees.

Each agent keeps one Q-table per area and fills the table of the area it is in. After
every world step the coordinator merges, per area, the agents' tables with the visit
counts as weights (Eq. 5, :func:`herdteam.learning.transfer.merge_count_weighted`) and
sends the result back, so after each step all agents hold identical tables (their own
visit counts stay their own).

Why the merge is cheap but still exactly Eq. 5 every step: right after a merge all
agents' tables are equal. During the next step each agent changes at most one entry, so
for every other entry the agents' values agree and Eq. 5 of equal values (any weights,
or the fallback for all-zero counts) returns that same value. Hence merging only the
entries touched in this step gives the same tables as merging everything; the
``full_merge`` option does the latter and a test checks both give identical results.
With eligibility traces an agent changes several entries per step; all of them are
merged, so the argument still holds.

Two options go beyond the paper (both off by default in the faithful variant; see
docs/goalsearch.md): ``goal_bias`` (a heading prior in the initial values) and
``trace_lambda`` (Watkins's Q(lambda) with replacing traces).
"""

from __future__ import annotations

import math

import numpy as np

from herdteam import numerics
from herdteam.experiments.goalsearch.config import ProposedConfig, QLearningConfig
from herdteam.experiments.goalsearch.env import DIRECTIONS, N_ACTIONS, GoalSearchEnv, RandomStream
from herdteam.experiments.goalsearch.qlearn import epsilon_greedy
from herdteam.learning.transfer import merge_count_weighted


class PolarState:
    """Index of the (distance bin, angle bin) state of a position."""

    def __init__(self, goal: tuple[float, float], size: float, cfg: ProposedConfig) -> None:
        self.gx, self.gy = goal
        self.d = cfg.d
        self.a = cfg.a
        self.n_angle = math.ceil(360.0 / cfg.a - 1e-9)
        self.n_dist = int(size * math.sqrt(2.0) / cfg.d) + 1
        self.n_states = self.n_dist * self.n_angle

    def bins(self, x: float, y: float) -> tuple[int, int]:
        dx = self.gx - x
        dy = self.gy - y
        angle = numerics.atan2(dy, dx) * numerics.DEGREES_PER_RADIAN % 360.0
        # bins in fixed point: a position on a bin edge in exact arithmetic (a multiple of
        # a degrees or d units) falls in the same bin on every machine
        ai = numerics.fixed_floor_div(angle, self.a)
        if ai >= self.n_angle:  # 360 - tiny after the modulo, or a not dividing 360
            ai = self.n_angle - 1
        di = min(numerics.fixed_floor_div(numerics.hypot(dx, dy), self.d), self.n_dist - 1)
        return di, ai

    def index(self, x: float, y: float) -> int:
        di, ai = self.bins(x, y)
        return di * self.n_angle + ai


def initial_rows(state: PolarState, q_init: float, goal_bias: float) -> list[list[float]]:
    """Initial Q-rows of one table: ``q_init``, plus the heading prior if ``goal_bias``.

    The prior is ``goal_bias * cos(phi)``, phi the angle between the action's direction
    and the direction to the goal at the centre of the state's angle bin.
    """
    rows = []
    for _ in range(state.n_dist):
        for ai in range(state.n_angle):
            sn, c = numerics.sincos_deg(min((ai + 0.5) * state.a, 360.0))
            rows.append([q_init + goal_bias * (dx * c + dy * sn) for dx, dy in DIRECTIONS])
    return rows


class AreaQTeam:
    """Per-area tabular Q-learners; ``share`` turns the coordinator's merge on."""

    def __init__(
        self,
        env: GoalSearchEnv,
        learning: QLearningConfig,
        proposed: ProposedConfig,
        rs: RandomStream,
        share: bool = True,
        full_merge: bool = False,
    ) -> None:
        self.env = env
        self.state = PolarState(env.goal_point, env.size, proposed)
        self.rs = rs
        self.share = share
        self.full_merge = full_merge
        self.alpha = learning.alpha
        self.gamma = learning.gamma
        self.lam = proposed.trace_lambda
        self.trace_episodes = proposed.trace_episodes  # traces in episodes < this (0: all)
        n, ns = env.n_agents, self.state.n_states
        init = initial_rows(self.state, learning.q_init, proposed.goal_bias)
        self.q = [[[list(r) for r in init] for _ in range(env.n_areas)] for _ in range(n)]
        # per agent: (area, state, action) -> trace (only with trace_lambda > 0)
        self._traces: list[dict[tuple[int, int, int], float]] = [{} for _ in range(n)]
        self._episode = [-1] * n  # per agent, counted at each discontinuity of its path
        self.m = [
            [[[0] * N_ACTIONS for _ in range(ns)] for _ in range(env.n_areas)] for _ in range(n)
        ]
        self._touched: list[tuple[int, int, int]] = []
        # (x, y, area, state) of each agent's last next-position, to skip recomputing it
        self._cache: list[tuple[float, float, int, int] | None] = [None] * n

    def _locate(self, agent: int, x: float, y: float) -> tuple[int, int]:
        c = self._cache[agent]
        if c is not None and c[0] == x and c[1] == y:
            return c[2], c[3]
        return self.env.area_of(x, y), self.state.index(x, y)

    def act(self, agent: int, x: float, y: float, epsilon: float) -> int:
        area, s = self._locate(agent, x, y)
        return epsilon_greedy(self.q[agent][area][s], epsilon, self.rs)

    def learn(
        self,
        agent: int,
        x: float,
        y: float,
        action: int,
        reward: float,
        nx: float,
        ny: float,
        done: bool,
    ) -> None:
        c = self._cache[agent]
        continues = c is not None and c[0] == x and c[1] == y  # else a new episode began
        if not continues:
            self._episode[agent] += 1
        area, s = self._locate(agent, x, y)
        row = self.q[agent][area][s]
        target = reward
        if not done:
            n_area, n_s = self.env.area_of(nx, ny), self.state.index(nx, ny)
            self._cache[agent] = (nx, ny, n_area, n_s)
            # the next value comes from the table of the area the agent is now in
            target += self.gamma * max(self.q[agent][n_area][n_s])
        else:
            self._cache[agent] = None
        self.m[agent][area][s][action] += 1
        if self.lam > 0.0 and (
            self.trace_episodes == 0 or self._episode[agent] < self.trace_episodes
        ):
            self._learn_traced(agent, (area, s, action), target - row[action], continues)
            return
        row[action] += self.alpha * (target - row[action])
        if self.share:
            self._touched.append((area, s, action))

    def _learn_traced(
        self, agent: int, key: tuple[int, int, int], delta: float, continues: bool
    ) -> None:
        """Watkins's Q(lambda), replacing traces; traces die below 1 % of their start."""
        traces = self._traces[agent]
        area, s, action = key
        row = self.q[agent][area][s]
        if not continues or row[action] < max(row):
            traces.clear()  # a new episode, or an exploratory action: cut the traces
        traces[key] = 1.0
        q = self.q[agent]
        step = self.alpha * delta
        decay = self.gamma * self.lam
        dead = []
        for k, e in traces.items():
            q[k[0]][k[1]][k[2]] += step * e
            e *= decay
            if e < 0.01:
                dead.append(k)
            else:
                traces[k] = e
        for k in dead:
            del traces[k]
        if self.share:
            self._touched.extend(traces)
            self._touched.extend(dead)

    def end_step(self) -> None:
        if not self.share or not self._touched:
            return
        if self.full_merge:
            self._touched.clear()
            self.merge_all()
            return
        keys = list(dict.fromkeys(self._touched))
        self._touched.clear()
        n = self.env.n_agents
        qs = [[self.q[j][ar][s][a] for ar, s, a in keys] for j in range(n)]
        ms = [[self.m[j][ar][s][a] for ar, s, a in keys] for j in range(n)]
        merged = merge_count_weighted(np.array(qs), np.array(ms, dtype=np.int64)).tolist()
        for (ar, s, a), value in zip(keys, merged, strict=True):
            for j in range(n):
                self.q[j][ar][s][a] = value

    def merge_all(self) -> None:
        """Eq. 5 over whole tables, area by area (the literal coordinator step)."""
        for ar in range(self.env.n_areas):
            merged = merge_count_weighted(self.table_stack(ar), self.count_stack(ar))
            rows = merged.tolist()
            for j in range(self.env.n_agents):
                self.q[j][ar] = [list(r) for r in rows]

    def table_stack(self, area: int) -> np.ndarray:
        """Agents' Q-tables of one area as an (agents, states, actions) array."""
        return np.array([self.q[j][area] for j in range(self.env.n_agents)])

    def count_stack(self, area: int) -> np.ndarray:
        return np.array([self.m[j][area] for j in range(self.env.n_agents)], dtype=np.int64)
