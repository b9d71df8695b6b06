"""What the viewer shows: one simulation as per-step arrays, whatever it was recorded from.

Every input (a fake_massim world log, a real server's world trace, our team's session
recordings, a raw stream) is turned into a :class:`Game`; the page and the PNG frames are
drawn from it. Frame ``t`` is the world as the agents perceive step ``t`` (world logs and
traces: the state after ``t`` steps; 0 is the initial placement).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from enum import Enum

import numpy as np
import numpy.typing as npt

from fake_massim.config import Rect
from herdteam.errors import RecordingError
from herdteam.recording import BEHAVIOUR_NAMES

Cell = tuple[int, int]
PosArray = npt.NDArray[np.int16]  # (frames, entities, 2); -1 where not shown
ABSENT = -1
UNKNOWN_SCORE = -1
MAX_FRAMES = 1_000_000
MAX_GRID = 150  # the scenario's bound (fake_massim.config.MAX_GRID)


def check_frames(path: object, frames: int, records: int) -> None:
    """Step numbers come from the file: a few gaps are fine, a step of 10**9 is not."""
    if frames > min(MAX_FRAMES, 2 * records + 10):
        raise RecordingError(
            f"{path}: step numbers out of range ({frames} steps, {records} records)"
        )


class SourceKind(Enum):
    """The kinds of input ``herdteam view`` reads."""

    WORLD_LOG = "fake_massim world log"
    WORLD_TRACE = "real-server world trace"
    TEAM_SESSIONS = "team session recordings"
    RAW_STREAM = "raw real-server stream"


@dataclass(frozen=True, slots=True)
class AgentSlot:
    name: str
    team: int  # 0 or 1: index into Game.teams (and the team's colour)


@dataclass(frozen=True, slots=True)
class AgentNote:
    """An annotation change: from ``step`` on (until the slot's next note) the agent at
    ``slot`` does ``behaviour`` (index into Game.behaviours, -1 none) in the ``role``
    (index into Game.roles, -1 none) towards ``target`` on the cows ``herd`` (indices
    into Game.cow_ids)."""

    step: int
    slot: int
    behaviour: int
    target: Cell | None
    herd: tuple[int, ...]
    role: int = -1


class NoteTable:
    """A game's notes built from annotations (a recording's or a world log's): behaviour
    and role names become indices, cow ids the game's cow indices (cows it never shows
    are left out), a target off the grid is dropped."""

    def __init__(self, width: int, height: int, cow_index: Mapping[str, int]) -> None:
        self.width, self.height = width, height
        self.cow_index = cow_index  # read when a note is added (it may still grow before)
        self.behaviours = list(BEHAVIOUR_NAMES)
        self.roles: list[str] = []
        self.notes: list[AgentNote] = []

    def add(
        self,
        slot: int,
        step: int,
        behaviour: str | None,
        role: str | None,
        target: Cell | None,
        herd: Iterable[str],
    ) -> None:
        on_grid = target is not None and (
            0 <= target[0] < self.width and 0 <= target[1] < self.height
        )
        self.notes.append(
            AgentNote(
                step,
                slot,
                _index(self.behaviours, behaviour),
                target if on_grid else None,
                tuple(self.cow_index[c] for c in herd if c in self.cow_index),
                _index(self.roles, role),
            )
        )

    def sorted_notes(self) -> list[AgentNote]:
        """By step, then slot; an agent's notes of one step keep their order."""
        return sorted(self.notes, key=lambda n: (n.step, n.slot))


def _index(names: list[str], name: str | None) -> int:
    if name is None:
        return -1
    if name not in names:
        names.append(name)
    return names.index(name)


@dataclass(slots=True)
class Game:
    title: str
    kind: SourceKind
    width: int
    height: int
    teams: tuple[str, str]
    corrals: tuple[Rect | None, Rect | None]  # per team; None where unknown
    obstacles: tuple[Cell, ...]
    agents: tuple[AgentSlot, ...]
    cow_ids: tuple[str, ...]
    agent_pos: PosArray  # (frames, agents, 2)
    cow_pos: PosArray  # (frames, cows, 2)
    scores: npt.NDArray[np.int32]  # (frames, 2); UNKNOWN_SCORE where not known
    # first frame each cell was seen ([y, x]; -1: never); None: the whole world is known
    first_seen: npt.NDArray[np.int32] | None = None
    behaviours: tuple[str, ...] = ()
    notes: list[AgentNote] = field(default_factory=list)
    roles: tuple[str, ...] = ()
    simulations: int = 1  # how many the input held (this is one of them)
    warnings: list[str] = field(default_factory=list)  # e.g. a truncated recording

    @property
    def frames(self) -> int:
        return int(self.agent_pos.shape[0])

    def positions(self) -> PosArray:
        """Agents then cows, (frames, entities, 2): the order the page's stream uses."""
        return np.concatenate([self.agent_pos, self.cow_pos], axis=1)

    def notes_at(self, frame: int) -> dict[int, AgentNote]:
        """The note in force for each agent slot at ``frame``."""
        current: dict[int, AgentNote] = {}
        for note in self.notes:
            if note.step <= frame:
                current[note.slot] = note
        return current


def check_grid(path: object, width: int, height: int) -> None:
    if not (0 < width <= MAX_GRID and 0 < height <= MAX_GRID):
        raise RecordingError(f"{path}: impossible grid {width}x{height}")


def check_game(game: Game) -> None:
    """Raise RecordingError unless the grid is possible and every position is on it."""
    check_grid(game.title, game.width, game.height)
    for what, pos in (("agent", game.agent_pos), ("cow", game.cow_pos)):
        shown = pos[..., 0] != ABSENT
        xs, ys = pos[..., 0][shown], pos[..., 1][shown]
        if xs.size and (
            xs.min() < 0 or ys.min() < 0 or xs.max() >= game.width or ys.max() >= game.height
        ):
            raise RecordingError(f"a {what} position is off the {game.width}x{game.height} grid")
    for x, y in game.obstacles:
        if not (0 <= x < game.width and 0 <= y < game.height):
            raise RecordingError(f"obstacle ({x}, {y}) is off the {game.width}x{game.height} grid")


def empty_positions(frames: int, entities: int) -> PosArray:
    return np.full((frames, entities, 2), ABSENT, dtype=np.int16)


def carry_forward(pos: PosArray, known: npt.NDArray[np.bool_]) -> None:
    """Where ``known[t, e]`` is false, repeat the entity's position of frame t-1 (in place)."""
    for t in range(1, pos.shape[0]):
        missing = ~known[t]
        if missing.any():
            pos[t, missing] = pos[t - 1, missing]
