"""Typed, frozen messages of the MASSIM 2008 protocol (both directions).

The codec (``herdteam.protocol.codec``) turns bytes into these and back; the simulator
core (``fake_massim.core``) builds the very same :class:`Perception` objects without any
XML, so live play and in-process training see identical inputs.

Coordinates: the grid's (0, 0) is the north-west corner, x grows east, y grows south.
A :class:`Perception` stores *absolute* cell coordinates (the wire carries them relative
to the agent); the codec converts.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum, IntFlag
from typing import Any

import numpy as np
import numpy.typing as npt


class Direction(Enum):
    """The nine actions of the 2008 scenario, valued by their wire names."""

    SKIP = "skip"
    NORTH = "north"
    NORTHEAST = "northeast"
    EAST = "east"
    SOUTHEAST = "southeast"
    SOUTH = "south"
    SOUTHWEST = "southwest"
    WEST = "west"
    NORTHWEST = "northwest"

    @property
    def dx(self) -> int:
        return _OFFSETS[self][0]

    @property
    def dy(self) -> int:
        return _OFFSETS[self][1]

    @property
    def offset(self) -> tuple[int, int]:
        return _OFFSETS[self]

    @classmethod
    def towards(cls, dx: int, dy: int) -> Direction:
        """The one-cell move in the direction of ``(dx, dy)`` (skip for ``(0, 0)``)."""
        return _BY_OFFSET[((dx > 0) - (dx < 0), (dy > 0) - (dy < 0))]


_OFFSETS: dict[Direction, tuple[int, int]] = {
    Direction.SKIP: (0, 0),
    Direction.NORTH: (0, -1),
    Direction.NORTHEAST: (1, -1),
    Direction.EAST: (1, 0),
    Direction.SOUTHEAST: (1, 1),
    Direction.SOUTH: (0, 1),
    Direction.SOUTHWEST: (-1, 1),
    Direction.WEST: (-1, 0),
    Direction.NORTHWEST: (-1, -1),
}
_BY_OFFSET: dict[tuple[int, int], Direction] = {v: k for k, v in _OFFSETS.items()}

#: The eight moves, counter-clockwise from east (the order of the scenario's Fig. 1).
MOVES: tuple[Direction, ...] = (
    Direction.EAST,
    Direction.NORTHEAST,
    Direction.NORTH,
    Direction.NORTHWEST,
    Direction.WEST,
    Direction.SOUTHWEST,
    Direction.SOUTH,
    Direction.SOUTHEAST,
)
#: All nine actions, skip first (index order used by Q-tables over compass actions).
ALL_DIRECTIONS: tuple[Direction, ...] = (Direction.SKIP, *MOVES)


class Content(IntFlag):
    """What a perceived cell holds; a cell may hold several (cow+corral, agent+cow ...)."""

    NONE = 0
    EMPTY = 1
    OBSTACLE = 2
    COW = 4
    ALLY = 8
    ENEMY = 16
    CORRAL_ALLY = 32
    CORRAL_ENEMY = 64
    UNKNOWN = 128


class AuthResult(Enum):
    OK = "ok"
    FAIL = "fail"


class SimResult(Enum):
    WIN = "win"
    DRAW = "draw"
    LOSE = "lose"


IntArray = npt.NDArray[np.int16]
FlagArray = npt.NDArray[np.uint8]


def _frozen_array(values: Any, dtype: type) -> npt.NDArray[Any]:
    arr: npt.NDArray[Any] = np.array(values, dtype=dtype).reshape(-1)
    arr.flags.writeable = False
    return arr


@dataclass(frozen=True, eq=False, slots=True)
class Perception:
    """One agent's view at one step, in absolute grid coordinates.

    ``xs``, ``ys`` and ``contents`` are parallel read-only arrays with one entry per
    cell the server listed (off-grid cells are simply absent), in wire order.
    ``contents`` holds :class:`Content` bit flags. ``cows`` lists ``(id, x, y)`` of every
    visible cow, in wire order.
    """

    step: int
    request_id: str
    deadline: int
    posx: int
    posy: int
    score: int
    xs: IntArray
    ys: IntArray
    contents: FlagArray
    cows: tuple[tuple[str, int, int], ...] = ()

    @classmethod
    def build(
        cls,
        *,
        step: int,
        request_id: str,
        deadline: int,
        posx: int,
        posy: int,
        score: int,
        xs: Any,
        ys: Any,
        contents: Any,
        cows: tuple[tuple[str, int, int], ...] | list[tuple[str, int, int]] = (),
    ) -> Perception:
        """Make a perception from any array-likes (copied and frozen)."""
        xa = _frozen_array(xs, np.int16)
        ya = _frozen_array(ys, np.int16)
        ca = _frozen_array(contents, np.uint8)
        if not (len(xa) == len(ya) == len(ca)):
            raise ValueError("xs, ys and contents must have the same length")
        return cls(step, request_id, deadline, posx, posy, score, xa, ya, ca, tuple(cows))

    @property
    def position(self) -> tuple[int, int]:
        return (self.posx, self.posy)

    def __len__(self) -> int:
        return len(self.xs)

    def mask(self, flag: Content) -> npt.NDArray[np.bool_]:
        """Boolean mask of the cells whose contents include ``flag``."""
        return (self.contents & np.uint8(flag)) != 0

    def where(self, flag: Content) -> list[tuple[int, int]]:
        """Absolute (x, y) of every cell holding ``flag``."""
        m = self.mask(flag)
        return list(zip(self.xs[m].tolist(), self.ys[m].tolist(), strict=True))

    def allies(self) -> list[tuple[int, int]]:
        """Cells with an allied agent (the agent's own cell included, as servers send)."""
        return self.where(Content.ALLY)

    def enemies(self) -> list[tuple[int, int]]:
        return self.where(Content.ENEMY)

    def obstacles(self) -> list[tuple[int, int]]:
        return self.where(Content.OBSTACLE)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Perception):
            return NotImplemented
        return (
            self.step == other.step
            and self.request_id == other.request_id
            and self.deadline == other.deadline
            and self.posx == other.posx
            and self.posy == other.posy
            and self.score == other.score
            and self.cows == other.cows
            and np.array_equal(self.xs, other.xs)
            and np.array_equal(self.ys, other.ys)
            and np.array_equal(self.contents, other.contents)
        )

    __hash__ = None  # type: ignore[assignment]


