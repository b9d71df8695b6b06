"""The transfer study's design: a base point, one factor varied at a time, three arms.

A design file (TOML; the bundled one is ``herdteam/data/transfer-study.toml``, linked
from ``configs/``) has::

    seeds = 10                  # games per arm and cell (the same seeds in every arm)
    gate = 10                   # the gated arm's LearningConfig.transfer_gate
    arms = ["off", "eq5", "gated"]

    [base]                      # the base point: every field of Setting
    scenario = 1
    ...
    [epsilon.fast]              # named exploration schedules (EpsilonSchedule fields;
                                # "default" is the package's unless redefined)
    start = 0.5
    ...
    [vary]                      # per factor, the values other than the base's
    heuristics = [false]
    steps = [10000, 20000]

A *cell* is the base point with at most one factor changed (the base itself is a cell);
each cell is played in every arm on the same seeds. Cells that differ only in their
training budget (``steps``) share their games: a budget is read off the first ``steps``
steps of the longest game of its line (:func:`games`), so the budget factor costs only
the longest budget. Such a prefix equals a game of that length but for its last step
(where the paper's agents skip, Algorithm 2 line 11; tests/test_transfer_study.py checks
the rest).
"""

from __future__ import annotations

import dataclasses
import enum
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from herdteam.errors import ConfigError
from herdteam.experiments.batchplay import MAX_STEPS
from herdteam.learning.config import EpsilonSchedule
from herdteam.typedconfig import from_table, in_range, load_toml

KIND = "transfer-study"


class Arm(enum.Enum):
    """How the team's agents share: not at all, Eq. 5, or Eq. 5 gated by visit counts."""

    OFF = "off"
    EQ5 = "eq5"
    GATED = "gated"

    def label(self, gate: int) -> str:
        return {
            Arm.OFF: "no sharing",
            Arm.EQ5: "Eq. 5",
            Arm.GATED: f"gated Eq. 5 (gate {gate})",
        }[self]


class Variant(enum.Enum):
    """herdteam.experiments.herding.VARIANTS: the paper's sparse team reward, or shaped."""

    PAPER = "paper"
    TUNED = "tuned"


class Scoring(enum.Enum):
    MASSIM2011 = "massim2011"
    PROTOCOL2008 = "protocol2008"


class Rules(enum.Enum):
    """The simulator's rules profile (fake_massim.rules.RulesProfile; docs/fidelity.md)."""

    MASSIM2011 = "massim2011"
    PROTOCOL2008 = "protocol2008"


class Corral(enum.Enum):
    """The learning team's corral (herding.scenario_config): the scenarios' south-west
    one, or the north-east one (the corner corrals swap owners)."""

    SW = "sw"
    NE = "ne"


@dataclass(frozen=True, slots=True)
class Setting:
    """One point of the design: everything a game depends on besides arm and seed."""

    scenario: int = field(default=1, metadata=in_range(1, 3))
    state_space: int = field(default=2, metadata=in_range(1, 2))
    agents: int = field(default=6, metadata=in_range(1, 20))
    heuristics: bool = True
    variant: Variant = Variant.PAPER
    epsilon: str = "default"
    scoring: Scoring = Scoring.MASSIM2011
    steps: int = field(default=5000, metadata=in_range(10, MAX_STEPS))
    rules: Rules | None = None  # None: the scenario file's (massim2011, the real server's)
    corral: Corral = Corral.SW

    @property
    def line(self) -> Setting:
        """The setting with the budget taken out: the games its budgets share."""
        return dataclasses.replace(self, steps=0)

    @property
    def key(self) -> str:
        """A folder name for the games of this setting's line (the budget left out)."""
        h = "heur" if self.heuristics else "noheur"
        rules = "" if self.rules is None else f"-rules_{self.rules.value}"
        corral = "" if self.corral is Corral.SW else f"-corral_{self.corral.value}"
        return (
            f"s{self.scenario}-ss{self.state_space}-n{self.agents}-{h}-{self.variant.value}"
            f"-eps_{self.epsilon}-{self.scoring.value}{rules}{corral}"
        )


#: The factors a design may vary (Setting's fields); how the docs name them.
FACTORS = {
    "heuristics": "Section 3.4 heuristics",
    "variant": "reward",
    "steps": "training budget (steps)",
    "epsilon": "exploration schedule",
    "state_space": "state space",
    "agents": "team size (herders)",
    "scoring": "scoring",
    "rules": "simulator rules",
    "corral": "the team's corral",
    "scenario": "scenario",
}


@dataclass(frozen=True, slots=True)
class Cell:
    """The base point (``factor`` None) or the base with one factor at another value."""

    setting: Setting
    factor: str | None = None

    @property
    def key(self) -> str:
        if self.factor is None:
            return "base"
        return f"{self.factor}={_text(getattr(self.setting, self.factor))}"

    def label(self) -> str:
        if self.factor is None:
            return "base point"
        return f"{FACTORS[self.factor]}: {_text(getattr(self.setting, self.factor))}"


def _text(value: Any) -> str:
    if isinstance(value, enum.Enum):
        return str(value.value)
    if isinstance(value, bool):
        return "on" if value else "off"
    return str(value)


