"""What a league is made of: its policies, its maps, its games, and the one seed rule.

A policy is what :func:`herdteam.policies.policy_spec` takes: a shipped or installed
name, an import path ``module:Name``, or a *policy file* (a small TOML file naming a
policy and its options, read by the registry's one loader); in a league a policy file
never saves Q-tables.

A map is a world config as ``herdteam match --config`` takes it (a bundled name such as
``map2008``, a TOML file, a real server's XML file). Every league game plays a fresh copy
of each policy on a world built for that game alone, so no game depends on another: the
results do not depend on the order the games run in, on ``--jobs`` or on a resume.

With ``--simulations N`` a league game is a contest match: N simulations, each on its own
map (:mod:`fake_massim.matches`), the same two policy objects playing them all in turn, so
a learning team learns on from one simulation to the next (and still starts every match
afresh).
"""

from __future__ import annotations

import dataclasses
import hashlib
from collections.abc import Sequence
from dataclasses import dataclass
from enum import Enum
from pathlib import Path
from typing import Any

from fake_massim.config import WorldConfig
from fake_massim.matches import match_map_names, match_worlds
from herdteam.errors import ConfigError, HerdteamError
from herdteam.policies import PolicySpec, check_name
from herdteam.policies import policy_spec as registry_spec
from herdteam.typedconfig import load_toml

DEFAULT_MAP = "map2008"
DEFAULT_STEPS = 700  # the contest's length


class Driver(Enum):
    INPROCESS = "inprocess"  # the team cores fed straight from the simulator
    TCP = "tcp"  # the bundled server on loopback, both teams over real TCP


def _league_options(options: dict[str, Any]) -> dict[str, Any]:
    """A policy file's options for league play: a league never writes Q-tables back (each
    game starts from the same tables, or the results would depend on the order the games
    ran in)."""
    if "save_qtables" in options:
        raise ConfigError(
            "options.save_qtables: a league never saves Q-tables (its games must not "
            "depend on each other); leave it out"
        )
    return dict(options)


def policy_spec(arg: str) -> PolicySpec:
    """``--policy``'s value (a name, an import path or a policy file) for league play."""
    spec = registry_spec(arg)
    if not spec.source:
        return spec
    try:
        options = _league_options(spec.options)
    except ConfigError as exc:
        raise ConfigError(f"{spec.source}: {exc}") from None
    return dataclasses.replace(spec, options=options)


def league_policies(args: list[str]) -> list[PolicySpec]:
    specs = [policy_spec(a) for a in args]
    if len(specs) < 2:
        raise ConfigError("a league needs at least two policies (--policy A --policy B ...)")
    names = [s.name for s in specs]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise ConfigError(
            f"--policy: {', '.join(twice)} given twice (a variant needs its own name: "
            "name = \"...\" in its policy file)"
        )
    return specs


# --- maps ------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class MapSpec:
    label: str  # the name in the tables and in the seed rule: the file's stem
    source: str  # as given (a bundled name or a path)
    path: Path
    digest: str  # of the file's bytes: an edited map is not served from the cache

    def world(self, seed: int, steps: int) -> WorldConfig:
        """The world of one league game: this map with ``seed`` as its seed (a generated
        map is generated from it too, unless the file fixes ``[map] seed``), ``steps``
        steps and one simulation, both teams included."""
        if self.path.suffix.lower() == ".xml":
            from fake_massim.massimxml import load_server_config

            config = load_server_config(self.path, seed=seed, steps=steps, simulations=1)
        else:
            from fake_massim.tomlconfig import parse_config

            data = load_toml(self.path)
            data.update(seed=seed, steps=steps, simulations=1)
            try:
                config = parse_config(data, self.path.parent, include_optional=True)
            except ConfigError as exc:
                raise ConfigError(f"{self.path}: {exc}") from None
        if len(config.teams) != 2:
            n = len(config.teams)
            raise ConfigError(f"{self.path}: a league game needs two teams, not {n}")
        return config


def map_spec(arg: str) -> MapSpec:
    from fake_massim.configs import resolve

    path = resolve(arg)
    try:
        digest = hashlib.sha256(path.read_bytes()).hexdigest()[:16]
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read ({exc.strerror})") from None
    return MapSpec(check_name(path.stem, f"--config {arg}"), arg, path, digest)


def league_maps(args: list[str] | None, steps: int, simulations: int = 1) -> list[MapSpec]:
    """The league's maps; with ``simulations`` > 1, the maps of its matches, simulation
    k on the k-th (fake_massim.matches.match_map_names), where a map may come twice."""
    if simulations > 1:
        args = match_map_names(args or [], simulations, DEFAULT_MAP)
    maps = [map_spec(a) for a in (args or [DEFAULT_MAP])]
    labels = [m.label for m in maps]
    twice = sorted({n for n in labels if labels.count(n) > 1})
    if twice and simulations == 1:
        raise ConfigError(f"--config: two maps named {', '.join(twice)} (rename one file)")
    for m in maps:
        m.world(0, steps)  # a bad map fails before any game
    if simulations > 1:
        match_worlds([m.world(0, steps) for m in maps])  # and maps a match cannot join
    return maps


# --- the one seed rule ------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class GameSeeds:
    world: int  # the world's seed (its dynamics, and a generated map's layout)
    teams: tuple[int, int]  # the policies' seeds, by team slot (0: the first team)


def _derive(*parts: object) -> int:
    text = "|".join(str(p) for p in ("herdteam-league", *parts))
    return int.from_bytes(hashlib.blake2b(text.encode(), digest_size=4).digest(), "big") >> 1


