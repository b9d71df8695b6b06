"""Configuration of the learning team (the paper's Section 3 knobs), from TOML or CLI.

:class:`LearningConfig` is frozen and validated on construction; every bad value raises
:class:`~herdteam.errors.ConfigError` naming the field. It loads from a TOML table
``[policy]`` (:meth:`LearningConfig.from_mapping`); the flags of :func:`add_cli_arguments`
(``herdteam run`` and ``match``) give the same keys (:func:`cli_table`), laid over the team
file's table, so every option is set the same way from a file or the command line.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields, replace
from enum import Enum
from pathlib import Path
from typing import Any

from herdteam.errors import ConfigError


class RewardKind(Enum):
    """How the paper's "percent of cows herded to the corral" becomes a per-step reward.

    ``GAIN`` (default): 100 * (cows that entered the corral this step) / total cows, so the
    undiscounted return of a game equals the paper's success percentage.
    ``LEVEL``: 100 * (cows in the corral now) / total cows, the success curve itself.
    """

    GAIN = "gain"
    LEVEL = "level"


class CreditKind(Enum):
    """Who is credited with a capture (``GAIN`` reward only).

    ``TEAM`` (the paper): every agent that held a herd gets the team's score change, no
    matter whose herd the cows came from. ``OWN`` (default): an agent gets the captures of
    the cows of *its own* (previous-step, possibly group) herd: 100 / total cows for every
    such cow that left the field next to the corral. Team credit hands each agent the
    other five agents' captures as noise; with it a few thousand steps do not learn.
    """

    TEAM = "team"
    OWN = "own"


@dataclass(frozen=True, slots=True)
class EpsilonSchedule:
    """Linear decay of the exploration rate over the team's learning steps.

    ``epsilon(t) = end + (start - end) * max(0, 1 - t / decay_steps)``; ``t`` counts the
    simulation steps the team has learned in, across simulations (it is saved with the
    Q-tables), so a loaded table continues where its schedule stopped.
    """

    start: float = 0.5
    end: float = 0.05
    decay_steps: int = 25_000

    def __post_init__(self) -> None:
        for name in ("start", "end"):
            value = getattr(self, name)
            if not (0.0 <= value <= 1.0):
                raise ConfigError(f"policy.epsilon_{name}: must be in [0, 1], got {value!r}")
        if self.end > self.start:
            raise ConfigError("policy.epsilon_end: must not exceed epsilon_start")
        if self.decay_steps < 1:
            raise ConfigError(f"policy.epsilon_decay_steps: must be >= 1, got {self.decay_steps}")

    def at(self, t: int) -> float:
        frac = max(0.0, 1.0 - t / self.decay_steps)
        return self.end + (self.start - self.end) * frac


@dataclass(frozen=True, slots=True)
class LearningConfig:
    """Everything the learning team needs besides the simulation's own SimStart.

    d, a: the abstraction factors of Eq. 3/4 (Table 2: 10/5 or 20/10).
    transfer: merge Q-tables with Eq. 5 through the coordinator (False: independent
    learners). heuristics: explore with rotational motion / middle action (Section 3.4)
    instead of uniform random actions. learn: update Q-tables at all (False freezes them:
    the "learning off" control). gamma: 0.95 (the paper gives no value). credit: see
    :class:`CreditKind`. shaping (on by default): the same-cow herd-progress term
    and the potential-based push-point term, weighted by shaping_weight (4), see
    docs/learning.md (False + credit TEAM + gamma 0.9 = the paper's sparse reward).
    haql: Bianchi et al.'s heuristically accelerated Q-learning weight xi (0 = off):
    greedy steps take argmax Q + xi * H with H = 1 on the Section 3.4 heuristic action.
    angle_threshold, angle_hysteresis: the 120 +/- 10 degrees
    of the behavioural decomposer. cluster_threshold: cows within this Chebyshev distance
    belong to one herd. reward: see :class:`RewardKind`. total_cows: the true number of
    cows if the runner knows it (None: estimate from the distinct cow ids seen).
    qtables: a file to load at start (if it exists) and save at the end.
    """

    d: int = 20
    a: int = 10
    transfer: bool = True
    heuristics: bool = True
    learn: bool = True
    alpha: float = 0.1
    gamma: float = 0.95
    epsilon: EpsilonSchedule = field(default_factory=EpsilonSchedule)
    angle_threshold: float = 120.0
    angle_hysteresis: float = 10.0
    cluster_threshold: int = 3
    reward: RewardKind = RewardKind.GAIN
    credit: CreditKind = CreditKind.OWN
    shaping: bool = True
    shaping_weight: float = 4.0
    haql: float = 0.0
    total_cows: int | None = None
    qtables: Path | None = None
    save_qtables: bool = True

    def __post_init__(self) -> None:
        if isinstance(self.d, bool) or not isinstance(self.d, int) or self.d < 1:
            raise ConfigError(f"policy.d: must be a positive int, got {self.d!r}")
        if isinstance(self.a, bool) or not isinstance(self.a, int) or not (1 <= self.a <= 180):
            raise ConfigError(f"policy.a: must be an int in 1..180, got {self.a!r}")
        if not (0.0 < self.alpha <= 1.0):
            raise ConfigError(f"policy.alpha: must be in (0, 1], got {self.alpha!r}")
        if not (0.0 <= self.gamma < 1.0):
            raise ConfigError(f"policy.gamma: must be in [0, 1), got {self.gamma!r}")
        if not (0.0 < self.angle_threshold < 180.0):
            raise ConfigError(
                f"policy.angle_threshold: must be in (0, 180), got {self.angle_threshold}"
            )
        h = self.angle_hysteresis
        if not (0.0 <= h < min(self.angle_threshold, 180.0 - self.angle_threshold)):
            raise ConfigError(f"policy.angle_hysteresis: {h} does not fit around the threshold")
        if self.cluster_threshold < 1:
            raise ConfigError(
                f"policy.cluster_threshold: must be >= 1, got {self.cluster_threshold}"
            )
        if not math.isfinite(self.shaping_weight):
            raise ConfigError("policy.shaping_weight: must be finite")
        if not (math.isfinite(self.haql) and self.haql >= 0.0):
            raise ConfigError(f"policy.haql: must be a finite number >= 0, got {self.haql!r}")
        if self.total_cows is not None and self.total_cows < 1:
            raise ConfigError(f"policy.total_cows: must be >= 1, got {self.total_cows}")

    # --- loading ----------------------------------------------------------------------

    @classmethod
    def from_mapping(cls, table: Mapping[str, Any]) -> LearningConfig:
        """Build from a TOML ``[policy]`` table; unknown keys are an error (typo guard)."""
        known = {f.name for f in fields(cls)} - {"epsilon"}
        eps_keys = {"epsilon_start", "epsilon_end", "epsilon_decay_steps"}
        unknown = set(table) - known - eps_keys
        if unknown:
            raise ConfigError(f"policy: unknown key(s) {', '.join(sorted(unknown))}")
        kwargs: dict[str, Any] = {}
        for name in known & set(table):
            kwargs[name] = _coerce(name, table[name])
        eps = EpsilonSchedule()
        eps = replace(
            eps,
            **{
                k.removeprefix("epsilon_"): _coerce_number(
                    k, table[k], int if "steps" in k else float
                )
                for k in eps_keys & set(table)
            },
        )
        return cls(epsilon=eps, **kwargs)


_BOOL_FIELDS = {"transfer", "heuristics", "learn", "shaping", "save_qtables"}
_INT_FIELDS = {"d", "a", "cluster_threshold", "total_cows"}
_FLOAT_FIELDS = {
    "alpha",
    "gamma",
    "angle_threshold",
    "angle_hysteresis",
    "shaping_weight",
    "haql",
}


_ENUM_FIELDS: dict[str, type[RewardKind] | type[CreditKind]] = {
    "reward": RewardKind,
    "credit": CreditKind,
}


def _coerce_number(name: str, value: Any, kind: type) -> Any:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ConfigError(f"policy.{name}: must be a number, got {value!r}")
    if kind is int:
        if isinstance(value, float) and not value.is_integer():
            raise ConfigError(f"policy.{name}: must be an integer, got {value!r}")
        return int(value)
    return float(value)


def _coerce(name: str, value: Any) -> Any:
    if name in _BOOL_FIELDS:
        if not isinstance(value, bool):
            raise ConfigError(f"policy.{name}: must be true or false, got {value!r}")
        return value
    if name in _INT_FIELDS:
        return _coerce_number(name, value, int)
    if name in _FLOAT_FIELDS:
        return _coerce_number(name, value, float)
    if name in _ENUM_FIELDS:
        kind = _ENUM_FIELDS[name]
        if isinstance(value, kind):
            return value
        try:
            return kind(str(value).lower())
        except ValueError:
            options = ", ".join(k.value for k in kind)
            raise ConfigError(f"policy.{name}: must be one of {options}, got {value!r}") from None
    if name == "qtables":
        if isinstance(value, Path):
            return value
        if not isinstance(value, str) or not value:
            raise ConfigError(f"policy.qtables: must be a path string, got {value!r}")
        return Path(value)
    raise ConfigError(f"policy.{name}: unsupported key")  # pragma: no cover - guarded above


def cli_table(args: argparse.Namespace) -> dict[str, Any]:
    """The ``[policy]`` keys the flags of :func:`add_cli_arguments` set (given flags only)."""
    prefix = "policy_"
    return {
        k.removeprefix(prefix): v
        for k, v in vars(args).items()
        if k.startswith(prefix) and v is not None
    }


def add_cli_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``--qtables``, ``--d``, ``--a``, ``--no-transfer`` ... flags to a parser.

    Every flag defaults to None ("not given"), so :func:`cli_table` only overrides what
    the user typed on top of the TOML ``[policy]`` table.
    """
    g = parser.add_argument_group("learning policy")
    g.add_argument(
        "--qtables",
        dest="policy_qtables",
        type=str,
        default=None,
        help="Q-table file: loaded at start if present, saved at the end",
    )
    g.add_argument("--d", dest="policy_d", type=int, default=None, help="distance bin (Eq. 3)")
    g.add_argument("--a", dest="policy_a", type=int, default=None, help="angle bin in degrees")
    g.add_argument(
        "--transfer",
        dest="policy_transfer",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="Eq. 5 knowledge transfer between the agents",
    )
    g.add_argument(
        "--heuristics",
        dest="policy_heuristics",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="rotational motion / middle action when exploring",
    )
    g.add_argument(
        "--learn",
        dest="policy_learn",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="update the Q-tables (--no-learn freezes them)",
    )
    g.add_argument("--alpha", dest="policy_alpha", type=float, default=None)
    g.add_argument("--gamma", dest="policy_gamma", type=float, default=None)
    g.add_argument("--epsilon-start", dest="policy_epsilon_start", type=float, default=None)
    g.add_argument("--epsilon-end", dest="policy_epsilon_end", type=float, default=None)
    g.add_argument(
        "--epsilon-decay-steps", dest="policy_epsilon_decay_steps", type=int, default=None
    )
    g.add_argument("--cluster-threshold", dest="policy_cluster_threshold", type=int, default=None)
    g.add_argument(
        "--reward", dest="policy_reward", choices=[k.value for k in RewardKind], default=None
    )
    g.add_argument(
        "--shaping",
        dest="policy_shaping",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="herd-progress reward shaping (on by default; --no-shaping: the paper's reward)",
    )
    g.add_argument("--shaping-weight", dest="policy_shaping_weight", type=float, default=None)
    g.add_argument(
        "--credit",
        dest="policy_credit",
        choices=[k.value for k in CreditKind],
        default=None,
        help="capture credit: own herd (default) or the whole team's score (the paper)",
    )
    g.add_argument(
        "--haql",
        dest="policy_haql",
        type=float,
        default=None,
        help="HAQL heuristic weight xi for greedy steps (0 = off)",
    )
    g.add_argument("--total-cows", dest="policy_total_cows", type=int, default=None)
