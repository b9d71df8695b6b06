"""The fully resolved configuration of a match on the fake MASSIM server.

:class:`WorldConfig` is what both the simulator core (``fake_massim.core``) and the TCP
server read: the grid, obstacles, the two corrals, the teams with their accounts and start
positions, the cows, the cow weights, the probabilities, the step timing and the number of
simulations. It is built from a TOML file (``fake_massim.tomlconfig``), from a real server's
XML config (``fake_massim.massimxml``) or in code; every constructor path validates it, and
a bad value raises :class:`~herdteam.errors.ConfigError` naming the field.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field, replace
from enum import Enum

from fake_massim.rules import RulesProfile
from herdteam.cowmodel import CowWeights
from herdteam.errors import ConfigError

#: The scenario's upper bound on the grid (scenario document 1.4.1).
MAX_GRID = 150

Cell = tuple[int, int]


class ScoringProfile(Enum):
    """How a team's score is counted.

    ``MASSIM2011`` (the default) is what the observed real server does: after each step the
    score is the number of cows standing in the team's corral; cows stay and may walk out.
    It is the default because the agents are tested against that server and its recordings
    (the bot's score in ``map70-200steps`` goes up *and down*). ``PROTOCOL2008`` is what the
    2008 documents say: a cow entering a corral scores one point and disappears.
    """

    MASSIM2011 = "massim2011"
    PROTOCOL2008 = "protocol2008"


@dataclass(frozen=True, slots=True)
class Rect:
    """An inclusive rectangle of cells, like the protocol's corralx0..corraly1."""

    x0: int
    y0: int
    x1: int
    y1: int

    @property
    def width(self) -> int:
        return self.x1 - self.x0 + 1

    @property
    def height(self) -> int:
        return self.y1 - self.y0 + 1

    def __contains__(self, cell: object) -> bool:
        if not isinstance(cell, tuple) or len(cell) != 2:
            return False
        x, y = cell
        return bool(self.x0 <= x <= self.x1 and self.y0 <= y <= self.y1)

    def cells(self) -> Iterator[Cell]:
        for x in range(self.x0, self.x1 + 1):
            for y in range(self.y0, self.y1 + 1):
                yield (x, y)

    def overlaps(self, other: Rect) -> bool:
        return not (
            self.x1 < other.x0 or other.x1 < self.x0 or self.y1 < other.y0 or other.y1 < self.y0
        )

    def check(self, name: str, width: int, height: int) -> None:
        for attr in ("x0", "y0", "x1", "y1"):
            value = getattr(self, attr)
            if isinstance(value, bool) or not isinstance(value, int):
                raise ConfigError(f"{name}.{attr}: must be an int, got {value!r}")
        if self.x0 > self.x1 or self.y0 > self.y1:
            raise ConfigError(f"{name}: empty rectangle {self} (need x0 <= x1 and y0 <= y1)")
        if self.x0 < 0 or self.y0 < 0 or self.x1 >= width or self.y1 >= height:
            raise ConfigError(f"{name}: {self} is off the {width}x{height} grid")


@dataclass(frozen=True, slots=True)
class Account:
    username: str
    password: str

    def __repr__(self) -> str:  # never print passwords into logs
        return f"Account(username={self.username!r}, password='***')"


@dataclass(frozen=True, slots=True)
class TeamConfig:
    """One team: its name, accounts (one per agent, in agent order) and start cells.

    The team's corral is ``WorldConfig.corrals[i]`` for the team at index ``i``.
    """

    name: str
    accounts: tuple[Account, ...]
    starts: tuple[Cell, ...]

    @property
    def size(self) -> int:
        return len(self.accounts)


def default_accounts(team: str, n: int) -> tuple[Account, ...]:
    """``<team>1..<team>n`` with passwords ``"1".."n"``, like the real server's accounts."""
    return tuple(Account(f"{team}{i}", str(i)) for i in range(1, n + 1))


def _check_int(name: str, value: object, lo: int, hi: int | None = None) -> None:
    if isinstance(value, bool) or not isinstance(value, int):
        raise ConfigError(f"{name}: must be an int, got {value!r}")
    if value < lo or (hi is not None and value > hi):
        bound = f">= {lo}" if hi is None else f"in [{lo}, {hi}]"
        raise ConfigError(f"{name}: must be {bound}, got {value}")


def _check_prob(name: str, value: object) -> None:
    if isinstance(value, bool) or not isinstance(value, int | float) or not 0.0 <= value <= 1.0:
        raise ConfigError(f"{name}: must be a probability in [0, 1], got {value!r}")


def _check_cells(name: str, cells: Sequence[Cell], width: int, height: int) -> None:
    for i, cell in enumerate(cells):
        ok = isinstance(cell, tuple) and len(cell) == 2
        ok = ok and all(isinstance(c, int) and not isinstance(c, bool) for c in cell)
        if not ok:
            raise ConfigError(f"{name}[{i}]: must be a pair of ints (x, y), got {cell!r}")
        x, y = cell
        if not (0 <= x < width and 0 <= y < height):
            raise ConfigError(f"{name}[{i}]: ({x}, {y}) is off the {width}x{height} grid")


@dataclass(frozen=True, slots=True)
class WorldConfig:
    """Everything a simulation needs, resolved to concrete cells.

    Cow ids are the 0-based indices into ``cows`` as strings, as the real server numbers
    the cows of its config arrays. Two cows may share a start cell (the real 2008 map has
    four such pairs); nothing else may overlap.
    """

    width: int
    height: int
    obstacles: tuple[Cell, ...]
    corrals: tuple[Rect, Rect]
    teams: tuple[TeamConfig, ...]
    cows: tuple[Cell, ...]
    weights: CowWeights = field(default_factory=CowWeights)
    p_fail: float = 0.10
    p_distort: float = 0.10
    line_of_sight: int = 17
    steps: int = 700
    cow_period: int = 3
    scoring: ScoringProfile = ScoringProfile.MASSIM2011
    rules: RulesProfile = RulesProfile.MASSIM2011
    step_timeout_ms: int = 4000
    grace_ms: int = 500
    simulations: int = 1
    seed: int = 0
    name: str = "world"

    def __post_init__(self) -> None:
        _check_int("width", self.width, 1, MAX_GRID)
        _check_int("height", self.height, 1, MAX_GRID)
        _check_int("line_of_sight", self.line_of_sight, 1)
        if self.line_of_sight % 2 == 0:
            raise ConfigError(f"line_of_sight: must be odd, got {self.line_of_sight}")
        _check_int("steps", self.steps, 1)
        _check_int("cow_period", self.cow_period, 1)
        _check_int("step_timeout_ms", self.step_timeout_ms, 1)
        _check_int("grace_ms", self.grace_ms, 0)
        _check_int("simulations", self.simulations, 1)
        _check_int("seed", self.seed, 0)
        _check_prob("p_fail", self.p_fail)
        _check_prob("p_distort", self.p_distort)
        if not isinstance(self.weights, CowWeights):
            raise ConfigError(f"weights: must be CowWeights, got {type(self.weights).__name__}")
        if not isinstance(self.scoring, ScoringProfile):
            raise ConfigError(f"scoring: must be a ScoringProfile, got {self.scoring!r}")
        if not isinstance(self.rules, RulesProfile):
            raise ConfigError(f"rules: must be a RulesProfile, got {self.rules!r}")
        self._check_corrals()
        self._check_teams()
        self._check_occupancy()

    def _check_corrals(self) -> None:
        if len(self.corrals) != 2:
            raise ConfigError(f"corrals: need exactly two, got {len(self.corrals)}")
        for i, rect in enumerate(self.corrals):
            if not isinstance(rect, Rect):
                raise ConfigError(f"corrals[{i}]: must be a Rect, got {rect!r}")
            rect.check(f"corrals[{i}]", self.width, self.height)
        if self.corrals[0].overlaps(self.corrals[1]):
            raise ConfigError(f"corrals: {self.corrals[0]} and {self.corrals[1]} overlap")

    def _check_teams(self) -> None:
        if not 1 <= len(self.teams) <= 2:
            raise ConfigError(f"teams: need one or two teams, got {len(self.teams)}")
        names = [t.name for t in self.teams]
        if len(set(names)) != len(names):
            raise ConfigError(f"teams: team names must differ, got {names}")
        seen: set[str] = set()
        for i, team in enumerate(self.teams):
            where = f"teams[{i}]"
            if not isinstance(team.name, str) or not team.name:
                raise ConfigError(f"{where}.name: must be a non-empty string")
            if not team.accounts:
                raise ConfigError(f"{where}.accounts: a team needs at least one agent")
            for j, acc in enumerate(team.accounts):
                if not acc.username:
                    raise ConfigError(f"{where}.accounts[{j}].username: must not be empty")
                if acc.username in seen:
                    raise ConfigError(
                        f"{where}.accounts[{j}].username: {acc.username!r} is used twice"
                    )
                seen.add(acc.username)
            if len(team.starts) != len(team.accounts):
                raise ConfigError(
                    f"{where}.starts: {len(team.starts)} start cells for "
                    f"{len(team.accounts)} agents"
                )
            _check_cells(f"{where}.starts", team.starts, self.width, self.height)

    def _check_occupancy(self) -> None:
        _check_cells("obstacles", self.obstacles, self.width, self.height)
        _check_cells("cows", self.cows, self.width, self.height)
        obstacles = set(self.obstacles)
        free = self.width * self.height - len(obstacles)
        if len(self.cows) > free:
            raise ConfigError(f"cows: {len(self.cows)} cows do not fit in {free} free cells")
        for i, cell in enumerate(self.cows):
            if cell in obstacles:
                raise ConfigError(f"cows[{i}]: {cell} is an obstacle")
        cows = set(self.cows)
        starts = Counter(c for t in self.teams for c in t.starts)
        for i, team in enumerate(self.teams):
            for j, cell in enumerate(team.starts):
                where = f"teams[{i}].starts[{j}]"
                if cell in obstacles:
                    raise ConfigError(f"{where}: {cell} is an obstacle")
                if cell in cows:
                    raise ConfigError(f"{where}: {cell} holds a cow")
                if starts[cell] > 1:
                    raise ConfigError(f"{where}: {cell} is another agent's start too")

    # --- conveniences -----------------------------------------------------------------

    @property
    def n_agents(self) -> int:
        return sum(t.size for t in self.teams)

    def team_index(self, name: str) -> int:
        for i, team in enumerate(self.teams):
            if team.name == name:
                return i
        raise KeyError(name)

    def account(self, username: str) -> tuple[int, Account]:
        """(team index, account) of ``username``; KeyError when unknown."""
        for i, team in enumerate(self.teams):
            for acc in team.accounts:
                if acc.username == username:
                    return i, acc
        raise KeyError(username)

    def check_password(self, username: str, password: str) -> bool:
        try:
            _, acc = self.account(username)
        except KeyError:
            return False
        return acc.password == password

    def with_changes(self, **changes: object) -> WorldConfig:
        """A validated copy with some fields replaced (``dataclasses.replace``)."""
        return replace(self, **changes)  # type: ignore[arg-type]


__all__ = [
    "MAX_GRID",
    "Account",
    "Cell",
    "Rect",
    "RulesProfile",
    "ScoringProfile",
    "TeamConfig",
    "WorldConfig",
    "default_accounts",
]
