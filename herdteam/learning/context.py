"""What every player agent may read during one step (built once by the team policy)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from herdteam.cowmodel import CODE_AGENT, CODE_COW, CODE_OBSTACLE, CODE_OFFGRID, CowWeights
from herdteam.learning.actionmap import CowBoard
from herdteam.learning.config import LearningConfig
from herdteam.learning.state import StateSpace
from herdteam.protocol.messages import ALL_DIRECTIONS, Direction
from herdteam.tactics.corral import Corral
from herdteam.tactics.herd import TeamSightings
from herdteam.teamview import TeamView

_DX = np.array([d.offset[0] for d in ALL_DIRECTIONS], dtype=np.intp)
_DY = np.array([d.offset[1] for d in ALL_DIRECTIONS], dtype=np.intp)
_BLOCKING = np.uint8(CODE_OBSTACLE | CODE_COW | CODE_AGENT | CODE_OFFGRID)
_SKIP = ALL_DIRECTIONS.index(Direction.SKIP)


@dataclass(frozen=True, slots=True)
class Settings:
    """Fixed for a simulation."""

    config: LearningConfig
    space: StateSpace
    corral: Corral
    width: int
    height: int
    sight_radius: int  # the agents' line of sight (8 for a 17-wide view)
    total_steps: int  # the paper's Total-iteration
    weights: CowWeights


@dataclass(slots=True, kw_only=True)
class StepContext:
    """Per-step facts shared by the six players (mutable only inside the team policy).
    Built by keyword only: fourteen positional arguments are a bug waiting to happen."""

    settings: Settings
    step: int
    view: TeamView
    rng: np.random.Generator
    occupied: set[tuple[int, int]]
    cow_cells: list[tuple[int, int]]
    agent_cells: list[tuple[int, int]]
    reward: float  # the team's reward this step (RewardKind of the config)
    epsilon: float
    cows: dict[str, tuple[int, int]]  # this step's sightings outside the own corral
    board: CowBoard  # the team's persistent board, refreshed on first use in a step
    reward_unit: float = 1.0  # 100 / total cows: the reward of one captured cow
    # The team's stable cow keys of ``cows`` (same order), and every known key's position
    # this step (NaN: not seen outside the corral now).
    cow_keys: npt.NDArray[np.int64] | None = None
    cow_now: npt.NDArray[np.float64] | None = None
    herd_holders: list[tuple[int, int]] = field(default_factory=list)
    _board_fresh: bool = False
    _sightings: TeamSightings | None = None

    def is_blocked(self, x: int, y: int) -> bool:
        """Would a move into (x, y) fail? Off-grid, a known obstacle, or occupied now."""
        s = self.settings
        if not (0 <= x < s.width and 0 <= y < s.height):
            return True
        return bool(self.view.obstacles[x, y]) or (x, y) in self.occupied

    def feasible_moves(self, x: int, y: int) -> tuple[bool, ...]:
        """``not is_blocked`` for the nine moves of ``ALL_DIRECTIONS`` from (x, y) (skip is
        always feasible), read off this step's cow board: it holds the same obstacles,
        cows, agents and off-grid padding that ``is_blocked`` looks at."""
        board = self.cow_board()
        pad = board.pad
        codes = board.codes[x + pad + _DX, y + pad + _DY]
        free = ((codes & _BLOCKING) == 0).tolist()
        free[_SKIP] = True
        return tuple(free)

    def cow_board(self) -> CowBoard:
        """The cow-algorithm board of this step (refreshed on first use)."""
        if not self._board_fresh:
            self.board.update(self.view.obstacles, self.cow_cells, self.agent_cells)
            self._board_fresh = True
        return self.board

    def sightings(self) -> TeamSightings:
        """This step's cows clustered once for every herd detector."""
        if self._sightings is None:
            thr = self.settings.config.cluster_threshold
            self._sightings = TeamSightings(self.cows, thr, self.cow_keys)
        return self._sightings
