"""What every player agent may read during one step (built once by the team policy)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from herdteam.cowmodel import CowWeights
from herdteam.learning.actionmap import CowBoard
from herdteam.learning.config import LearningConfig
from herdteam.learning.state import StateSpace
from herdteam.tactics.corral import Corral
from herdteam.tactics.herd import Herd, TeamSightings
from herdteam.teamview import TeamView

_FEW_POINTS = 8  # up to this many points, nearest() is faster in plain Python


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
    cow_cells: npt.NDArray[np.int64]  # (n, 2): every cow sighting's cell this step
    agent_cells: npt.NDArray[np.int64]  # (m, 2): our agents' and the enemies' cells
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
    # Per agent, the rows of ``cows`` (in its order) the agent itself sees.
    visible: dict[str, list[int]] = field(default_factory=dict)
    positions: dict[str, tuple[int, int]] = field(default_factory=dict)  # per agent
    cow_positions: npt.NDArray[np.int64] | None = None  # the cells of ``cows``, (k, 2)
    _board_fresh: bool = False
    _occupied: set[tuple[int, int]] | None = None
    _sightings: TeamSightings | None = None
    _herds: dict[str, Herd | None] | None = None
    _nearest: dict[tuple[int, tuple[float, float]], int] = field(default_factory=dict)

    def is_blocked(self, x: int, y: int) -> bool:
        """Would a move into (x, y) fail? Off-grid, a known obstacle, or occupied now."""
        s = self.settings
        if not (0 <= x < s.width and 0 <= y < s.height):
            return True
        return bool(self.view.obstacles[x, y]) or (x, y) in self.occupied

    @property
    def occupied(self) -> set[tuple[int, int]]:
        """Cells with a cow or an agent this step (made on first use: few steps need it)."""
        if self._occupied is None:
            cells = self.cow_cells.tolist() + self.agent_cells.tolist()
            self._occupied = {(x, y) for x, y in cells}
        return self._occupied

    def nearest(self, points: npt.NDArray[np.float64], p: tuple[float, float]) -> int:
        """Index of the row of ``points`` ((k, 2), e.g. entrances) nearest ``p`` (squared
        distance, the first of equals), asked once per step and point: the members of a
        group share their herd's centre."""
        key = (id(points), p)
        best = self._nearest.get(key)
        if best is None:
            k = len(points)
            if k == 0:
                raise ValueError("nearest: no points")
            if k > _FEW_POINTS:
                d = points - p
                d *= d
                best = int((d[:, 0] + d[:, 1]).argmin())
            else:
                # Plain floats over a few rows (numpy's per-call cost dominates there):
                # the same squared distances and the first of equals.
                px, py = p
                best, low = 0, math.inf
                for i, (x, y) in enumerate(points.tolist()):
                    dx, dy = x - px, y - py
                    d2 = dx * dx + dy * dy
                    if d2 < low or i == 0:
                        best, low = i, d2
            self._nearest[key] = best
        return best

    def cow_board(self) -> CowBoard:
        """The cow-algorithm board of this step (refreshed on first use)."""
        if not self._board_fresh:
            self.board.update(self.view.obstacles, self.cow_cells, self.agent_cells)
            self._board_fresh = True
        return self.board

    def herd_of(self, agent: str) -> Herd | None:
        """The herd ``agent``'s detector finds in its own view this step (the team's
        detectors run as one batch on first use: :meth:`TeamSightings.herds_of`)."""
        herds = self._herds
        if herds is None:
            names = list(self.visible)
            found = self.sightings().herds_of(
                [self.visible[n] for n in names], [self.positions[n] for n in names]
            )
            herds = self._herds = dict(zip(names, found, strict=True))
        return herds.get(agent)

    def sightings(self) -> TeamSightings:
        """This step's cows clustered once for every herd detector."""
        if self._sightings is None:
            thr = self.settings.config.cluster_threshold
            self._sightings = TeamSightings(self.cows, thr, self.cow_keys, self.cow_positions)
        return self._sightings
