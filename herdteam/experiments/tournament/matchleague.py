"""A league of contest matches (``--simulations N``), tallied and written as Markdown.

A match is won by the team that won more of its simulations, a draw on equal wins. MAPC
2008 ranked the teams by points over all the simulations they played, 3 for a simulation
won and 1 for a draw, and broke ties by the cows caught (scenario document, 1.1; the
final table of ``peer-teams.md``): the standings do the same, beside the matches won,
drawn and lost. Cows are counted per simulation, with the tallies of the single-game
league (:class:`~herdteam.experiments.tournament.league.Tally`) over the simulations.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from herdteam.experiments.tournament.league import (
    KIND,
    Record,
    Tally,
    ci_json,
    policies_json,
    tally_league,
)
from herdteam.experiments.tournament.matches import MatchRecord
from herdteam.experiments.tournament.play import GameRecord
from herdteam.experiments.tournament.report import _ci, _map_line, _seeds, league_markdown
from herdteam.experiments.tournament.spec import Game, MapSpec, PolicySpec
from herdteam.stats import mean_ci

WIN_POINTS, DRAW_POINTS = 3, 1  # MAPC 2008's, per simulation


def tally(
    policies: Sequence[PolicySpec],
    maps: Sequence[MapSpec],
    games: Sequence[Game],
    records: Sequence[Record],
) -> dict[str, Any]:
    """The league as one JSON object, of single games or of matches."""
    matches = [r for r in records if isinstance(r, MatchRecord)]
    if matches:
        return tally_matches(policies, games, matches)
    return tally_league(policies, maps, games, [r for r in records if isinstance(r, GameRecord)])


def markdown(league: dict[str, Any]) -> str:
    return matches_markdown(league) if league.get("simulations", 1) > 1 else league_markdown(league)


def _matches_tally(records: Sequence[MatchRecord], a: str, b: str) -> dict[str, Any]:
    """Matches won by simulations won, MAPC points, and the simulations' tally."""
    winners = [r.winner for r in records]
    sims = [s for r in records for s in r.simulations]
    sim_winners = [s.winner for s in sims]
    draws = sim_winners.count(None)
    return {
        "matches": len(records),
        "a_wins": winners.count(a),
        "draws": winners.count(None),
        "b_wins": winners.count(b),
        "a_points": WIN_POINTS * sim_winners.count(a) + DRAW_POINTS * draws,
        "b_points": WIN_POINTS * sim_winners.count(b) + DRAW_POINTS * draws,
        "simulations": Tally.of(sims, a, b).to_json(),
    }


def _pairing(a: str, b: str, games: Sequence[Game], records: Sequence[MatchRecord],
             n: int) -> dict[str, Any]:
    mine = [(g, r) for g, r in zip(games, records, strict=True) if (g.a.name, g.b.name) == (a, b)]
    rec = [r for _, r in mine]
    return {
        "a": a,
        "b": b,
        **_matches_tally(rec, a, b),
        "a_first": _matches_tally([r for g, r in mine if g.side == 0], a, b),
        "b_first": _matches_tally([r for g, r in mine if g.side == 1], a, b),
        # simulation k of every match: its map, and how far the match had learnt
        "by_simulation": [Tally.of([r.simulations[k] for r in rec], a, b).to_json()
                          for k in range(n)],
    }


def _standing(name: str, records: Sequence[MatchRecord]) -> dict[str, Any]:
    mine = [r for r in records if name in r.policies]
    winners = [r.winner for r in mine]
    wins, draws = winners.count(name), winners.count(None)
    sims = [s for r in mine for s in r.simulations]
    sim_winners = [s.winner for s in sims]
    sim_wins, sim_draws = sim_winners.count(name), sim_winners.count(None)
    cows = [float(s.score_of(name)) for s in sims]
    cows_mean, cows_ci = ci_json(mean_ci(cows))
    conc_mean, conc_ci = ci_json(mean_ci([float(s.conceded_by(name)) for s in sims]))
    return {
        "policy": name,
        "matches": len(mine),
        "wins": wins,
        "draws": draws,
        "losses": len(mine) - wins - draws,
        "simulations": len(sims),
        "simulation_wins": sim_wins,
        "simulation_draws": sim_draws,
        "simulation_losses": len(sims) - sim_wins - sim_draws,
        "contest_points": WIN_POINTS * sim_wins + DRAW_POINTS * sim_draws,
        "cows": int(sum(cows)),
        "cows_mean": cows_mean,
        "cows_ci": cows_ci,
        "conceded_mean": conc_mean,
        "conceded_ci": conc_ci,
    }


def _simulation_json(k: int, m: MapSpec, records: Sequence[MatchRecord]) -> dict[str, Any]:
    """Simulation k's map, its teams (by slot) and corrals (None where they vary)."""
    seen = [r.simulations[k].teams for r in records]
    corrals: list[list[int] | None] = []
    for slot in (0, 1):
        rects = {teams[slot].corral for teams in seen}
        corrals.append(list(rects.pop()) if len(rects) == 1 else None)
    return {
        "simulation": k + 1,
        "label": m.label,
        "source": m.source,
        "file": str(m.path),
        "teams": [t.team for t in seen[0]] if seen else [],
        "corrals": corrals,
    }


