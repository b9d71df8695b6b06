"""``herdteam match --simulations N``: the worlds of a contest match and its result.

A MAPC 2008 match was several simulations on different maps against one opponent, over
one connection session (:mod:`fake_massim.matches`). Its winner is the team that won
more of the simulations, a draw on equal wins. The contest ranked teams by points over
all its matches' simulations, 3 for a simulation won and 1 for a draw (ties by cows
caught): the result reports those points beside the simulations won.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from herdteam.errors import ConfigError

if TYPE_CHECKING:
    from fake_massim.config import WorldConfig
    from fake_massim.server import MatchResult

#: MAPC 2008's points for a simulation won and drawn (scenario document, 1.1).
WIN_POINTS, DRAW_POINTS = 3, 1


def load_match_worlds(
    configs: Sequence[Path | str], simulations: int, seed: int, steps: int | None
) -> tuple[list[str], tuple[WorldConfig, ...]]:
    """The maps (as given, or the defaults) and the worlds of the match's simulations:
    simulation k on map k with world seed ``simulation_seed(seed, k)``."""
    from fake_massim.configs import DEFAULT_MATCH, load_any_config
    from fake_massim.matches import match_map_names, match_worlds, simulation_seed

    names = match_map_names([str(c) for c in configs], simulations, DEFAULT_MATCH)
    worlds = []
    for k, name in enumerate(names):
        overrides: dict[str, Any] = {"seed": simulation_seed(seed, k)}
        if steps is not None:
            overrides["steps"] = steps
        config = load_any_config(name, **overrides)
        if len(config.teams) != 2:
            n = len(config.teams)
            raise ConfigError(f"{name}: a match needs two teams, the config has {n}")
        worlds.append(config)
    if simulations == 1:
        return names, (worlds[0],)  # as it stands: one simulation, the config's teams
    return names, match_worlds(worlds)


def _side(winner: str | None, ours: str) -> str:
    return "ours" if winner == ours else "theirs" if winner else "draw"


def match_json(result: MatchResult, names: Sequence[str], ours: str) -> dict[str, Any]:
    """Every simulation's map, steps, score and winner, and the match's tally: the
    simulations each side won, the draws and MAPC 2008's points."""
    sims = [
        {
            "simulation": s.index + 1,
            "config": names[s.index % len(names)],  # a config's own simulations: its map
            "steps": s.steps,
            "score": {"ours": s.scores[0], "theirs": s.scores[1]},
            "winner": _side(s.winner, ours),
        }
        for s in result.simulations
    ]
    winners = [s["winner"] for s in sims]
    won = {side: winners.count(side) for side in ("ours", "theirs")}
    draws = winners.count("draw")
    return {
        "by_simulation": sims,
        "simulations_won": {**won, "draws": draws},
        "points": {side: WIN_POINTS * n + DRAW_POINTS * draws for side, n in won.items()},
    }


def match_lines(out: dict[str, Any]) -> list[str]:
    """The printed lines of a match of several simulations, before the totals."""
    lines = []
    for s in out["by_simulation"]:
        score = s["score"]
        lines.append(
            f"simulation {s['simulation']} on {s['config']}: ours {score['ours']} - "
            f"{score['theirs']} theirs after {s['steps']} steps; winner: {s['winner']}"
        )
    won, points = out["simulations_won"], out["points"]
    lines.append(
        f"simulations won: ours {won['ours']}, theirs {won['theirs']}, {won['draws']} drawn; "
        f"points (3 a win, 1 a draw) {points['ours']} - {points['theirs']}"
    )
    return lines


__all__ = ["load_match_worlds", "match_json", "match_lines"]