def game_seeds(map_label: str, seed: int, side: int) -> GameSeeds:
    """The seeds of the game on ``map_label`` with league seed ``seed`` played from
    ``side``. The world's seed ignores the side, so both sides of a pairing play the same
    world (the same generated map, the same cow dynamics' seed) with the teams swapped;
    the team seeds depend on the side and the slot, and not on who plays, so every
    pairing sees the same worlds and seeds (common random numbers)."""
    if seed < 0:
        raise HerdteamError(f"seed {seed}: league seeds are >= 0")
    world = _derive("world", map_label, seed)
    teams = (_derive("team", map_label, seed, side, 0), _derive("team", map_label, seed, side, 1))
    return GameSeeds(world, teams)


def match_world_seeds(map_labels: Sequence[str], seed: int) -> tuple[int, ...]:
    """The world seeds of a match's simulations on ``map_labels`` with league seed
    ``seed``: the first is the single game's on that map (:func:`game_seeds`), so a
    match's first simulation is that game; the others also hash the simulation's index,
    so a map played twice in a match is two worlds. Like the single game's, they ignore
    the side."""
    return tuple(
        _derive("world", label, seed) if k == 0 else _derive("world", label, seed, "sim", k)
        for k, label in enumerate(map_labels)
    )


# --- games -----------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class Game:
    """One league game: ``a`` against ``b`` on ``map`` with league seed ``seed``; side 0:
    ``a`` plays the first team (the first corral), side 1: ``b`` does."""

    a: PolicySpec
    b: PolicySpec
    map: MapSpec
    seed: int
    side: int
    steps: int
    driver: Driver = Driver.INPROCESS
    view: Path | None = None  # the game's page, if one is wanted
    # a match: the maps of its simulations after the first (on ``map``), same teams
    later: tuple[MapSpec, ...] = ()

    @property
    def order(self) -> tuple[PolicySpec, PolicySpec]:
        """The policies by team slot."""
        return (self.a, self.b) if self.side == 0 else (self.b, self.a)

    @property
    def seeds(self) -> GameSeeds:
        """The (first simulation's) world seed and the teams' seeds, which seed every
        simulation of a match (the team core's rule: ``policy_rng(seed, k)``)."""
        return game_seeds(self.map.label, self.seed, self.side)

    @property
    def maps(self) -> tuple[MapSpec, ...]:
        """The map of each simulation."""
        return (self.map, *self.later)

    @property
    def simulations(self) -> int:
        return 1 + len(self.later)

    @property
    def label(self) -> str:
        """The map's label, a match's maps joined by '+' (its games' folder)."""
        return "+".join(m.label for m in self.maps)

    @property
    def stem(self) -> str:
        first = self.order[0].name
        return f"{self.label}/{self.a.name}-vs-{self.b.name}/seed{self.seed}-{first}-first"

    def describe(self) -> str:
        first, second = self.order
        return f"{first.name} vs {second.name} on {self.label}, seed {self.seed}"

    def world(self) -> WorldConfig:
        return self.map.world(self.seeds.world, self.steps)

    def worlds(self) -> tuple[WorldConfig, ...]:
        """The worlds of the simulations (of a match: with the first one's teams)."""
        if not self.later:
            return (self.world(),)
        seeds = match_world_seeds([m.label for m in self.maps], self.seed)
        return match_worlds([m.world(s, self.steps) for m, s in zip(self.maps, seeds, strict=True)])

    def pages(self) -> list[Path]:
        """The pages ``view`` asks for: the game's, or one per simulation of a match."""
        if self.view is None:
            return []
        if not self.later:
            return [self.view]
        v = self.view
        return [v.with_name(f"{v.stem}.sim{k + 1}{v.suffix}") for k in range(self.simulations)]

    def settings(self) -> dict[str, Any]:
        """Everything that decides the game's result (its cache key)."""
        s = self.seeds
        match = {}
        if self.later:
            seeds = match_world_seeds([m.label for m in self.maps], self.seed)
            match["match"] = [
                {"label": m.label, "digest": m.digest, "world_seed": w}
                for m, w in zip(self.maps, seeds, strict=True)
            ]
        return {
            "a": {"name": self.a.name, **self.a.identity()},
            "b": {"name": self.b.name, **self.b.identity()},
            "map": {"label": self.map.label, "digest": self.map.digest},
            "seed": self.seed,
            "side": self.side,
            "steps": self.steps,
            "driver": self.driver.value,
            "world_seed": s.world,
            "team_seeds": list(s.teams),
            **match,
        }


def league_games(
    policies: list[PolicySpec],
    maps: list[MapSpec],
    seeds: range,
    steps: int,
    driver: Driver = Driver.INPROCESS,
    view: Path | None = None,
    simulations: int = 1,
) -> list[Game]:
    """Every pairing (in command-line order) on every map, every seed, both sides; seed
    by seed, so an interrupted league has about as many seeds for every pairing. With
    ``simulations`` > 1 each game is a match, simulation k on ``maps[k]``."""
    games = []
    later: tuple[MapSpec, ...] = ()
    if simulations > 1:
        if len(maps) != simulations:
            raise ConfigError(f"{len(maps)} maps for matches of {simulations} simulations")
        maps, later = maps[:1], tuple(maps[1:])
    for seed in seeds:
        for m in maps:
            for i, a in enumerate(policies):
                for b in policies[i + 1 :]:
                    for side in (0, 1):
                        game = Game(a, b, m, seed, side, steps, driver, later=later)
                        if view is not None:
                            game = dataclasses.replace(game, view=view / f"{game.stem}.html")
                        games.append(game)
    return games
