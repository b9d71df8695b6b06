"""Policy registry: the names users type (``--policy``, ``--opponent``) to policy objects."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from herdteam.errors import ConfigError
from herdteam.policy import RandomPolicy, TeamPolicy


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
    ``mode = "paper"``)."""
    from herdteam.learning.config import LearningConfig, PlayMode
    from herdteam.learning.team import LearningTeamPolicy

    return LearningTeamPolicy(
        LearningConfig.from_mapping({"mode": PlayMode.CONTEST.value, **options})
    )


def _learning_paper(options: dict[str, Any]) -> TeamPolicy:
    """The paper's system as printed (Section 3; the experiments' team)."""
    from herdteam.learning.config import LearningConfig, PlayMode

    if options.get("mode", PlayMode.PAPER.value) != PlayMode.PAPER.value:
        raise ConfigError("policy: 'learning-paper' plays the paper's mode; use 'learning'")
    return _learning({**options, "mode": PlayMode.PAPER.value})


POLICIES: dict[str, Callable[[dict[str, Any]], TeamPolicy]] = {
    "random": _random,
    "baseline": _baseline,
    "learning": _learning,
    "learning-paper": _learning_paper,
}


def make_policy(name: str, options: dict[str, Any] | None = None) -> TeamPolicy:
    """A fresh policy by name; ``options`` is the ``[policy]`` table of a team file (with
    the command line's policy flags laid over it). Only ``learning`` takes options."""
    try:
        factory = POLICIES[name]
    except KeyError:
        known = ", ".join(sorted(POLICIES))
        raise ConfigError(f"policy: unknown policy {name!r} (known: {known})") from None
    try:
        return factory(dict(options or {}))
    except ImportError as exc:
        raise ConfigError(f"policy: {name!r} is not available ({exc})") from None
