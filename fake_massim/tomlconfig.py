"""TOML configs for the fake server (``configs/*.toml``), read with :mod:`tomllib`.

Layout (every key optional unless noted; unknown keys are refused)::

    name = "scenario1"
    steps = 50000            # line_of_sight, p_fail, p_distort, cow_period, scoring, rules,
    seed = 1                 # step_timeout_ms, grace_ms, simulations: WorldConfig fields

    [cow_weights]            # CowWeights fields: agent, cow_attract, cow_scare, empty,
    agent = -200.0           # obstacle, sight, private, strict

    [map]
    kind = "random"          # "random" | "explicit" | "massim_xml"
    width = 100              # random and explicit
    height = 100
    cows = 130               # random: a count; explicit: [[x, y], ...]
    obstacles = 160          # likewise
    corral_width = 20        # random only (with placement = "opposite_corners" | "random")
    corrals = [{x0 = 0, y0 = 80, x1 = 19, y1 = 99}, {...}]   # explicit, or to fix them
    seed = 7                 # random: map seed (default: the top-level seed)
    file = "serverconfig.xml"   # massim_xml: path relative to this TOML file
    team_order = ["participant", "bot"]                      # massim_xml

    [[teams]]                # required for random and explicit maps, at most two
    name = "herdteam"
    agents = 6               # accounts <name>1..<name>6 with passwords "1".."6", or:
    accounts = [{username = "a1", password = "x"}, ...]
    starts = [[x, y], ...]   # explicit maps only (random maps place the agents)
    optional = true          # left out unless load_config(include_optional=True)

In a random map the start cells of *all* declared teams are generated, so including an
optional opponent does not change the map, the cows or the first team's starts.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import fields
from enum import Enum
from pathlib import Path
from typing import Any

import numpy as np

from fake_massim.config import (
    Account,
    Cell,
    Rect,
    TeamConfig,
    WorldConfig,
    default_accounts,
)
from fake_massim.maps import CorralPlacement, RandomMapSpec, generate_map
from fake_massim.massimxml import load_server_config
from herdteam.cowmodel import CowWeights
from herdteam.errors import ConfigError
from herdteam.typedconfig import coerce, coerce_fields, from_table, load_toml, scalar_fields

# Top-level keys: every scalar field of WorldConfig (a new field is a new key); the grid's
# size is the map's.
_TOP = [f for f in scalar_fields(WorldConfig) if f not in ("width", "height")]
_SECTIONS = ("map", "teams", "cow_weights")
_MAP_SEED_SALT = 0x6D6170  # "map": the map's stream differs from the dynamics' stream


class _Table:
    """A TOML table read key by key; :meth:`done` refuses whatever was not read."""

    def __init__(self, data: Any, where: str) -> None:
        if not isinstance(data, dict):
            raise ConfigError(f"{where}: must be a table")
        self.data, self.where = data, where
        self.used: set[str] = set()

    def has(self, key: str) -> bool:
        return key in self.data

    def get(self, key: str, kind: type | tuple[type, ...], default: Any = None) -> Any:
        self.used.add(key)
        if key not in self.data:
            return default
        kinds = kind if isinstance(kind, tuple) else (kind,)
        where = f"{self.where}.{key}"
        for k in kinds[:-1]:
            try:
                return coerce(k, self.data[key], where)
            except ConfigError:
                continue
        return coerce(kinds[-1], self.data[key], where)

    def done(self) -> None:
        extra = sorted(set(self.data) - self.used)
        if extra:
            raise ConfigError(f"{self.where}: unknown key(s) {', '.join(map(repr, extra))}")


def _cells(value: Any, where: str) -> tuple[Cell, ...]:
    if not isinstance(value, list):
        raise ConfigError(f"{where}: must be a list of [x, y] pairs")
    out = []
    for i, item in enumerate(value):
        ok = isinstance(item, list) and len(item) == 2
        if not ok or not all(isinstance(v, int) and not isinstance(v, bool) for v in item):
            raise ConfigError(f"{where}[{i}]: must be [x, y] with two ints, got {item!r}")
        out.append((item[0], item[1]))
    return tuple(out)


def _rects(value: Any, where: str) -> tuple[Rect, Rect]:
    if not isinstance(value, list) or len(value) != 2:
        raise ConfigError(f"{where}: must be a list of two {{x0, y0, x1, y1}} tables")
    rects = []
    for i, item in enumerate(value):
        t = _Table(item, f"{where}[{i}]")
        rects.append(Rect(*(t.get(k, int) for k in ("x0", "y0", "x1", "y1"))))
        if any(v is None for v in (rects[-1].x0, rects[-1].y0, rects[-1].x1, rects[-1].y1)):
            raise ConfigError(f"{where}[{i}]: needs x0, y0, x1 and y1")
        t.done()
    return rects[0], rects[1]


def _weights(data: Any) -> CowWeights:
    return from_table(CowWeights, data, "cow_weights")


def _team(data: Any, i: int, explicit_map: bool) -> tuple[TeamConfig, bool, int]:
    t = _Table(data, f"teams[{i}]")
    name = t.get("name", str)
    if not name:
        raise ConfigError(f"teams[{i}].name: required")
    n = t.get("agents", int)
    accounts_raw = t.get("accounts", list)
    if accounts_raw is not None:
        accounts = []
        for j, acc in enumerate(accounts_raw):
            a = _Table(acc, f"teams[{i}].accounts[{j}]")
            user, pw = a.get("username", str), a.get("password", str)
            if user is None or pw is None:
                raise ConfigError(f"teams[{i}].accounts[{j}]: needs username and password")
            a.done()
            accounts.append(Account(user, pw))
        if n is not None and n != len(accounts):
            raise ConfigError(f"teams[{i}].agents: {n} but {len(accounts)} accounts listed")
        accs = tuple(accounts)
    else:
        if n is None or n < 1:
            raise ConfigError(f"teams[{i}].agents: a positive count (or accounts) is required")
        accs = default_accounts(name, n)
    starts: tuple[Cell, ...] = ()
    if t.has("starts"):
        if not explicit_map:
            raise ConfigError(
                f"teams[{i}].starts: only for explicit maps (random maps place the agents)"
            )
        starts = _cells(t.get("starts", list), f"teams[{i}].starts")
    elif explicit_map:
        raise ConfigError(f"teams[{i}].starts: required for an explicit map")
    optional = bool(t.get("optional", bool, False))
    t.done()
    return TeamConfig(name, accs, starts), optional, len(accs)


def _top(doc: _Table) -> dict[str, Any]:
    scalars = {k: v for k, v in doc.data.items() if k not in _SECTIONS}
    out = coerce_fields(WorldConfig, scalars, "config", only=_TOP)
    doc.used.update(scalars)
    if doc.has("cow_weights"):
        out["weights"] = _weights(doc.get("cow_weights", dict))
    return out


def _random_map(m: _Table, top: dict[str, Any], sizes: list[int]) -> dict[str, Any]:
    placement_raw = m.get("placement", str, CorralPlacement.OPPOSITE_CORNERS.value)
    try:
        placement = CorralPlacement(placement_raw)
    except ValueError:
        names = [p.value for p in CorralPlacement]
        raise ConfigError(f"map.placement: {placement_raw!r} is not one of {names}") from None
    spec = RandomMapSpec(
        width=m.get("width", int, 100),
        height=m.get("height", int, 100),
        cows=m.get("cows", int, 0),
        obstacles=m.get("obstacles", int, 0),
        team_sizes=tuple(sizes),
        corral_width=m.get("corral_width", int, 20),
        corral_height=m.get("corral_height", int, m.data.get("corral_width", 20)),
        placement=placement,
    )
    corrals = _rects(m.get("corrals", list), "map.corrals") if m.has("corrals") else None
    seed = m.get("seed", int, top.get("seed", 0))
    if seed < 0:
        raise ConfigError(f"map.seed: must be >= 0, got {seed}")
    gen = generate_map(spec, np.random.default_rng([seed, _MAP_SEED_SALT]), corrals)
    return dict(
        width=spec.width,
        height=spec.height,
        obstacles=gen.obstacles,
        corrals=gen.corrals,
        cows=gen.cows,
        starts=gen.starts,
    )


def parse_config(
    data: dict[str, Any], base_dir: Path = Path("."), *, include_optional: bool = False
) -> WorldConfig:
    """Build a :class:`WorldConfig` from a parsed TOML document."""
    doc = _Table(data, "config")
    top = _top(doc)
    m = _Table(doc.get("map", dict, {}), "map")
    kind = m.get("kind", str, "random")
    if kind == "massim_xml":
        return _xml_map(doc, m, top, base_dir)
    if kind not in ("random", "explicit"):
        raise ConfigError(f"map.kind: {kind!r} is not one of 'random', 'explicit', 'massim_xml'")
    explicit = kind == "explicit"
    raw_teams = doc.get("teams", list)
    if not raw_teams:
        raise ConfigError("teams: at least one [[teams]] table is required")
    if len(raw_teams) > 2:
        raise ConfigError(f"teams: at most two teams, got {len(raw_teams)}")
    teams = [_team(t, i, explicit) for i, t in enumerate(raw_teams)]
    doc.done()
    if explicit:
        world = dict(
            width=m.get("width", int),
            height=m.get("height", int),
            obstacles=_cells(m.get("obstacles", list, []), "map.obstacles"),
            cows=_cells(m.get("cows", list, []), "map.cows"),
            corrals=_rects(m.get("corrals", list), "map.corrals"),
        )
        starts = tuple(team.starts for team, _, _ in teams)
    else:
        world = _random_map(m, top, [size for _, _, size in teams])
        starts = world.pop("starts")
    m.done()
    chosen = tuple(
        TeamConfig(team.name, team.accounts, start)
        for (team, optional, _), start in zip(teams, starts, strict=True)
        if include_optional or not optional
    )
    if not chosen:
        raise ConfigError("teams: every team is optional; include_optional=True to play")
    return WorldConfig(teams=chosen, **world, **top)


def _xml_map(doc: _Table, m: _Table, top: dict[str, Any], base_dir: Path) -> WorldConfig:
    file = m.get("file", str)
    if not file:
        raise ConfigError("map.file: required for kind = 'massim_xml'")
    order = m.get("team_order", list)
    index = m.get("simulation", int, 0)
    m.done()
    doc.done()
    weights = top.pop("weights", None)
    return load_server_config(base_dir / file, index, team_order=order, weights=weights, **top)


def load_config(path: str | Path, *, include_optional: bool = False) -> WorldConfig:
    """Read and validate a TOML config; errors name the file and the field."""
    path = Path(path)
    data = load_toml(path)
    try:
        return parse_config(data, path.parent, include_optional=include_optional)
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from None


# --- writing (for explicit maps such as configs/map2008.toml) -----------------------------


def _pairs_toml(cells: tuple[Cell, ...], per_line: int = 8) -> Iterator[str]:
    yield "["
    for i in range(0, len(cells), per_line):
        chunk = ", ".join(f"[{x}, {y}]" for x, y in cells[i : i + per_line])
        yield f"    {chunk},"
    yield "]"


def _q(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'


def config_to_toml(cfg: WorldConfig, header: str = "") -> str:
    """An explicit-map TOML text that :func:`load_config` reads back to ``cfg``."""
    lines = [f"# {line}" if line else "#" for line in header.splitlines()]
    lines.append(f"name = {_q(cfg.name)}")
    for key in _TOP:
        if key == "name":
            continue
        value = getattr(cfg, key)
        if isinstance(value, Enum):
            lines.append(f"{key} = {_q(value.value)}")
        elif isinstance(value, str):
            lines.append(f"{key} = {_q(value)}")
        else:
            lines.append(f"{key} = {value!r}")
    lines.append("\n[cow_weights]")
    for f in fields(CowWeights):
        value = getattr(cfg.weights, f.name)
        text = str(value).lower() if isinstance(value, bool) else repr(value)
        lines.append(f"{f.name} = {text}")
    lines += ["\n[map]", 'kind = "explicit"', f"width = {cfg.width}", f"height = {cfg.height}"]
    rects = ", ".join(
        f"{{x0 = {r.x0}, y0 = {r.y0}, x1 = {r.x1}, y1 = {r.y1}}}" for r in cfg.corrals
    )
    lines.append(f"corrals = [{rects}]")
    lines.append("obstacles = " + "\n".join(_pairs_toml(cfg.obstacles)))
    lines.append("cows = " + "\n".join(_pairs_toml(cfg.cows)))
    for team in cfg.teams:
        lines += ["\n[[teams]]", f"name = {_q(team.name)}", "accounts = ["]
        lines += [
            f"    {{username = {_q(a.username)}, password = {_q(a.password)}}},"
            for a in team.accounts
        ]
        lines.append("]")
        lines.append("starts = " + "\n".join(_pairs_toml(team.starts)))
    return "\n".join(lines) + "\n"


__all__ = ["config_to_toml", "load_config", "parse_config"]
