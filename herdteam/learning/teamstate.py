"""The learning team as arrays: every agent of G games in one :class:`TeamState`.

The leading axes are the game and the agent, as Gymnasium's vector environments put the
batch first: per-agent quantities are rows K = G * N in game-major order (agent k is agent
``k % N`` of game ``k // N``), per-game ones have G rows. One Q store holds the tables
(:class:`~herdteam.learning.qstore.QStore`: one per game with Eq. 5 sharing, one per agent
without), one :class:`~herdteam.learning.teammap.TeamMaps` the pooled map knowledge.

A state is made by :func:`new_team` and changed only by the step functions of
:mod:`herdteam.learning.core`; randomness comes from each game's own generator, so a game
plays the same alone or beside others.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from herdteam.cowmodel import CowWeights
from herdteam.learning.behaviours import BEHAVIOURS
from herdteam.learning.config import LearningConfig
from herdteam.learning.mapper import N_MOVES
from herdteam.learning.qstore import QStore
from herdteam.learning.roam import Explorers
from herdteam.learning.state import StateSpace, state_space_for
from herdteam.learning.teammap import StepBoard, TeamMaps
from herdteam.tactics.corral import Corral, Entrance, EntranceScout, Side, provisional_entrances

IntArray = npt.NDArray[np.int64]
FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

#: Draws per agent and step: the exploration coin, a tie or random action, a move.
DRAWS = 3
_SIDES = (Side.NORTH, Side.EAST, Side.SOUTH, Side.WEST)


@dataclass(frozen=True, slots=True)
class TeamSettings:
    """What is fixed for the batch: the config, the state space, the grid, the corrals."""

    config: LearningConfig
    space: StateSpace
    width: int
    height: int
    sight_radius: int
    total_steps: int
    weights: CowWeights
    corrals: tuple[Corral, ...]  # per game
    total_cows: IntArray  # (G,) cows of each game (or 0: estimate from the ids seen)

    @property
    def games(self) -> int:
        return len(self.corrals)

    def corral_array(self) -> IntArray:
        """(G, 4) x0, y0, x1, y1 of each game's corral."""
        return np.array([(c.x0, c.y0, c.x1, c.y1) for c in self.corrals], dtype=np.int64)


def team_settings(
    config: LearningConfig,
    corrals: list[Corral],
    width: int,
    height: int,
    total_steps: int,
    weights: CowWeights,
    line_of_sight: int = 17,
    total_cows: list[int] | None = None,
) -> TeamSettings:
    space = state_space_for(config.d, config.a, width, height)
    cows = total_cows or [config.total_cows or 0] * len(corrals)
    return TeamSettings(
        config,
        space,
        width,
        height,
        line_of_sight // 2,
        total_steps,
        weights,
        tuple(corrals),
        np.array(cows, dtype=np.int64),
    )


@dataclass(slots=True, eq=False)
class Entrances:
    """Each game's target entrances (padded to the most any game has)."""

    sets: list[tuple[Entrance, ...]]
    xy: FloatArray = field(init=False)  # (G, E, 2)
    sides: BoolArray = field(init=False)  # (G, E, 4): north, east, south, west
    valid: BoolArray = field(init=False)  # (G, E)

    def __post_init__(self) -> None:
        self.refresh()

    def refresh(self) -> None:
        e = max(1, max(len(s) for s in self.sets))
        g = len(self.sets)
        self.xy = np.zeros((g, e, 2), dtype=np.float64)
        self.sides = np.zeros((g, e, 4), dtype=np.bool_)
        self.valid = np.zeros((g, e), dtype=np.bool_)
        for i, s in enumerate(self.sets):
            for j, ent in enumerate(s):
                self.xy[i, j] = ent.position
                self.sides[i, j] = [side in ent.sides for side in _SIDES]
                self.valid[i, j] = True

    def set(self, g: int, found: tuple[Entrance, ...]) -> None:
        if found:
            self.sets[g] = found
            self.refresh()


