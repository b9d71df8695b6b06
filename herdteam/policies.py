"""Policy registry: what users type (``--policy``, ``--opponent``, a team file's ``policy``,
a policy file's ``policy``) to policy objects.

A policy is named in one of three ways, tried in this order:

- a shipped name (:data:`POLICIES`: ``random``, ``baseline``, ``learning`` ...);
- a name an installed package registers in the entry-point group ``herdteam.policies``
  (``[project.entry-points."herdteam.policies"] mine = "mypackage.module:MyPolicy"``);
- an import path ``mypackage.module:MyPolicy``.

An installed or imported policy is a class (or a function) called with the policy's
options as keyword arguments, once per game; what it returns must be a
:class:`~herdteam.policy.TeamPolicy` (``name``, ``start``, ``act``, ``end``). A policy's
options come from a team file's ``[policy]`` table or from a *policy file*, a small TOML
file naming a policy and its options (:func:`load_policy_file`)::

    # policies/learning-frozen.toml
    name = "frozen"          # optional: the name in a league's tables (default: the stem)
    policy = "learning"      # any policy as above
    [options]                # its options (for learning: a team file's [policy] keys)
    learn = false

Every bad name, import path, class or entry point is a one-line :class:`ConfigError`.
"""

from __future__ import annotations

import functools
import hashlib
import importlib
import inspect
import os
import re
import sys
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from typing import Any

from herdteam.errors import ConfigError
from herdteam.policy import RandomPolicy, TeamPolicy
from herdteam.typedconfig import check_name, from_table, load_toml

Factory = Callable[[dict[str, Any]], TeamPolicy]
#: The entry-point group where installed packages register policy names.
ENTRY_POINT_GROUP = "herdteam.policies"
_IMPORT_PATH = re.compile(r"[A-Za-z_]\w*(?:\.[A-Za-z_]\w*)*:[A-Za-z_]\w*(?:\.[A-Za-z_]\w*)*")
_METHODS = ("start", "act", "end")


def _no_options(name: str, options: dict[str, Any]) -> None:
    if options:
        keys = ", ".join(sorted(options))
        raise ConfigError(f"policy: {name!r} takes no options (got {keys})")


def _random(options: dict[str, Any]) -> TeamPolicy:
    _no_options("random", options)
    return RandomPolicy()


def _baseline(options: dict[str, Any]) -> TeamPolicy:
    from herdteam.baseline import BaselinePolicy

    _no_options("baseline", options)
    return BaselinePolicy()


def _learning(options: dict[str, Any]) -> TeamPolicy:
    """The learning team as a contest team (the mode ``contest`` unless the options say
    ``mode = "paper"``), from the shipped tables at the contest exploration rate unless the
    options say otherwise (learning/shipped.py)."""
    from herdteam.learning.shipped import contest_config
    from herdteam.learning.team import LearningTeamPolicy

    return LearningTeamPolicy(contest_config(options))


def _learning_paper(options: dict[str, Any]) -> TeamPolicy:
    """The paper's system as printed (Section 3; the experiments' team), from empty tables
    unless the options name a file (the shipped tables are the contest mode's)."""
    from herdteam.learning.config import PlayMode
    from herdteam.learning.shipped import FRESH

    if options.get("mode", PlayMode.PAPER.value) != PlayMode.PAPER.value:
        raise ConfigError("policy: 'learning-paper' plays the paper's mode; use 'learning'")
    if options.get("qtables") is None:
        options = {FRESH: True, **options}
    return _learning({**options, "mode": PlayMode.PAPER.value})


def _opponent(name: str) -> Factory:
    """A factory for one of the rule-based opponents (herdteam/opponents, no options)."""

    def make(options: dict[str, Any]) -> TeamPolicy:
        from herdteam.opponents.registry import OPPONENTS

        _no_options(name, options)
        return OPPONENTS[name]()

    return make


#: The rule-based opponents' names (herdteam/opponents/registry.py, imported only when one
#: is made; tests/test_opponents.py checks the two lists agree).
OPPONENT_NAMES = ("formation", "strombom", "brainbug", "raider", "jason", "contester")

#: The shipped policies.
POLICIES: dict[str, Factory] = {
    "random": _random,
    "baseline": _baseline,
    "learning": _learning,
    "learning-paper": _learning_paper,
    **{name: _opponent(name) for name in OPPONENT_NAMES},
}


# --- names, entry points, import paths ---------------------------------------------------


def installed_policies() -> dict[str, metadata.EntryPoint]:
    """The names installed packages register (a shipped name is not overridden)."""
    found = metadata.entry_points(group=ENTRY_POINT_GROUP)
    return {ep.name: ep for ep in found if ep.name not in POLICIES}


def policy_names() -> list[str]:
    """Every name ``--policy`` takes: the shipped ones, then the installed ones."""
    return [*POLICIES, *sorted(installed_policies())]


def is_import_path(text: str) -> bool:
    return _IMPORT_PATH.fullmatch(text) is not None


