"""Running a league through the one job runner, resumably, and tallying it.

Each finished game is written at once to ``OUT/games/<map>/<a>-vs-<b>/seed<k>-<first>-first.json``
(atomically); a rerun reuses every game whose file holds the same settings (policies and
their options, the map file's digest, seeds, steps, driver) and plays only the rest. The
league is tallied from the game files alone, in the games' fixed order, so it does not
depend on ``--jobs`` or ``--executor``, on the order the games finished in, or on how
often the run was interrupted.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from herdteam.errors import HerdteamError
from herdteam.experiments.executor import SERIAL, Executor
from herdteam.experiments.jobs import JobProgress, Sink
from herdteam.experiments.tournament.matches import MatchRecord
from herdteam.experiments.tournament.play import GameRecord
from herdteam.experiments.tournament.spec import Game, MapSpec, PolicySpec
from herdteam.files import atomic_write
from herdteam.stats import MeanCI, mean_ci

GAMES = "games"
LEAGUE_JSON = "league.json"
LEAGUE_MD = "league.md"
KIND = "tournament"

#: A finished league game: one simulation, or a match of several.
Record = GameRecord | MatchRecord
Play = Callable[[Game, Sink], Record]


def game_file(out: Path, game: Game) -> Path:
    return out / GAMES / f"{game.stem}.json"


def _write(path: Path, text: str) -> None:
    try:
        atomic_write(path, text)
    except OSError as exc:
        raise HerdteamError(f"cannot write {exc.filename or path}: {exc.strerror}") from None


def save_record(out: Path, game: Game, record: Record) -> None:
    _write(game_file(out, game), json.dumps(record.to_json(), indent=1) + "\n")


def load_record(out: Path, game: Game) -> Record | None:
    """A finished game's record, or None if the game must be played (again): no file, a
    damaged one, other settings, or a page asked for and missing."""
    path = game_file(out, game)
    kind = MatchRecord if game.later else GameRecord
    try:
        record: Record = kind.from_json(json.loads(path.read_text(encoding="utf-8")))
    except (OSError, ValueError, KeyError, TypeError, StopIteration):
        return None
    if record.settings != json.loads(json.dumps(game.settings())):
        return None
    if not all(page.exists() for page in game.pages()):
        return None
    return record


@dataclass(frozen=True, slots=True)
class LeagueRun:
    records: list[Record]  # in the games' order
    played: int  # games played by this run (the rest came from OUT)


def run_league(
    games: Sequence[Game],
    out: Path,
    play: Play,
    *,
    executor: Executor = SERIAL,
    show_progress: bool = True,
) -> LeagueRun:
    """Play the games not finished yet on ``executor``, then read them all."""
    todo = [g for g in games if load_record(out, g) is None]
    if todo:
        progress = JobProgress(
            sum(g.steps * g.simulations for g in todo),
            len(games) - len(todo),
            len(games),
            label="league ",
            enabled=show_progress,
        )
        executor.run(todo, play, lambda g, r: save_record(out, g, r), progress)
    records = []
    for game in games:
        record = load_record(out, game)
        if record is None:
            raise HerdteamError(f"{game_file(out, game)}: the game's result was not written")
        records.append(record)
    return LeagueRun(records, len(todo))


# --- tallies ---------------------------------------------------------------------------


def ci_json(ci: MeanCI) -> tuple[float, list[float]]:
    return round(ci.mean, 3), [round(ci.low, 3), round(ci.high, 3)]


@dataclass(frozen=True, slots=True)
class Tally:
    """``a`` against ``b`` over some games: results and cows per game with 95 % CIs."""

    simulations: int
    a_wins: int
    draws: int
    b_wins: int
    a_cows: MeanCI
    b_cows: MeanCI  # the cows a conceded
    margin: MeanCI  # a's cows minus b's, per game

    @classmethod
    def of(cls, records: Sequence[GameRecord], a: str, b: str) -> Tally:
        winners = [r.winner for r in records]
        a_cows = [float(r.score_of(a)) for r in records]
        b_cows = [float(r.score_of(b)) for r in records]
        return cls(
            simulations=len(records),
            a_wins=winners.count(a),
            draws=winners.count(None),
            b_wins=winners.count(b),
            a_cows=mean_ci(a_cows),
            b_cows=mean_ci(b_cows),
            margin=mean_ci([x - y for x, y in zip(a_cows, b_cows, strict=True)]),
        )

    def to_json(self) -> dict[str, Any]:
        a_mean, a_ci = ci_json(self.a_cows)
        b_mean, b_ci = ci_json(self.b_cows)
        m_mean, m_ci = ci_json(self.margin)
        return {
            "simulations": self.simulations,
            "a_wins": self.a_wins,
            "draws": self.draws,
            "b_wins": self.b_wins,
            "a_cows_mean": a_mean,
            "a_cows_ci": a_ci,
            "b_cows_mean": b_mean,
            "b_cows_ci": b_ci,
            "margin_mean": m_mean,
            "margin_ci": m_ci,
        }


def _pairing(a: str, b: str, games: Sequence[Game], records: Sequence[GameRecord],
             maps: Sequence[MapSpec]) -> dict[str, Any]:
    mine = [(g, r) for g, r in zip(games, records, strict=True) if (g.a.name, g.b.name) == (a, b)]
    rec = [r for _, r in mine]
    return {
        "a": a,
        "b": b,
        **Tally.of(rec, a, b).to_json(),
        # a played the first team (the map's first corral), then b did
        "a_first": Tally.of([r for g, r in mine if g.side == 0], a, b).to_json(),
        "b_first": Tally.of([r for g, r in mine if g.side == 1], a, b).to_json(),
        "maps": {
            m.label: Tally.of([r for g, r in mine if g.map == m], a, b).to_json() for m in maps
        },
    }


def _standing(name: str, records: Sequence[GameRecord]) -> dict[str, Any]:
    mine = [r for r in records if name in (r.teams[0].policy, r.teams[1].policy)]
    winners = [r.winner for r in mine]
    wins, draws = winners.count(name), winners.count(None)
    cows_mean, cows_ci = ci_json(mean_ci([float(r.score_of(name)) for r in mine]))
    conc_mean, conc_ci = ci_json(mean_ci([float(r.conceded_by(name)) for r in mine]))
    return {
        "policy": name,
        "games": len(mine),
        "wins": wins,
        "draws": draws,
        "losses": len(mine) - wins - draws,
        "points": wins + 0.5 * draws,
        "cows_mean": cows_mean,
        "cows_ci": cows_ci,
        "conceded_mean": conc_mean,
        "conceded_ci": conc_ci,
    }


def _map_json(m: MapSpec, games: Sequence[Game], records: Sequence[GameRecord]) -> dict[str, Any]:
    """The map's teams (by slot) and their corrals (None where they vary by seed)."""
    seen = [r.teams for g, r in zip(games, records, strict=True) if g.map == m]
    corrals: list[list[int] | None] = []
    for slot in (0, 1):
        rects = {teams[slot].corral for teams in seen}
        corrals.append(list(rects.pop()) if len(rects) == 1 else None)
    return {
        "label": m.label,
        "source": m.source,
        "file": str(m.path),
        "teams": [t.team for t in seen[0]] if seen else [],
        "corrals": corrals,
    }