@dataclass(slots=True, eq=False)
class TeamState:
    """The whole team of G games (see the module text)."""

    settings: TeamSettings
    agents: int
    q: QStore
    maps: TeamMaps
    board: StepBoard
    rngs: list[np.random.Generator]  # per game: the step's draws
    aux: list[np.random.Generator]  # per game: the scout's own draws
    entrances: Entrances
    explorers: Explorers
    step: int = 0  # decisions made (Algorithm 2's Step)
    trained: IntArray = field(default_factory=lambda: np.zeros(0, np.int64))  # (G,) epsilon clock
    score: IntArray = field(default_factory=lambda: np.zeros(0, np.int64))  # (G,) last score
    behaviour: IntArray = field(default_factory=lambda: np.zeros(0, np.int64))  # (K,) -1: none
    pending: BoolArray = field(default_factory=lambda: np.zeros(0, np.bool_))  # (K,)
    pend_b: IntArray = field(default_factory=lambda: np.zeros(0, np.int64))
    pend_s: IntArray = field(default_factory=lambda: np.zeros(0, np.int64))
    pend_a: IntArray = field(default_factory=lambda: np.zeros(0, np.int64))
    pend_potential: FloatArray = field(default_factory=lambda: np.zeros(0))
    pend_target: FloatArray = field(default_factory=lambda: np.zeros((0, 2)))
    pend_member: BoolArray = field(default_factory=lambda: np.zeros((0, 0), np.bool_))  # (K, C)
    prev_cow_xy: IntArray = field(
        default_factory=lambda: np.zeros((0, 0, 2), np.int64)
    )  # (G, C, 2)
    scouting: BoolArray = field(default_factory=lambda: np.zeros(0, np.bool_))  # (K,) detector
    scouts: list[EntranceScout | None] = field(default_factory=list)  # per game

    @property
    def games(self) -> int:
        return self.settings.games

    @property
    def cows(self) -> int:
        return int(self.pend_member.shape[1])

    def ensure_cows(self, n: int) -> None:
        """Room for ``n`` cow keys in every per-cow array."""
        self.maps.ensure_cows(n)
        have = self.cows
        if n <= have:
            return
        k, g = self.pend_member.shape[0], self.games
        self.pend_member = np.concatenate([self.pend_member, np.zeros((k, n - have), np.bool_)], 1)
        grow = np.zeros((g, n - have, 2), dtype=np.int64)
        self.prev_cow_xy = np.concatenate([self.prev_cow_xy, grow], 1)


def new_team(
    settings: TeamSettings, agents: int, rngs: list[np.random.Generator], cows: int = 64
) -> TeamState:
    """A team of ``agents`` per game with empty tables; ``rngs``: one generator per game."""
    cfg = settings.config
    g = settings.games
    if len(rngs) != g:
        raise ValueError(f"{len(rngs)} generators for {g} games")
    shape = (len(BEHAVIOURS), settings.space.size, N_MOVES)
    shared = cfg.transfer and cfg.transfer_gate == 0
    q = QStore(g, agents, shape, shared, cfg.transfer_gate)
    streams = [rng.spawn(2) for rng in rngs]
    k = g * agents
    return TeamState(
        settings=settings,
        agents=agents,
        q=q,
        maps=TeamMaps(g, settings.width, settings.height, cows),
        board=StepBoard(g, settings.width, settings.height, settings.weights),
        rngs=[s[0] for s in streams],
        aux=[s[1] for s in streams],
        entrances=Entrances([provisional_entrances(c) for c in settings.corrals]),
        explorers=Explorers(k),
        trained=np.zeros(g, dtype=np.int64),
        score=np.zeros(g, dtype=np.int64),
        behaviour=np.full(k, -1, dtype=np.int64),
        pending=np.zeros(k, dtype=np.bool_),
        pend_b=np.zeros(k, dtype=np.int64),
        pend_s=np.zeros(k, dtype=np.int64),
        pend_a=np.zeros(k, dtype=np.int64),
        pend_potential=np.zeros(k),
        pend_target=np.zeros((k, 2)),
        pend_member=np.zeros((k, cows), dtype=np.bool_),
        prev_cow_xy=np.zeros((g, cows, 2), dtype=np.int64),
        scouting=np.zeros(k, dtype=np.bool_),
        scouts=[None] * g,
    )


def draws(state: TeamState) -> FloatArray:
    """This step's uniforms (K, DRAWS): one call per game to its own generator."""
    return np.concatenate([rng.random((state.agents, DRAWS)) for rng in state.rngs])