def is_registered(name: str) -> bool:
    return name in POLICIES or name in installed_policies()


def resolve(name: str) -> Factory:
    """The factory of a shipped name, an installed name or an import path."""
    if name in POLICIES:
        return POLICIES[name]
    installed = installed_policies()
    if name in installed:
        return _external(_load_entry_point(installed[name]), repr(name))
    if is_import_path(name):
        return _external(_import(name), repr(name))
    known = ", ".join(policy_names())
    raise ConfigError(
        f"policy: unknown policy {name!r} (known: {known}; or an import path module:Name)"
    )


def make_policy(name: str, options: Mapping[str, Any] | None = None) -> TeamPolicy:
    """A fresh policy; ``options`` is the ``[policy]`` table of a team file or the options
    of a policy file (with the command line's policy flags laid over it)."""
    factory = resolve(name)
    try:
        return factory(dict(options or {}))
    except ImportError as exc:
        raise ConfigError(f"policy: {name!r} is not available ({exc})") from None


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def _load_entry_point(ep: metadata.EntryPoint) -> Any:
    try:
        return ep.load()
    except Exception as exc:  # a broken package must not take the command down
        dist = ep.dist.name if ep.dist is not None else "an installed package"
        raise ConfigError(
            f"policy {ep.name!r}: the entry point {ep.value} ({ENTRY_POINT_GROUP}, from "
            f"{dist}) failed to load: {_one_line(exc)}"
        ) from None


def _import(path: str) -> Any:
    module_name, _, attrs = path.partition(":")
    # as ``python -m`` and uvicorn do: a module in the current folder imports without
    # being installed (the console script's sys.path starts with its own folder instead)
    if os.getcwd() not in sys.path:
        sys.path.insert(0, os.getcwd())
    try:
        obj: Any = importlib.import_module(module_name)
    except ModuleNotFoundError as exc:
        if exc.name is not None and module_name.startswith(exc.name):
            raise ConfigError(f"policy {path!r}: no module named {exc.name!r}") from None
        raise ConfigError(
            f"policy {path!r}: importing {module_name} failed: {_one_line(exc)}"
        ) from None
    except Exception as exc:  # the module's own error, as one line
        raise ConfigError(
            f"policy {path!r}: importing {module_name} failed: {_one_line(exc)}"
        ) from None
    for attr in attrs.split("."):
        if not hasattr(obj, attr):
            raise ConfigError(f"policy {path!r}: {module_name} has no {attrs!r}")
        obj = getattr(obj, attr)
    return obj


def _external(obj: Any, label: str) -> Factory:
    """The factory of an installed or imported class (or function)."""
    if isinstance(obj, TeamPolicy) and not isinstance(obj, type):
        raise ConfigError(
            f"policy {label}: is a policy object, not a class or a function that makes "
            "one (every game needs a fresh policy)"
        )
    if not callable(obj):
        raise ConfigError(f"policy {label}: a {type(obj).__name__}, not a policy class")
    if isinstance(obj, type):
        missing = [m for m in _METHODS if not callable(getattr(obj, m, None))]
        if missing:  # (its name may be set per object, so it is checked below)
            raise ConfigError(
                f"policy {label}: class {obj.__name__} is not a policy (it has no "
                f"{', '.join(missing)}; see herdteam.policy.TeamPolicy)"
            )

    def make(options: dict[str, Any]) -> TeamPolicy:
        try:
            policy = obj(**options)
        except Exception as exc:  # bad options or a failing constructor: one line
            keys = ", ".join(sorted(options)) or "no options"
            raise ConfigError(
                f"policy {label}: making it ({keys}) failed: {_one_line(exc)}"
            ) from None
        missing = [m for m in ("name", *_METHODS) if not hasattr(policy, m)]
        missing += [] if isinstance(getattr(policy, "name", ""), str) else ["name string"]
        if missing:
            raise ConfigError(
                f"policy {label}: made a {type(policy).__name__}, which is not a policy "
                f"(it has no {', '.join(missing)}; see herdteam.policy.TeamPolicy)"
            )
        return policy

    return make


# --- policy files and specs ----------------------------------------------------------------

@dataclass(frozen=True, slots=True)
class PolicyFile:
    """The document of a policy file (read by :mod:`herdteam.typedconfig`)."""

    policy: str
    name: str = ""
    options: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True, slots=True)
class PolicySpec:
    """A chosen policy: its display name, what names it, its options, its file if any."""

    name: str  # the name in tables and reports (a league's), as given
    policy: str  # a shipped or installed name, or an import path
    options: dict[str, Any] = field(default_factory=dict, hash=False)
    source: str = ""  # the policy file ("" for a name or import path)

    def build(self) -> TeamPolicy:
        """A fresh policy object (one per game)."""
        return make_policy(self.policy, self.options)

    def identity(self) -> dict[str, Any]:
        """What decides how this policy plays (a cached game is reused only if it matches):
        its name, its options and the content of the Q-tables file it starts from."""
        out = {"policy": self.policy, "options": _plain(self.options)}
        config = getattr(self.build(), "config", None)  # the learning policy's
        path = getattr(config, "qtables", None)
        if isinstance(path, Path) and path.is_file():
            stat = path.stat()
            out["tables_digest"] = _digest(str(path), stat.st_mtime_ns, stat.st_size)
        return out


