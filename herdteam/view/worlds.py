"""Whole-world inputs: a fake_massim world log and a real server's world trace.

Both hold every agent and every cow at every step, so the game they give has no fog
(``first_seen`` is None) and both teams' scores.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from fake_massim.config import Rect
from fake_massim.worldlog import WorldLogHeader, WorldSnapshot, iter_world_log
from herdteam.errors import RecordingError
from herdteam.recording import read_bytes
from herdteam.view.game import (
    ABSENT,
    AgentSlot,
    Game,
    SourceKind,
    check_frames,
    check_grid,
    empty_positions,
)


def game_from_world_log(path: Path) -> Game:
    header: WorldLogHeader | None = None
    snaps: list[WorldSnapshot] = []
    for item in iter_world_log(path):
        if isinstance(item, WorldLogHeader):
            header = item
        else:
            snaps.append(item)
    if header is None:
        raise RecordingError(f"{path}: empty world log")
    if not snaps:
        raise RecordingError(f"{path}: the world log has a header but no step")
    frames = max(s.played for s in snaps) + 1
    check_frames(path, frames, len(snaps))
    if min(s.played for s in snaps) < 0:
        raise RecordingError(f"{path}: a negative step number")
    check_grid(path, header.width, header.height)
    slots = tuple(AgentSlot(user, t) for t, (_, users) in enumerate(header.teams) for user in users)
    agents = empty_positions(frames, len(slots))
    cows = empty_positions(frames, len(header.cow_ids))
    scores = np.zeros((frames, 2), dtype=np.int32)
    known = np.zeros((frames,), dtype=np.bool_)
    for s in snaps:
        if len(s.agents) != len(slots) or len(s.cows) != len(header.cow_ids):
            raise RecordingError(f"{path}: step {s.played} does not match the header's agents/cows")
        agents[s.played] = s.agents
        cows[s.played] = [(ABSENT, ABSENT) if c is None else c for c in s.cows]
        scores[s.played] = s.scores
        known[s.played] = True
    first = min(s.played for s in snaps)
    for arr in (agents, cows, scores):
        arr[:first] = arr[first]  # a log without the initial state: show the first one
    _carry_frames(known, agents, cows, scores)
    names = [*(n for n, _ in header.teams), "", ""]
    return Game(
        title=f"{header.name}: {names[0]} vs {names[1]}",
        kind=SourceKind.WORLD_LOG,
        width=header.width,
        height=header.height,
        teams=(names[0], names[1]),
        corrals=(header.corrals[0], header.corrals[1]),
        obstacles=header.obstacles,
        agents=slots,
        cow_ids=header.cow_ids,
        agent_pos=agents,
        cow_pos=cows,
        scores=scores,
        warnings=[f"{path}: the log starts at step {first}"] if first else [],
    )


def _carry_frames(known: np.ndarray, *arrays: np.ndarray) -> None:
    """Frames no line wrote (a gap in the log) repeat the frame before them."""
    for t in np.nonzero(~known)[0].tolist():
        if t > 0:
            for arr in arrays:
                arr[t] = arr[t - 1]


# --- real-server world traces (shared/world-traces) ------------------------------------


def is_world_trace(first: Any) -> bool:
    return isinstance(first, dict) and {"step", "grid", "agents", "cows", "teams"} <= set(first)


def game_from_world_trace(path: Path) -> Game:
    lines = [ln for ln in read_bytes(path).split(b"\n") if ln.strip()]
    if not lines:
        raise RecordingError(f"{path}: empty file")
    try:
        return _trace_game(path, [json.loads(ln) for ln in lines])
    except RecordingError:
        raise
    except (ValueError, KeyError, TypeError, IndexError, OverflowError) as exc:
        raise RecordingError(
            f"{path}: not a readable world trace ({type(exc).__name__}: {exc})"
        ) from None


def _trace_game(path: Path, rows: list[dict[str, Any]]) -> Game:
    first = rows[0]
    if not is_world_trace(first):
        raise RecordingError(f"{path}: line 1 is not a world trace's first line")
    width, height = int(first["grid"][0]), int(first["grid"][1])
    teams = [*[str(t) for t in first["teams"]][:2], "", ""]
    team_index = {name: i for i, name in enumerate(teams[:2])}
    corrals: list[Rect | None] = [None, None]
    for corral in first["corrals"].values():
        i = team_index.get(str(corral["team"]))
        if i is not None:
            (x0, x1), (y0, y1) = corral["x"], corral["y"]
            corrals[i] = Rect(int(x0), int(y0), int(x1), int(y1))
    slots = tuple(
        AgentSlot(str(a["name"]), team_index.get(str(a["team"]), 1)) for a in first["agents"]
    )
    slot_of = {s.name: i for i, s in enumerate(slots)}
    cow_ids = tuple(str(c["id"]) for c in first["cows"])
    cow_of = {c: i for i, c in enumerate(cow_ids)}
    frames = max(int(r["step"]) for r in rows) + 1
    check_frames(path, frames, len(rows))
    check_grid(path, width, height)
    agents = empty_positions(frames, len(slots))
    cows = empty_positions(frames, len(cow_ids))
    scores = np.zeros((frames, 2), dtype=np.int32)
    known = np.zeros((frames,), dtype=np.bool_)
    for r in rows:
        t = int(r["step"])
        if t < 0:
            raise RecordingError(f"{path}: negative step {t}")
        for a in r["agents"]:
            agents[t, slot_of[str(a["name"])]] = (int(a["x"]), int(a["y"]))
        for c in r["cows"]:
            if not c.get("hidden"):  # stacked on another cow's cell: nobody sees it
                cows[t, cow_of[str(c["id"])]] = (int(c["x"]), int(c["y"]))
        for name, score in r["scores"].items():
            if name in team_index:
                scores[t, team_index[name]] = int(score)
        known[t] = True
    _carry_frames(known, agents, cows, scores)
    return Game(
        title=f"{first.get('simulation', path.name)}: {teams[0]} vs {teams[1]}",
        kind=SourceKind.WORLD_TRACE,
        width=width,
        height=height,
        teams=(teams[0], teams[1]),
        corrals=(corrals[0], corrals[1]),
        obstacles=tuple((int(x), int(y)) for x, y in first["obstacles"]),
        agents=slots,
        cow_ids=cow_ids,
        agent_pos=agents,
        cow_pos=cows,
        scores=scores,
    )
