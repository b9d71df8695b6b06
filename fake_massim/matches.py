"""A contest match: several simulations on different maps between the same two teams.

A MAPC 2008 match was a series of simulations, each on its own map, played by the same two
teams over the same connections: the real server sends a sim-start and a sim-end per
simulation and a bye after the last. :func:`match_worlds` turns the worlds of the
simulations into what one :class:`~fake_massim.server.MatchServer` session serves: every
world keeps its own map, cows and start cells but takes the first world's teams (names
and accounts), since the agents log in once for the whole match.

The maps of a match of N simulations (:func:`match_map_names`): those given, in order,
repeated from the first when fewer than N are given; by default the 2008 contest map,
then the generated contest maps ``contest70`` and ``contest100``. Simulation k's world
seed is :func:`simulation_seed` of the match's seed: the match seed itself for the first
simulation (so a match's first simulation is the single game of that seed), a hash of
the seed and k for the others (so a map played twice in a match is two games, and a
generated map two maps).
"""

from __future__ import annotations

import hashlib
from collections.abc import Sequence

from fake_massim.config import TeamConfig, WorldConfig
from herdteam.errors import ConfigError

#: The maps of a match of several simulations when none are given: the 2008 contest map,
#: then generated maps with the contest's numbers (70x70, then 100x100).
DEFAULT_MATCH_MAPS = ("map2008", "contest70", "contest100")


def match_map_names(given: Sequence[str], simulations: int, single: str) -> list[str]:
    """Simulation k's map, for k < ``simulations``: ``given`` (repeated from the first
    when shorter), by default ``single`` for one simulation and
    :data:`DEFAULT_MATCH_MAPS` for more. More maps than simulations is an error."""
    if simulations < 1:
        raise ConfigError(f"--simulations {simulations}: a match needs at least one simulation")
    if len(given) > simulations:
        raise ConfigError(
            f"--config given {len(given)} times for {simulations} simulation(s): one map per "
            f"simulation at most (--simulations {len(given)} plays them all)"
        )
    names = list(given) or ([single] if simulations == 1 else list(DEFAULT_MATCH_MAPS))
    return [names[k % len(names)] for k in range(simulations)]


def simulation_seed(seed: int, simulation: int) -> int:
    """The world seed of simulation ``simulation`` (from 0) of a match with ``seed``."""
    if simulation == 0:
        return seed
    text = f"herdteam-match|{seed}|{simulation}"
    return int.from_bytes(hashlib.blake2b(text.encode(), digest_size=4).digest(), "big") >> 1


def _sizes(teams: Sequence[TeamConfig]) -> str:
    return "+".join(str(t.size) for t in teams)


def match_worlds(worlds: Sequence[WorldConfig]) -> tuple[WorldConfig, ...]:
    """The simulations of one match: each world with the first world's teams (the agents
    log in once, so every simulation has the same accounts) and ``simulations`` set to
    the match's length. A world whose teams differ in number or size is refused."""
    if not worlds:
        raise ConfigError("a match needs at least one simulation")
    first = worlds[0].teams
    out = []
    for k, world in enumerate(worlds):
        if _sizes(world.teams) != _sizes(first):
            raise ConfigError(
                f"simulation {k + 1} ({world.name}): teams of {_sizes(world.teams)} agents, "
                f"the match's first simulation has {_sizes(first)}"
            )
        teams = tuple(
            TeamConfig(ours.name, ours.accounts, theirs.starts)
            for ours, theirs in zip(first, world.teams, strict=True)
        )
        out.append(world.with_changes(teams=teams, simulations=len(worlds)))
    return tuple(out)


__all__ = ["DEFAULT_MATCH_MAPS", "match_map_names", "match_worlds", "simulation_seed"]
