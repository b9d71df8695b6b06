"""Sensitivity sweeps: a grid of settings over the base config, one result folder per point.

A sweep file (``configs/goalsearch-ref2-sweep.toml``) lists axes, each one scalar setting
of a config section and the values it takes::

    [[axis]]
    section = "ref2"
    key = "dist_threshold"
    values = [0.1, 0.2, 0.3, 0.4]

The points are every combination of the axes' values (the first axis varies slowest).
Point ``p`` is the base config (defaults and ``--config`` files) with its settings laid
over it, validated like any config; it is run by the ordinary runner into ``OUT/<name>/``
(a normal goal-search folder), its name being ``key=value`` pairs joined by commas, e.g.
``dist_threshold=0.1,replay_steps=5``. ``OUT/sweep.json`` records the grid.
"""

from __future__ import annotations

import itertools
import json
import re
import typing
from dataclasses import dataclass
from enum import Enum
from pathlib import Path
from typing import Any

from herdteam.errors import ConfigError
from herdteam.experiments.goalsearch.config import GoalSearchConfig
from herdteam.experiments.goalsearch.configfile import apply_sections, validate
from herdteam.files import atomic_write
from herdteam.typedconfig import coerce, field_names, load_toml, scalar_fields

SWEEP_MARKER = "sweep.json"
SWEEP_KIND = "goal-search-sweep"
_SAFE_TEXT = re.compile(r"^[A-Za-z0-9_.+-]+$")  # values become parts of folder names

Scalar = bool | int | float | str


@dataclass(frozen=True)
class SweepAxis:
    """One setting (``section.key``) and the values the sweep gives it."""

    section: str
    key: str
    values: tuple[Scalar, ...]


@dataclass(frozen=True)
class SweepPoint:
    name: str
    settings: tuple[tuple[str, str, Scalar], ...]  # (section, key, value) per axis
    config: GoalSearchConfig

    def value(self, key: str) -> Scalar:
        for _section, k, v in self.settings:
            if k == key:
                return v
        raise KeyError(key)


@dataclass(frozen=True)
class Sweep:
    axes: tuple[SweepAxis, ...]

    def points(self, base: GoalSearchConfig) -> list[SweepPoint]:
        """Every combination of the axes' values laid over ``base`` (validated)."""
        out = []
        for combo in itertools.product(*(axis.values for axis in self.axes)):
            settings = tuple(
                (axis.section, axis.key, value)
                for axis, value in zip(self.axes, combo, strict=True)
            )
            name = ",".join(f"{key}={format_value(value)}" for _s, key, value in settings)
            tables: dict[str, dict[str, Any]] = {}
            for section, key, value in settings:
                tables.setdefault(section, {})[key] = value
            cfg = apply_sections(base, tables, f"sweep point {name}")
            try:
                validate(cfg)
            except ConfigError as exc:
                raise ConfigError(f"sweep point {name}: {exc}") from None
            out.append(SweepPoint(name, settings, cfg))
        return out

    def to_dict(self) -> dict[str, Any]:
        return {
            "axis": [
                {"section": a.section, "key": a.key, "values": list(a.values)} for a in self.axes
            ]
        }

    def to_toml(self) -> str:
        """The sweep as a TOML document that :func:`parse_sweep` reads back unchanged."""
        blocks = []
        for a in self.axes:
            values = ", ".join(toml_value(v) for v in a.values)
            blocks.append(
                f'[[axis]]\nsection = "{a.section}"\nkey = "{a.key}"\nvalues = [{values}]\n'
            )
        return "\n".join(blocks)


def format_value(value: Scalar) -> str:
    """A value as it appears in a point's name (and, but for strings, in TOML)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return str(value)


def toml_value(value: Scalar) -> str:
    return json.dumps(value) if isinstance(value, str) else format_value(value)


def parse_sweep(data: dict[str, Any], where: str) -> Sweep:
    """A sweep from a TOML document: ``[[axis]]`` tables of section, key and values."""
    unknown = sorted(set(data) - {"axis"})
    if unknown:
        raise ConfigError(
            f"{where}: unknown key(s) {', '.join(map(repr, unknown))} (known: 'axis')"
        )
    raw_axes = data.get("axis")
    if not isinstance(raw_axes, list) or not raw_axes:
        raise ConfigError(f"{where}: needs at least one [[axis]] table")
    axes = tuple(_parse_axis(raw, f"{where}: axis[{i}]") for i, raw in enumerate(raw_axes))
    keys = [a.key for a in axes]
    if len(set(keys)) != len(keys):
        raise ConfigError(f"{where}: two axes set the same key ({', '.join(keys)})")
    return Sweep(axes)


def _parse_axis(raw: Any, where: str) -> SweepAxis:
    if not isinstance(raw, dict):
        raise ConfigError(f"{where}: must be a table")
    extra = sorted(set(raw) - {"section", "key", "values"})
    if extra:
        raise ConfigError(f"{where}: unknown key(s) {', '.join(map(repr, extra))}")
    section, key, values = raw.get("section"), raw.get("key"), raw.get("values")
    sections = field_names(GoalSearchConfig)
    if section not in sections:
        raise ConfigError(f"{where}: section must be one of {', '.join(sections)}, got {section!r}")
    cls = type(getattr(GoalSearchConfig(), section))
    if key not in scalar_fields(cls):
        known = ", ".join(scalar_fields(cls))
        raise ConfigError(f"{where}: key must be a scalar setting of [{section}] ({known})")
    if not isinstance(values, list) or not values:
        raise ConfigError(f"{where}: values must be a non-empty list")
    kind = typing.get_type_hints(cls)[key]
    typed = []
    for i, v in enumerate(values):
        value = coerce(kind, v, f"{where}.values[{i}]")
        if isinstance(value, Enum):
            value = value.value
        if isinstance(value, str) and not _SAFE_TEXT.match(value):
            raise ConfigError(f"{where}.values[{i}]: use letters, digits and . _ + - only")
        typed.append(value)
    if len(set(typed)) != len(typed):
        raise ConfigError(f"{where}: values repeat")
    return SweepAxis(section, key, tuple(typed))


def load_sweep(path: Path) -> Sweep:
    return parse_sweep(load_toml(path), str(path))


def write_sweep_marker(out: Path, sweep: Sweep, points: list[SweepPoint]) -> None:
    out.mkdir(parents=True, exist_ok=True)
    data = {"kind": SWEEP_KIND, "format": 1, **sweep.to_dict(), "points": [p.name for p in points]}
    atomic_write(out / SWEEP_MARKER, json.dumps(data))


def read_sweep_marker(out: Path) -> tuple[Sweep, list[str]]:
    """The grid and point names recorded in a sweep folder."""
    path = out / SWEEP_MARKER
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError):
        raise ConfigError(
            f"{out}: not a goal-search sweep folder (no readable {SWEEP_MARKER})"
        ) from None
    if not isinstance(data, dict) or data.get("kind") != SWEEP_KIND:
        raise ConfigError(f"{path}: not a goal-search sweep marker")
    points = data.get("points")
    if not isinstance(points, list) or not all(isinstance(p, str) for p in points):
        raise ConfigError(f"{path}: no list of points")
    return parse_sweep({"axis": data.get("axis")}, str(path)), points
