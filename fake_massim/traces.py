"""Real-server world traces (``../shared/world-traces/*.jsonl.gz``) as typed arrays.

A trace is one whole game as a real MASSIM server held it: line N is the world the agents
perceive as step N (line 0 the initial placement, the last line the state after the last
actions), with every agent (position, previous position, the action the server executed
in that step and whether it failed) and every cow (position, and whether the board shows
it). The first line also holds the grid, obstacles, corrals, the server's parameters and
each cow's phase (``cow_turn``; ``null`` for the cows hidden at the start).

:func:`load_trace` reads one (gzip or plain JSON lines) into a :class:`WorldTrace` of numpy
arrays, and :func:`trace_config` gives the :class:`~fake_massim.config.WorldConfig` of the
same game (map, teams, weights, rules), so fake_massim can replay it. Anything malformed
raises :class:`~herdteam.errors.RecordingError` naming the file and line.
"""

from __future__ import annotations

import gzip
import json
import zlib
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from fake_massim.config import Account, Rect, ScoringProfile, TeamConfig, WorldConfig
from fake_massim.rules import RulesProfile
from herdteam.cowmodel import CowWeights
from herdteam.errors import ConfigError, RecordingError
from herdteam.protocol.codec import action_direction
from herdteam.protocol.messages import ALL_DIRECTIONS

IntArray = npt.NDArray[np.intp]
BoolArray = npt.NDArray[np.bool_]

#: The server draws an action failure as ``abs(nextInt()) % 100 < 10``.
SERVER_P_FAIL = 0.10
_DIR_INDEX = {d: i for i, d in enumerate(ALL_DIRECTIONS)}


@dataclass(frozen=True, slots=True, eq=False)
class WorldTrace:
    """One game: ``T`` lines (steps 0..T-1), ``A`` agents, ``C`` cows.

    ``actions[t, a]`` is the direction index (into ``ALL_DIRECTIONS``) the server executed
    for agent ``a`` in the step that led to line ``t`` (line 0: skip); ``-1`` for an action
    name the server accepted but that is no move. ``cow_turn[c]`` is the cow's phase, or
    ``-1`` where the trace does not give it.
    """

    path: Path
    width: int
    height: int
    teams: tuple[str, ...]
    agent_names: tuple[str, ...]
    agent_team: IntArray  # (A,) team index
    obstacles: tuple[tuple[int, int], ...]
    corrals: tuple[Rect, Rect]  # in team order
    params: dict[str, Any]
    cow_turn: IntArray  # (C,)
    agent_pos: IntArray  # (T, A, 2)
    agent_old: IntArray  # (T, A, 2)
    actions: IntArray  # (T, A)
    failed: BoolArray  # (T, A)
    cow_pos: IntArray  # (T, C, 2)
    cow_hidden: BoolArray  # (T, C)
    scores: IntArray  # (T, 2) in team order
    final: bool  # the last line is the state after the last actions

    @property
    def name(self) -> str:
        base = self.path.name
        for suffix in (".gz", ".jsonl", ".json"):
            base = base.removesuffix(suffix)
        return base

    @property
    def n_lines(self) -> int:
        return int(self.agent_pos.shape[0])

    @property
    def n_cows(self) -> int:
        return int(self.cow_pos.shape[1])


def _lines(path: Path) -> Iterator[tuple[int, Any]]:
    opener = gzip.open if path.suffix == ".gz" else open
    try:
        with opener(path, "rt", encoding="utf-8") as stream:
            for number, text in enumerate(stream, start=1):
                if not text.strip():
                    continue
                try:
                    yield number, json.loads(text)
                except json.JSONDecodeError as exc:
                    raise RecordingError(f"{path}:{number}: not JSON: {exc.msg}") from None
    except OSError as exc:  # missing file, or not gzip (gzip.BadGzipFile is an OSError)
        raise RecordingError(f"{path}: cannot read: {exc}") from None
    except (EOFError, zlib.error) as exc:  # a .gz cut short or damaged inside
        raise RecordingError(f"{path}: truncated or damaged gzip file ({exc})") from None
    except UnicodeDecodeError:
        raise RecordingError(f"{path}: not UTF-8 text") from None


class _Line:
    """Field access with errors that name the file, line and key."""

    def __init__(self, path: Path, number: int, obj: Any) -> None:
        if not isinstance(obj, dict):
            raise RecordingError(f"{path}:{number}: a trace line must be a JSON object")
        self.path, self.number, self.obj = path, number, obj

    def fail(self, what: str) -> RecordingError:
        return RecordingError(f"{self.path}:{self.number}: {what}")

    def get(self, key: str, kind: type | tuple[type, ...]) -> Any:
        if key not in self.obj:
            raise self.fail(f"missing key {key!r}")
        value = self.obj[key]
        if not isinstance(value, kind) or (isinstance(value, bool) and kind is int):
            raise self.fail(f"{key!r} has the wrong type ({type(value).__name__})")
        return value


