"""Which games a training run plays: drawn from the trainer's generator, and held out.

A training game's map, opponent, snapshot and seeds come from the trainer's one
``numpy.random.Generator`` (seeded by the plan, its state checkpointed), three uniforms and
three integers per game whatever is drawn, so the stream never depends on the pool's size
or on earlier results. The learner alternates corral sides game by game (or keeps
the one the plan's ``corral`` names). Training worlds
take seeds below :data:`HELD_OUT` and evaluation worlds seeds from it up, so no evaluation
world (a generated map, its cows' dynamics) is ever trained on.
"""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TypeVar

import numpy as np

from fake_massim.config import WorldConfig
from herdteam.experiments.tournament.spec import MapSpec, PolicySpec
from herdteam.experiments.training.plan import Opponent, Plan

HELD_OUT = 2**30
T = TypeVar("T")


@dataclass(frozen=True, slots=True)
class TrainGame:
    index: int  # 0-based, over the whole run
    map: MapSpec
    side: int  # 0: the learner plays the first team (the map's first corral), 1: the second
    opponent: Opponent
    snapshot: int  # the snapshot pool's entry, if the opponent is a snapshot
    world_seed: int
    team_seeds: tuple[int, int]  # by team slot

    def world(self, steps: int) -> WorldConfig:
        return self.map.world(self.world_seed, steps)


@dataclass(frozen=True, slots=True)
class EvalGame:
    point: int  # games trained when this evaluation ran
    opponent: PolicySpec
    map: MapSpec
    seed: int  # the held-out seed's number (first_seed + k)
    side: int

    @property
    def world_seed(self) -> int:
        return HELD_OUT + self.seed

    @property
    def team_seeds(self) -> tuple[int, int]:
        return (_derive(self.map.label, self.seed, self.side, 0),
                _derive(self.map.label, self.seed, self.side, 1))

    def world(self, steps: int) -> WorldConfig:
        return self.map.world(self.world_seed, steps)


def _derive(*parts: object) -> int:
    text = "|".join(str(p) for p in ("herdteam-train-eval", *parts))
    return int.from_bytes(hashlib.blake2b(text.encode(), digest_size=4).digest(), "big") >> 1


def _pick(items: Sequence[T], weights: Sequence[float], u: float) -> T:
    total = float(sum(weights))
    acc = 0.0
    for item, w in zip(items, weights, strict=True):
        acc += w / total
        if u < acc:
            return item
    return items[-1]


def draw_games(
    plan: Plan, rng: np.random.Generator, first: int, n: int, pool: int
) -> list[TrainGame]:
    """Games ``first`` .. ``first + n - 1`` (``pool``: snapshots to choose from)."""
    games = []
    weights = [o.weight for o in plan.opponents]
    sides = plan.doc.corral.sides
    for index in range(first, first + n):
        u = rng.random(3)
        seeds = rng.integers(0, HELD_OUT, size=3)
        games.append(
            TrainGame(
                index=index,
                map=_pick(plan.maps, plan.map_weights, float(u[0])),
                side=sides[index % len(sides)],
                opponent=_pick(plan.opponents, weights, float(u[1])),
                snapshot=min(int(u[2] * pool), max(0, pool - 1)),
                world_seed=int(seeds[0]),
                team_seeds=(int(seeds[1]), int(seeds[2])),
            )
        )
    return games


def eval_games(plan: Plan, point: int) -> list[EvalGame]:
    """One evaluation: every opponent on every map, every held-out seed, both sides."""
    ev = plan.doc.evaluation
    return [
        EvalGame(point, opponent, m, seed, side)
        for opponent in plan.eval_opponents
        for m in plan.eval_maps
        for seed in range(ev.first_seed, ev.first_seed + ev.seeds)
        for side in (0, 1)
    ]
