"""Team files (TOML): the accounts, the server, and the policy and timing settings.

[server]                 # optional; --host/--port override
host = "127.0.0.1"
port = 12300

[team]
name = "participant"     # names the recordings (letters, digits, _ . + -; default: the
                         # first account without its digits)
policy = "learning"      # any --policy: a name, module:Name, or a policy file
accounts = [
  { username = "participant1", password = "1" },
  ...
]

[policy]                 # handed to the policy (see docs/learning.md); --gamma etc. override
transfer = true

[timing]                 # optional, herdteam.teamcore.team.TimingOptions
think_ms = 200

Every table is read by :mod:`herdteam.typedconfig` against the dataclass below it, so the
keys, their types and ranges are the fields'.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from herdteam.errors import ConfigError
from herdteam.teamcore.team import TimingOptions
from herdteam.typedconfig import check_name, from_table, in_range, load_toml


@dataclass(frozen=True, slots=True)
class Account:
    username: str
    password: str

    def __post_init__(self) -> None:
        if not self.username:
            raise ConfigError("username: must not be empty")

    def __repr__(self) -> str:  # never print passwords into logs
        return f"Account(username={self.username!r}, password='***')"


@dataclass(frozen=True, slots=True)
class ServerSection:
    host: str = "127.0.0.1"
    port: int = field(default=12300, metadata=in_range(1, 65535))

    def __post_init__(self) -> None:
        if not self.host:
            raise ConfigError("server.host: a host name is required")


@dataclass(frozen=True, slots=True)
class TeamSection:
    accounts: tuple[Account, ...]
    name: str = ""
    policy: str = "learning"

    def __post_init__(self) -> None:
        if not self.accounts:
            raise ConfigError("team.accounts: a non-empty list of {username, password}")
        names = [a.username for a in self.accounts]
        if len(set(names)) != len(names):
            raise ConfigError("team.accounts: usernames must be distinct")
        if self.name:  # it names the recordings' folder: no "/", "..", spaces
            check_name(self.name, "team.name")


@dataclass(frozen=True, slots=True)
class TeamFileDoc:
    team: TeamSection
    server: ServerSection = field(default_factory=ServerSection)
    policy: dict[str, Any] = field(default_factory=dict)
    timing: TimingOptions = field(default_factory=TimingOptions)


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
    data = load_toml(path)
    try:
        return parse_team(data)
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from None


def _default_name(username: str) -> str:
    """The first account without its digits, if that is a safe folder name."""
    name = username.rstrip("0123456789")
    try:
        return check_name(name, "team.name")
    except ConfigError:
        return "team"


def parse_team(data: dict[str, Any]) -> TeamFile:
    if "team" not in data:
        raise ConfigError("[team] with its accounts is required")
    doc = from_table(TeamFileDoc, data, "")
    team = doc.team
    pairs = tuple((a.username, a.password) for a in team.accounts)
    return TeamFile(
        name=team.name or _default_name(pairs[0][0]),
        accounts=pairs,
        policy=team.policy,
        policy_options=doc.policy,
        host=doc.server.host,
        port=doc.server.port,
        timing=doc.timing,
    )