def _int(line: _Line, item: dict[str, Any], key: str) -> int:
    value = item.get(key)
    if not isinstance(value, int) or isinstance(value, bool):
        raise line.fail(f"{key!r} must be an integer, got {value!r}")
    return value


def _action(line: _Line, name: Any) -> int:
    if not isinstance(name, str):
        raise line.fail(f"action must be a string, got {name!r}")
    direction = action_direction(name)
    return -1 if direction is None else _DIR_INDEX[direction]  # -1: accepted, no move


def _header(line: _Line) -> dict[str, Any]:
    grid = line.get("grid", list)
    teams = tuple(line.get("teams", list))
    corrals_raw = line.get("corrals", dict)
    by_team: dict[str, Rect] = {}
    for spec in corrals_raw.values():
        try:
            (x0, x1), (y0, y1) = spec["x"], spec["y"]
            by_team[str(spec["team"])] = Rect(int(x0), int(y0), int(x1), int(y1))
        except (KeyError, TypeError, ValueError):
            raise line.fail(f"a corral needs team, x and y ranges, got {spec!r}") from None
    if len(teams) != 2 or set(by_team) != set(teams):
        raise line.fail(f"need two teams with a corral each, got teams {teams!r}")
    turns = line.get("cow_turn", dict)
    try:
        width, height = (int(v) for v in grid)
        obstacles = tuple((int(x), int(y)) for x, y in line.get("obstacles", list))
    except (TypeError, ValueError):
        raise line.fail("grid must be [width, height] and obstacles [x, y] pairs") from None
    return {
        "width": width,
        "height": height,
        "teams": teams,
        "obstacles": obstacles,
        "corrals": (by_team[teams[0]], by_team[teams[1]]),
        "params": dict(line.get("params", dict)),
        "turns": turns,
    }


def load_trace(path: str | Path) -> WorldTrace:
    """Read one world trace; :class:`RecordingError` for anything that does not fit."""
    path = Path(path)
    head: dict[str, Any] | None = None
    names: tuple[str, ...] = ()
    rows: list[tuple[Any, ...]] = []
    final = False
    for number, obj in _lines(path):
        line = _Line(path, number, obj)
        if head is None:
            head = _header(line)
        if line.get("step", int) != len(rows):
            raise line.fail(f"expected step {len(rows)}, got {obj.get('step')!r}")
        agents = _objects(line, "agents")
        cows = _objects(line, "cows")
        if not names:
            names = tuple(str(a.get("name")) for a in agents)
        if tuple(str(a.get("name")) for a in agents) != names:
            raise line.fail("the agents differ from the first line's")
        scores = line.get("scores", dict)
        rows.append(_row(line, head, agents, cows, scores))
        final = bool(obj.get("final", False))
    if head is None:
        raise RecordingError(f"{path}: empty trace")
    return _assemble(path, head, names, rows, final)


def _objects(line: _Line, key: str) -> list[dict[str, Any]]:
    items = line.get(key, list)
    for item in items:
        if not isinstance(item, dict):
            raise line.fail(f"{key!r} must hold JSON objects, got {item!r}")
    return items


def _row(
    line: _Line,
    head: dict[str, Any],
    agents: list[Any],
    cows: list[Any],
    scores: dict[str, Any],
) -> tuple[Any, ...]:
    try:
        apos = [(_int(line, a, "x"), _int(line, a, "y")) for a in agents]
        aold = [(_int(line, a, "old_x"), _int(line, a, "old_y")) for a in agents]
        acts = [_action(line, a.get("action")) for a in agents]
        fails = [bool(a.get("failed", False)) for a in agents]
        ids = [_int(line, c, "id") for c in cows]
        cpos = [(_int(line, c, "x"), _int(line, c, "y")) for c in cows]
        hidden = [bool(c.get("hidden", False)) for c in cows]
        score = [int(scores[t]) for t in head["teams"]]
    except (AttributeError, KeyError, TypeError, ValueError) as exc:
        raise line.fail(f"malformed agents, cows or scores ({exc})") from None
    if ids != list(range(len(ids))):
        raise line.fail("cows must be listed by id 0..n-1")
    return apos, aold, acts, fails, cpos, hidden, score


