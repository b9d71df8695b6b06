"""Baseline [2]: model learning, model-based replay, knowledge sharing and fusing.

Reconstructed from what is known of Jiang, Narayanan & Li (IEEE TCYB 2021); every
assumed value is a field of :class:`~herdteam.experiments.goalsearch.config.Ref2Config`.

Per agent i: a Q-table over grid cells s = phi(x) (``cell`` x ``cell`` units) and a
model M^i (:mod:`herdteam.experiments.goalsearch.ref2_model`). After each real step:

1. direct Q-learning on (phi(x), a, r, phi(x'));
2. ModelLearning (Algorithm 2) adds (dx, dy, r) to M^i(phi(x), a);
3. replay: K virtual Q-updates from the model. ``CURRENT``: rollouts of depth H from
   the real position, virtual actions epsilon-greedy (``replay_epsilon``), the outcome
   cluster sampled by N_l / sum N with probability ``outcome_sample_prob`` and the most
   probable one otherwise (exploration vs exploitation); x~' = x~ + mean dx of the
   cluster, clipped to the outer walls only (the model does not know the obstacles).
   A rollout stops at a terminal outcome or an unknown (s, a). ``RANDOM``: Dyna-Q style
   one-step updates from random known pairs, starting at the cell centre.

Knowledge sharing, on demand ("as needed"): when agent i enters a cell, and whenever
replay meets an unknown pair, each (s, a) whose own count is below ``share_min_count``
is requested from the teammates; each teammate that has clusters for it replies and
agent i fuses them. A given teammate's (s, a) is fused at most once (prevents double
counting of the same experience; the receiver's own later experience adds to it).
"""

from __future__ import annotations

import math
from operator import attrgetter

from herdteam.experiments.goalsearch.config import QLearningConfig, Ref2Config, ReplayStart
from herdteam.experiments.goalsearch.env import N_ACTIONS, GoalSearchEnv, RandomStream
from herdteam.experiments.goalsearch.qlearn import epsilon_greedy, greedy, new_table
from herdteam.experiments.goalsearch.ref2_model import (
    Cluster,
    ModelScale,
    count_at_least,
    fuse_cell,
    learn_transition,
)


