"""Playing one league game, and what is kept of it.

Each team's policy is wrapped in a :class:`Witness` that keeps what the team itself was
told: the corral its sim-start gave it and the score its sim-end gave it. Both drivers
(in process, and over TCP in :mod:`herdteam.cli.tournament`) call the same policy
methods, so the game record says the same things, taken the same way, for either; the
score is the world's after the last step (the real server's rule for the winner).
"""

from __future__ import annotations

import dataclasses
import tempfile
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from fake_massim.config import WorldConfig
from fake_massim.core import World, simulation_rng
from herdteam.errors import HerdteamError
from herdteam.experiments.jobs import Sink
from herdteam.experiments.tournament.spec import Game
from herdteam.policy import AgentNote, TeamPolicy, notes_of
from herdteam.protocol.messages import Direction, Perception, SimStart
from herdteam.teamview import TeamView
from herdteam.testing import PolicyCheckError, action_problem, raised

if TYPE_CHECKING:
    from herdteam.experiments.tournament.matches import MatchRecord

PROGRESS_EVERY = 50  # steps between progress reports


class Witness:
    """A team's policy, unchanged, plus what the team's sim-starts and sim-ends said (the
    last, and of a match every simulation's, with the seconds from start to end).

    It also stops a broken policy (one whose method raises, or whose ``act`` returns no
    mapping of the team's agents to Directions, :func:`herdteam.testing.action_problem`)
    with a :class:`PolicyCheckError` naming the policy, ``label``, and what it did: in
    process the error ends the league; over TCP the team core sends fallbacks instead,
    so the error is kept in ``failure`` and raised after the game."""

    def __init__(self, inner: TeamPolicy, label: str | None = None) -> None:
        self.inner = inner
        self.name = inner.name
        self.label = label or inner.name
        self.failure: PolicyCheckError | None = None  # the first
        self.corral: tuple[int, int, int, int] | None = None
        self.score: int | None = None
        self.corrals: list[tuple[int, int, int, int]] = []
        self.seconds: list[float] = []
        self._started = 0.0
        self._agents: tuple[str, ...] = ()
        self._acts = 0

    def start(self, sim: SimStart, agents: Sequence[str], rng: np.random.Generator) -> None:
        self.corral = (sim.corralx0, sim.corraly0, sim.corralx1, sim.corraly1)
        self.corrals.append(self.corral)
        self._started = time.perf_counter()
        self._agents = tuple(agents)
        self._call("start", sim, agents, rng)

    def act(self, view: TeamView, perceptions: Mapping[str, Perception]) -> dict[str, Direction]:
        self._acts += 1
        actions = self._call("act", view, perceptions)
        problem = action_problem(actions, self._agents)
        if problem is not None:
            raise self._broken(problem)
        return actions  # checked just above

    def notes(self) -> Mapping[str, AgentNote]:
        """The inner policy's notes (none if it writes none), for the game's page."""
        return notes_of(self.inner)

    def end(self, score: int | None) -> None:
        self.score = score
        self.seconds.append(time.perf_counter() - self._started)
        self._call("end", score)

    def _call(self, method: str, *args: Any) -> Any:
        try:
            return getattr(self.inner, method)(*args)
        except Exception as exc:
            raise self._broken(raised(method, exc)) from exc

    def _broken(self, what: str) -> PolicyCheckError:
        error = PolicyCheckError(f"policy {self.label}, decision {self._acts}: {what}")
        if self.failure is None:
            self.failure = error
        return error


def witnesses(game: Game) -> list[Witness]:
    """Fresh policies for the game's teams, each in its witness (labelled with the game)."""
    return [Witness(spec.build(), f"{spec.name} in {game.describe()}") for spec in game.order]


def raise_failure(witnessed: Sequence[Witness]) -> None:
    """The first broken policy's error, if a witness stopped one (over TCP, after the game:
    the team core answered with fallbacks, and the game's result means nothing)."""
    for w in witnessed:
        if w.failure is not None:
            raise w.failure


@dataclass(frozen=True, slots=True)
class TeamRecord:
    policy: str  # the league name of the policy that played this team
    team: str  # the world's name of the team (participant, bot on the 2008 map)
    corral: tuple[int, int, int, int]  # x0, y0, x1, y1 as the team's sim-start said
    score: int  # after the last step
    # over TCP: actions the team core sent as fallbacks (the policy was late), and actions
    # the server did not get in time; either makes the game differ from its in-process twin
    fallbacks: int = 0
    missed: int = 0

    def to_json(self) -> dict[str, Any]:
        return {"policy": self.policy, "team": self.team, "corral": list(self.corral),
                "score": self.score, "fallbacks": self.fallbacks, "missed": self.missed}

    @classmethod
    def from_json(cls, d: Mapping[str, Any]) -> TeamRecord:
        x0, y0, x1, y1 = (int(v) for v in d["corral"])
        return cls(str(d["policy"]), str(d["team"]), (x0, y0, x1, y1), int(d["score"]),
                   int(d.get("fallbacks", 0)), int(d.get("missed", 0)))


