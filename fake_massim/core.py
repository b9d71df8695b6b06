"""The pure, seeded simulator core of the fake MASSIM server: the world of the 2008 scenario.

No I/O and no clock: a :class:`World` is built from a :class:`~fake_massim.config.WorldConfig`
and a ``numpy.random.Generator``; the same seed gives the same trajectory. The TCP server and
the in-process experiment runner drive it the same way, so both see identical perceptions::

    world = World(config, np.random.default_rng(config.seed))
    starts = [world.sim_start_for(a.index) for a in world.agents]
    while not world.finished:
        views = world.perceptions(deadline=0)      # one Perception per agent, step s
        report = world.step([choose(v) for v in views])

One step, in the real server's order: actions are collected; each fails (becomes skip) with
probability ``p_fail``; the agents move in random order into cells that were free (no
agent, cow or obstacle; corrals never block) at the start of the step and are still free,
so contested cells get one random winner, swaps and following fail; then the cows due this
step all compute their move from the same board (after the agents moved) and move one by
one in a random order; then the score is counted. The rules of each part, and how the
``massim2011`` and ``protocol2008`` profiles differ, are in :mod:`fake_massim.rules`.

Grids are ``[x, y]``; see ``fake_massim.board`` for the bit codes.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from enum import IntEnum
from typing import Any

import numpy as np
import numpy.typing as npt

from fake_massim import board as B
from fake_massim import rules
from fake_massim.config import ScoringProfile, WorldConfig
from fake_massim.perceive import PerceptionBuilder
from herdteam.cowmodel import DIRECTION_OFFSETS, BoardSight, direction_indices, weight_tables
from herdteam.protocol.messages import ALL_DIRECTIONS, Direction, Perception, SimStart

IntArray = npt.NDArray[np.intp]
FloatArray = npt.NDArray[np.float64]
_DIR_INDEX: dict[Direction, int] = {d: i for i, d in enumerate(ALL_DIRECTIONS)}
Actions = Sequence[Direction | None] | Mapping[int, Direction] | Mapping[str, Direction]


class AgentOutcome(IntEnum):
    SKIPPED = 0  # asked to skip (or no answer)
    MOVED = 1
    FAILED = 2  # the random action failure turned the move into a skip
    BLOCKED = 3  # target off-grid, occupied at the start, or lost to another agent


_OUTCOMES = tuple(AgentOutcome)  # by value (0, 1, 2, 3)


@dataclass(frozen=True, slots=True)
class AgentInfo:
    index: int  # global agent index: team 0's agents first, in account order
    team: int  # team index (= corral index)
    team_name: str
    username: str
    number: int  # index inside the team


@dataclass(frozen=True, slots=True)
class StepReport:
    step: int  # the step just played
    outcomes: tuple[AgentOutcome, ...]
    cows_moved: int
    removed: tuple[int, int]  # cows removed into each corral this step (protocol2008)
    scores: tuple[int, int]


def simulation_rng(config: WorldConfig, simulation: int = 0) -> np.random.Generator:
    """The generator for simulation ``simulation`` of a match, derived from the config seed."""
    return np.random.default_rng([config.seed, simulation])


class World:
    """Mutable state of one simulation; everything else is derived from the config."""

    def __init__(self, config: WorldConfig, rng: np.random.Generator) -> None:
        self.config = config
        # Separate streams: building perceptions (fog) must not change the dynamics.
        dyn, fog = rng.spawn(2)
        self._rng = dyn
        self._fog_rng = fog
        self._pad = max(B.DEFAULT_PAD, config.weights.radius, 1)
        w, h = config.width, config.height
        self.width, self.height = w, h
        self._step = 0
        self.agents = tuple(self._agent_infos())
        self._init_board()
        self._init_agents()
        self._init_cows()
        far, near = weight_tables(
            config.weights,
            size=B.N_CODES,
            agent_bits=B.ANY_AGENT,
            cow_bits=B.COW,
            obstacle_bits=B.OBSTACLE,
            offgrid_bits=B.OFFGRID,
        )
        self._sight = BoardSight(self.board, self._pad, config.weights, far, near)
        h = self.board.shape[1]
        # Flat-index step of each direction on the padded board.
        self._step_flat = rules.flat_steps(h)
        self._scores = [0, 0]
        self._removed_total = [0, 0]
        self._viewer = PerceptionBuilder(config, self._pad)
        self._fog_step = -1
        self._fog: npt.NDArray[np.bool_] | None = None
        # cows_in_corrals() as counted after step k (the driver asks again for herded())
        self._in_corrals: tuple[int, tuple[int, int]] | None = None

    # --- construction -----------------------------------------------------------------

    def _agent_infos(self) -> list[AgentInfo]:
        infos: list[AgentInfo] = []
        for t, team in enumerate(self.config.teams):
            for k, acc in enumerate(team.accounts):
                infos.append(AgentInfo(len(infos), t, team.name, acc.username, k))
        return infos

    def _init_board(self) -> None:
        cfg, p = self.config, self._pad
        self.board = B.empty_board(cfg.width, cfg.height, p)
        inner = self.board[p : p + cfg.width, p : p + cfg.height]
        self.corral_id = np.full((cfg.width, cfg.height), -1, dtype=np.int8)
        for t, rect in enumerate(cfg.corrals):
            inner[rect.x0 : rect.x1 + 1, rect.y0 : rect.y1 + 1] |= B.CORRAL_BITS[t]
            self.corral_id[rect.x0 : rect.x1 + 1, rect.y0 : rect.y1 + 1] = t
        for x, y in cfg.obstacles:
            inner[x, y] |= B.OBSTACLE

    def _init_agents(self) -> None:
        p = self._pad
        starts = [c for team in self.config.teams for c in team.starts]
        self.agent_pos = np.array(starts, dtype=np.intp).reshape(-1, 2)
        self.agent_team = np.array([a.team for a in self.agents], dtype=np.intp)
        self._agent_bits = np.array([B.AGENT_BITS[t] for t in self.agent_team], dtype=np.uint8)
        for (x, y), bit in zip(starts, self._agent_bits.tolist(), strict=True):
            self.board[x + p, y + p] |= bit

    def _init_cows(self) -> None:
        cfg, p = self.config, self._pad
        n = len(cfg.cows)
        self.cow_ids = tuple(str(i) for i in range(n))
        self.cow_pos = np.array(cfg.cows, dtype=np.intp).reshape(-1, 2)
        self.cow_alive = np.ones(n, dtype=bool)
        self.cow_phase = rules.draw_cow_phases(self._rng, n, cfg.cow_period, cfg.rules)
        # The board keeps one cow mark per cell (the server's board[x][y].cow / cowID): a
        # start cell shared by two cows shows the later one; the other is hidden.
        self.cow_at = np.full((cfg.width, cfg.height), -1, dtype=np.int32)
        for i, (x, y) in enumerate(cfg.cows):
            self.cow_at[x, y] = i
            self.board[x + p, y + p] |= B.COW

    def restore(
        self,
        step: int,
        agent_pos: npt.ArrayLike,
        cow_pos: npt.ArrayLike,
        cow_shown: npt.ArrayLike,
        cow_phase: npt.ArrayLike | None = None,
    ) -> None:
        """Put a recorded state into this world: positions, which cows the board shows.

        For replaying a real server's world trace through these rules (fake_massim.fidelity)
        and for tests. Scores are recounted; removed cows (protocol2008) are not restored.
        """
        p, w, h = self._pad, self.width, self.height
        agents = np.array(agent_pos, dtype=np.intp).reshape(self.agent_pos.shape)
        cows = np.array(cow_pos, dtype=np.intp).reshape(self.cow_pos.shape)
        shown = np.asarray(cow_shown, dtype=bool).reshape(len(cows))
        inner = self.board[p : p + w, p : p + h]
        inner &= np.uint8(~(B.ANY_AGENT | B.COW) & 0xFF)
        for (x, y), bit in zip(agents.tolist(), self._agent_bits.tolist(), strict=True):
            inner[x, y] |= bit
        self.cow_at[:] = -1
        marked = np.flatnonzero(shown)
        inner[cows[marked, 0], cows[marked, 1]] |= B.COW
        self.cow_at[cows[marked, 0], cows[marked, 1]] = marked
        self.agent_pos[:] = agents
        self.cow_pos[:] = cows
        self.cow_alive[:] = True
        if cow_phase is not None:
            self.cow_phase[:] = np.asarray(cow_phase, dtype=np.intp)
        self._step = step
        self._in_corrals = None
        if self.config.scoring is ScoringProfile.MASSIM2011:
            self._scores = list(self.cows_in_corrals())

    # --- read-only views --------------------------------------------------------------

    @property
    def step_index(self) -> int:
        """The step about to be played (0-based); equals the number of steps played."""
        return self._step

    @property
    def finished(self) -> bool:
        return self._step >= self.config.steps

    @property
    def scores(self) -> tuple[int, int]:
        return (self._scores[0], self._scores[1])

    @property
    def removed_total(self) -> tuple[int, int]:
        return (self._removed_total[0], self._removed_total[1])

    @property
    def agent_positions(self) -> IntArray:
        """(n_agents, 2) x, y per agent, read-only view (agent index order)."""
        return _read_only(self.agent_pos)

    @property
    def cow_positions(self) -> IntArray:
        """(n_cows, 2) x, y per cow id (removed cows keep their last cell), read-only."""
        return _read_only(self.cow_pos)

    @property
    def cows_alive(self) -> npt.NDArray[np.bool_]:
        return _read_only(self.cow_alive)

    @property
    def n_cows(self) -> int:
        return len(self.cow_ids)

    def inner_board(self) -> npt.NDArray[np.uint8]:
        """The unpadded ``[x, y]`` code grid (a read-only view)."""
        p = self._pad
        view = self.board[p : p + self.width, p : p + self.height]
        view.flags.writeable = False
        return view

    def agent_index(self, agent: int | str) -> int:
        if isinstance(agent, int):
            if not 0 <= agent < len(self.agents):
                raise KeyError(agent)
            return agent
        for info in self.agents:
            if info.username == agent:
                return info.index
        raise KeyError(agent)

    def cows_in_corrals(self) -> tuple[int, int]:
        """Live cows standing in each corral now."""
        live = self.cow_pos[self.cow_alive]
        cid = self.corral_id[live[:, 0], live[:, 1]]
        counts = np.bincount(cid[cid >= 0], minlength=2)
        return (int(counts[0]), int(counts[1]))

    def herded(self) -> tuple[float, float]:
        """Fraction of the initial cows herded per corral, the experiments' "% of cows".

        massim2011: cows standing in the corral now; protocol2008: cows removed so far.
        """
        n = max(1, self.n_cows)
        if self.config.scoring is ScoringProfile.PROTOCOL2008:
            got = self.removed_total
        elif self._in_corrals is not None and self._in_corrals[0] == self._step:
            got = self._in_corrals[1]
        else:
            got = self.cows_in_corrals()
        return (got[0] / n, got[1] / n)

    # --- protocol-facing ----------------------------------------------------------------

    def sim_start_for(self, agent: int | str, sim_id: str = "0", timestamp: int = 0) -> SimStart:
        info = self.agents[self.agent_index(agent)]
        cfg = self.config
        rect = cfg.corrals[info.team]
        others = [t.name for i, t in enumerate(cfg.teams) if i != info.team]
        return SimStart(
            sim_id=sim_id,
            opponent=others[0] if others else "",
            steps=cfg.steps,
            gsizex=cfg.width,
            gsizey=cfg.height,
            corralx0=rect.x0,
            corralx1=rect.x1,
            corraly0=rect.y0,
            corraly1=rect.y1,
            line_of_sight=cfg.line_of_sight,
            timestamp=timestamp,
        )

    def _fog_mask(self) -> npt.NDArray[np.bool_] | None:
        """This step's distortion draws, one full sight square per agent, drawn once."""
        if self.config.p_distort <= 0.0:
            return None
        if self._fog_step != self._step:
            los = self.config.line_of_sight
            draws = self._fog_rng.random((len(self.agents), los, los))
            self._fog = draws < self.config.p_distort
            self._fog_step = self._step
        return self._fog

    def perception(self, agent: int | str, deadline: int = 0) -> Perception:
        """What ``agent`` perceives at the current step (same result however often asked)."""
        i = self.agent_index(agent)
        fog = self._fog_mask()
        team = int(self.agent_team[i])
        x, y = int(self.agent_pos[i, 0]), int(self.agent_pos[i, 1])
        return self._viewer.build(
            self.board,
            self.cow_at,
            self.cow_ids,
            team,
            x,
            y,
            step=self._step,
            deadline=deadline,
            score=self._scores[team],
            fog=None if fog is None else fog[i],
        )

    def perceptions(self, deadline: int = 0) -> tuple[Perception, ...]:
        """One perception per agent (in agent index order) for the current step."""
        return tuple(self.perception(i, deadline) for i in range(len(self.agents)))

    # --- the step -----------------------------------------------------------------------

    def step(self, actions: Actions) -> StepReport:
        """Play one step with the agents' actions (missing or None = skip)."""
        if self.finished:
            raise RuntimeError(f"the simulation is over ({self.config.steps} steps)")
        acts = self._action_indices(actions)
        outcomes = self._move_agents(acts)
        moved = self._move_cows()
        removed = self._count_score()
        report = StepReport(
            self._step,
            tuple([_OUTCOMES[o] for o in outcomes.tolist()]),
            moved,
            removed,
            self.scores,
        )
        self._step += 1
        return report

    def _action_indices(self, actions: Actions) -> IntArray:
        n = len(self.agents)
        out = np.zeros(n, dtype=np.intp)
        items: list[tuple[int | str, Direction | None]]
        if isinstance(actions, Mapping):
            items = list(actions.items())
        else:
            if len(actions) > n:
                raise ValueError(f"{len(actions)} actions for {n} agents")
            items = list(enumerate(actions))
        for i, d in items:
            if d is not None:
                out[self.agent_index(i)] = _DIR_INDEX[d]
        return out

    def _flat(self, pos: IntArray) -> IntArray:
        """Flat indices on the padded board of grid cells (n, 2)."""
        p, h = self._pad, self.board.shape[1]
        return (pos[:, 0] + p) * h + (pos[:, 1] + p)

    def _ranks(self, n: int) -> IntArray:
        """A random processing order: rank of each of ``n`` movers."""
        return self._rng.permutation(n).astype(np.intp)

    def agent_targets(self, acts: IntArray, failed: npt.NDArray[np.bool_]) -> IntArray:
        """Flat target cell per agent (-1: stays) for these action indices and failures."""
        return rules.agent_targets(
            self.board.ravel(), self._flat(self.agent_pos), acts, failed, self._step_flat
        )

    def _move_agents(self, acts: IntArray) -> npt.NDArray[np.int8]:
        n = len(acts)
        fail = self._rng.random(n) < self.config.p_fail
        outcomes = np.zeros(n, dtype=np.int8)
        wants = acts != 0
        outcomes[wants & fail] = AgentOutcome.FAILED
        outcomes[wants & ~fail] = AgentOutcome.BLOCKED
        targets = self.agent_targets(acts, fail)
        cand = (targets >= 0).nonzero()[0]
        if len(cand) == 0:
            return outcomes
        keys = targets[cand]
        if len(set(keys.tolist())) < len(keys):  # a contested cell: a random agent gets it
            cand = cand[rules.first_claims(keys, self._ranks(len(keys)))]
        p = self._pad
        wold = self.agent_pos[cand]
        wnew = wold + DIRECTION_OFFSETS[acts[cand]]
        bits = self._agent_bits[cand]
        self.board[wold[:, 0] + p, wold[:, 1] + p] &= ~bits
        self.board[wnew[:, 0] + p, wnew[:, 1] + p] |= bits
        self.agent_pos[cand] = wnew
        outcomes[cand] = AgentOutcome.MOVED
        return outcomes

    def due_cows(self) -> IntArray:
        """Indices of the live cows that move in the step about to be played."""
        cfg = self.config
        phase = rules.phase_of_world_step(self._step, cfg.cow_period, cfg.rules)
        return (self.cow_alive & (self.cow_phase == phase)).nonzero()[0]

    def hidden_cows(self, cows: IntArray) -> npt.NDArray[np.bool_]:
        """Which of ``cows`` the board does not show (a twin left their shared cell)."""
        pos = self.cow_pos[cows]
        return self.cow_at[pos[:, 0], pos[:, 1]] != cows

    def _wanted_moves(self, cows: IntArray) -> tuple[IntArray, IntArray]:
        """The cells of ``cows`` and the move each prefers (its weighted vector's sector)."""
        pos = self.cow_pos[cows]
        vectors = self._sight.vectors(pos[:, 0], pos[:, 1])
        return pos, direction_indices(vectors, self.config.rules.sector_rule)

    def cow_claim_table(self, cows: IntArray) -> FloatArray:
        """(n, 9) probabilities of the move each of ``cows`` tries, from the current board."""
        pos, wanted = self._wanted_moves(cows)
        return rules.cow_claims(
            self.board.ravel(), self._flat(pos), wanted, self._step_flat, self.config.rules
        )

    def _sample_cow_moves(self, cows: IntArray) -> IntArray:
        """The move each of ``cows`` tries: ``rules.sample_claims`` of
        :meth:`cow_claim_table`, drawn the same way without the certain rows' table."""
        pos, wanted = self._wanted_moves(cows)
        return rules.sample_cow_moves(
            self.board.ravel(),
            self._flat(pos),
            wanted,
            self._step_flat,
            self.config.rules,
            self._rng,
        )

    def _move_cows(self) -> int:
        due = self.due_cows()
        if len(due) == 0:
            return 0
        d = self._sample_cow_moves(due)
        rank = self._ranks(len(due))
        if self.hidden_cows(due).any():
            return self._move_cows_one_by_one(due, d, rank)
        # Every due cow stands on its own marked cell and every claimed cell was free when
        # the cows decided, so the only conflict left is two cows claiming one cell: the
        # first in the order gets it, and no mark but the movers' changes.
        movers = (d != 0).nonzero()[0]
        new = self.cow_pos[due[movers]] + DIRECTION_OFFSETS[d[movers]]
        win = rules.first_claims(self._flat(new), rank[movers])
        cows, new = due[movers[win]], new[win]
        self._lift_cows(cows)
        self._place_cows(cows, new)
        return len(cows)

    def _move_cows_one_by_one(self, due: IntArray, d: IntArray, rank: IntArray) -> int:
        """The server's move loop, cow by cow (only needed while some due cow is hidden)."""
        p, moved = self._pad, 0
        for i in np.argsort(rank).tolist():
            cow, (x, y) = int(due[i]), self.cow_pos[due[i]].tolist()
            dx, dy = DIRECTION_OFFSETS[d[i]].tolist()
            nx, ny = x + dx, y + dy
            if (dx or dy) and not self.board[nx + p, ny + p] & B.BLOCKING:
                moved += 1
            else:
                nx, ny = x, y
            # The server clears the mark of the cell left and marks the cell stood on.
            self.board[x + p, y + p] &= np.uint8(~B.COW & 0xFF)
            self.cow_at[x, y] = -1
            self.board[nx + p, ny + p] |= B.COW
            self.cow_at[nx, ny] = cow
            self.cow_pos[cow] = (nx, ny)
        return moved

    def _lift_cows(self, cows: IntArray) -> None:
        """Clear the marks of the cells these cows stand on (a hidden twin stays hidden)."""
        p = self._pad
        old = self.cow_pos[cows]
        shown = self.cow_at[old[:, 0], old[:, 1]] == cows
        old = old[shown]
        self.board[old[:, 0] + p, old[:, 1] + p] &= np.uint8(~B.COW & 0xFF)
        self.cow_at[old[:, 0], old[:, 1]] = -1

    def _place_cows(self, cows: IntArray, new: IntArray) -> None:
        p = self._pad
        self.board[new[:, 0] + p, new[:, 1] + p] |= B.COW
        self.cow_at[new[:, 0], new[:, 1]] = cows
        self.cow_pos[cows] = new

    def _count_score(self) -> tuple[int, int]:
        if self.config.scoring is ScoringProfile.MASSIM2011:
            in_corrals = self.cows_in_corrals()
            self._in_corrals = (self._step + 1, in_corrals)  # valid once the step is played
            self._scores = list(in_corrals)
            return (0, 0)
        live = np.flatnonzero(self.cow_alive)
        cid = self.corral_id[self.cow_pos[live, 0], self.cow_pos[live, 1]]
        caught = live[cid >= 0]
        if len(caught) == 0:
            return (0, 0)
        counts = np.bincount(cid[cid >= 0], minlength=2)
        self._lift_cows(caught)
        self.cow_alive[caught] = False
        removed = (int(counts[0]), int(counts[1]))
        for t in (0, 1):
            self._removed_total[t] += removed[t]
            self._scores[t] += removed[t]
        return removed


def _read_only(arr: npt.NDArray[Any]) -> npt.NDArray[Any]:
    view = arr.view()
    view.flags.writeable = False
    return view


__all__ = ["AgentInfo", "AgentOutcome", "StepReport", "World", "simulation_rng"]
