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

A :class:`World` is the single-game view of a :class:`~fake_massim.batch.WorldBatch` of
one game: the batch holds the state and plays the step (one implementation for one game
and for G games at once); the world's arrays are views of the batch's game 0.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from fake_massim.batch import AgentOutcome, WorldBatch
from fake_massim.config import WorldConfig
from herdteam.protocol.messages import ALL_DIRECTIONS, Direction, Perception, SimStart

IntArray = npt.NDArray[np.intp]
FloatArray = npt.NDArray[np.float64]
_DIR_INDEX: dict[Direction, int] = {d: i for i, d in enumerate(ALL_DIRECTIONS)}
Actions = Sequence[Direction | None] | Mapping[int, Direction] | Mapping[str, Direction]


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
        self.batch = WorldBatch([(config, rng)])
        b = self.batch
        self.width, self.height = config.width, config.height
        self.agents = tuple(self._agent_infos())
        self.cow_ids = b.cow_ids
        # Views of the batch's game 0 (the batch changes them in place).
        self.board = b.boards[0]
        self.corral_id = b.corral_id[0]
        self.cow_at = b.cow_at[0]
        self.agent_pos = b.agent_pos[0]
        self.agent_team = b.agent_team
        self.cow_pos = b.cow_pos[0]
        self.cow_alive = b.cow_alive[0]
        self.cow_phase = b.cow_phase[0]
        #: Flat-index step of each direction on the padded board.
        self.flat_steps = b.flat_steps
        self._game0 = np.zeros(1, dtype=np.intp)

    def _agent_infos(self) -> list[AgentInfo]:
        infos: list[AgentInfo] = []
        for t, team in enumerate(self.config.teams):
            for k, acc in enumerate(team.accounts):
                infos.append(AgentInfo(len(infos), t, team.name, acc.username, k))
        return infos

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
        phase = None if cow_phase is None else np.asarray(cow_phase)[None]
        self.batch.restore(
            step,
            np.asarray(agent_pos)[None],
            np.asarray(cow_pos)[None],
            np.asarray(cow_shown)[None],
            phase,
        )

    # --- read-only views --------------------------------------------------------------

    @property
    def step_index(self) -> int:
        """The step about to be played (0-based); equals the number of steps played."""
        return self.batch.step_index

    @property
    def finished(self) -> bool:
        return self.batch.finished

    @property
    def scores(self) -> tuple[int, int]:
        s = self.batch.scores[0].tolist()
        return (s[0], s[1])

    @property
    def removed_total(self) -> tuple[int, int]:
        r = self.batch.removed_total[0].tolist()
        return (r[0], r[1])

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
        p = self.batch.pad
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
        c = self.batch.cows_in_corrals()[0].tolist()
        return (c[0], c[1])

    def herded(self) -> tuple[float, float]:
        """Fraction of the initial cows herded per corral, the experiments' "% of cows".

        massim2011: cows standing in the corral now; protocol2008: cows removed so far.
        """
        h = self.batch.herded()[0].tolist()
        return (h[0], h[1])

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

    def perception(self, agent: int | str, deadline: int = 0) -> Perception:
        """What ``agent`` perceives at the current step (same result however often asked)."""
        return self.batch.perception(0, self.agent_index(agent), deadline)

    def perceptions(self, deadline: int = 0) -> tuple[Perception, ...]:
        """One perception per agent (in agent index order) for the current step."""
        return tuple(self.batch.perception(0, i, deadline) for i in range(len(self.agents)))

    # --- the step -----------------------------------------------------------------------

    def step(self, actions: Actions) -> StepReport:
        """Play one step with the agents' actions (missing or None = skip)."""
        if self.finished:
            raise RuntimeError(f"the simulation is over ({self.config.steps} steps)")
        rep = self.batch.step(self._action_indices(actions)[None])
        return StepReport(
            rep.step,
            tuple([_OUTCOMES[o] for o in rep.outcomes[0].tolist()]),
            int(rep.cows_moved[0]),
            (int(rep.removed[0, 0]), int(rep.removed[0, 1])),
            (int(rep.scores[0, 0]), int(rep.scores[0, 1])),
        )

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

    def flat_cells(self, pos: IntArray) -> IntArray:
        """Flat indices on the padded board of grid cells (n, 2)."""
        return self.batch.flat_cells(self._game0, pos)

    def agent_targets(self, acts: IntArray, failed: npt.NDArray[np.bool_]) -> IntArray:
        """Flat target cell per agent (-1: stays) for these action indices and failures."""
        return self.batch.agent_targets(acts[None], failed[None])[0]

    def due_cows(self) -> IntArray:
        """Indices of the live cows that move in the step about to be played."""
        return self.batch.due_mask()[0].nonzero()[0]

    def hidden_cows(self, cows: IntArray) -> npt.NDArray[np.bool_]:
        """Which of ``cows`` the board does not show (a twin left their shared cell)."""
        cows = np.asarray(cows, dtype=np.intp)
        return self.batch.hidden(np.zeros(len(cows), dtype=np.intp), cows)

    def cow_claim_table(self, cows: IntArray) -> FloatArray:
        """(n, 9) probabilities of the move each of ``cows`` tries, from the current board."""
        cows = np.asarray(cows, dtype=np.intp)
        return self.batch.cow_claim_table(np.zeros(len(cows), dtype=np.intp), cows)


def _read_only(arr: npt.NDArray[Any]) -> npt.NDArray[Any]:
    view = arr.view()
    view.flags.writeable = False
    return view


__all__ = ["AgentInfo", "AgentOutcome", "StepReport", "World", "simulation_rng"]