@dataclass(frozen=True, slots=True)
class GameRecord:
    settings: dict[str, Any]  # Game.settings() of the game played
    teams: tuple[TeamRecord, TeamRecord]  # by team slot (0: the first team)
    steps: int
    seconds: float

    def score_of(self, policy: str) -> int:
        return next(t.score for t in self.teams if t.policy == policy)

    def conceded_by(self, policy: str) -> int:
        return next(t.score for t in self.teams if t.policy != policy)

    @property
    def disturbed(self) -> bool:
        """Some action was a fallback or came too late (TCP under load)."""
        return any(t.fallbacks or t.missed for t in self.teams)

    @property
    def winner(self) -> str | None:
        """The league name of the winner (the higher score after the last step), None: draw."""
        first, second = self.teams
        if first.score == second.score:
            return None
        return first.policy if first.score > second.score else second.policy

    def to_json(self) -> dict[str, Any]:
        return {
            "settings": self.settings,
            "teams": [t.to_json() for t in self.teams],
            "winner": self.winner,
            "steps": self.steps,
            "seconds": round(self.seconds, 3),
        }

    @classmethod
    def from_json(cls, d: Mapping[str, Any]) -> GameRecord:
        first, second = (TeamRecord.from_json(t) for t in d["teams"])
        return cls(dict(d["settings"]), (first, second), int(d["steps"]), float(d["seconds"]))


def game_record(
    game: Game,
    config: WorldConfig,
    witnesses: Sequence[Witness],
    scores: Sequence[int],
    steps: int,
    seconds: float,
    fallbacks: Sequence[int] = (0, 0),
    missed: Sequence[int] = (0, 0),
) -> GameRecord:
    """The record of a game played: each team's policy, corral (as its sim-start said)
    and score (the world's or the server's after the last step)."""
    teams = []
    for slot, (spec, witness) in enumerate(zip(game.order, witnesses, strict=True)):
        if witness.corral is None:
            raise HerdteamError(f"{game.describe()}: team {slot + 1} never got a sim-start")
        teams.append(
            TeamRecord(spec.name, config.teams[slot].name, witness.corral, scores[slot],
                       fallbacks[slot], missed[slot])
        )
    return GameRecord(game.settings(), (teams[0], teams[1]), steps, seconds)


def write_page(game: Game, world_log: Path, simulation: int = 0) -> None:
    """The game's page (herdteam view), its teams labelled with the policies; of a
    match, the page of its simulation ``simulation`` (from 0)."""
    from herdteam.view.cli import write_game
    from herdteam.view.load import load_game

    view = load_game(world_log)
    first, second = game.order
    title = f"league game: {game.describe()}"
    if game.later:
        title += f", simulation {simulation + 1} on {game.maps[simulation].label}"
    view = dataclasses.replace(
        view,
        title=title,
        teams=(f"{first.name} ({view.teams[0]})", f"{second.name} ({view.teams[1]})"),
    )
    write_game(view, game.pages()[simulation])


def play_inprocess_game(game: Game, progress: Sink | None = None) -> GameRecord | MatchRecord:
    """Play one league game through the team cores' in-process driver (a job of
    :class:`herdteam.experiments.executor.Executor`); a match, if the game is one."""
    from herdteam.drivers.inprocess import play_inprocess

    if game.later:
        from herdteam.experiments.tournament.matches import play_inprocess_match

        return play_inprocess_match(game, progress)

    config = game.world()
    witnessed = witnesses(game)
    with tempfile.TemporaryDirectory(prefix="herdteam-league-") as tmp:
        log_path = Path(tmp) / "world.jsonl"
        log = open_world_log(config, log_path) if game.view is not None else None
        final: list[int] = [0, 0]

        def tick(step: int, world: World) -> None:
            final[:] = world.scores[:2]
            if log is not None:
                log.record(world)
            if progress is not None and (step + 1) % PROGRESS_EVERY == 0:
                progress.put(PROGRESS_EVERY)

        started = time.perf_counter()
        try:
            result = play_inprocess(
                config, witnessed, seeds=list(game.seeds.teams), on_step=tick,
                on_note=None if log is None else annotator(log),
            )
        finally:
            if log is not None:
                log.close()
        seconds = time.perf_counter() - started
        if progress is not None:
            progress.put(result.steps % PROGRESS_EVERY)
        if game.view is not None:
            write_page(game, log_path)
    return game_record(game, config, witnessed, final, result.steps, seconds)


def annotator(log: Any) -> Callable[[str, int, AgentNote], None]:
    """A note hook that writes each note into ``log`` (a fake_massim ``WorldLogWriter``)."""

    def annotate(agent: str, step: int, note: AgentNote) -> None:
        log.annotate(agent, step, note.behaviour, note.role, note.target, note.herd)

    return annotate


def open_world_log(config: WorldConfig, path: Path, simulation: int = 0) -> Any:
    """A world log opened on the game's initial state. The in-process driver builds its
    world inside; a world built from the same config starts the same (the initial
    placement is the config's), so it gives the first line."""
    from fake_massim.worldlog import WorldLogWriter

    start = World(config, simulation_rng(config, simulation))
    log = WorldLogWriter.open(path, start)
    log.record(start)
    return log
