"""A league game of several simulations (``--simulations N``): a contest match.

Each team is one policy object for the whole match (wrapped in one
:class:`~herdteam.experiments.tournament.play.Witness`), told ``end()`` and ``start()``
between the simulations, in process exactly as over TCP, where one team core lives
through the connection session: a learning team starts simulation k+1 from the tables
simulation k left. The record keeps every simulation as a game record of its own (map,
world seed, each team's corral and score) and the match's winner, the team that won more
simulations (a draw on equal wins, as MAPC 2008 scored a match).
"""

from __future__ import annotations

import tempfile
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from fake_massim.config import WorldConfig
from fake_massim.core import World
from herdteam.errors import HerdteamError
from herdteam.experiments.jobs import Sink
from herdteam.experiments.tournament.play import (
    PROGRESS_EVERY,
    GameRecord,
    TeamRecord,
    Witness,
    annotator,
    open_world_log,
    witnesses,
    write_page,
)
from herdteam.experiments.tournament.spec import Game
from herdteam.policy import AgentNote


@dataclass(frozen=True, slots=True)
class MatchRecord:
    settings: dict[str, Any]  # Game.settings() of the match
    simulations: tuple[GameRecord, ...]  # in order; their settings: simulation, map, seed
    seconds: float
    # over TCP, by team slot over the whole match: fallbacks sent, actions the server
    # missed (see TeamRecord)
    fallbacks: tuple[int, int] = (0, 0)
    missed: tuple[int, int] = (0, 0)

    @property
    def policies(self) -> tuple[str, str]:
        """The league names by team slot (the same in every simulation)."""
        first, second = self.simulations[0].teams
        return first.policy, second.policy

    @property
    def steps(self) -> int:
        return sum(s.steps for s in self.simulations)

    def wins(self, policy: str) -> int:
        """The simulations ``policy`` won."""
        return sum(s.winner == policy for s in self.simulations)

    @property
    def winner(self) -> str | None:
        """The league name of the team that won more simulations; None: a draw."""
        first, second = self.policies
        a, b = self.wins(first), self.wins(second)
        return None if a == b else first if a > b else second

    @property
    def disturbed(self) -> bool:
        return any(self.fallbacks) or any(self.missed)

    def to_json(self) -> dict[str, Any]:
        return {
            "settings": self.settings,
            "simulations": [s.to_json() for s in self.simulations],
            "wins": {p: self.wins(p) for p in self.policies},
            "winner": self.winner,
            "steps": self.steps,
            "seconds": round(self.seconds, 3),
            "fallbacks": list(self.fallbacks),
            "missed": list(self.missed),
        }

    @classmethod
    def from_json(cls, d: Mapping[str, Any]) -> MatchRecord:
        sims = tuple(GameRecord.from_json(s) for s in d["simulations"])
        if not sims:
            raise ValueError("a match record without simulations")
        f0, f1 = (int(v) for v in d["fallbacks"])
        m0, m1 = (int(v) for v in d["missed"])
        return cls(dict(d["settings"]), sims, float(d["seconds"]), (f0, f1), (m0, m1))


def match_record(
    game: Game,
    worlds: Sequence[WorldConfig],
    witnesses: Sequence[Witness],
    outcomes: Sequence[tuple[Sequence[int], int]],
    seconds: float,
    fallbacks: Sequence[int] = (0, 0),
    missed: Sequence[int] = (0, 0),
) -> MatchRecord:
    """The record of a match played: ``outcomes[k]`` is simulation k's (scores by team
    slot, steps); each team's corral in it is what its k-th sim-start said."""
    match = game.settings()["match"]
    sims = []
    for k, (world, (scores, steps)) in enumerate(zip(worlds, outcomes, strict=True)):
        teams = []
        for slot, (spec, witness) in enumerate(zip(game.order, witnesses, strict=True)):
            if len(witness.corrals) <= k:
                raise HerdteamError(
                    f"{game.describe()}: team {slot + 1} got no sim-start for simulation {k + 1}"
                )
            teams.append(
                TeamRecord(spec.name, world.teams[slot].name, witness.corrals[k], scores[slot])
            )
        settings = {"simulation": k + 1, **match[k]}
        timer = witnesses[0].seconds  # the first team's, start to end
        took = timer[k] if len(timer) > k else 0.0
        sims.append(GameRecord(settings, (teams[0], teams[1]), steps, took))
    return MatchRecord(
        game.settings(), tuple(sims), seconds,
        (fallbacks[0], fallbacks[1]), (missed[0], missed[1]),
    )


def play_inprocess_match(game: Game, progress: Sink | None = None) -> MatchRecord:
    """Play one league match through the in-process driver: the same two policy objects
    through all its simulations (:func:`herdteam.drivers.inprocess.play_inprocess_match`)."""
    from herdteam.drivers.inprocess import play_inprocess_match as play

    worlds = game.worlds()
    witnessed = witnesses(game)
    finals = [[0, 0] for _ in worlds]
    with tempfile.TemporaryDirectory(prefix="herdteam-league-") as tmp:
        paths = [Path(tmp) / f"world.sim{k}.jsonl" for k in range(len(worlds))]
        logs = (
            [open_world_log(w, p, k) for k, (w, p) in enumerate(zip(worlds, paths, strict=True))]
            if game.view is not None
            else []
        )

        def tick(sim: int, step: int, world: World) -> None:
            finals[sim][:] = world.scores[:2]
            if logs:
                logs[sim].record(world)
            if progress is not None and (step + 1) % PROGRESS_EVERY == 0:
                progress.put(PROGRESS_EVERY)

        annotators = [annotator(log) for log in logs]

        def note(sim: int, agent: str, step: int, note: AgentNote) -> None:
            annotators[sim](agent, step, note)

        started = time.perf_counter()
        try:
            results = play(
                worlds, witnessed, seeds=list(game.seeds.teams), on_step=tick,
                on_note=note if logs else None,
            )
        finally:
            for log in logs:
                log.close()
        seconds = time.perf_counter() - started
        if progress is not None:
            progress.put(sum(r.steps % PROGRESS_EVERY for r in results))
        for k, path in enumerate(paths if logs else []):
            write_page(game, path, k)
    outcomes = [(f, r.steps) for f, r in zip(finals, results, strict=True)]
    return match_record(game, worlds, witnessed, outcomes, seconds)


__all__ = ["MatchRecord", "match_record", "play_inprocess_match"]