def _assemble(
    path: Path, head: dict[str, Any], names: tuple[str, ...], rows: list[Any], final: bool
) -> WorldTrace:
    def stack(k: int, dtype: type) -> Any:
        try:
            return np.array([r[k] for r in rows], dtype=dtype)
        except ValueError:
            msg = f"{path}: lines differ in their number of agents or cows"
            raise RecordingError(msg) from None

    if head["width"] < 1 or head["height"] < 1:
        raise RecordingError(f"{path}: grid {head['width']}x{head['height']} is empty")
    for k, what in ((0, "an agent"), (1, "an agent's old position"), (4, "a cow")):
        _check_inside(path, stack(k, np.intp), what, head["width"], head["height"])
    team_of = {t: i for i, t in enumerate(head["teams"])}
    agent_team = np.array([_team_of(path, n, team_of) for n in names], dtype=np.intp)
    cow_pos = stack(4, np.intp)
    turns = np.full(cow_pos.shape[1], -1, dtype=np.intp)
    for key, value in head["turns"].items():
        if isinstance(value, int) and key.isdigit() and int(key) < len(turns):
            turns[int(key)] = value
    return WorldTrace(
        path=path,
        width=head["width"],
        height=head["height"],
        teams=head["teams"],
        agent_names=names,
        agent_team=agent_team,
        obstacles=head["obstacles"],
        corrals=head["corrals"],
        params=head["params"],
        cow_turn=turns,
        agent_pos=stack(0, np.intp),
        agent_old=stack(1, np.intp),
        actions=stack(2, np.intp),
        failed=stack(3, bool),
        cow_pos=cow_pos,
        cow_hidden=stack(5, bool),
        scores=stack(6, np.intp),
        final=final,
    )


def _check_inside(path: Path, pos: IntArray, what: str, width: int, height: int) -> None:
    """Positions (T, N, 2) on the grid: the replay indexes the board with them."""
    if pos.size == 0:
        return
    off = (pos[..., 0] < 0) | (pos[..., 0] >= width) | (pos[..., 1] < 0) | (pos[..., 1] >= height)
    if off.any():
        t, n = (int(v) for v in np.argwhere(off)[0])
        x, y = (int(v) for v in pos[t, n])
        raise RecordingError(
            f"{path}: step {t}: {what} at ({x}, {y}) is off the {width}x{height} grid"
        )


def _team_of(path: Path, name: str, team_of: dict[str, int]) -> int:
    # Agent names are "<team><n>" on the real server's 2008 config (participant1, botagent1).
    for team, index in team_of.items():
        if name.startswith(team):
            return index
    raise RecordingError(f"{path}: agent {name!r} belongs to none of the teams {list(team_of)}")


def trace_config(trace: WorldTrace) -> WorldConfig:
    """The WorldConfig of the traced game: its map and teams under the ``massim2011`` rules."""
    params = trace.params
    try:
        weights = CowWeights(
            agent=float(params.get("agentWeight", -200)),
            cow_attract=float(params.get("cowAttractedWeight", 5)),
            cow_scare=float(params.get("cowScareWeight", -5)),
            empty=float(params.get("emptyWeight", 1)),
            obstacle=float(params.get("obstacleWeight", -1)),
            sight=2 * int(params.get("cowSight", 4)) + 1,
            private=2 * int(params.get("cowPrivateField", 1)) + 1,
            strict=False,
        )
        teams = []
        for t, team in enumerate(trace.teams):
            members = [i for i in range(len(trace.agent_names)) if trace.agent_team[i] == t]
            accounts = tuple(Account(trace.agent_names[i], "trace") for i in members)
            starts = tuple((int(x), int(y)) for x, y in trace.agent_pos[0, members])
            teams.append(TeamConfig(team, accounts, starts))
        return WorldConfig(
            width=trace.width,
            height=trace.height,
            obstacles=trace.obstacles,
            corrals=trace.corrals,
            teams=tuple(teams),
            cows=tuple((int(x), int(y)) for x, y in trace.cow_pos[0]),
            weights=weights,
            p_fail=SERVER_P_FAIL,
            # The server blurs a cell when abs(nextInt()) < fogprobability: p = f / 2^31.
            p_distort=float(params.get("fogprobability", 10)) / 2**31,
            line_of_sight=int(params.get("lineOfSight", 17)),
            steps=max(1, trace.n_lines - 1),
            cow_period=int(params.get("cowSpeed", 3)),
            scoring=ScoringProfile.MASSIM2011,
            rules=RulesProfile.MASSIM2011,
            name=trace.name,
        )
    except (ConfigError, TypeError, ValueError) as exc:
        msg = f"{trace.path}: the traced world is not a valid config: {exc}"
        raise RecordingError(msg) from None


__all__ = ["SERVER_P_FAIL", "WorldTrace", "load_trace", "trace_config"]