@dataclass(frozen=True, slots=True)
class Design:
    base: Setting
    vary: dict[str, tuple[Any, ...]]
    epsilons: dict[str, EpsilonSchedule]
    seeds: int = 10
    gate: int = 10
    arms: tuple[Arm, ...] = (Arm.OFF, Arm.EQ5, Arm.GATED)

    def cells(self) -> list[Cell]:
        out = [Cell(self.base)]
        for factor, values in self.vary.items():
            for value in values:
                if value != getattr(self.base, factor):
                    out.append(Cell(dataclasses.replace(self.base, **{factor: value}), factor))
        return out

    def with_overrides(self, seeds: int | None = None, steps: int | None = None) -> Design:
        """``--seeds`` and ``--steps``: the base budget; the budget factor scales with it."""
        design = self if seeds is None else dataclasses.replace(self, seeds=seeds)
        if steps is None:
            return design
        ratio = steps / self.base.steps
        vary = dict(design.vary)
        if "steps" in vary:
            vary["steps"] = tuple(max(10, round(v * ratio)) for v in vary["steps"])
        base = dataclasses.replace(self.base, steps=steps)
        return dataclasses.replace(design, base=base, vary=vary)

    def to_json(self) -> dict[str, Any]:
        return {
            "base": _setting_json(self.base),
            "vary": {k: [_jsonable(v) for v in vs] for k, vs in self.vary.items()},
            "epsilon": {k: dataclasses.asdict(v) for k, v in self.epsilons.items()},
            "seeds": self.seeds,
            "gate": self.gate,
            "arms": [a.value for a in self.arms],
        }


def _jsonable(value: Any) -> Any:
    return value.value if isinstance(value, enum.Enum) else value


def _setting_json(s: Setting) -> dict[str, Any]:
    return {f.name: _jsonable(getattr(s, f.name)) for f in dataclasses.fields(s)}


# --- files ---------------------------------------------------------------------------

_TOP = {"seeds", "gate", "arms", "base", "epsilon", "vary"}


def bundled_design() -> Path:
    entry = resources.files("herdteam") / "data" / "transfer-study.toml"
    return Path(str(entry))


def load_design(path: Path | None = None) -> Design:
    """The design in ``path`` (None: the bundled one); ConfigError naming what is wrong."""
    path = path or bundled_design()
    return parse_design(load_toml(path), str(path))


def design_from_json(data: Any, where: str) -> Design:
    """The design :meth:`Design.to_json` wrote (a study folder's design.json); a
    ConfigError naming ``where`` if it is not one."""
    if not isinstance(data, dict) or not isinstance(data.get("base"), dict):
        raise ConfigError(f"{where}: not a transfer-study design")
    # JSON's null is TOML's absent key (rules: the scenario file's)
    base = {k: v for k, v in data["base"].items() if v is not None}
    return parse_design({**data, "base": base}, where)


def parse_design(data: dict[str, Any], where: str) -> Design:
    unknown = sorted(set(data) - _TOP)
    if unknown:
        raise ConfigError(f"{where}: unknown key(s) {', '.join(map(repr, unknown))}")
    base = from_table(Setting, data.get("base", {}), f"{where}: base")
    epsilons = _epsilons(data.get("epsilon", {}), where)
    vary = _vary(data.get("vary", {}), base, where)
    seeds, gate = data.get("seeds", 10), data.get("gate", 10)
    for name, value, lo in (("seeds", seeds, 2), ("gate", gate, 1)):
        if isinstance(value, bool) or not isinstance(value, int) or value < lo:
            raise ConfigError(f"{where}: {name}: an integer of at least {lo}, got {value!r}")
    arms = _arms(data.get("arms", [a.value for a in Arm]), where)
    design = Design(base, vary, epsilons, seeds, gate, arms)
    for cell in design.cells():
        if cell.setting.epsilon not in epsilons:
            known = ", ".join(sorted(epsilons)) or "none"
            raise ConfigError(
                f"{where}: exploration schedule {cell.setting.epsilon!r} is not defined "
                f"(an [epsilon.NAME] table; defined: {known})"
            )
    return design


def _epsilons(table: Any, where: str) -> dict[str, EpsilonSchedule]:
    if not isinstance(table, dict):
        raise ConfigError(f"{where}: epsilon: must be a table of [epsilon.NAME] tables")
    schedules = {"default": EpsilonSchedule()}  # the package's, unless the file says
    for name, t in table.items():
        schedules[name] = from_table(EpsilonSchedule, t, f"{where}: epsilon.{name}")
    return schedules


def _vary(table: Any, base: Setting, where: str) -> dict[str, tuple[Any, ...]]:
    if not isinstance(table, dict):
        raise ConfigError(f"{where}: vary: must be a table (factor = [values])")
    out: dict[str, tuple[Any, ...]] = {}
    for factor, values in table.items():
        if factor not in FACTORS:
            known = ", ".join(FACTORS)
            raise ConfigError(f"{where}: vary.{factor}: not a factor (factors: {known})")
        if not isinstance(values, list) or not values:
            raise ConfigError(f"{where}: vary.{factor}: must be a non-empty list of values")
        typed = [
            getattr(from_table(Setting, {factor: v}, f"{where}: vary", base=base), factor)
            for v in values
        ]
        out[factor] = tuple(typed)
    return out


def _arms(values: Any, where: str) -> tuple[Arm, ...]:
    names = [a.value for a in Arm]
    if not isinstance(values, list) or not values:
        raise ConfigError(f"{where}: arms: a non-empty list of {', '.join(names)}")
    arms = []
    for v in values:
        if v not in names:
            raise ConfigError(f"{where}: arms: {v!r} is not one of {', '.join(names)}")
        arms.append(Arm(v))
    if Arm.OFF not in arms or len(arms) < 2:
        raise ConfigError(f"{where}: arms: needs 'off' and at least one sharing arm")
    return tuple(dict.fromkeys(arms))
