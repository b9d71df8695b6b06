"""Configuration of the learning team (the paper's Section 3 knobs), from TOML or CLI.

:class:`LearningConfig` is frozen and validated on construction; every bad value raises
:class:`~herdteam.errors.ConfigError` naming the field. It loads from a TOML table
``[policy]`` (:meth:`LearningConfig.from_mapping`); the flags of :func:`add_cli_arguments`
(``herdteam run`` and ``match``) give the same keys (:func:`cli_table`), laid over the team
file's table, so every option is set the same way from a file or the command line.
"""

from __future__ import annotations

import argparse
from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import Enum
from pathlib import Path
from typing import Any, TypeVar

from herdteam.errors import ConfigError
from herdteam.typedconfig import check_ranges, field_names, from_table, in_range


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
    Q-tables), so a loaded table continues where its schedule stopped. In a ``[policy]``
    table the fields are ``epsilon_start``, ``epsilon_end`` and ``epsilon_decay_steps``.
    """

    start: float = field(default=0.5, metadata=in_range(0.0, 1.0))
    end: float = field(default=0.05, metadata=in_range(0.0, 1.0))
    decay_steps: int = field(default=25_000, metadata=in_range(1))

    def __post_init__(self) -> None:
        check_ranges(self, "policy.epsilon")
        if self.end > self.start:
            raise ConfigError("policy.epsilon_end: must not exceed epsilon_start")

    def at(self, t: int) -> float:
        frac = max(0.0, 1.0 - t / self.decay_steps)
        return self.end + (self.start - self.end) * frac


_EPSILON_PREFIX = "epsilon_"
_CONTEST_PREFIX = "contest_"


class PlayMode(Enum):
    """What the learning team plays around the paper's core.

    ``PAPER`` (the class default, and the paper's experiments): Section 3 as printed: the
    herd an agent sees, the nearest entrance as the target, the entrance-scouting lap, the
    distance-matching action mapper of Section 3.3. ``CONTEST`` (the registered policy
    ``learning``): the same behaviours, Q-tables, Eq. 3/4 states, Eq. 5 merge and
    heuristics inside a contest team: herds assigned across the team, the corral field's
    local goal as the target, and a model-predictive action mapper (docs/contest.md).
    """

    PAPER = "paper"
    CONTEST = "contest"


@dataclass(frozen=True, slots=True)
class ContestConfig:
    """The contest mode's knobs (``contest_<field>`` in a ``[policy]`` table).

    intent: weight of an engaged agent's intent in the model-predictive mapper, per cell of
    distance between a move's cell and the intended one (the cows' predicted progress
    counts one per cell a due cow walks down the corral potential). offset: the intent is
    the agent's slot in its herd's formation moved this many cells in the direction of
    the Q-table's relative action (skip: the slot itself), docs/contest.md, "What the
    Q-tables decide". not_due:
    weight of a cow that does not move in the coming step (a cow whose phase is unknown
    counts 1/3, a due one 1). depth_cap: corral depth beyond which a cow counts as safe.
    inner_depth: how deep into the own corral agents may walk. west_bug: predict the real
    server's blocked cows (a drawn westward move stays). lookahead: cells of the corral
    field followed from a herd's centre for its target. engage: an agent plays the paper's
    part on its herd within this many cells (Chebyshev) of the herd's nearest cow; farther
    out the team layer walks it to its place behind the herd. slot_shaping: the weight of
    the potential-based positioning term (minus the distance to the agent's slot in its
    herd's formation) in place of ``shaping_weight``'s push point. settle_depth: cows the
    team sees in its own corral less than this deep (corral depth, as ``depth_cap``) still
    belong to the herds it works, so agents push them deeper before leaving them (an open
    corral leaks at its edge: docs/contest.md, "Settling"; 0: corral cows are left alone).
    yield_to: a herd's distance in the ranking is multiplied by 1 + ``yield_to`` x the
    enemy agents working it (within its radius plus ``CONTESTED_REACH`` cells of its
    centre), so the team takes free herds before contested ones: a tug of war of three
    agents against three over one herd stalls both teams for hundreds of steps (0: off).
    endgame_pace: steps a herd is taken to need per cell of corral-field distance; a herd
    farther than the steps left allow is not worked (0: every herd is worked to the end).
    keep_steps: in the simulation's last this many steps, agents without a herd that can
    arrive keep the cows in our corral instead of exploring (0: off).
    crews: the crew table decides how many agents each herd gets (learnt crews,
    :mod:`herdteam.learning.crews`; false: the hand rule by herd size). crew_cost: the price
    of an agent's step in a crew's value (cells of corral potential times cows).
    """

    intent: float = field(default=0.6, metadata=in_range(0.0))
    offset: int = field(default=2, metadata=in_range(0))
    not_due: float = field(default=0.3, metadata=in_range(0.0, 1.0))
    depth_cap: int = field(default=6, metadata=in_range(1))
    inner_depth: int = field(default=2, metadata=in_range(0))
    west_bug: bool = True
    lookahead: int = field(default=6, metadata=in_range(1))
    engage: int = field(default=8, metadata=in_range(0))
    slot_shaping: float = field(default=4.0, metadata=in_range(0.0))
    settle_depth: int = field(default=2, metadata=in_range(0))
    yield_to: int = field(default=1, metadata=in_range(0))
    endgame_pace: int = field(default=4, metadata=in_range(0))
    keep_steps: int = field(default=100, metadata=in_range(0))
    crews: bool = False
    crew_cost: float = field(default=1.0, metadata=in_range(0.0))

    def __post_init__(self) -> None:
        check_ranges(self, "policy.contest")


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
    transfer_gate (not the paper; 0 = off, plain Eq. 5): confidence-gated sharing. The
    coordinator still merges with Eq. 5, but an agent adopts the merged value of a cell
    only while its own visit count of that cell is below the gate; from then on it keeps
    learning from its own experience at the full rate (docs/transfer.md says why).
    angle_threshold, angle_hysteresis: the 120 +/- 10 degrees
    of the behavioural decomposer. cluster_threshold: cows within this Chebyshev distance
    belong to one herd. reward: see :class:`RewardKind`. total_cows: the true number of
    cows if the runner knows it (None: estimate from the distinct cow ids seen).
    qtables: a Q-table file to start from (it must exist; None: empty tables). The tables
    stay in memory across the simulations the policy plays, learning on.
    save_qtables: where to save the tables after every simulation (None: nowhere).
    mode: :class:`PlayMode` (the class default is the paper's system; the registered
    policy ``learning`` plays the contest mode). contest: its knobs, :class:`ContestConfig`.
    """

    d: int = field(default=20, metadata=in_range(1))
    a: int = field(default=10, metadata=in_range(1, 180))
    transfer: bool = True
    heuristics: bool = True
    learn: bool = True
    alpha: float = field(default=0.1, metadata=in_range(0.0, 1.0, lo_open=True))
    gamma: float = field(default=0.95, metadata=in_range(0.0, 1.0, hi_open=True))
    epsilon: EpsilonSchedule = field(default_factory=EpsilonSchedule)
    angle_threshold: float = field(
        default=120.0, metadata=in_range(0.0, 180.0, lo_open=True, hi_open=True)
    )
    angle_hysteresis: float = 10.0
    cluster_threshold: int = field(default=3, metadata=in_range(1))
    reward: RewardKind = RewardKind.GAIN
    credit: CreditKind = CreditKind.OWN
    shaping: bool = True
    shaping_weight: float = field(default=4.0, metadata=in_range())
    haql: float = field(default=0.0, metadata=in_range(0.0))
    transfer_gate: int = field(default=0, metadata=in_range(0))
    total_cows: int | None = field(default=None, metadata=in_range(1))
    qtables: Path | None = None
    save_qtables: Path | None = None
    mode: PlayMode = PlayMode.PAPER
    contest: ContestConfig = field(default_factory=ContestConfig)

    def __post_init__(self) -> None:
        for name in ("d", "a", "cluster_threshold", "transfer_gate"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int):
                raise ConfigError(f"policy.{name}: must be an integer, got {value!r}")
        check_ranges(self, "policy")
        h = self.angle_hysteresis
        if not (0.0 <= h < min(self.angle_threshold, 180.0 - self.angle_threshold)):
            raise ConfigError(f"policy.angle_hysteresis: {h} does not fit around the threshold")

    @classmethod
    def from_mapping(cls, table: Mapping[str, Any]) -> LearningConfig:
        """Build from a TOML ``[policy]`` table (keys: the fields, with ``epsilon_start``,
        ``epsilon_end``, ``epsilon_decay_steps`` for the schedule); unknown keys are an
        error (typo guard)."""
        table = dict(table)
        schedule = _prefixed(table, _EPSILON_PREFIX, EpsilonSchedule, "epsilon")
        contest = _prefixed(table, _CONTEST_PREFIX, ContestConfig, "contest")
        return from_table(cls, table, "policy", epsilon=schedule, contest=contest)


def option_keys() -> frozenset[str]:
    """Every key :meth:`LearningConfig.from_mapping` takes (the schedule's and the
    contest's flattened with their prefixes)."""
    own = set(field_names(LearningConfig)) - {"epsilon", "contest"}
    own |= {_EPSILON_PREFIX + name for name in field_names(EpsilonSchedule)}
    own |= {_CONTEST_PREFIX + name for name in field_names(ContestConfig)}
    return frozenset(own)


_T = TypeVar("_T")


def _prefixed(table: dict[str, Any], prefix: str, cls: type[_T], name: str) -> _T:
    """Pop the ``<prefix><field>`` keys of ``table`` into a ``cls`` (errors name the flat
    key the user wrote)."""
    sub = {k.removeprefix(prefix): table.pop(k) for k in list(table) if k.startswith(prefix)}
    try:
        return from_table(cls, sub, f"policy.{name}")
    except ConfigError as exc:
        raise ConfigError(str(exc).replace(f"policy.{name}.", f"policy.{prefix}")) from None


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
        metavar="PATH",
        help="start from the Q-tables in PATH instead of the shipped ones",
    )
    g.add_argument(
        "--fresh",
        dest="policy_fresh",
        action="store_const",
        const=True,
        default=None,
        help="start from empty Q-tables instead of the shipped ones",
    )
    g.add_argument(
        "--save-qtables",
        dest="policy_save_qtables",
        type=str,
        default=None,
        metavar="PATH",
        help="save the Q-tables to PATH after every simulation (nothing is saved otherwise)",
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
        "--transfer-gate",
        dest="policy_transfer_gate",
        type=int,
        default=None,
        metavar="VISITS",
        help="confidence-gated sharing (not the paper): an agent adopts a merged value "
        "only while its own visits of the cell are below VISITS (0 = plain Eq. 5)",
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
    g.add_argument(
        "--mode",
        dest="policy_mode",
        choices=[k.value for k in PlayMode],
        default=None,
        help="contest (the team around the paper's core, the default of `learning`) or "
        "paper (Section 3 as printed)",
    )
