"""Loading a real MASSIM 2008 server config (``serverconfig.xml``) into :class:`WorldConfig`.

What the format holds (see ``massim2008-conf/serverconfig.xml``): per ``<simulation>`` a
``<configuration>`` with ``sizex``/``sizey``, ``maxNumberOfSteps``, ``lineOfSight``, the cow
weights (``cowWeight``, ``agentWeight``, ``emptyWeight``, ``obstacleWeight``) and
``<array meta:name=.. meta:length=.. item0=..>`` elements for ``agentPositionX/Y``,
``cowPositionX/Y``, ``obstaclePositionX/Y`` and the corrals ``stable1X/Y``, ``stable2X/Y``
(``[low, high]``); an ``<agents>`` list whose ``team`` attributes name two slots; and the
``<accounts>`` with username, password, team, timeout and auxtimeout.

How accounts become agents, as the recordings confirm: agent *i* of the ``<agents>`` list
starts at position *i*; the first slot (the first six) is the match's first team and gets
``stable1``. Which account team is the match's first is not in the file (the tournament
picks it); the recorded server made ``participant`` (listed second) the first team, so
``participant1`` starts at (6, 35) and ``botagent1`` at (63, 35). The default order is
therefore the account teams in *reverse* order of first appearance; pass ``team_order``
to choose. ``cowWeight`` gives both w(cow) = 5 and w(cowprivate) = -5 as observed; the
file's ``fearRange``/``attractionRange`` have no documented meaning, so the cow squares stay
at the documented 9 and 3 unless ``weights`` is given.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from lxml import etree

from fake_massim.config import Account, Cell, Rect, TeamConfig, WorldConfig
from herdteam.cowmodel import CowWeights
from herdteam.errors import ConfigError

_META = "{http://www.tu-clausthal.de/}"


def _parser() -> etree.XMLParser:
    # No entities, no DTDs, no network: a config file must not reach outside itself.
    return etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False, huge_tree=False)


def _int_attr(el: Any, name: str, where: str, default: int | None = None) -> int:
    raw = el.get(name)
    if raw is None:
        if default is not None:
            return default
        raise ConfigError(f"{where}: missing attribute {name!r} (line {el.sourceline})")
    try:
        return int(raw)
    except ValueError:
        raise ConfigError(
            f"{where}.{name}: not an integer: {raw!r} (line {el.sourceline})"
        ) from None


def _arrays(conf: Any, where: str) -> dict[str, list[int]]:
    out: dict[str, list[int]] = {}
    for el in conf.iter("array"):
        name = el.get(f"{_META}name")
        if name is None:
            raise ConfigError(f"{where}: <array> without meta:name (line {el.sourceline})")
        length = _int_attr(el, f"{_META}length", f"{where}.{name}")
        out[name] = [_int_attr(el, f"item{i}", f"{where}.{name}") for i in range(length)]
    return out


def _pairs(arrays: dict[str, list[int]], stem: str, where: str) -> list[Cell]:
    xs, ys = arrays.get(f"{stem}X"), arrays.get(f"{stem}Y")
    if xs is None or ys is None:
        raise ConfigError(f"{where}: missing array {stem}X or {stem}Y")
    if len(xs) != len(ys):
        raise ConfigError(f"{where}.{stem}X: {len(xs)} items but {stem}Y has {len(ys)}")
    return list(zip(xs, ys, strict=True))


def _corral(arrays: dict[str, list[int]], stem: str, where: str) -> Rect:
    xs, ys = arrays.get(f"{stem}X"), arrays.get(f"{stem}Y")
    if xs is None or ys is None or len(xs) != 2 or len(ys) != 2:
        raise ConfigError(f"{where}.{stem}X/{stem}Y: need two items each (low, high)")
    return Rect(xs[0], ys[0], xs[1], ys[1])


def _accounts(root: Any) -> tuple[list[tuple[str, Account]], int, int]:
    accounts: list[tuple[str, Account]] = []
    timeout = grace = 0
    for el in root.iter("account"):
        where = f"accounts[{len(accounts)}]"
        user, pw, team = el.get("username"), el.get("password"), el.get("team")
        if not user or pw is None or not team:
            raise ConfigError(f"{where}: needs username, password and team (line {el.sourceline})")
        timeout = max(timeout, _int_attr(el, "timeout", where, 4000))
        grace = max(grace, _int_attr(el, "auxtimeout", where, 500))
        accounts.append((team, Account(user, pw)))
    if not accounts:
        raise ConfigError("accounts: the file lists no <account>")
    return accounts, timeout, grace


def _slots(sim: Any, n_agents: int, where: str) -> list[list[int]]:
    """Agent indices per slot, in the order the <agents> list first names each slot."""
    labels = [el.get("team") or "" for el in sim.iter("agent")]
    if len(labels) != n_agents:
        raise ConfigError(
            f"{where}.agents: {len(labels)} <agent> entries for numberOfAgents={n_agents}"
        )
    order = list(dict.fromkeys(labels))
    if len(order) > 2:
        raise ConfigError(f"{where}.agents: more than two teams: {order}")
    return [[i for i, lab in enumerate(labels) if lab == slot] for slot in order]


def _weights(cf: Any, where: str, weights: CowWeights | None) -> CowWeights:
    if weights is not None:
        return weights
    cow = _int_attr(cf, "cowWeight", where, 5)
    return CowWeights(
        agent=float(_int_attr(cf, "agentWeight", where, -200)),
        cow_attract=float(cow),
        cow_scare=float(-cow),
        empty=float(_int_attr(cf, "emptyWeight", where, 1)),
        obstacle=float(_int_attr(cf, "obstacleWeight", where, -1)),
    )


def _teams(
    accounts: list[tuple[str, Account]],
    slots: list[list[int]],
    starts: list[Cell],
    team_order: Sequence[str] | None,
    where: str,
) -> tuple[TeamConfig, ...]:
    names = list(dict.fromkeys(team for team, _ in accounts))
    order = list(team_order) if team_order is not None else names[::-1]
    for name in order:
        if name not in names:
            raise ConfigError(f"team_order: no account has team {name!r} (teams: {names})")
    if len(order) > len(slots):
        raise ConfigError(f"{where}.agents: {len(order)} teams but {len(slots)} slots")
    teams = []
    for slot, name in zip(slots, order, strict=False):
        accs = tuple(acc for team, acc in accounts if team == name)
        if len(accs) > len(slot):
            raise ConfigError(
                f"accounts: team {name!r} has {len(accs)} accounts for {len(slot)} agent slots"
            )
        teams.append(TeamConfig(name, accs, tuple(starts[i] for i in slot[: len(accs)])))
    return tuple(teams)


def _simulation(
    sim: Any,
    accounts: tuple[list[tuple[str, Account]], int, int],
    team_order: Sequence[str] | None,
    weights: CowWeights | None,
    n_sims: int,
    overrides: dict[str, Any],
) -> WorldConfig:
    where = f"simulation {sim.get('id', '?')!r}"
    cf = sim.find("configuration")
    if cf is None:
        raise ConfigError(f"{where}: no <configuration> element")
    arrays = _arrays(cf, where)
    n_agents = _int_attr(cf, "numberOfAgents", where)
    starts = _pairs(arrays, "agentPosition", where)
    if len(starts) != n_agents:
        raise ConfigError(
            f"{where}.agentPositionX: {len(starts)} positions for numberOfAgents={n_agents}"
        )
    cows = _pairs(arrays, "cowPosition", where)
    obstacles = _pairs(arrays, "obstaclePosition", where)
    steps_attr = "numberOfSteps" if cf.get("numberOfSteps") is not None else "maxNumberOfSteps"
    account_list, timeout, grace = accounts
    fields: dict[str, Any] = dict(
        width=_int_attr(cf, "sizex", where),
        height=_int_attr(cf, "sizey", where),
        obstacles=tuple(dict.fromkeys(obstacles)),
        corrals=(_corral(arrays, "stable1", where), _corral(arrays, "stable2", where)),
        teams=_teams(account_list, _slots(sim, n_agents, where), starts, team_order, where),
        cows=tuple(cows),
        weights=_weights(cf, where, weights),
        line_of_sight=_int_attr(cf, "lineOfSight", where, 17),
        # The server blurs a cell when abs(nextInt()) < fogprobability (default 10): p = f/2^31.
        p_distort=_int_attr(cf, "fogprobability", where, 10) / 2**31,
        steps=_int_attr(cf, steps_attr, where, 700),
        step_timeout_ms=timeout,
        grace_ms=grace,
        simulations=n_sims,
        name=sim.get("id") or "massim",
    )
    unknown = sorted(set(overrides) - set(WorldConfig.__dataclass_fields__))
    if unknown:
        raise ConfigError(f"overrides: unknown WorldConfig field(s) {unknown}")
    fields.update(overrides)
    return WorldConfig(**fields)


def load_server_configs(
    path: str | Path,
    *,
    team_order: Sequence[str] | None = None,
    weights: CowWeights | None = None,
    **overrides: Any,
) -> tuple[WorldConfig, ...]:
    """One :class:`WorldConfig` per ``<simulation>`` of the match in the file.

    ``overrides`` replace WorldConfig fields after loading (e.g. ``steps=200``, ``seed=3``,
    ``p_distort=0.0``).
    """
    path = Path(path)
    try:
        root = etree.parse(str(path), _parser()).getroot()
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read: {exc}") from None
    except etree.XMLSyntaxError as exc:
        raise ConfigError(f"{path}: not well-formed XML: {exc}") from None
    sims = root.findall("./match/simulation")
    if not sims:
        raise ConfigError(f"{path}: no <match><simulation> element")
    accounts = _accounts(root)
    try:
        return tuple(
            _simulation(sim, accounts, team_order, weights, len(sims), overrides) for sim in sims
        )
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from None


def load_server_config(path: str | Path, index: int = 0, **kwargs: Any) -> WorldConfig:
    """The ``index``-th simulation of :func:`load_server_configs`."""
    configs = load_server_configs(path, **kwargs)
    if not 0 <= index < len(configs):
        raise ConfigError(f"{path}: simulation index {index} of {len(configs)}")
    return configs[index]


__all__ = ["load_server_config", "load_server_configs"]