# --- server -> agent -------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class AuthResponse:
    result: AuthResult
    timestamp: int = 0


@dataclass(frozen=True, slots=True)
class SimStart:
    """Start of a simulation. ``sim_id`` is a string (a real server sends a counter)."""

    sim_id: str
    opponent: str
    steps: int
    gsizex: int
    gsizey: int
    corralx0: int
    corralx1: int
    corraly0: int
    corraly1: int
    line_of_sight: int | None = None
    timestamp: int = 0


@dataclass(frozen=True, slots=True)
class RequestAction:
    perception: Perception
    timestamp: int = 0


@dataclass(frozen=True, slots=True)
class SimEnd:
    score: int
    result: SimResult
    timestamp: int = 0


@dataclass(frozen=True, slots=True)
class Bye:
    timestamp: int = 0


@dataclass(frozen=True, slots=True)
class Pong:
    payload: str
    timestamp: int = 0


# --- agent -> server -------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class AuthRequest:
    username: str
    password: str


@dataclass(frozen=True, slots=True)
class Action:
    request_id: str
    direction: Direction


@dataclass(frozen=True, slots=True)
class Ping:
    payload: str


ServerMessage = AuthResponse | SimStart | RequestAction | SimEnd | Bye | Pong
AgentMessage = AuthRequest | Action | Ping
Message = ServerMessage | AgentMessage

__all__ = [
    "ALL_DIRECTIONS",
    "MOVES",
    "Action",
    "AgentMessage",
    "AuthRequest",
    "AuthResponse",
    "AuthResult",
    "Bye",
    "Content",
    "Direction",
    "Message",
    "Perception",
    "Ping",
    "Pong",
    "RequestAction",
    "ServerMessage",
    "SimEnd",
    "SimResult",
    "SimStart",
]