def tally_matches(
    policies: Sequence[PolicySpec], games: Sequence[Game], records: Sequence[MatchRecord]
) -> dict[str, Any]:
    """The league of matches as one JSON object (``league.json``, ``--json``'s output)."""
    names = [p.name for p in policies]
    maps = games[0].maps if games else ()
    standings = [_standing(n, records) for n in names]
    standings.sort(key=lambda s: (-s["contest_points"], -s["cows"]))  # MAPC 2008's order
    return {
        "kind": KIND,
        "policies": policies_json(policies),
        "simulations": len(maps),
        "maps": [_simulation_json(k, m, records) for k, m in enumerate(maps)],
        "seeds": sorted({g.seed for g in games}),
        "steps": games[0].steps if games else None,
        "driver": games[0].driver.value if games else None,
        "matches": len(games),
        "game_seconds": round(sum(r.seconds for r in records), 1),
        "disturbed_games": sum(r.disturbed for r in records),
        "pairings": [
            _pairing(a, b, games, records, len(maps))
            for i, a in enumerate(names)
            for b in names[i + 1 :]
        ],
        "standings": standings,
    }


_STANDINGS_HEAD = (
    "| policy | matches | won | drawn | lost | simulations W-D-L | points | cows "
    "| cows / simulation | conceded / simulation |\n"
    "|---|---|---|---|---|---|---|---|---|---|\n"
)
_PAIRING_HEAD = (
    "| A | B | matches | A wins | draws | B wins | points A-B | simulations | A won | drawn "
    "| B won | A cows / sim. | B cows / sim. | A - B / sim. |\n"
    "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n"
)


def _sims(t: dict[str, Any]) -> str:
    return (
        f"{t['simulations']} | {t['a_wins']} | {t['draws']} | {t['b_wins']} | "
        f"{_ci(t['a_cows_mean'], t['a_cows_ci'])} | {_ci(t['b_cows_mean'], t['b_cows_ci'])} | "
        f"{_ci(t['margin_mean'], t['margin_ci'])} |\n"
    )


def _row(a: str, b: str, t: dict[str, Any]) -> str:
    return (
        f"| {a} | {b} | {t['matches']} | {t['a_wins']} | {t['draws']} | {t['b_wins']} | "
        f"{t['a_points']}-{t['b_points']} | " + _sims(t["simulations"])
    )


def matches_markdown(league: dict[str, Any]) -> str:
    """``league.md`` of a league of matches; CIs are 95 % Student-t intervals."""
    names = [p["name"] for p in league["policies"]]
    driver = "over loopback TCP" if league["driver"] == "tcp" else "in process"
    text = (
        f"League of {', '.join(names)}: {league['matches']} matches of "
        f"{league['simulations']} simulations of {league['steps']} steps, "
        f"{_seeds(league['seeds'])}, every pairing from both sides, {driver} "
        f"({league['game_seconds']:.0f} s of games).\n\n"
    )
    if league["disturbed_games"]:
        text += (
            f"In {league['disturbed_games']} matches a team sent fallback actions or the "
            "server missed some: those matches may differ from the same matches in process.\n\n"
        )
    text += "The simulations of every match:\n\n"
    text += "".join(f"{m['simulation']}. " + _map_line(m)[2:] for m in league["maps"]) + "\n"
    text += (
        "A match is won by the team that won more of its simulations (a draw on equal "
        "wins); each simulation by the higher score after its last step. Points are MAPC "
        "2008's, 3 for a simulation won and 1 for a draw, and rank the standings, ties "
        "broken by cows (the contest's rule). Cows per simulation: mean [95 % CI].\n\n"
    )
    text += "Standings:\n\n" + _STANDINGS_HEAD
    for s in league["standings"]:
        text += (
            f"| {s['policy']} | {s['matches']} | {s['wins']} | {s['draws']} | {s['losses']} | "
            f"{s['simulation_wins']}-{s['simulation_draws']}-{s['simulation_losses']} | "
            f"{s['contest_points']} | {s['cows']} | {_ci(s['cows_mean'], s['cows_ci'])} | "
            f"{_ci(s['conceded_mean'], s['conceded_ci'])} |\n"
        )
    text += (
        "\nPairings (both sides, then A as the first team, then A as the second; then each "
        "simulation of the matches, both sides):\n\n" + _PAIRING_HEAD
    )
    for p in league["pairings"]:
        a, b = p["a"], p["b"]
        text += _row(f"**{a}**", f"**{b}**", p)
        text += _row(f"{a} first", f"{b} second", p["a_first"])
        text += _row(f"{a} second", f"{b} first", p["b_first"])
        for m, t in zip(league["maps"], p["by_simulation"], strict=True):
            label = f"{a}, simulation {m['simulation']} ({m['label']})"
            text += f"| {label} | {b} | | | | | | " + _sims(t)
    return text


__all__ = ["markdown", "matches_markdown", "tally", "tally_matches"]
