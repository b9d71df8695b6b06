"""A training plan: a TOML file saying what ``herdteam train`` plays, and how often.

::

    games = 120              # training games (a multiple of learners)
    steps = 700              # steps per game (the contest's length)
    seed = 2008              # the trainer's seed: every game's map, side, opponent, seeds
    learners = 2             # games per round, played from the same tables, merged (Eq. 5)
    checkpoint_every = 4     # games between checkpoints
    start_tables = ""        # a Q-table file to start from ("": empty tables)
    corral = "both"          # the learner's side: "both" in turn, or only "first" or
                             # "second" (the map's first corral: south-west on the
                             # bundled maps)

    [epsilon]                # the learner's exploration schedule over its steps
    start = 0.3
    end = 0.05
    decay_steps = 40000
    contest = 0.05           # the rate the trained tables are played (and evaluated) with

    [learner]                # the learning team's [policy] options (docs/learning.md)
    gamma = 0.95

    [[maps]]                 # world configs: bundled names or files (relative to the plan)
    config = "map2008"
    weight = 1.0

    [[opponents]]            # registered policies, policy files, or "snapshot": an earlier
    policy = "baseline"      # frozen copy of the learner
    weight = 3.0

    [snapshots]
    every = 20               # games between frozen copies of the learner
    keep = 3                 # the pool keeps the latest ones

    [evaluation]             # every K games, on held-out seeds, against fixed opponents
    every = 20
    seeds = 2                # per map and side
    opponents = ["baseline", "random"]
    maps = []                # default: the training maps

Every bad value is one :class:`~herdteam.errors.ConfigError` naming the file and the key.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass, field, replace
from enum import Enum
from pathlib import Path
from typing import Any

from herdteam.errors import ConfigError
from herdteam.experiments.tournament.spec import MapSpec, PolicySpec, map_spec, policy_spec
from herdteam.learning.config import EpsilonSchedule, LearningConfig
from herdteam.learning.shipped import team_options
from herdteam.typedconfig import check_ranges, from_table, in_range, load_toml

SNAPSHOT = "snapshot"  # the opponent that is an earlier frozen copy of the learner


class LearnerCorral(Enum):
    """The plan's ``corral``: which of the map's corrals the learner plays from."""

    BOTH = "both"
    FIRST = "first"
    SECOND = "second"

    @property
    def sides(self) -> tuple[int, ...]:
        """The learner's team slots in turn (0: the map's first corral)."""
        return {"both": (0, 1), "first": (0,), "second": (1,)}[self.value]

#: keys of the learning team's options the trainer sets itself
_MANAGED = ("qtables", "save_qtables", "fresh", "epsilon")


@dataclass(frozen=True, slots=True)
class MapEntry:
    config: str
    weight: float = field(default=1.0, metadata=in_range(0.0, lo_open=True))


@dataclass(frozen=True, slots=True)
class OpponentEntry:
    policy: str  # a registered policy, a policy file, or "snapshot"
    weight: float = field(default=1.0, metadata=in_range(0.0, lo_open=True))


@dataclass(frozen=True, slots=True)
class EpsilonPlan:
    start: float = field(default=0.3, metadata=in_range(0.0, 1.0))
    end: float = field(default=0.05, metadata=in_range(0.0, 1.0))
    decay_steps: int = field(default=40_000, metadata=in_range(1))
    contest: float = field(default=0.05, metadata=in_range(0.0, 1.0))

    def schedule(self) -> EpsilonSchedule:
        if self.end > self.start:
            raise ConfigError("epsilon.end: must not exceed epsilon.start")
        return EpsilonSchedule(self.start, self.end, self.decay_steps)


@dataclass(frozen=True, slots=True)
class SnapshotPlan:
    every: int = field(default=20, metadata=in_range(1))
    keep: int = field(default=3, metadata=in_range(1))


@dataclass(frozen=True, slots=True)
class EvaluationPlan:
    every: int = field(default=20, metadata=in_range(1))
    seeds: int = field(default=2, metadata=in_range(0))
    first_seed: int = field(default=0, metadata=in_range(0))
    opponents: tuple[str, ...] = ("baseline", "random")
    maps: tuple[str, ...] = ()


@dataclass(frozen=True, slots=True)
class PlanFile:
    """The document of a plan file, as written (read by :mod:`herdteam.typedconfig`)."""

    games: int = field(metadata=in_range(1))
    maps: tuple[MapEntry, ...]
    opponents: tuple[OpponentEntry, ...]
    name: str = ""
    steps: int = field(default=700, metadata=in_range(1))
    seed: int = field(default=0, metadata=in_range(0))
    learners: int = field(default=1, metadata=in_range(1))
    checkpoint_every: int = field(default=4, metadata=in_range(1))
    start_tables: str = ""
    corral: LearnerCorral = LearnerCorral.BOTH
    epsilon: EpsilonPlan = field(default_factory=EpsilonPlan)
    learner: dict[str, Any] = field(default_factory=dict)
    snapshots: SnapshotPlan = field(default_factory=SnapshotPlan)
    evaluation: EvaluationPlan = field(default_factory=EvaluationPlan)

    def __post_init__(self) -> None:
        check_ranges(self)


@dataclass(frozen=True, slots=True)
class Opponent:
    name: str  # as the plan writes it (a snapshot's is "snapshot")
    weight: float
    spec: PolicySpec | None  # None: a snapshot of the learner


@dataclass(frozen=True, slots=True)
class Plan:
    """A checked plan: its document plus the maps, policies and learner it names."""

    doc: PlanFile
    source: str  # the plan file as given
    text: str  # its content (recorded in the trained file)
    maps: tuple[MapSpec, ...]
    map_weights: tuple[float, ...]
    opponents: tuple[Opponent, ...]
    eval_maps: tuple[MapSpec, ...]
    eval_opponents: tuple[PolicySpec, ...]
    learner: LearningConfig
    start_tables: Path | None

    @property
    def contest(self) -> LearningConfig:
        """The learner as it plays in a contest: the contest exploration rate, and online
        learning on (the trained tables are its start)."""
        rate = self.doc.epsilon.contest
        return replace(self.learner, epsilon=EpsilonSchedule(rate, rate, 1))

    @property
    def snapshots_used(self) -> bool:
        return any(o.spec is None for o in self.opponents)

    def with_games(self, games: int) -> Plan:
        _multiple(games, self.doc.learners, "--games")
        return replace(self, doc=replace(self.doc, games=games))

    def identity(self) -> dict[str, Any]:
        """Everything that decides the trained tables except the number of games (so a
        run can be extended with ``--games``): a checkpoint resumes only the same plan."""
        doc = asdict(self.doc)
        doc.pop("games")
        if self.doc.corral is LearnerCorral.BOTH:
            doc.pop("corral")  # plans before the key keep their identity
        else:
            doc["corral"] = self.doc.corral.value
        return {
            "plan": doc,
            "maps": {m.label: m.digest for m in (*self.maps, *self.eval_maps)},
            "opponents": {
                o.name: o.spec.identity() if o.spec else SNAPSHOT for o in self.opponents
            },
            "start_tables": _digest(self.start_tables) if self.start_tables else None,
        }

    def digest(self) -> str:
        text = json.dumps(self.identity(), sort_keys=True, default=str)
        return hashlib.sha256(text.encode()).hexdigest()[:16]


def _digest(path: Path) -> str:
    try:
        return hashlib.sha256(path.read_bytes()).hexdigest()[:16]
    except OSError as exc:
        raise ConfigError(f"start_tables: cannot read {path} ({exc.strerror})") from None


def _multiple(value: int, learners: int, where: str) -> None:
    if value % learners:
        raise ConfigError(f"{where}: {value} is not a multiple of learners ({learners})")


def _near(base: Path, value: str) -> str:
    """A path relative to the plan's folder if it names a file there, else as given (a
    bundled name or a registered policy)."""
    candidate = base / value
    return str(candidate) if not Path(value).is_absolute() and candidate.exists() else value


def _map(base: Path, value: str, where: str, steps: int) -> MapSpec:
    try:
        spec = map_spec(_near(base, value))
        spec.world(0, steps)  # a bad map fails now
    except ConfigError as exc:
        raise ConfigError(f"{where}: {exc}") from None
    return spec


def _policy(base: Path, value: str, where: str) -> PolicySpec:
    try:
        return policy_spec(_near(base, value))
    except ConfigError as exc:
        raise ConfigError(f"{where}: {exc}") from None


def _learner(doc: PlanFile) -> LearningConfig:
    for key in doc.learner:
        if key in _MANAGED or key.startswith("epsilon_"):
            raise ConfigError(
                f"learner.{key}: the trainer sets this itself (tables: start_tables; "
                "exploration: the [epsilon] table)"
            )
    try:
        config = LearningConfig.from_mapping(team_options(doc.learner))
    except ConfigError as exc:
        raise ConfigError(str(exc).replace("policy.", "learner.", 1)) from None
    return replace(config, epsilon=doc.epsilon.schedule())


def _check_every(doc: PlanFile) -> None:
    for value, where in (
        (doc.games, "games"),
        (doc.checkpoint_every, "checkpoint_every"),
        (doc.snapshots.every, "snapshots.every"),
        (doc.evaluation.every, "evaluation.every"),
    ):
        _multiple(value, doc.learners, where)


def parse_plan(data: dict[str, Any], base: Path, source: str = "", text: str = "") -> Plan:
    """A checked plan from a parsed TOML document (paths relative to ``base``)."""
    doc = from_table(PlanFile, data, "")
    if not doc.maps:
        raise ConfigError("maps: at least one [[maps]] entry")
    if not doc.opponents:
        raise ConfigError("opponents: at least one [[opponents]] entry")
    _check_every(doc)
    maps = tuple(
        _map(base, m.config, f"maps[{i}].config", doc.steps) for i, m in enumerate(doc.maps)
    )
    opponents = tuple(
        Opponent(SNAPSHOT, o.weight, None)
        if o.policy == SNAPSHOT
        else Opponent(o.policy, o.weight, _policy(base, o.policy, f"opponents[{i}].policy"))
        for i, o in enumerate(doc.opponents)
    )
    ev = doc.evaluation
    eval_maps = tuple(
        _map(base, m, f"evaluation.maps[{i}]", doc.steps) for i, m in enumerate(ev.maps)
    ) or maps
    eval_opponents = tuple(
        _policy(base, o, f"evaluation.opponents[{i}]") for i, o in enumerate(ev.opponents)
    )
    if ev.seeds and not eval_opponents:
        raise ConfigError("evaluation.opponents: name at least one (or set seeds = 0)")
    start = Path(_near(base, doc.start_tables)) if doc.start_tables else None
    if start is not None and not start.is_file():
        raise ConfigError(f"start_tables: {start}: no such file")
    return Plan(
        doc, source, text, maps, tuple(m.weight for m in doc.maps), opponents, eval_maps,
        eval_opponents, _learner(doc), start,
    )


def load_plan(spec: Path | str) -> Plan:
    """Read and check a plan file (a bundled plan's name works too: train-contest); the
    plan is recorded as ``spec`` says it, so the record does not depend on where the
    package is installed."""
    path = resolve_plan(spec)
    data = load_toml(path)
    try:
        return parse_plan(data, path.parent, str(spec), path.read_text(encoding="utf-8"))
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from None


def resolve_plan(spec: Path | str) -> Path:
    """``spec`` as a file, else as the name of a bundled plan (herdteam/data/)."""
    from importlib import resources

    path = Path(spec)
    if path.exists() or path.parent != Path(".") or path.suffix not in ("", ".toml"):
        return path
    entry = resources.files("herdteam") / "data" / f"{path.name.removesuffix('.toml')}.toml"
    return Path(str(entry)) if entry.is_file() else path
