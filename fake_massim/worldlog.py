"""A per-step recording of the world (agents, cows, scores) as JSON lines, and its reader.

For viewing and statistics, not for replaying the dynamics. The first line is a header
(grid, corrals, teams, obstacles, cow ids, scoring); every further line is one
:class:`WorldSnapshot`, the state after ``played`` steps (0 = the initial state)::

    with WorldLogWriter.open(path, world) as log:
        log.record(world)                 # initial state
        while not world.finished:
            world.step(actions)
            log.record(world)
    header, snapshots = read_world_log(path)
    series = herded_series(header, snapshots)   # fraction of cows herded per team per step

A log may also hold annotation records (optional, for viewers: what a team's policy said
an agent was doing, see :meth:`WorldLogWriter.annotate`), one whenever the agent's note
changes; each holds until the agent's next, and one with only ``agent`` and ``step``
clears it::

    {"annotate": 1, "agent": "participant3", "step": 12, "behaviour": "group_herding",
     "role": "herding", "target": [14, 60], "herd": ["3", "17"]}

``step`` is the perception step the agent decided on (the snapshot with ``played`` equal
to it is what the agent perceived). The format's version stays 1: a log without
annotations is what it always was; readers before these records reject a log with one.
"""

from __future__ import annotations

import json
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import IO, Any

from fake_massim.config import Cell, Rect, ScoringProfile
from fake_massim.core import World
from herdteam.errors import RecordingError

FORMAT = "fake_massim.worldlog"
VERSION = 1
ANNOTATION_VERSION = 1


@dataclass(frozen=True, slots=True)
class WorldLogHeader:
    name: str
    width: int
    height: int
    corrals: tuple[Rect, Rect]
    teams: tuple[tuple[str, tuple[str, ...]], ...]  # (team name, usernames)
    obstacles: tuple[Cell, ...]
    cow_ids: tuple[str, ...]
    scoring: ScoringProfile
    steps: int


@dataclass(frozen=True, slots=True)
class WorldSnapshot:
    played: int  # steps played so far
    agents: tuple[Cell, ...]  # per agent, in agent index order
    cows: tuple[Cell | None, ...]  # per cow id; None once removed (protocol2008)
    scores: tuple[int, int]
    in_corral: tuple[int, int]  # live cows standing in each corral
    removed: tuple[int, int]  # cows removed into each corral so far


@dataclass(frozen=True, slots=True)
class WorldAnnotation:
    """An agent's note from ``step`` on (all but ``agent`` and ``step`` optional)."""

    agent: str  # the username, as the header lists it
    step: int
    behaviour: str | None = None
    role: str | None = None
    target: Cell | None = None
    herd: tuple[str, ...] = ()


def header_of(world: World) -> WorldLogHeader:
    cfg = world.config
    return WorldLogHeader(
        name=cfg.name,
        width=cfg.width,
        height=cfg.height,
        corrals=cfg.corrals,
        teams=tuple((t.name, tuple(a.username for a in t.accounts)) for t in cfg.teams),
        obstacles=cfg.obstacles,
        cow_ids=world.cow_ids,
        scoring=cfg.scoring,
        steps=cfg.steps,
    )


def snapshot_of(world: World) -> WorldSnapshot:
    agents = tuple((x, y) for x, y in world.agent_pos.tolist())
    alive = world.cow_alive.tolist()
    cows = tuple(
        (p[0], p[1]) if a else None for p, a in zip(world.cow_pos.tolist(), alive, strict=True)
    )
    return WorldSnapshot(
        world.step_index, agents, cows, world.scores, world.cows_in_corrals(), world.removed_total
    )


def _header_json(h: WorldLogHeader) -> dict[str, Any]:
    return {
        "format": FORMAT,
        "version": VERSION,
        "name": h.name,
        "width": h.width,
        "height": h.height,
        "corrals": [[r.x0, r.y0, r.x1, r.y1] for r in h.corrals],
        "teams": [{"name": n, "agents": list(users)} for n, users in h.teams],
        "obstacles": [list(c) for c in h.obstacles],
        "cow_ids": list(h.cow_ids),
        "scoring": h.scoring.value,
        "steps": h.steps,
    }


