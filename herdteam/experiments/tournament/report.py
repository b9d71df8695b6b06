"""The league as Markdown: standings, then every pairing overall, per side and per map."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

_PAIRING_HEAD = (
    "| A | B | games | A wins | draws | B wins | A cows / game | B cows / game | A - B / game |\n"
    "|---|---|---|---|---|---|---|---|---|\n"
)
_STANDINGS_HEAD = (
    "| policy | games | wins | draws | losses | cows / game | conceded / game |\n"
    "|---|---|---|---|---|---|---|\n"
)


def _ci(mean: float, ci: Sequence[float]) -> str:
    return f"{mean:.1f} [{ci[0]:.1f}, {ci[1]:.1f}]"


def _seeds(seeds: Sequence[int]) -> str:
    if not seeds:
        return "no seeds"
    if list(seeds) == list(range(seeds[0], seeds[-1] + 1)):
        return f"seed {seeds[0]}" if len(seeds) == 1 else f"seeds {seeds[0]}-{seeds[-1]}"
    return "seeds " + ", ".join(map(str, seeds))


def _row(a: str, b: str, t: dict[str, Any]) -> str:
    return (
        f"| {a} | {b} | {t['simulations']} | {t['a_wins']} | {t['draws']} | {t['b_wins']} | "
        f"{_ci(t['a_cows_mean'], t['a_cows_ci'])} | {_ci(t['b_cows_mean'], t['b_cows_ci'])} | "
        f"{_ci(t['margin_mean'], t['margin_ci'])} |\n"
    )


def _map_line(m: dict[str, Any]) -> str:
    parts = []
    for slot, (team, corral) in enumerate(zip(m["teams"], m["corrals"], strict=False)):
        where = "generated per seed" if corral is None else (
            f"({corral[0]},{corral[1]})-({corral[2]},{corral[3]})"
        )
        parts.append(f"{'first' if slot == 0 else 'second'} team {team}, corral {where}")
    name = m["label"] if m["source"] == m["label"] else f"{m['label']} ({m['source']})"
    return f"- `{name}`: " + "; ".join(parts) + "\n"


def league_markdown(league: dict[str, Any]) -> str:
    """``league.md``: the header says what was played; CIs are 95 % Student-t intervals."""
    names = [p["name"] for p in league["policies"]]
    driver = "over loopback TCP" if league["driver"] == "tcp" else "in process"
    text = (
        f"League of {', '.join(names)}: {league['games']} games of {league['steps']} steps, "
        f"{_seeds(league['seeds'])}, every pairing from both sides on every map, "
        f"{driver} ({league['game_seconds']:.0f} s of games).\n\n"
    )
    if league["disturbed_games"]:
        text += (
            f"In {league['disturbed_games']} games a team sent fallback actions or the server "
            "missed some (the machine was too slow for the timing): those games may differ "
            "from the same games in process.\n\n"
        )
    text += "".join(_map_line(m) for m in league["maps"]) + "\n"
    text += "Cows per game: the score after the last step, mean [95 % CI]. " \
            "The winner has the higher score (the real server's rule).\n\n"
    text += "Standings (a win counts 1, a draw 1/2):\n\n" + _STANDINGS_HEAD
    for s in league["standings"]:
        text += (
            f"| {s['policy']} | {s['games']} | {s['wins']} | {s['draws']} | {s['losses']} | "
            f"{_ci(s['cows_mean'], s['cows_ci'])} | "
            f"{_ci(s['conceded_mean'], s['conceded_ci'])} |\n"
        )
    text += "\nPairings (both sides, then A as the first team, then A as the second):\n\n"
    text += _PAIRING_HEAD
    several_maps = len(league["maps"]) > 1
    for p in league["pairings"]:
        a, b = p["a"], p["b"]
        text += _row(f"**{a}**", f"**{b}**", p)
        text += _row(f"{a} first", f"{b} second", p["a_first"])
        text += _row(f"{a} second", f"{b} first", p["b_first"])
        if several_maps:
            for label, t in p["maps"].items():
                text += _row(f"{a} on {label}", b, t)
    return text
