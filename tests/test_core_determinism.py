"""Same seed, same trajectory; the world log records and reads it back."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from fake_massim.config import Account, ScoringProfile, TeamConfig, WorldConfig
from fake_massim.core import World, simulation_rng
from fake_massim.maps import RandomMapSpec, generate_map
from fake_massim.worldlog import (
    WorldLogWriter,
    WorldSnapshot,
    herded_series,
    read_world_log,
    snapshot_of,
)
from herdteam.protocol.messages import ALL_DIRECTIONS, Perception

ROOT = Path(__file__).parents[1]


def random_config(seed: int = 3, **kw: object) -> WorldConfig:
    spec = RandomMapSpec(
        40, 40, cows=80, obstacles=60, team_sizes=(6, 6), corral_width=8, corral_height=8
    )
    m = generate_map(spec, np.random.default_rng(seed))
    teams = tuple(
        TeamConfig(name, tuple(Account(f"{name}{i}", str(i)) for i in range(6)), starts)
        for name, starts in zip(("a", "b"), m.starts, strict=True)
    )
    return WorldConfig(
        width=40,
        height=40,
        obstacles=m.obstacles,
        corrals=m.corrals,
        teams=teams,
        cows=m.cows,
        seed=seed,
        steps=200,
        **kw,
    )  # type: ignore[arg-type]


def trajectory(cfg: WorldConfig) -> list[tuple[WorldSnapshot, list[Perception]]]:
    w = World(cfg, simulation_rng(cfg))
    acts = np.random.default_rng(99)
    out = []
    while not w.finished:
        views = list(w.perceptions())
        out.append((snapshot_of(w), views))
        w.step([ALL_DIRECTIONS[int(i)] for i in acts.integers(0, 9, w.config.n_agents)])
    out.append((snapshot_of(w), []))
    return out


def first_difference(a: list, b: list) -> int | None:  # type: ignore[type-arg]
    for i, (x, y) in enumerate(zip(a, b, strict=True)):
        if x != y:
            return i
    return None


def test_same_seed_same_trajectory() -> None:
    cfg = random_config()
    a, b = trajectory(cfg), trajectory(cfg)
    assert len(a) == len(b) == 201
    step = first_difference(a, b)
    assert step is None, f"trajectories differ first at step index {step}"


def test_other_seed_other_trajectory() -> None:
    a = trajectory(random_config())
    b = trajectory(random_config().with_changes(seed=4))
    assert first_difference(a, b) is not None


def test_world_log_round_trip(tmp_path: Path) -> None:
    cfg = random_config(scoring=ScoringProfile.PROTOCOL2008)
    w = World(cfg, simulation_rng(cfg))
    path = tmp_path / "world.jsonl"
    written = []
    acts = np.random.default_rng(1)
    with WorldLogWriter.open(path, w) as log:
        written.append(log.record(w))
        for _ in range(30):
            w.step([ALL_DIRECTIONS[int(i)] for i in acts.integers(0, 9, 12)])
            written.append(log.record(w))
    header, snaps = read_world_log(path)
    assert snaps == written
    assert header.width == 40 and header.cow_ids == w.cow_ids
    assert header.teams[1] == ("b", tuple(f"b{i}" for i in range(6)))
    series = herded_series(header, snaps)
    assert [s[0] for s in series] == list(range(31))
    assert series[-1][1:] == w.herded()


def test_world_log_skips_a_cut_off_last_line(tmp_path: Path) -> None:
    cfg = random_config()
    w = World(cfg, simulation_rng(cfg))
    path = tmp_path / "world.jsonl"
    with WorldLogWriter.open(path, w) as log:
        log.record(w)
        w.step([])
        log.record(w)
    text = path.read_text()
    path.write_text(text[: len(text) - 20])
    _, snaps = read_world_log(path)
    assert len(snaps) == 1
