"""What our team saw: a game from our agents' session recordings (or one raw stream).

Each account's recording holds that agent's perceptions; the union of the six views at a
step is what the team saw. Our agents are known by name; enemy agents appear only as
anonymous cells, so they fill slots matched step to step by distance. Cows are shown
where some agent sees them this step. ``first_seen`` says from which step a cell was
seen, so the page greys what the team has not seen yet. The opponent's score is not in
an agent's perception: it stays unknown.
"""

from __future__ import annotations

import re
from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np

from fake_massim.config import MAX_GRID, Rect
from herdteam.errors import HerdteamError, RecordingError
from herdteam.protocol.codec import decode_server_message
from herdteam.protocol.messages import Content, Perception, RequestAction, SimStart
from herdteam.recording import Annotation, Frame, Session, Way
from herdteam.view.game import (
    ABSENT,
    UNKNOWN_SCORE,
    AgentSlot,
    Cell,
    Game,
    NoteTable,
    SourceKind,
    carry_forward,
    check_frames,
    empty_positions,
)

_KNOWN_MASK = np.uint8(Content.UNKNOWN)
_OBSTACLE = np.uint8(Content.OBSTACLE)
_ENEMY_CORRAL = np.uint8(Content.CORRAL_ENEMY)
_ENEMY = np.uint8(Content.ENEMY)


@dataclass(slots=True)
class _Sim:
    start: SimStart
    begin: int  # index of the sim-start among the session's entries
    perceptions: dict[int, Perception] = field(default_factory=dict)
    annotations: list[Annotation] = field(default_factory=list)


def _simulations(session: Session) -> list[_Sim]:
    """The session's simulations, each with its perceptions by step (first one wins)."""
    sims: list[_Sim] = []
    for i, entry in enumerate(session.entries):
        if not isinstance(entry, Frame) or entry.way is not Way.RECV:
            continue
        if b"sim-start" not in entry.data[:300] and b"request-action" not in entry.data[:300]:
            continue
        try:
            msg = decode_server_message(entry.data)
        except HerdteamError:
            continue  # an undecodable frame: `herdteam replay` reports those
        if isinstance(msg, SimStart):
            if sims and sims[-1].start.sim_id == msg.sim_id and _same_world(sims[-1].start, msg):
                continue  # a reconnect re-sends the running simulation's sim-start
            sims.append(_Sim(msg, i))
        elif isinstance(msg, RequestAction) and sims:
            sims[-1].perceptions.setdefault(msg.perception.step, msg.perception)
    for note in session.annotations:
        owner = [s for s in sims if s.begin < note.position]
        if owner:
            owner[-1].annotations.append(note)
    return sims


def _same_world(a: SimStart, b: SimStart) -> bool:
    return (a.opponent, a.steps, a.gsizex, a.gsizey) == (b.opponent, b.steps, b.gsizex, b.gsizey)


def team_name(accounts: Iterable[str]) -> str:
    """``participant1..6`` -> ``participant``; the accounts' common name without digits."""
    names = list(accounts)
    prefix = names[0] if names else ""
    for n in names[1:]:
        while not n.startswith(prefix):
            prefix = prefix[:-1]
    return re.sub(r"[\d_\-.]+$", "", prefix) or "ours"


def game_from_sessions(sessions: list[Session], sim: int, kind: SourceKind) -> Game:
    """The ``sim``-th simulation (1-based) seen through the given accounts' recordings."""
    per_account = sorted(
        ((s.account or s.source, _simulations(s)) for s in sessions), key=lambda a: a[0]
    )
    count = max((len(sims) for _, sims in per_account), default=0)
    if count == 0:
        raise RecordingError("no simulation found (no sim-start message in the recording)")
    if not 1 <= sim <= count:
        raise RecordingError(f"--sim {sim}: the recording has {count} simulation(s)")
    chosen = [(name, sims[sim - 1]) for name, sims in per_account if len(sims) >= sim]
    start = chosen[0][1].start
    corrals = {
        (s.start.corralx0, s.start.corraly0, s.start.corralx1, s.start.corraly1) for _, s in chosen
    }
    if len(corrals) > 1:
        raise RecordingError(
            "recordings of more than one team (different corrals): give one team's"
        )
    if not (0 < start.gsizex <= MAX_GRID and 0 < start.gsizey <= MAX_GRID):
        raise RecordingError(f"sim-start gives an impossible grid {start.gsizex}x{start.gsizey}")
    steps = [t for _, s in chosen for t in s.perceptions]
    if not steps:
        raise RecordingError(f"simulation {sim} has no perception (no request-action)")
    if min(steps) < 0:
        raise RecordingError(f"simulation {sim}: a negative step number")
    check_frames(f"simulation {sim}", max(steps) + 1, len(steps))
    builder = _TeamSight(start, max(steps) + 1, [name for name, _ in chosen])
    for t in range(builder.frames):
        builder.add_frame(t, [(a, s.perceptions.get(t)) for a, (_, s) in enumerate(chosen)])
    for a, (_, s) in enumerate(chosen):
        builder.add_notes(a, s.annotations)
    return builder.game(kind, count)


