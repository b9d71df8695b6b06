"""Reading goal-search settings from TOML files, and checking them.

A file holds any of the sections ``[env]``, ``[learning]``, ``[proposed]``, ``[ref2]``;
keys are the dataclass field names of :mod:`herdteam.experiments.goalsearch.config`, read
by :mod:`herdteam.typedconfig`. Rectangles are
``[x0, y0, x1, y1]``; ``areas``, ``starts`` and ``obstacles`` are lists of them. Several
files are applied in order (a layout file, then a baseline file), each overriding the
defaults only where it says something. Unknown keys are errors, so typos do not pass.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

from herdteam.errors import ConfigError
from herdteam.experiments.goalsearch.config import (
    EnvConfig,
    GoalSearchConfig,
    Rect,
    Ref2Config,
)
from herdteam.typedconfig import field_names, from_table, load_toml


def load_config(*paths: Path) -> GoalSearchConfig:
    """Defaults overridden by each file in turn; validated."""
    cfg = GoalSearchConfig()
    for path in paths:
        cfg = apply_sections(cfg, load_toml(path), str(path))
    validate(cfg)
    return cfg


def apply_sections(cfg: GoalSearchConfig, data: dict[str, Any], where: str) -> GoalSearchConfig:
    """``cfg`` with the sections of a TOML document laid over it (typed, keys checked)."""
    changes = {}
    for name, table in data.items():
        if name not in field_names(GoalSearchConfig):
            raise ConfigError(f"{where}: unknown section [{name}]")
        current = getattr(cfg, name)
        changes[name] = from_table(
            type(current), table, f"{where}: {name}", base=current, converters={Rect: _rect}
        )
    return dataclasses.replace(cfg, **changes)


def _rect(value: Any, where: str) -> Rect:
    ok = isinstance(value, list) and len(value) == 4
    if not ok or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in value):
        raise ConfigError(f"{where}: expected [x0, y0, x1, y1]")
    x0, y0, x1, y1 = (float(v) for v in value)
    if not (x0 < x1 and y0 < y1):
        raise ConfigError(f"{where}: needs x0 < x1 and y0 < y1")
    return Rect(x0, y0, x1, y1)


def validate(cfg: GoalSearchConfig) -> None:
    """Raise ConfigError (naming the field) for settings the simulation cannot use."""
    _validate_env(cfg.env)
    lc = cfg.learning
    if not (0.0 < lc.alpha <= 1.0):
        raise ConfigError("learning.alpha must be in (0, 1]")
    if not (0.0 <= lc.gamma <= 1.0):
        raise ConfigError("learning.gamma must be in [0, 1]")
    for name in ("epsilon_start", "epsilon_end", "epsilon_decay"):
        if not (0.0 <= getattr(lc, name) <= 1.0):
            raise ConfigError(f"learning.{name} must be in [0, 1]")
    pc = cfg.proposed
    if pc.d <= 0.0 or not (0.0 < pc.a <= 360.0):
        raise ConfigError("proposed.d must be > 0 and proposed.a in (0, 360]")
    if not (0.0 <= pc.trace_lambda < 1.0) or not math.isfinite(pc.goal_bias):
        raise ConfigError("proposed.trace_lambda must be in [0, 1), proposed.goal_bias finite")
    if pc.trace_episodes < 0:
        raise ConfigError("proposed.trace_episodes must be >= 0")
    _validate_ref2(cfg.ref2)


def _validate_env(ec: EnvConfig) -> None:
    if ec.size <= 0 or ec.step <= 0:
        raise ConfigError("env.size and env.step must be > 0")
    if not (0.0 <= ec.slip_prob <= 1.0) or ec.noise_sigma < 0:
        raise ConfigError("env.slip_prob must be in [0, 1] and env.noise_sigma >= 0")
    if ec.max_steps < 1:
        raise ConfigError("env.max_steps must be >= 1")
    world = Rect(0.0, 0.0, ec.size, ec.size)
    # A move is checked at its end point only, so an obstacle thinner than a move
    # (plus 6 sigma of noise) could be jumped through.
    reach = ec.step + 6.0 * ec.noise_sigma
    for i, ob in enumerate(ec.obstacles):
        if min(ob.width, ob.height) <= reach:
            raise ConfigError(f"env.obstacles[{i}]: thinner than one move ({reach:g} units)")
    if not _inside(ec.goal, world) or _hits(ec.goal, ec.obstacles):
        raise ConfigError("env.goal must lie inside the world and off the obstacles")
    if not ec.starts:
        raise ConfigError("env.starts: need at least one agent")
    for i, st in enumerate(ec.starts):
        if not _inside(st, world) or _hits(st, ec.obstacles) or _overlap(st, ec.goal):
            raise ConfigError(f"env.starts[{i}]: must be inside, off obstacles and the goal")
    if not ec.areas:
        raise ConfigError("env.areas: need at least one area")
    _check_area_cover(ec)


def _check_area_cover(ec: EnvConfig) -> None:
    n = 61  # sample grid; the areas must cover the whole world (every position has a table)
    for i in range(n):
        for j in range(n):
            x, y = ec.size * i / (n - 1), ec.size * j / (n - 1)
            if not any(a.contains(x, y) for a in ec.areas):
                raise ConfigError(f"env.areas do not cover the point ({x:g}, {y:g})")


def _validate_ref2(rc: Ref2Config) -> None:
    if rc.cell <= 0 or rc.dist_threshold < 0 or rc.reward_scale <= 0:
        raise ConfigError("ref2.cell, ref2.reward_scale must be > 0, ref2.dist_threshold >= 0")
    if rc.replay_steps < 0 or rc.rollout_depth < 1:
        raise ConfigError("ref2.replay_steps must be >= 0 and ref2.rollout_depth >= 1")
    for name in ("replay_epsilon", "outcome_sample_prob", "terminal_threshold"):
        if not (0.0 <= getattr(rc, name) <= 1.0):
            raise ConfigError(f"ref2.{name} must be in [0, 1]")
    if rc.share_min_count < 0 or not (0.0 < rc.share_weight <= 1.0):
        raise ConfigError("ref2.share_min_count must be >= 0 and ref2.share_weight in (0, 1]")
    if not math.isfinite(rc.cell):
        raise ConfigError("ref2.cell must be finite")


def _inside(r: Rect, outer: Rect) -> bool:
    return outer.x0 <= r.x0 and r.x1 <= outer.x1 and outer.y0 <= r.y0 and r.y1 <= outer.y1


def _overlap(a: Rect, b: Rect) -> bool:
    return a.x0 < b.x1 and b.x0 < a.x1 and a.y0 < b.y1 and b.y0 < a.y1


def _hits(r: Rect, obstacles: tuple[Rect, ...]) -> bool:
    return any(_overlap(r, ob) for ob in obstacles)
