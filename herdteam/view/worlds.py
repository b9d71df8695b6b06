"""Whole-world inputs: a fake_massim world log and a real server's world trace.

Both hold every agent and every cow at every step, so the game they give has no fog
(``first_seen`` is None) and both teams' scores.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from fake_massim.worldlog import WorldAnnotation, WorldLogHeader, WorldSnapshot, iter_world_log
from herdteam.errors import RecordingError
from herdteam.view.game import (
    ABSENT,
    AgentSlot,
    Game,
    NoteTable,
    SourceKind,
    check_frames,
    check_grid,
    empty_positions,
)


def game_from_world_log(path: Path) -> Game:
    header: WorldLogHeader | None = None
    snaps: list[WorldSnapshot] = []
    annotations: list[WorldAnnotation] = []
    for item in iter_world_log(path):
        if isinstance(item, WorldLogHeader):
            header = item
        elif isinstance(item, WorldAnnotation):
            annotations.append(item)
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
    notes = _notes(path, header, slots, annotations)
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
        behaviours=tuple(notes.behaviours),
        notes=notes.sorted_notes(),
        roles=tuple(notes.roles),
        warnings=[f"{path}: the log starts at step {first}"] if first else [],
    )


def _notes(
    path: Path,
    header: WorldLogHeader,
    slots: tuple[AgentSlot, ...],
    annotations: list[WorldAnnotation],
) -> NoteTable:
    """The log's annotation records as the game's notes (agents by username)."""
    slot_of = {s.name: i for i, s in enumerate(slots)}
    table = NoteTable(header.width, header.height, {c: i for i, c in enumerate(header.cow_ids)})
    for a in annotations:
        if a.agent not in slot_of:
            raise RecordingError(f"{path}: an annotation of {a.agent!r}, not an agent of the log")
        table.add(slot_of[a.agent], a.step, a.behaviour, a.role, a.target, a.herd)
    return table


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
    """A real server's world trace, read by :func:`fake_massim.traces.load_trace`."""
    from fake_massim.traces import load_trace

    trace = load_trace(path)
    check_frames(path, trace.n_lines, trace.n_lines)
    check_grid(path, trace.width, trace.height)
    cows = trace.cow_pos.astype(np.int16)
    cows[trace.cow_hidden] = ABSENT  # stacked on another cow's cell: nobody sees it
    teams = [*trace.teams[:2], "", ""]
    return Game(
        title=f"{trace.name}: {teams[0]} vs {teams[1]}",
        kind=SourceKind.WORLD_TRACE,
        width=trace.width,
        height=trace.height,
        teams=(teams[0], teams[1]),
        corrals=(trace.corrals[0], trace.corrals[1]),
        obstacles=trace.obstacles,
        agents=tuple(
            AgentSlot(name, int(team))
            for name, team in zip(trace.agent_names, trace.agent_team.tolist(), strict=True)
        ),
        cow_ids=tuple(str(i) for i in range(trace.n_cows)),  # the trace lists cows by id
        agent_pos=trace.agent_pos.astype(np.int16),
        cow_pos=cows,
        scores=trace.scores.astype(np.int32),
    )
