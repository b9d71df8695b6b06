"""G worlds of one shape stepped at once: the simulator core as arrays with the game first.

A :class:`WorldBatch` holds G games of the same shape (grid, team sizes, number of cows,
padding, rules, scoring, cow period, line of sight, cow weights, length), each with its
own map (obstacles, corrals, cows, starts), its own ``p_fail`` and ``p_distort`` and its
own generator, and plays one step of all of them with one set of numpy operations per part
of the step::

    batch = WorldBatch([(cfg, simulation_rng(cfg)) for cfg in configs])
    while not batch.finished:
        seen = batch.observe()                    # arrays (G, N, ...) for the step
        report = batch.step(choose(seen))         # (G, N) direction indices

**One flat board.** The games' padded boards ``(G, W + 2p, H + 2p)`` are one C-ordered
array; stacked along x they form one tall padded board, so a cell's flat index is its
game's offset plus its index in its own board, and the padding keeps every neighbour look-up
and every cow's sight square inside its game. The rules of :mod:`fake_massim.rules` take
flat indices, so agent targets, cow claims, contested cells and board marks are computed
for all games at once; the cow model's :class:`~herdteam.cowmodel.BoardSight` reads the
tall board directly.

**Draws per game.** Each game keeps its own two streams (dynamics and fog, spawned from its
generator as a lone :class:`~fake_massim.core.World` does) and draws, in a fixed order, what
a lone game draws: its ``p_fail`` draws; a permutation of its moving agents if one of its
cells is contested; its blocked cows' draws; a permutation of its due cows; its fog block
when first observed. A game draws nothing for another game, so its trajectory does not
depend on G or on which games share its batch. Only a game where a due cow is hidden (its
twin left their shared cell) runs the server's cow-by-cow loop, for that game alone. The
draws are those a :class:`~fake_massim.core.World` made before it became the batch of one,
in the same order, so its trajectories did not change.

The step's order and rules are those of :mod:`fake_massim.core` (module docstring there).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from enum import Enum, IntEnum

import numpy as np
import numpy.typing as npt

from fake_massim import board as B
from fake_massim import rules
from fake_massim.config import ScoringProfile, WorldConfig
from fake_massim.perceive import BatchObservation, BatchViewer, PerceptionBuilder
from herdteam.cowmodel import (
    DIRECTION_OFFSETS,
    BoardSight,
    CowWeights,
    direction_indices,
    weight_tables,
)
from herdteam.errors import ConfigError
from herdteam.protocol.messages import ALL_DIRECTIONS, Perception

IntArray = npt.NDArray[np.intp]
BoolArray = npt.NDArray[np.bool_]
FloatArray = npt.NDArray[np.float64]
CountArray = npt.NDArray[np.int64]
_NOT_COW = np.uint8(~B.COW & 0xFF)


class AgentOutcome(IntEnum):
    SKIPPED = 0  # asked to skip (or no answer)
    MOVED = 1
    FAILED = 2  # the random action failure turned the move into a skip
    BLOCKED = 3  # target off-grid, occupied at the start, or lost to another agent


# The outcome before the moves, by 2 * (asked to move) + (failed): blocked until it moves.
_OUTCOME_CODES = np.array(
    [AgentOutcome.SKIPPED, AgentOutcome.SKIPPED, AgentOutcome.BLOCKED, AgentOutcome.FAILED],
    dtype=np.int8,
)


@dataclass(frozen=True, slots=True, eq=False)
class BatchStepReport:
    step: int  # the step just played
    outcomes: npt.NDArray[np.int8]  # (G, N) AgentOutcome values
    cows_moved: CountArray  # (G,)
    removed: CountArray  # (G, 2) cows removed into each corral this step (protocol2008)
    scores: CountArray  # (G, 2)


def world_pad(config: WorldConfig) -> int:
    """Off-grid margin of a world's padded board (room for the cow sight square)."""
    return max(B.DEFAULT_PAD, config.weights.radius, 1)


def batch_shape(cfg: WorldConfig) -> dict[str, object]:
    """What must be equal across the games of a batch (everything else is map content)."""
    return {
        "width": cfg.width,
        "height": cfg.height,
        "agents per team": tuple(t.size for t in cfg.teams),
        "cows": len(cfg.cows),
        "pad": world_pad(cfg),
        "rules": cfg.rules,
        "scoring": cfg.scoring,
        "cow_period": cfg.cow_period,
        "line_of_sight": cfg.line_of_sight,
        "weights": cfg.weights,
        "steps": cfg.steps,
    }