def _snapshot_json(s: WorldSnapshot) -> dict[str, Any]:
    return {
        "played": s.played,
        "agents": [list(c) for c in s.agents],
        "cows": [None if c is None else list(c) for c in s.cows],
        "scores": list(s.scores),
        "in_corral": list(s.in_corral),
        "removed": list(s.removed),
    }


def _annotation_json(a: WorldAnnotation) -> dict[str, Any]:
    rec: dict[str, Any] = {"annotate": ANNOTATION_VERSION, "agent": a.agent, "step": a.step}
    if a.behaviour is not None:
        rec["behaviour"] = a.behaviour
    if a.role is not None:
        rec["role"] = a.role
    if a.target is not None:
        rec["target"] = list(a.target)
    if a.herd:
        rec["herd"] = list(a.herd)
    return rec


class WorldLogWriter:
    """Appends one JSON line per :meth:`record`; flushes each line so readers can follow."""

    def __init__(self, stream: IO[str], header: WorldLogHeader) -> None:
        self._stream = stream
        self.header = header
        self._write(_header_json(header))

    @classmethod
    def open(cls, path: str | Path, world: World) -> WorldLogWriter:
        return cls(Path(path).open("w", encoding="utf-8"), header_of(world))

    def _write(self, obj: dict[str, Any]) -> None:
        self._stream.write(json.dumps(obj, separators=(",", ":")) + "\n")
        self._stream.flush()

    def record(self, world: World) -> WorldSnapshot:
        snap = snapshot_of(world)
        self._write(_snapshot_json(snap))
        return snap

    def annotate(
        self,
        agent: str | int,
        step: int,
        behaviour: str | None = None,
        role: str | None = None,
        target: tuple[int, int] | None = None,
        herd: Sequence[str] = (),
    ) -> WorldAnnotation:
        """An annotation record: what agent ``agent`` (its username, or its index in the
        header's agent order) was doing from ``step`` on (see the module docstring)."""
        name = self._agent_name(agent)
        note = WorldAnnotation(
            name,
            int(step),
            behaviour,
            role,
            None if target is None else (int(target[0]), int(target[1])),
            tuple(str(c) for c in herd),
        )
        self._write(_annotation_json(note))
        return note

    def _agent_name(self, agent: str | int) -> str:
        names = [u for _, users in self.header.teams for u in users]
        if isinstance(agent, int):
            if not 0 <= agent < len(names):
                raise ValueError(f"no agent {agent} (the log has {len(names)})")
            return names[agent]
        if agent not in names:
            raise ValueError(f"no agent {agent!r} in the log's teams")
        return agent

    def close(self) -> None:
        self._stream.close()

    def __enter__(self) -> WorldLogWriter:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


def _pair(v: Any) -> tuple[int, int]:
    return (int(v[0]), int(v[1]))


def _parse_header(obj: Any) -> WorldLogHeader:
    if not isinstance(obj, dict) or obj.get("format") != FORMAT:
        raise RecordingError("not a fake_massim world log (bad or missing header)")
    if obj.get("version") != VERSION:
        raise RecordingError(f"world log version {obj.get('version')!r}, expected {VERSION}")
    r0, r1 = (Rect(*map(int, r)) for r in obj["corrals"])
    return WorldLogHeader(
        name=str(obj["name"]),
        width=int(obj["width"]),
        height=int(obj["height"]),
        corrals=(r0, r1),
        teams=tuple((str(t["name"]), tuple(map(str, t["agents"]))) for t in obj["teams"]),
        obstacles=tuple(_pair(c) for c in obj["obstacles"]),
        cow_ids=tuple(map(str, obj["cow_ids"])),
        scoring=ScoringProfile(obj["scoring"]),
        steps=int(obj["steps"]),
    )