@functools.cache
def _digest(path: str, mtime_ns: int, size: int) -> str:
    """A file's content digest (cached while the file is unchanged)."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()[:16]


def _plain(value: Any) -> Any:
    """TOML values as JSON values (dates and paths as text) for result files."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in sorted(value.items())}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if isinstance(value, bool | int | float | str) or value is None:
        return value
    return str(value)


def _file_relative(options: dict[str, Any], base: Path) -> dict[str, Any]:
    """A policy file's relative Q-table path is the file's neighbour."""
    if isinstance(options.get("qtables"), str):
        path = Path(options["qtables"]).expanduser()
        path = path if path.is_absolute() else (base / path).resolve()
        options = {**options, "qtables": str(path)}
    return options


def load_policy_file(path: Path) -> PolicySpec:
    """Read a policy file; its policy is made once, so bad options fail now, as one line
    naming the file."""
    data = load_toml(path)
    try:
        doc = from_table(PolicyFile, data, "")
        resolve(doc.policy)
        name = check_name(doc.name or path.stem, "name")
        spec = PolicySpec(name, doc.policy, _file_relative(doc.options, path.parent), str(path))
        spec.build()
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from None
    return spec


def policy_spec(
    arg: str, options: Mapping[str, Any] | None = None, *, build: bool = True
) -> PolicySpec:
    """A policy as the command line names it: a shipped or installed name, an import
    path, else a policy file (``options`` laid over the file's). With ``build`` it is made
    once, so a policy that cannot load or take its options fails here."""
    if is_registered(arg) or is_import_path(arg):
        label = arg.rpartition(":")[2] if is_import_path(arg) else arg
        spec = PolicySpec(label, arg, dict(options or {}))
        if build:
            spec.build()
        else:
            resolve(arg)  # a bad import path or entry point fails here all the same
        return spec
    path = Path(arg)
    if path.suffix.lower() == ".toml" or path.exists():
        spec = load_policy_file(path)
        if options:
            spec = PolicySpec(spec.name, spec.policy, {**spec.options, **options}, spec.source)
            spec.build()
        return spec
    known = ", ".join(policy_names())
    raise ConfigError(
        f"policy: unknown policy {arg!r}: not a registered policy ({known}), an import path "
        "(module:Name) nor a policy file"
    )


def option_keys(name: str) -> frozenset[str] | None:
    """The options policy ``name`` (a shipped or installed name, or an import path) takes;
    None when it cannot say (it takes ``**options``, or its signature is hidden)."""
    if name in ("learning", "learning-paper"):
        from herdteam.learning.config import option_keys as learning_keys
        from herdteam.learning.shipped import FRESH

        return learning_keys() | {FRESH}
    if name in POLICIES:
        return frozenset()  # the other shipped ones take none
    installed = installed_policies()
    obj = _load_entry_point(installed[name]) if name in installed else _import(name)
    try:
        params = inspect.signature(obj).parameters.values()
    except (TypeError, ValueError):
        return None
    if any(p.kind is p.VAR_KEYWORD for p in params):
        return None
    return frozenset(p.name for p in params if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY))


def fit_table(arg: str, table: Mapping[str, Any]) -> tuple[dict[str, Any], str]:
    """A team file's ``[policy]`` table for a policy it was not written for (``--policy``
    names another): the options ``arg`` takes, and a line naming those left out ("" if
    none). A policy file brings its own options, so it gets none of the table's."""
    table = dict(table)
    spec = policy_spec(arg, build=False)
    if spec.source:
        keep: dict[str, Any] = {}
        why = f"policy file {arg} brings its own options"
    else:
        keys = option_keys(spec.policy)
        keep = table if keys is None else {k: v for k, v in table.items() if k in keys}
        takes = "takes no options" if keys == frozenset() else "has other options"
        why = f"policy {arg} {takes}"
    left = sorted(set(table) - set(keep))
    note = f"{why}; left out the team file's: {', '.join(left)}" if left else ""
    return keep, note


def choose_policy(
    arg: str, table: Mapping[str, Any] | None = None, flags: Mapping[str, Any] | None = None
) -> TeamPolicy:
    """The policy ``arg`` names, with ``flags`` (the command line's policy flags) laid over
    its options: a policy file's, else ``table`` (a team file's ``[policy]`` table; see
    :func:`fit_table` for a table written for another policy)."""
    spec = policy_spec(arg, build=False)
    base = spec.options if spec.source else dict(table or {})
    return make_policy(spec.policy, {**base, **dict(flags or {})})