def _shown(value: object) -> str:
    return repr(value.value) if isinstance(value, Enum) else repr(value)


def check_same_shape(configs: Sequence[WorldConfig]) -> None:
    """ConfigError (one line) unless every config has the first one's shape."""
    if not configs:
        raise ConfigError("world batch: needs at least one game")
    first = batch_shape(configs[0])
    for i, cfg in enumerate(configs[1:], start=1):
        for key, value in batch_shape(cfg).items():
            if value != first[key]:
                raise ConfigError(
                    f"world batch: game {i} ({cfg.name}) has {key} {_shown(value)}, game 0 "
                    f"({configs[0].name}) {_shown(first[key])}: a batch's worlds share one shape"
                )


class WorldBatch:
    """Mutable state of G simulations of one shape, arrays with the game first."""

    def __init__(self, games: Sequence[tuple[WorldConfig, np.random.Generator]]) -> None:
        configs = tuple(cfg for cfg, _ in games)
        check_same_shape(configs)
        cfg = configs[0]
        self.configs = configs
        self.n_games, self.n_agents, self.n_cows = len(configs), cfg.n_agents, len(cfg.cows)
        self.width, self.height, self.pad = cfg.width, cfg.height, world_pad(cfg)
        self.cow_ids = tuple(str(i) for i in range(self.n_cows))
        # Two streams per game: building perceptions (fog) must not change the dynamics.
        streams = [rng.spawn(2) for _, rng in games]
        self._rngs = [dyn for dyn, _ in streams]
        self._fog_rngs = [fog for _, fog in streams]
        self._p_fail = np.array([c.p_fail for c in configs], dtype=np.float64)
        self._p_distort = np.array([c.p_distort for c in configs], dtype=np.float64)
        self.agent_team = np.array(
            [t for t, team in enumerate(cfg.teams) for _ in team.accounts], dtype=np.intp
        )
        self._agent_bits = np.array([B.AGENT_BITS[t] for t in self.agent_team], dtype=np.uint8)
        self._step = 0
        self._init_boards()
        self._init_agents()
        self._init_cows()
        self._init_views()
        self._sight = _board_sight(self.boards, self.pad, cfg.weights)
        self.flat_steps = rules.flat_steps(self.boards.shape[2])
        self._scores = np.zeros((self.n_games, 2), dtype=np.int64)
        self._removed_total = np.zeros((self.n_games, 2), dtype=np.int64)
        self._viewer = PerceptionBuilder(cfg, self.pad)
        self._batch_viewer = BatchViewer(cfg, self.pad)
        self._fogged = (self._p_distort > 0.0).tolist()
        self._fog_step = -1
        self._fog: BoolArray | None = None
        self._fail_draws = np.zeros((self.n_games, self.n_agents))
        # cows_in_corrals() as counted after step k (asked again for herded())
        self._in_corrals: tuple[int, CountArray] | None = None

    # --- construction -----------------------------------------------------------------

    def _init_boards(self) -> None:
        w, h, p = self.width, self.height, self.pad
        self.boards = np.empty((self.n_games, w + 2 * p, h + 2 * p), dtype=np.uint8)
        self.corral_id = np.full((self.n_games, w, h), -1, dtype=np.int8)
        for g, cfg in enumerate(self.configs):
            self.boards[g] = B.empty_board(w, h, p)
            inner = self.boards[g, p : p + w, p : p + h]
            for t, rect in enumerate(cfg.corrals):
                inner[rect.x0 : rect.x1 + 1, rect.y0 : rect.y1 + 1] |= B.CORRAL_BITS[t]
                self.corral_id[g, rect.x0 : rect.x1 + 1, rect.y0 : rect.y1 + 1] = t
            for x, y in cfg.obstacles:
                inner[x, y] |= B.OBSTACLE
        self.flat_board = self.boards.reshape(-1)  # a view
        cells = self.boards.shape[1] * self.boards.shape[2]
        self.offsets = np.arange(self.n_games, dtype=np.intp) * cells
        self._games = np.arange(self.n_games, dtype=np.intp)[:, None]  # (G, 1)

    def _init_agents(self) -> None:
        p = self.pad
        self.agent_pos = np.zeros((self.n_games, self.n_agents, 2), dtype=np.intp)
        for g, cfg in enumerate(self.configs):
            starts = [c for team in cfg.teams for c in team.starts]
            self.agent_pos[g] = np.array(starts, dtype=np.intp).reshape(-1, 2)
            for (x, y), bit in zip(starts, self._agent_bits.tolist(), strict=True):
                self.boards[g, x + p, y + p] |= bit

    def _init_cows(self) -> None:
        p, n = self.pad, self.n_cows
        shape = (self.n_games, n)
        self.cow_pos = np.zeros((*shape, 2), dtype=np.intp)
        self.cow_alive = np.ones(shape, dtype=np.bool_)
        self.cow_phase = np.zeros(shape, dtype=np.intp)
        self.cow_at = np.full((self.n_games, self.width, self.height), -1, dtype=np.int32)
        for g, cfg in enumerate(self.configs):
            self.cow_pos[g] = np.array(cfg.cows, dtype=np.intp).reshape(-1, 2)
            self.cow_phase[g] = rules.draw_cow_phases(self._rngs[g], n, cfg.cow_period, cfg.rules)
            # One cow mark per cell (the server's board[x][y].cow): a start cell shared by
            # two cows shows the later one; the other is hidden.
            for i, (x, y) in enumerate(cfg.cows):
                self.cow_at[g, x, y] = i
                self.boards[g, x + p, y + p] |= B.COW

    def _init_views(self) -> None:
        """Per-game and flat views of the state (changed in place, never rebound)."""
        self._board_views = list(self.boards)
        self._cow_at_views = list(self.cow_at)
        self._agent_pos_flat = self.agent_pos.reshape(-1, 2)
        self._agent_bits_flat = np.tile(self._agent_bits, self.n_games)
        self._cow_pos_flat = self.cow_pos.reshape(-1, 2)
        self._cow_at_flat = self.cow_at.reshape(-1)
        self._corral_flat = self.corral_id.reshape(-1)
        self._grid_offsets = self._games * (self.width * self.height)  # (G, 1)
        self._grid_steps = DIRECTION_OFFSETS[:, 0] * self.height + DIRECTION_OFFSETS[:, 1]
        self._team_keys = self._games * 2  # (G, 1)

    def restore(
        self,
        step: int,
        agent_pos: npt.ArrayLike,
        cow_pos: npt.ArrayLike,
        cow_shown: npt.ArrayLike,
        cow_phase: npt.ArrayLike | None = None,
    ) -> None:
        """Put recorded states ((G, ...) arrays) into the batch: positions, which cows the
        boards show. Scores are recounted; removed cows (protocol2008) are not restored."""
        p, w, h = self.pad, self.width, self.height
        agents = np.array(agent_pos, dtype=np.intp).reshape(self.agent_pos.shape)
        cows = np.array(cow_pos, dtype=np.intp).reshape(self.cow_pos.shape)
        shown = np.asarray(cow_shown, dtype=np.bool_).reshape(self.cow_alive.shape)
        inner = self.boards[:, p : p + w, p : p + h]
        inner &= np.uint8(~(B.ANY_AGENT | B.COW) & 0xFF)
        games = np.broadcast_to(self._games, agents.shape[:2])
        bits = np.broadcast_to(self._agent_bits, agents.shape[:2])
        np.bitwise_or.at(inner, (games, agents[..., 0], agents[..., 1]), bits)
        self.cow_at[:] = -1
        g, c = np.nonzero(shown)
        inner[g, cows[g, c, 0], cows[g, c, 1]] |= B.COW
        self.cow_at[g, cows[g, c, 0], cows[g, c, 1]] = c
        self.agent_pos[:] = agents
        self.cow_pos[:] = cows
        self.cow_alive[:] = True
        if cow_phase is not None:
            self.cow_phase[:] = np.asarray(cow_phase, dtype=np.intp).reshape(shown.shape)
        self._step = step
        self._in_corrals = None
        if self.configs[0].scoring is ScoringProfile.MASSIM2011:
            self._scores[:] = self.cows_in_corrals()

    # --- read-only views --------------------------------------------------------------

    @property
    def step_index(self) -> int:
        """The step about to be played (0-based); equals the number of steps played."""
        return self._step

    @property
    def finished(self) -> bool:
        return self._step >= self.configs[0].steps

    @property
    def scores(self) -> CountArray:
        """(G, 2) scores now, read-only."""
        return _read_only(self._scores)

    @property
    def removed_total(self) -> CountArray:
        """(G, 2) cows removed into each corral so far (protocol2008), read-only."""
        return _read_only(self._removed_total)

    def flat_cells(self, games: IntArray, pos: IntArray) -> IntArray:
        """Flat indices on the batch's board of grid cells ``pos`` (..., 2) of ``games``."""
        p, rows = self.pad, self.boards.shape[2]
        out: IntArray = self.offsets[games] + (pos[..., 0] + p) * rows + (pos[..., 1] + p)
        return out

    def grid_cells(self, games: IntArray, pos: IntArray) -> IntArray:
        """Flat indices into the (G, W, H) grids (``cow_at``, ``corral_id``) of cells."""
        out: IntArray = (games * self.width + pos[..., 0]) * self.height + pos[..., 1]
        return out

    def _corral_of_cows(self) -> npt.NDArray[np.int8]:
        """(G, C) the corral each cow stands in (-1: none), removed cows included."""
        h = self.height
        cells = self._grid_offsets + self.cow_pos[..., 0] * h + self.cow_pos[..., 1]
        return self._corral_flat[cells]

    def cows_in_corrals(self) -> CountArray:
        """(G, 2) live cows standing in each corral now."""
        cid = self._corral_of_cows()
        inside = self.cow_alive & (cid >= 0)
        keys = (self._team_keys + cid)[inside]
        return np.bincount(keys, minlength=2 * self.n_games).reshape(-1, 2).astype(np.int64)

    def herded(self) -> FloatArray:
        """(G, 2) fraction of the initial cows herded per corral (``World.herded``)."""
        n = max(1, self.n_cows)
        if self.configs[0].scoring is ScoringProfile.PROTOCOL2008:
            got = self._removed_total
        elif self._in_corrals is not None and self._in_corrals[0] == self._step:
            got = self._in_corrals[1]
        else:
            got = self.cows_in_corrals()
        out: FloatArray = got / n
        return out

    def due_mask(self) -> BoolArray:
        """(G, C): the live cows that move in the step about to be played."""
        cfg = self.configs[0]
        phase = rules.phase_of_world_step(self._step, cfg.cow_period, cfg.rules)
        out: BoolArray = self.cow_alive & (self.cow_phase == phase)
        return out

    def hidden(self, games: IntArray, cows: IntArray) -> BoolArray:
        """Which of the cows (``games``, ``cows``) the boards do not show."""
        pos = self.cow_pos[games, cows]
        out: BoolArray = self._cow_at_flat[self.grid_cells(games, pos)] != cows
        return out

    def _wanted(self, games: IntArray, pos: IntArray) -> IntArray:
        """The move each cow at ``pos`` of ``games`` prefers (its weighted vector's sector)."""
        xs = games * self.boards.shape[1] + pos[:, 0]  # rows of the tall board
        vectors = self._sight.vectors(xs, pos[:, 1])
        return direction_indices(vectors, self.configs[0].rules.sector_rule)

    def cow_claim_table(self, games: IntArray, cows: IntArray) -> FloatArray:
        """(n, 9) probabilities of the move each cow tries, from the current boards."""
        pos = self.cow_pos[games, cows]
        base = self.flat_cells(games, pos)
        wanted = self._wanted(games, pos)
        profile = self.configs[0].rules
        return rules.cow_claims(self.flat_board, base, wanted, self.flat_steps, profile)

    def agent_targets(self, acts: IntArray, failed: BoolArray) -> IntArray:
        """(G, N) flat target cell per agent (-1: stays) for these actions and failures."""
        base = self.flat_cells(self._games, self.agent_pos)
        flat = rules.agent_targets(
            self.flat_board, base.ravel(), acts.ravel(), failed.ravel(), self.flat_steps
        )
        return flat.reshape(acts.shape)

    # --- observations -------------------------------------------------------------------

    def fog(self) -> BoolArray | None:
        """(G, N, L, L) this step's distorted cells of every agent's sight square, drawn
        once per step from each fogged game's fog stream; None without fog anywhere."""
        if self._fog_step == self._step or not any(self._fogged):
            return self._fog
        los = self.configs[0].line_of_sight
        fog = np.zeros((self.n_games, self.n_agents, los, los), dtype=np.bool_)
        for g, fogged in enumerate(self._fogged):
            if fogged:
                draws = self._fog_rngs[g].random((self.n_agents, los, los))
                fog[g] = draws < self._p_distort[g]
        self._fog, self._fog_step = fog, self._step
        return fog

    def perception(self, game: int, agent: int, deadline: int = 0) -> Perception:
        """What ``agent`` of ``game`` perceives at the current step."""
        fog = self.fog() if self._fogged[game] else None
        team = int(self.agent_team[agent])
        x, y = self.agent_pos[game, agent].tolist()
        return self._viewer.build(
            self._board_views[game],
            self._cow_at_views[game],
            self.cow_ids,
            team,
            x,
            y,
            step=self._step,
            deadline=deadline,
            score=int(self._scores[game, team]),
            fog=None if fog is None else fog[game, agent],
        )

    def observe(self) -> BatchObservation:
        """What every agent perceives at the current step, as arrays (same fog draws as
        :meth:`perception`)."""
        return self._batch_viewer.observe(
            self.boards,
            self.cow_at,
            self.cow_pos,
            self.cow_alive,
            self.agent_pos,
            self.fog(),
            step=self._step,
            scores=self._scores,
        )

    # --- the step -----------------------------------------------------------------------

    def step(self, actions: npt.ArrayLike) -> BatchStepReport:
        """Play one step of every game: ``actions`` (G, N) indices into ALL_DIRECTIONS."""
        if self.finished:
            raise RuntimeError(f"the simulation is over ({self.configs[0].steps} steps)")
        acts = np.asarray(actions)
        if acts.shape != (self.n_games, self.n_agents) or acts.dtype.kind not in "iu":
            raise ValueError(
                f"actions: need a ({self.n_games}, {self.n_agents}) integer array, "
                f"got {acts.dtype} {acts.shape}"
            )
        if acts.size and (acts.min() < 0 or acts.max() >= len(ALL_DIRECTIONS)):
            raise ValueError(f"actions: direction indices must be in 0..{len(ALL_DIRECTIONS) - 1}")
        outcomes = self._move_agents(acts.astype(np.intp))
        moved = self._move_cows()
        removed = self._count_score()
        report = BatchStepReport(self._step, outcomes, moved, removed, self._scores.copy())
        self._step += 1
        return report

    def _move_agents(self, acts: IntArray) -> npt.NDArray[np.int8]:
        fail = rules.draw_failures(self._rngs, self._p_fail, self._fail_draws)
        outcomes = _OUTCOME_CODES.take((acts != 0) * 2 + fail)
        base = self.flat_cells(self._games, self.agent_pos).ravel()
        flat_acts = acts.ravel()
        targets = rules.agent_targets(
            self.flat_board, base, flat_acts, fail.ravel(), self.flat_steps
        )
        cand = (targets >= 0).nonzero()[0]
        if len(cand) == 0:
            return outcomes
        cand = cand[rules.agent_winners(targets[cand], self._rngs, cand // self.n_agents)]
        bits = self._agent_bits_flat[cand]
        self.flat_board[base[cand]] &= ~bits
        self.flat_board[targets[cand]] |= bits
        self._agent_pos_flat[cand] += DIRECTION_OFFSETS[flat_acts[cand]]
        outcomes.reshape(-1)[cand] = AgentOutcome.MOVED
        return outcomes

    def _move_cows(self) -> CountArray:
        moved = np.zeros(self.n_games, dtype=np.int64)
        due = self.due_mask().ravel().nonzero()[0]  # game * C + cow: grouped by game
        if len(due) == 0:
            return moved
        games = due // self.n_cows
        cows = due - games * self.n_cows
        pos = self._cow_pos_flat[due]
        base = self.flat_cells(games, pos)
        profile = self.configs[0].rules
        wanted = self._wanted(games, pos)
        d = rules.sample_cow_moves(
            self.flat_board, base, wanted, self.flat_steps, profile, self._rngs, games
        )
        rank = rules.draw_ranks(self._rngs, games, len(cows))
        cells = self.grid_cells(games, pos)
        hidden = self._cow_at_flat[cells] != cows
        fast = d != 0
        if hidden.any():
            slow = np.zeros(self.n_games, dtype=np.bool_)
            slow[games[hidden]] = True
            fast &= ~slow[games]
            for g in np.flatnonzero(slow).tolist():
                rows = (games == g).nonzero()[0]
                moved[g] = self._move_cows_one_by_one(g, cows[rows], d[rows], rank[rows])
        # Every due cow of the other games stands on its own marked cell and every claimed
        # cell was free when the cows decided, so the only conflict left is two cows
        # claiming one cell: the first in its game's order gets it; only the movers' marks
        # change.
        rows = fast.nonzero()[0]
        if len(rows):
            targets = base[rows] + self.flat_steps[d[rows]]
            win = rules.first_claims(targets, rank[rows])
            rows, targets = rows[win], targets[win]
            self.flat_board[base[rows]] &= _NOT_COW
            self._cow_at_flat[cells[rows]] = -1
            self.flat_board[targets] |= B.COW
            self._cow_at_flat[cells[rows] + self._grid_steps[d[rows]]] = cows[rows]
            self._cow_pos_flat[due[rows]] = pos[rows] + DIRECTION_OFFSETS[d[rows]]
            moved += np.bincount(games[rows], minlength=self.n_games)
        return moved

    def _move_cows_one_by_one(self, g: int, due: IntArray, d: IntArray, rank: IntArray) -> int:
        """The server's move loop, cow by cow (only for a game where a due cow is hidden)."""
        p, moved = self.pad, 0
        board, cow_at, cow_pos = self.boards[g], self.cow_at[g], self.cow_pos[g]
        for i in np.argsort(rank).tolist():
            cow, (x, y) = int(due[i]), cow_pos[due[i]].tolist()
            dx, dy = DIRECTION_OFFSETS[d[i]].tolist()
            nx, ny = x + dx, y + dy
            if (dx or dy) and not board[nx + p, ny + p] & B.BLOCKING:
                moved += 1
            else:
                nx, ny = x, y
            # The server clears the mark of the cell left and marks the cell stood on.
            board[x + p, y + p] &= _NOT_COW
            cow_at[x, y] = -1
            board[nx + p, ny + p] |= B.COW
            cow_at[nx, ny] = cow
            cow_pos[cow] = (nx, ny)
        return moved

    def _lift_cows(self, games: IntArray, cows: IntArray) -> None:
        """Clear the marks of the cells these cows stand on (a hidden twin stays hidden)."""
        old = self.cow_pos[games, cows]
        cells = self.grid_cells(games, old)
        shown = self._cow_at_flat[cells] == cows
        games, old = games[shown], old[shown]
        self.flat_board[self.flat_cells(games, old)] &= _NOT_COW
        self._cow_at_flat[cells[shown]] = -1

    def _count_score(self) -> CountArray:
        removed = np.zeros((self.n_games, 2), dtype=np.int64)
        if self.configs[0].scoring is ScoringProfile.MASSIM2011:
            in_corrals = self.cows_in_corrals()
            self._in_corrals = (self._step + 1, in_corrals)  # valid once the step is played
            self._scores[:] = in_corrals
            return removed
        caught = self.cow_alive & (self._corral_of_cows() >= 0)
        games, cows = caught.nonzero()
        if len(cows) == 0:
            return removed
        removed = self.cows_in_corrals()
        self._lift_cows(games, cows)
        self.cow_alive[games, cows] = False
        self._removed_total += removed
        self._scores += removed
        return removed


def _board_sight(boards: npt.NDArray[np.uint8], pad: int, weights: CowWeights) -> BoardSight:
    """The cows' sight on the games' boards stacked along x (a view: one tall board)."""
    far, near = weight_tables(
        weights,
        size=B.N_CODES,
        agent_bits=B.ANY_AGENT,
        cow_bits=B.COW,
        obstacle_bits=B.OBSTACLE,
        offgrid_bits=B.OFFGRID,
    )
    return BoardSight(boards.reshape(-1, boards.shape[2]), pad, weights, far, near)


def _read_only(arr: npt.NDArray[np.int64]) -> npt.NDArray[np.int64]:
    view = arr.view()
    view.flags.writeable = False
    return view


__all__ = [
    "AgentOutcome",
    "BatchObservation",
    "BatchStepReport",
    "WorldBatch",
    "check_same_shape",
    "world_pad",
]