def _parse_snapshot(obj: Any) -> WorldSnapshot:
    return WorldSnapshot(
        played=int(obj["played"]),
        agents=tuple(_pair(c) for c in obj["agents"]),
        cows=tuple(None if c is None else _pair(c) for c in obj["cows"]),
        scores=_pair(obj["scores"]),
        in_corral=_pair(obj["in_corral"]),
        removed=_pair(obj["removed"]),
    )


def _parse_annotation(obj: dict[str, Any], header: WorldLogHeader | None) -> WorldAnnotation:
    agent = obj["agent"]
    if isinstance(agent, int) and not isinstance(agent, bool) and header is not None:
        names = [u for _, users in header.teams for u in users]
        agent = names[agent]
    if not isinstance(agent, str):
        raise TypeError("'agent' must be a username or an agent index")
    step = obj["step"]
    if isinstance(step, bool) or not isinstance(step, int):
        raise TypeError("'step' must be an integer")
    behaviour, role, target = obj.get("behaviour"), obj.get("role"), obj.get("target")
    herd = obj.get("herd", [])
    if not isinstance(herd, list):
        raise TypeError("'herd' must be a list of cow ids")
    return WorldAnnotation(
        agent,
        step,
        None if behaviour is None else str(behaviour),
        None if role is None else str(role),
        None if target is None else _pair(target),
        tuple(str(c) for c in herd),
    )


WorldLogItem = WorldLogHeader | WorldSnapshot | WorldAnnotation


def iter_world_log(path: str | Path) -> Iterator[WorldLogItem]:
    """The header, then every snapshot and annotation in file order. An annotation of a
    newer version than this reader's is skipped. A cut-off last line (a writer still
    running or killed mid-line) is skipped; any other unreadable line raises
    RecordingError."""
    text = Path(path).read_text(encoding="utf-8")
    lines = text.split("\n")
    complete = text.endswith("\n")
    header: WorldLogHeader | None = None
    for n, line in enumerate(lines, start=1):
        if not line:
            continue
        try:
            obj = json.loads(line)
            if n == 1:
                header = _parse_header(obj)
                yield header
            elif isinstance(obj, dict) and "annotate" in obj:
                version = obj["annotate"]
                if isinstance(version, bool) or not isinstance(version, int) or version < 1:
                    raise TypeError("'annotate' must be a version number")
                if version > ANNOTATION_VERSION:
                    continue  # a newer writer's record: tolerated, not understood
                yield _parse_annotation(obj, header)
            else:
                yield _parse_snapshot(obj)
        except (ValueError, KeyError, TypeError, IndexError) as exc:
            if n == len(lines) and not complete:
                return
            raise RecordingError(f"{path}:{n}: unreadable world log line: {exc}") from None


def read_world_log(path: str | Path) -> tuple[WorldLogHeader, list[WorldSnapshot]]:
    """The header and the snapshots (annotations left out: :func:`iter_world_log`)."""
    items = list(iter_world_log(path))
    if not items or not isinstance(items[0], WorldLogHeader):
        raise RecordingError(f"{path}: empty world log")
    snaps = [s for s in items[1:] if isinstance(s, WorldSnapshot)]
    return items[0], snaps


def herded_series(
    header: WorldLogHeader, snapshots: list[WorldSnapshot]
) -> list[tuple[int, float, float]]:
    """(steps played, fraction herded into corral 0, into corral 1) per snapshot.

    Same definition as :meth:`World.herded`: cows standing in the corral (massim2011) or
    cows removed so far (protocol2008), over the initial number of cows.
    """
    n = max(1, len(header.cow_ids))
    cumulative = header.scoring is ScoringProfile.PROTOCOL2008
    out = []
    for s in snapshots:
        got = s.removed if cumulative else s.in_corral
        out.append((s.played, got[0] / n, got[1] / n))
    return out


__all__ = [
    "WorldAnnotation",
    "WorldLogHeader",
    "WorldLogWriter",
    "WorldSnapshot",
    "header_of",
    "herded_series",
    "iter_world_log",
    "read_world_log",
    "snapshot_of",
]