def policies_json(policies: Sequence[PolicySpec]) -> list[dict[str, Any]]:
    return [
        {"name": p.name, "policy": p.policy, "options": p.identity()["options"],
         "file": p.source or None}
        for p in policies
    ]


def tally_league(
    policies: Sequence[PolicySpec],
    maps: Sequence[MapSpec],
    games: Sequence[Game],
    records: Sequence[GameRecord],
) -> dict[str, Any]:
    """The league of single games as one JSON object (``league.json``, and ``--json``'s
    output; a league of matches: :func:`~.matchleague.tally_matches`)."""
    seeds = sorted({g.seed for g in games})
    names = [p.name for p in policies]
    standings = [_standing(n, records) for n in names]
    standings.sort(key=lambda s: (-s["points"], -(s["cows_mean"] - s["conceded_mean"])))
    return {
        "kind": KIND,
        "policies": policies_json(policies),
        "maps": [_map_json(m, games, records) for m in maps],
        "seeds": seeds,
        "steps": games[0].steps if games else None,
        "driver": games[0].driver.value if games else None,
        "games": len(games),
        "game_seconds": round(sum(r.seconds for r in records), 1),
        "disturbed_games": sum(r.disturbed for r in records),  # see TeamRecord.fallbacks
        "pairings": [
            _pairing(a, b, games, records, maps)
            for i, a in enumerate(names)
            for b in names[i + 1 :]
        ],
        "standings": standings,
    }


def write_league(out: Path, league: dict[str, Any], markdown: str) -> tuple[Path, Path]:
    json_path, md_path = out / LEAGUE_JSON, out / LEAGUE_MD
    _write(json_path, json.dumps(league, indent=1) + "\n")
    _write(md_path, markdown)
    return json_path, md_path
