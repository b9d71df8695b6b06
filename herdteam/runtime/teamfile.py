"""Team files (TOML): the six accounts, the server, and the policy settings.

[server]                 # optional; --host/--port override
host = "127.0.0.1"
port = 12300

[team]
name = "participant"     # informative
policy = "learning"      # random | baseline | learning
accounts = [
  { username = "participant1", password = "1" },
  ...
]

[policy]                 # handed to the policy (see docs/learning.md)
transfer = true

[timing]                 # optional, see herdteam.runtime.team.TimingOptions
think_ms = 200
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from herdteam.errors import ConfigError
from herdteam.teamcore.team import Fallback, TimingOptions

_TIMING_KEYS = {"think_ms", "safety", "max_budget_ms", "fallback"}


@dataclass(frozen=True, slots=True)
class TeamFile:
    name: str
    accounts: tuple[tuple[str, str], ...]
    policy: str = "learning"
    policy_options: dict[str, Any] = field(default_factory=dict)
    host: str = "127.0.0.1"
    port: int = 12300
    timing: TimingOptions = field(default_factory=TimingOptions)


def bundled_team_file(name: str) -> Path | None:
    """A team file shipped in the package (``herdteam/data/<name>.toml``), or None."""
    entry = resources.files("herdteam") / "data" / f"{name.removesuffix('.toml')}.toml"
    return Path(str(entry)) if entry.is_file() else None


def load_team_file(path: Path) -> TeamFile:
    """Read a team file; ``path`` may also name a bundled one (``team-2008``)."""
    path = Path(path)
    if not path.exists() and path.parent == Path("."):
        path = bundled_team_file(path.name) or path
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such team file") from None
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read ({exc.strerror})") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML: {exc}") from None
    except UnicodeDecodeError:
        raise ConfigError(f"{path}: not UTF-8 text") from None
    try:
        return parse_team(data)
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from None


def _table(data: dict[str, Any], key: str) -> dict[str, Any]:
    value = data.get(key, {})
    if not isinstance(value, dict):
        raise ConfigError(f"[{key}] must be a table")
    return value


def parse_team(data: dict[str, Any]) -> TeamFile:
    unknown = set(data) - {"server", "team", "policy", "timing"}
    if unknown:
        raise ConfigError(f"unknown section(s): {', '.join(sorted(unknown))}")
    team = _table(data, "team")
    accounts = team.get("accounts")
    if not isinstance(accounts, list) or not accounts:
        raise ConfigError("team.accounts: a non-empty list of {username, password} is required")
    pairs = []
    for i, acc in enumerate(accounts):
        if (
            not isinstance(acc, dict)
            or not isinstance(acc.get("username"), str)
            or not acc["username"]
        ):
            raise ConfigError(f"team.accounts[{i}].username: a non-empty string is required")
        if not isinstance(acc.get("password"), str):
            raise ConfigError(f"team.accounts[{i}].password: a string is required")
        pairs.append((acc["username"], acc["password"]))
    names = [u for u, _ in pairs]
    if len(set(names)) != len(names):
        raise ConfigError("team.accounts: usernames must be distinct")
    server = _table(data, "server")
    port = server.get("port", 12300)
    if not isinstance(port, int) or not 0 < port < 65536:
        raise ConfigError(f"server.port: {port!r} is not a TCP port")
    host = server.get("host", "127.0.0.1")
    if not isinstance(host, str) or not host:
        raise ConfigError("server.host: a host name is required")
    policy = team.get("policy", "learning")
    if not isinstance(policy, str):
        raise ConfigError("team.policy: a policy name is required")
    timing_data = _table(data, "timing")
    bad = set(timing_data) - _TIMING_KEYS
    if bad:
        raise ConfigError(f"timing: unknown key(s) {', '.join(sorted(bad))}")
    try:
        timing_data = dict(timing_data)
        if "fallback" in timing_data:
            timing_data["fallback"] = Fallback(timing_data["fallback"])
        timing = TimingOptions(**timing_data)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"timing: {exc}") from None
    return TeamFile(
        name=str(team.get("name", names[0].rstrip("0123456789") or "team")),
        accounts=tuple(pairs),
        policy=policy,
        policy_options=_table(data, "policy"),
        host=host,
        port=port,
        timing=timing,
    )
