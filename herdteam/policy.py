"""The narrow interface between the runtime (timing, sockets) and decision code.

A :class:`TeamPolicy` decides for the whole team at once: the runtime gathers the
perceptions of one step (one per connected agent), folds them into the shared
:class:`~herdteam.teamview.TeamView`, then calls :meth:`TeamPolicy.act` and sends the
actions. Everything behind ``act`` is pure and synchronous; randomness comes only from
the ``numpy.random.Generator`` handed to :meth:`TeamPolicy.start`. The in-process
experiment driver calls exactly the same methods, which is why live play and training
produce the same actions for the same seed.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from herdteam.protocol.messages import MOVES, Direction, Perception, SimStart
from herdteam.teamview import TeamView


@dataclass(frozen=True, slots=True)
class AgentNote:
    """What one agent was doing at a step, for viewers and logs (all optional): its
    ``behaviour`` (one of the paper's six in lower case, e.g. ``solo_herding``), its
    ``role`` in the team (``herding``, ``walking``, ``exploring``, ``guarding``,
    ``scouting`` ...), the ``target`` cell it heads or drives its herd to, and the ids of
    the cows of its ``herd``. A policy that can say it has a ``notes()`` method returning
    one per agent of its last :meth:`TeamPolicy.act` (see :func:`notes_of`)."""

    behaviour: str | None = None
    role: str | None = None
    target: tuple[int, int] | None = None
    herd: tuple[str, ...] = ()


def notes_of(policy: object) -> Mapping[str, AgentNote]:
    """The policy's notes on its last decision, if it writes any (an empty mapping if not)."""
    method = getattr(policy, "notes", None)
    if method is None:
        return {}
    got: Mapping[str, AgentNote] = method()
    return got


@runtime_checkable
class TeamPolicy(Protocol):
    """Decision code for a team of agents (player agents plus their coordinator)."""

    name: str

    def start(self, sim: SimStart, agents: Sequence[str], rng: np.random.Generator) -> None:
        """A simulation starts; ``agents`` are the team's account names, in order."""

    def act(self, view: TeamView, perceptions: Mapping[str, Perception]) -> dict[str, Direction]:
        """One step: an action for (at least) every agent in ``perceptions``."""

    def end(self, score: int | None) -> None:
        """The simulation ended (``score`` from sim-end, or None if unknown)."""


class RandomPolicy:
    """Uniformly random moves (the recordings' agents played like this)."""

    name = "random"

    def __init__(self) -> None:
        self._rng = np.random.default_rng(0)

    def start(self, sim: SimStart, agents: Sequence[str], rng: np.random.Generator) -> None:
        self._rng = rng

    def act(self, view: TeamView, perceptions: Mapping[str, Perception]) -> dict[str, Direction]:
        picks = self._rng.integers(0, len(MOVES), size=len(perceptions))
        return {name: MOVES[int(i)] for name, i in zip(sorted(perceptions), picks, strict=True)}

    def end(self, score: int | None) -> None:
        return None