class Ref2Team:
    def __init__(
        self, env: GoalSearchEnv, learning: QLearningConfig, cfg: Ref2Config, rs: RandomStream
    ) -> None:
        self.env = env
        self.cfg = cfg
        self.rs = rs
        self.alpha = learning.alpha
        self.gamma = learning.gamma
        self.size = env.size
        self.n_side = math.ceil(env.size / cfg.cell - 1e-9)
        self._inv_cell = 1.0 / cfg.cell
        n_cells = self.n_side * self.n_side
        n = env.n_agents
        self.q = [new_table(n_cells, learning.q_init) for _ in range(n)]
        self.models: list[dict[int, list[Cluster]]] = [{} for _ in range(n)]
        self.known: list[list[int]] = [[] for _ in range(n)]  # keys in order of creation
        # per agent i, per teammate j: the pairs of j's model that i has fused
        self._fused_from: list[list[set[int]]] = [[set() for _ in range(n)] for _ in range(n)]
        self._peers = [
            [(self.models[j], self._fused_from[i][j]) for j in range(n) if j != i] for i in range(n)
        ]
        self.scale = ModelScale(env.cfg.step, cfg.reward_scale, cfg.dist_threshold)
        self._last_cell = [-1] * n
        # per agent, pair -> _summary of its clusters, for replay; dropped whenever the
        # pair's clusters change (learn_transition, fusing), the only places they do
        self._outcomes: list[dict[int, tuple[Cluster, float]]] = [{} for _ in range(n)]
        self._where = [(math.nan, math.nan, -1)] * n  # per agent (x, y, cell(x, y))
        self.shared_pairs = 0  # (teammate, pair) fusions performed, for the report

    @property
    def fused(self) -> list[set[tuple[int, int]]]:
        """Per agent, the (teammate, pair) fusions done (each is done at most once)."""
        return [
            {(j, key) for j, keys in enumerate(by_peer) for key in keys}
            for by_peer in self._fused_from
        ]

    def cell(self, x: float, y: float) -> int:
        n = self.n_side
        ix = min(int(x * self._inv_cell), n - 1)
        iy = min(int(y * self._inv_cell), n - 1)
        return ix * n + iy

    def cell_centre(self, s: int) -> tuple[float, float]:
        ix, iy = divmod(s, self.n_side)
        c = self.cfg.cell
        return (min((ix + 0.5) * c, self.size), min((iy + 0.5) * c, self.size))

    # -- acting and real learning -------------------------------------------------------

    def _cell_of(self, agent: int, x: float, y: float) -> int:
        """``cell(x, y)``, remembered per agent: act and learn of a step ask for the same
        position, and the next step's act for the position learn just saw."""
        c = self._where[agent]
        if c[0] == x and c[1] == y:
            return c[2]
        s = self.cell(x, y)
        self._where[agent] = (x, y, s)
        return s

    def act(self, agent: int, x: float, y: float, epsilon: float) -> int:
        s = self._cell_of(agent, x, y)
        if self.cfg.share and s != self._last_cell[agent]:
            self._last_cell[agent] = s
            self._request_cell(agent, s)
        return epsilon_greedy(self.q[agent][s], epsilon, self.rs)

    def _request_cell(self, agent: int, s: int) -> None:
        """:meth:`request` of each pair of cell ``s``, in action order, skipping those it
        would refuse at once: most are strong already or have no teammate offer."""
        model, peers = self.models[agent], self._peers[agent]
        bound = self.cfg.share_min_count
        for key in range(s * N_ACTIONS, (s + 1) * N_ACTIONS):
            own = model.get(key)
            if own and own[0].n >= bound:  # count_at_least's first partial sum
                continue
            for theirs, fused in peers:
                if key not in fused and theirs.get(key):
                    self.request(agent, key)
                    break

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
        s = self._cell_of(agent, x, y)
        # the next cell through _cell_of: the next step's act asks for the same position
        self._q_update(agent, s, action, reward, None if done else self._cell_of(agent, nx, ny))
        key = s * N_ACTIONS + action
        model = self.models[agent]
        if key not in model:
            self.known[agent].append(key)
        learn_transition(model, key, nx - x, ny - y, reward, done, self.scale)
        self._outcomes[agent].pop(key, None)
        if self.cfg.replay_steps > 0:
            if done:  # plan from where the agent was, not from inside the goal
                nx, ny = x, y
            self._replay(agent, nx, ny)

    def end_step(self) -> None:
        """No coordinator: [2] shares model cells between agents on demand instead."""

    def _q_update(self, agent: int, s: int, a: int, r: float, next_cell: int | None) -> None:
        """One-step Q update of (s, a); ``next_cell`` None: the step ended the episode."""
        q = self.q[agent]
        row = q[s]
        target = r if next_cell is None else r + self.gamma * max(q[next_cell])
        row[a] += self.alpha * (target - row[a])

    # -- sharing and fusing -------------------------------------------------------------

    def request(self, agent: int, key: int) -> bool:
        """Ask teammates for pair ``key`` if own knowledge of it is weak; True if fused."""
        # teammates' clusters not fused yet (fusing does not change them); looked for
        # before the own count, the same answer, as most requests get no offer
        offers = [
            (fused, clusters)
            for theirs, fused in self._peers[agent]
            if key not in fused and (clusters := theirs.get(key))
        ]
        model = self.models[agent]
        if not offers or count_at_least(model.get(key), self.cfg.share_min_count):
            return False
        own = model.get(key)
        if own is None:
            own = model[key] = []
            self.known[agent].append(key)
        for fused, clusters in offers:
            fuse_cell(own, clusters, self.scale, self.cfg.share_weight)
            fused.add(key)
            self.shared_pairs += 1
        self._outcomes[agent].pop(key, None)
        return True

    # -- model-based replay -------------------------------------------------------------

    def _replay(self, agent: int, x: float, y: float) -> None:
        budget = self.cfg.replay_steps
        if self.cfg.replay_start is ReplayStart.RANDOM:
            known = self.known[agent]
            for _ in range(budget):
                key = known[self.rs.below(len(known))]
                s, a = divmod(key, N_ACTIONS)
                cx, cy = self.cell_centre(s)
                self._virtual_step(agent, cx, cy, a)
            return
        self._rollouts(agent, x, y, budget)

    def _rollouts(self, agent: int, x: float, y: float, budget: int) -> None:
        """``CURRENT`` replay: rollouts of depth H from (x, y) until ``budget`` updates.

        This loop is where [2] spends its time (K updates per real step), so it is
        :meth:`act`'s action choice, :meth:`_virtual_step` and :meth:`_q_update` written
        out in one function on local names: the same operations in the same order (the
        same random draws, the same floats; tests/test_goalsearch_golden.py checks it),
        each cell computed once instead of three times, no call per step.
        """
        cfg = self.cfg
        depth, eps, share = cfg.rollout_depth, cfg.replay_epsilon, cfg.share
        thr, alpha, gamma = cfg.terminal_threshold, self.alpha, self.gamma
        sample_prob = cfg.outcome_sample_prob
        q, model, outcomes = self.q[agent], self.models[agent], self._outcomes[agent]
        n, inv, size = self.n_side, self._inv_cell, self.size
        last, n_actions = n - 1, N_ACTIONS
        rs = self.rs
        uniform, below = rs.uniform, rs.below
        while budget > 0:
            vx, vy = x, y
            ix, iy = int(vx * inv), int(vy * inv)
            s = (ix if ix < last else last) * n + (iy if iy < last else last)
            used, best, known_best = 0, 0.0, False
            for used in range(1, min(depth, budget) + 1):  # noqa: B007 (read below; depth >= 1)
                row = q[s]
                if eps > 0.0 and uniform() < eps:  # epsilon_greedy, written out
                    a = below(n_actions)
                else:
                    if not known_best:
                        best = max(row)
                    a = row.index(best) if row.count(best) == 1 else greedy(row, rs)
                key = s * n_actions + a
                clusters = model.get(key)
                if not clusters:
                    if share:
                        self.request(agent, key)
                        clusters = model.get(key)
                    if not clusters:
                        break
                if len(clusters) == 1:  # _pick, written out
                    c = clusters[0]
                else:
                    known = outcomes.get(key)
                    if known is None:
                        known = outcomes[key] = _summary(clusters)
                    if uniform() < sample_prob:
                        c = _sample(clusters, uniform() * known[1])
                    else:
                        c = known[0]
                mean = c.mean
                terminal = c.n_terminal > thr * c.n
                nx = vx + mean[0]  # clipped to the outer walls only: min(max(., 0), size)
                if not 0.0 <= nx <= size:
                    nx = 0.0 if nx < 0.0 else size
                ny = vy + mean[1]
                if not 0.0 <= ny <= size:
                    ny = 0.0 if ny < 0.0 else size
                if terminal:
                    row[a] += alpha * (mean[2] - row[a])
                    break
                ix, iy = int(nx * inv), int(ny * inv)
                ns = (ix if ix < last else last) * n + (iy if iy < last else last)
                best = max(q[ns])
                row[a] += alpha * (mean[2] + gamma * best - row[a])
                known_best = ns != s  # then q[ns] is unchanged: best is its max next step
                vx, vy, s = nx, ny, ns
            budget -= used  # the updates of this rollout, the one that broke it off included

    def _virtual_step(
        self, agent: int, x: float, y: float, a: int
    ) -> tuple[float, float, bool] | None:
        """One model-generated transition and its Q update; None if the pair is unknown."""
        s = self.cell(x, y)
        key = s * N_ACTIONS + a
        clusters = self.models[agent].get(key)
        if not clusters and self.cfg.share:
            self.request(agent, key)
            clusters = self.models[agent].get(key)
        if not clusters:
            return None
        c = self._pick(clusters)
        terminal = c.n_terminal > self.cfg.terminal_threshold * c.n
        nx = min(max(x + c.mean[0], 0.0), self.size)
        ny = min(max(y + c.mean[1], 0.0), self.size)
        self._q_update(agent, s, a, c.mean[2], None if terminal else self.cell(nx, ny))
        return nx, ny, terminal

    def _pick(self, clusters: list[Cluster]) -> Cluster:
        if len(clusters) == 1:
            return clusters[0]
        if self.rs.uniform() < self.cfg.outcome_sample_prob:
            return _sample(clusters, self.rs.uniform() * _summary(clusters)[1])
        return max(clusters, key=_COUNT)  # the first of the most frequent


_COUNT = attrgetter("n")


def _summary(clusters: list[Cluster]) -> tuple[Cluster, float]:
    """The first of the most frequent clusters, and the total count N (summed in order)."""
    return max(clusters, key=_COUNT), sum(c.n for c in clusters)


def _sample(clusters: list[Cluster], u: float) -> Cluster:
    """The cluster that ``u`` in [0, sum N) falls into: cluster l with probability
    N_l / sum N for ``u`` uniform."""
    for c in clusters:
        u -= c.n
        if u < 0.0:
            return c
    return clusters[-1]
