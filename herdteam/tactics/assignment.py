"""Which agents work which herd, carried from step to step.

Herds are re-clustered every step, so a herd has no identity of its own; a group of
agents follows *its* herd by the cows they share (the herd of this step holding most of
the group's cows of the last step). Groups are then resized to what each herd wants: the
farthest members are let go when a herd shrinks, the nearest free agents recruited when
it grows or is new. Herds are staffed in the order given (the caller's ranking), so the
best herds get agents first; agents nobody needs stay free (to explore).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Generic, Protocol, TypeVar

from herdteam import numerics

Point = tuple[float, float]


class HerdLike(Protocol):
    @property
    def ids(self) -> tuple[str, ...]: ...

    @property
    def gcm(self) -> Point: ...


H = TypeVar("H", bound=HerdLike)


@dataclass(slots=True)
class Group:
    """Agents working one herd: ``cows`` are the herd's cow ids of the last step,
    ``track`` the herd's centre over the last steps, ``turn`` the angle (degrees) the
    formation is turned by while the herd is stuck (:meth:`turn_when_stuck`)."""

    members: list[str]
    cows: set[str]
    track: deque[tuple[int, Point]] = field(default_factory=lambda: deque(maxlen=64))
    turn: float = 0.0
    turns: int = 0

    def turn_when_stuck(
        self, step: int, ready: bool, window: int, move: float, angle: float, limit: float
    ) -> float:
        """The Jason team's stall rule: when the herd's centre moved less than ``move``
        cells over the last ``window`` steps with the group in position (``ready``; time
        spent getting there does not count), turn the formation by ``angle`` more,
        alternating sides (+a, -a, +2a, -2a ... up to ``limit``); when it moves twice
        that, straighten it again. Returns the current turn."""
        if not self.track:
            return self.turn
        if not ready:
            last = self.track[-1]
            self.track.clear()
            self.track.append(last)
            return self.turn
        now = self.track[-1][1]
        old = [p for s, p in self.track if s <= step - window]
        if not old:
            return self.turn
        moved = numerics.dist(old[-1], now)
        if moved < move:
            self.turns += 1
            k = (self.turns + 1) // 2
            self.turn = math.copysign(min(limit, angle * k), 1.0 if self.turns % 2 else -1.0)
            self.track.clear()
            self.track.append((step, now))
        elif moved >= 2 * move:
            self.turn, self.turns = 0.0, 0
        return self.turn


class HerdGroups(Generic[H]):
    """The groups of one team (see the module docstring)."""

    def __init__(self) -> None:
        self.groups: list[Group] = []

    def assign(
        self,
        herds: Sequence[H],
        positions: Mapping[str, tuple[int, int]],
        wanted: Callable[[H], int],
        step: int,
    ) -> list[tuple[Group, H]]:
        """Groups for ``herds`` (ranked best first) at ``step``; ``positions`` of the
        agents present; ``wanted(herd)``: how many agents the herd should have."""
        names = sorted(positions)
        index = {id(h): k for k, h in enumerate(herds)}
        matched: dict[int, Group] = {}
        for g in self.groups:
            g.members = [a for a in g.members if a in positions]
            best, best_shared = -1, 0
            for k, h in enumerate(herds):
                shared = len(g.cows.intersection(h.ids))
                if k not in matched and shared > best_shared:
                    best, best_shared = k, shared
            if best >= 0 and g.members:
                matched[best] = g
        busy = {a for g in matched.values() for a in g.members}
        free = [a for a in names if a not in busy]
        out: list[tuple[Group, H]] = []
        for k, h in enumerate(herds):
            g = matched.get(k) or Group([], set())
            want = max(0, wanted(h))
            g.members.sort(key=lambda a: (numerics.fixed_dist(positions[a], h.gcm), a))
            free.extend(g.members[want:])
            del g.members[want:]
            matched[k] = g
        free.sort()
        for h in herds:
            g = matched[index[id(h)]]
            need = max(0, wanted(h)) - len(g.members)
            if need > 0 and free:
                free.sort(key=lambda a: (numerics.fixed_dist(positions[a], h.gcm), a))
                g.members.extend(free[:need])
                del free[:need]
            if g.members:
                g.cows = set(h.ids)
                g.track.append((step, h.gcm))
                out.append((g, h))
        self.groups = [g for g, _ in out]
        return out