class _TeamSight:
    """Accumulates the team's view frame by frame."""

    def __init__(self, start: SimStart, frames: int, accounts: list[str]) -> None:
        self.start = start
        self.frames = frames
        self.w, self.h = start.gsizex, start.gsizey
        self.accounts = accounts
        self.ours = empty_positions(frames, len(accounts))
        self.ours_known = np.zeros((frames, len(accounts)), dtype=np.bool_)
        self.enemies: list[list[Cell | None]] = []  # per frame, per enemy slot
        self.cow_index: dict[str, int] = {}
        self.cow_cells: list[dict[int, Cell]] = []  # per frame: cow index -> cell
        self.score = np.full(frames, UNKNOWN_SCORE, dtype=np.int32)
        self.first_seen = np.full((self.h, self.w), -1, dtype=np.int32)
        self.obstacle = np.zeros((self.h, self.w), dtype=np.bool_)
        self.enemy_corral = np.zeros((self.h, self.w), dtype=np.bool_)
        self.notes = NoteTable(self.w, self.h, self.cow_index)

    def add_frame(self, t: int, views: list[tuple[int, Perception | None]]) -> None:
        seen = [(a, p) for a, p in views if p is not None]
        enemy_cells: set[Cell] = set()
        cows: dict[int, Cell] = {}
        for a, p in seen:
            if 0 <= p.posx < self.w and 0 <= p.posy < self.h:
                self.ours[t, a] = p.position
                self.ours_known[t, a] = True
            self.score[t] = max(int(self.score[t]), p.score)
            inside = (p.xs >= 0) & (p.xs < self.w) & (p.ys >= 0) & (p.ys < self.h)
            xs, ys, contents = p.xs[inside], p.ys[inside], p.contents[inside]
            known = (contents & _KNOWN_MASK) == 0
            fresh = self.first_seen[ys[known], xs[known]] < 0
            self.first_seen[ys[known][fresh], xs[known][fresh]] = t
            self.obstacle[ys, xs] |= (contents & _OBSTACLE) != 0
            self.enemy_corral[ys, xs] |= (contents & _ENEMY_CORRAL) != 0
            hit = (contents & _ENEMY) != 0
            enemy_cells.update(zip(xs[hit].tolist(), ys[hit].tolist(), strict=True))
            for cow_id, x, y in p.cows:
                if 0 <= x < self.w and 0 <= y < self.h:
                    cows[self.cow_index.setdefault(cow_id, len(self.cow_index))] = (x, y)
        if not seen and t > 0:  # nobody perceived this step: keep the last picture
            self.score[t] = self.score[t - 1]
            self.enemies.append(list(self.enemies[-1]))
            self.cow_cells.append(dict(self.cow_cells[-1]))
            return
        self.enemies.append(_match_slots(self.enemies[-1] if self.enemies else [], enemy_cells))
        self.cow_cells.append(cows)

    def add_notes(self, slot: int, notes: list[Annotation]) -> None:
        for n in sorted(notes, key=lambda n: n.step):
            self.notes.add(slot, n.step, n.behaviour, n.role, n.target, n.herd)

    def game(self, kind: SourceKind, simulations: int) -> Game:
        carry_forward(self.ours, self.ours_known)
        n_enemies = max((len(e) for e in self.enemies), default=0)
        enemies = empty_positions(self.frames, n_enemies)
        for t, seen in enumerate(self.enemies):
            for i, cell in enumerate(seen):
                if cell is not None:
                    enemies[t, i] = cell
        cows = empty_positions(self.frames, len(self.cow_index))
        for t, cells in enumerate(self.cow_cells):
            for i, cell in cells.items():
                cows[t, i] = cell
        names = (team_name(self.accounts), self.start.opponent or "opponent")
        slots = tuple(AgentSlot(a, 0) for a in self.accounts) + tuple(
            AgentSlot(f"{names[1]} (seen)", 1) for _ in range(n_enemies)
        )
        s = self.start
        scores = np.stack([self.score, np.full(self.frames, UNKNOWN_SCORE, np.int32)], axis=1)
        return Game(
            title=f"simulation {s.sim_id}: {names[0]} vs {names[1]}, as {names[0]} saw it",
            kind=kind,
            width=self.w,
            height=self.h,
            teams=names,
            corrals=(
                Rect(s.corralx0, s.corraly0, s.corralx1, s.corraly1),
                _bounding(self.enemy_corral),
            ),
            obstacles=_cells(self.obstacle),
            agents=slots,
            cow_ids=tuple(self.cow_index),
            agent_pos=np.concatenate([self.ours, enemies], axis=1),
            cow_pos=cows,
            scores=scores,
            first_seen=self.first_seen,
            behaviours=tuple(self.notes.behaviours),
            notes=self.notes.sorted_notes(),
            roles=tuple(self.notes.roles),
            simulations=simulations,
        )


def _cells(mask: np.ndarray) -> tuple[Cell, ...]:
    ys, xs = np.nonzero(mask)
    return tuple(sorted(zip(xs.tolist(), ys.tolist(), strict=True)))


def _bounding(mask: np.ndarray) -> Rect | None:
    ys, xs = np.nonzero(mask)
    if len(xs) == 0:
        return None
    return Rect(int(xs.min()), int(ys.min()), int(xs.max()), int(ys.max()))


def _match_slots(previous: list[Cell | None], cells: set[Cell]) -> list[Cell | None]:
    """Put this step's enemy cells into slots: each keeps the slot of an enemy it could
    have stepped from (one cell away), the rest take free slots or new ones."""
    slots: list[Cell | None] = [None] * len(previous)
    left = sorted(cells)
    for i, old in enumerate(previous):
        if old is None:
            continue
        near = [c for c in left if max(abs(c[0] - old[0]), abs(c[1] - old[1])) <= 1]
        if near:
            best = min(near, key=lambda c: (abs(c[0] - old[0]) + abs(c[1] - old[1]), c))
            slots[i] = best
            left.remove(best)
    for c in left:
        free = [
            i
            for i, v in enumerate(slots)
            if v is None and (i >= len(previous) or previous[i] is None)
        ]
        free = free or [i for i, v in enumerate(slots) if v is None]
        if free:
            slots[free[0]] = c
        else:
            slots.append(c)
    return slots


__all__ = ["ABSENT", "game_from_sessions", "team_name"]
