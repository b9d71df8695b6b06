"""The batched simulator core: a game's trajectory does not depend on its batch, World is
the batch of one, bad batches are refused, and the array observations are the perceptions."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from fake_massim.batch import BatchObservation, WorldBatch
from fake_massim.config import Account, Rect, ScoringProfile, TeamConfig, WorldConfig
from fake_massim.configs import load_any_config
from fake_massim.core import World, simulation_rng
from fake_massim.maps import RandomMapSpec, generate_map
from fake_massim.rules import RulesProfile, agent_winners, draw_ranks, uniforms
from fake_massim.tomlconfig import parse_config
from herdteam.errors import ConfigError
from herdteam.protocol.messages import ALL_DIRECTIONS, Content, Perception
from herdteam.typedconfig import load_toml

ROOT = Path(__file__).resolve().parents[1]
PROFILES = [
    (ScoringProfile.MASSIM2011, RulesProfile.MASSIM2011),
    (ScoringProfile.PROTOCOL2008, RulesProfile.MASSIM2011),
    (ScoringProfile.PROTOCOL2008, RulesProfile.PROTOCOL2008),
]
PROFILE_IDS = ["massim2011", "protocol2008-scoring", "protocol2008"]


def scenario2(seed: int, steps: int) -> WorldConfig:
    """Scenario 2 (100x100, 400 cows) with the map of ``seed``."""
    doc = load_toml(ROOT / "configs" / "scenario2.toml")
    doc["seed"] = seed
    return parse_config(doc, ROOT / "configs").with_changes(steps=steps)


def like_map2008(seed: int, base: WorldConfig) -> WorldConfig:
    """A random map of the 2008 map's shape (70x70, 100 cows, two teams of six)."""
    spec = RandomMapSpec(70, 70, 100, 200, (6, 6), 15, 15)
    m = generate_map(spec, np.random.default_rng([seed, 8]))
    teams = tuple(
        TeamConfig(t.name, t.accounts, st) for t, st in zip(base.teams, m.starts, strict=True)
    )
    return base.with_changes(
        obstacles=m.obstacles, corrals=m.corrals, cows=m.cows, teams=teams, seed=seed
    )


def batch_of(configs: list[WorldConfig]) -> WorldBatch:
    return WorldBatch([(c, simulation_rng(c)) for c in configs])


def games(kind: str, scoring: ScoringProfile, rules: RulesProfile) -> list[WorldConfig]:
    """16 games of one shape: different seeds and (but for the 2008 map's twins) maps."""
    profile = {"scoring": scoring, "rules": rules, "p_distort": 0.1}
    if kind == "scenario2":
        return [scenario2(seed, 250).with_changes(**profile) for seed in range(16)]
    real = load_any_config("map2008").with_changes(steps=250, **profile)
    return [real.with_changes(seed=s) if s % 2 == 0 else like_map2008(s, real) for s in range(16)]


STATE = ("agent_pos", "cow_pos", "cow_alive", "cow_phase", "cow_at", "boards")


def assert_same_game(a: WorldBatch, i: int, b: WorldBatch, j: int, step: int) -> None:
    for name in STATE:
        x, y = getattr(a, name)[i], getattr(b, name)[j]
        assert np.array_equal(x, y), f"step {step}: {name} differs"
    for name in ("scores", "removed_total"):
        assert getattr(a, name)[i].tolist() == getattr(b, name)[j].tolist(), (step, name)


def assert_same_view(a: BatchObservation, i: int, b: BatchObservation, j: int) -> None:
    for name in ("agent_pos", "cows_seen", "agents_seen", "visible", "obstacles", "cow_pos"):
        assert np.array_equal(getattr(a, name)[i], getattr(b, name)[j]), name


@pytest.mark.parametrize("kind", ["scenario2", "map2008"])
@pytest.mark.parametrize(("scoring", "rules"), PROFILES, ids=PROFILE_IDS)
def test_a_game_plays_the_same_alone_and_in_any_batch(
    kind: str, scoring: ScoringProfile, rules: RulesProfile
) -> None:
    """Game 0 alone, as game 0 of 16 and as game 5 of another 8: identical every step."""
    configs = games(kind, scoring, rules)
    alone = batch_of(configs[:1])
    full = batch_of(configs)
    other = configs[9:12] + configs[1:3] + configs[:1] + configs[13:16]  # game 0 at index 5
    mixed = batch_of(other)
    picks = np.random.default_rng(17)
    hidden_steps = 0
    for step in range(configs[0].steps):
        acts = picks.integers(0, len(ALL_DIRECTIONS), (16, full.n_agents))
        order = [9, 10, 11, 1, 2, 0, 13, 14, 15]
        seen = full.observe(), alone.observe(), mixed.observe()
        assert_same_view(seen[0], 0, seen[1], 0)
        assert_same_view(seen[0], 0, seen[2], 5)
        due = alone.due_mask()[0].nonzero()[0]
        hidden_steps += bool(alone.hidden(np.zeros(len(due), dtype=np.intp), due).any())
        reports = full.step(acts), alone.step(acts[:1]), mixed.step(acts[order])
        for rep, g in zip(reports, (0, 0, 5), strict=True):
            assert rep.outcomes[g].tolist() == reports[1].outcomes[0].tolist(), step
            assert rep.cows_moved[g] == reports[1].cows_moved[0], step
            assert rep.removed[g].tolist() == reports[1].removed[0].tolist(), step
        assert_same_game(full, 0, alone, 0, step)
        assert_same_game(mixed, 5, alone, 0, step)
    assert full.finished and alone.finished
    if kind == "map2008":
        assert hidden_steps > 0  # the twins of the 2008 map went through the one-by-one loop
    if scoring is ScoringProfile.PROTOCOL2008:
        assert full.removed_total.sum() > 0  # cows were removed into corrals
    # The other games really are other games.
    assert not np.array_equal(full.cow_pos[0], full.cow_pos[2])


@pytest.mark.parametrize(("scoring", "rules"), PROFILES, ids=PROFILE_IDS)
def test_world_is_the_batch_of_one(scoring: ScoringProfile, rules: RulesProfile) -> None:
    cfg = load_any_config("map2008").with_changes(
        steps=150, p_distort=0.1, scoring=scoring, rules=rules, seed=4
    )
    world = World(cfg, simulation_rng(cfg))
    batch = batch_of([cfg])
    picks = np.random.default_rng(3)
    while not world.finished:
        for i in range(cfg.n_agents):
            assert world.perception(i) == batch.perception(0, i)
        acts = picks.integers(0, len(ALL_DIRECTIONS), cfg.n_agents)
        rep = world.step([ALL_DIRECTIONS[a] for a in acts.tolist()])
        brep = batch.step(acts[None])
        assert [int(o) for o in rep.outcomes] == brep.outcomes[0].tolist()
        assert (rep.cows_moved, rep.removed, rep.scores) == (
            int(brep.cows_moved[0]),
            tuple(brep.removed[0].tolist()),
            tuple(brep.scores[0].tolist()),
        )
        assert world.herded() == tuple(batch.herded()[0].tolist())
        assert np.array_equal(world.board, batch.boards[0])
        assert np.array_equal(world.cow_pos, batch.cow_pos[0])
    assert batch.finished


@pytest.mark.parametrize(
    ("change", "field"),
    [
        ({"width": 71}, "width"),
        ({"scoring": ScoringProfile.PROTOCOL2008}, "scoring"),
        ({"rules": RulesProfile.PROTOCOL2008}, "rules"),
        ({"line_of_sight": 15}, "line_of_sight"),
        ({"cow_period": 2}, "cow_period"),
        ({"steps": 100}, "steps"),
    ],
)
def test_a_batch_of_different_shapes_is_refused_in_one_line(
    change: dict[str, object], field: str
) -> None:
    cfg = load_any_config("map2008")
    other = cfg.with_changes(**change)
    with pytest.raises(ConfigError, match=field) as err:
        batch_of([cfg, cfg.with_changes(seed=1), other])
    assert "\n" not in str(err.value) and "game 2" in str(err.value)


def test_a_batch_of_other_team_sizes_or_cows_is_refused() -> None:
    cfg = load_any_config("map2008")
    one_team = cfg.with_changes(teams=cfg.teams[:1])
    with pytest.raises(ConfigError, match="agents per team"):
        batch_of([cfg, one_team])
    with pytest.raises(ConfigError, match="cows"):
        batch_of([cfg, cfg.with_changes(cows=cfg.cows[:-1])])
    with pytest.raises(ConfigError, match="at least one game"):
        WorldBatch([])


def test_bad_actions_are_refused() -> None:
    batch = batch_of([load_any_config("map2008")] * 2)
    with pytest.raises(ValueError, match=r"\(2, 12\)"):
        batch.step(np.zeros((1, 12), dtype=np.intp))
    with pytest.raises(ValueError, match=r"0\.\.8"):
        batch.step(np.full((2, 12), 9))


def test_per_game_draws_touch_only_their_games_generators() -> None:
    """A game without a contested cell or a blocked cow draws nothing; each game's rows
    get its own generator's numbers, in the order a lone game draws them."""
    rngs = [np.random.default_rng(s) for s in range(3)]
    fresh = [np.random.default_rng(s) for s in range(3)]
    keys = np.array([10, 11, 205, 205, 206])  # game 1 (cells 2xx) has a contested cell
    games = np.array([0, 0, 1, 1, 1])
    winners = agent_winners(keys, rngs, games)
    rank = fresh[1].permutation(3)
    want_205 = 2 + int(np.argmin(rank[:2]))
    assert sorted(winners.tolist()) == sorted([0, 1, want_205, 4])
    assert rngs[0].random() == fresh[0].random()  # untouched
    assert rngs[2].random() == fresh[2].random()
    u = uniforms(rngs, np.array([0, 2, 2]), np.arange(3))
    assert u[1:].tolist() == fresh[2].random(2).tolist() and u[0] == fresh[0].random()
    ranks = draw_ranks(rngs, np.array([1, 1, 1, 2]), 4)
    assert ranks[:3].tolist() == fresh[1].permutation(3).tolist() and ranks[3] == 0
    with pytest.raises(ValueError, match="grouped by game"):
        uniforms(rngs, np.array([2, 0]), np.arange(2))


# --- array observations against the perceptions ----------------------------------------


def small_config(los: int, p_distort: float, scoring: ScoringProfile, seed: int) -> WorldConfig:
    spec = RandomMapSpec(26, 22, 40, 50, (3, 2), 6, 5)
    m = generate_map(spec, np.random.default_rng([seed, 1]))
    cows = m.cows[:-6] + m.cows[:6]  # six pairs of twins on one cell
    teams = tuple(
        TeamConfig(name, tuple(Account(f"{name}{i}", "p") for i in range(len(st))), st)
        for name, st in zip(("a", "b"), m.starts, strict=True)
    )
    return WorldConfig(
        width=26, height=22, obstacles=m.obstacles, corrals=m.corrals, teams=teams, cows=cows,
        line_of_sight=los, p_distort=p_distort, scoring=scoring, seed=seed, steps=60,
    )  # fmt: skip


def expected_view(
    p: Perception, origin: tuple[int, int], los: int, agents: list[tuple[int, int]]
) -> tuple[np.ndarray, np.ndarray, set[int], set[int]]:
    visible = np.zeros((los, los), dtype=bool)
    obstacles = np.zeros((los, los), dtype=bool)
    seen_agents: set[int] = set()
    for x, y, c in zip(p.xs.tolist(), p.ys.tolist(), p.contents.tolist(), strict=True):
        ix, iy = x - origin[0], y - origin[1]
        visible[ix, iy] = c != Content.UNKNOWN
        obstacles[ix, iy] = c != Content.UNKNOWN and bool(c & Content.OBSTACLE)
        if c != Content.UNKNOWN and c & (Content.ALLY | Content.ENEMY):
            seen_agents.add(agents.index((x, y)))
    return visible, obstacles, {int(c[0]) for c in p.cows}, seen_agents


def assert_observation_is_the_perceptions(batch: WorldBatch) -> None:
    obs = batch.observe()
    los = batch.configs[0].line_of_sight
    for g in range(batch.n_games):
        agents = [tuple(a) for a in batch.agent_pos[g].tolist()]
        for i in range(batch.n_agents):
            p = batch.perception(g, i)
            origin = tuple(obs.window_origin[g, i].tolist())
            visible, obstacles, cows, seen = expected_view(p, origin, los, agents)
            assert np.array_equal(obs.visible[g, i], visible), (g, i)
            assert np.array_equal(obs.obstacles[g, i], obstacles), (g, i)
            assert set(np.flatnonzero(obs.cows_seen[g, i]).tolist()) == cows, (g, i)
            assert set(np.flatnonzero(obs.agents_seen[g, i]).tolist()) == seen, (g, i)
            for cid, x, y in p.cows:
                assert obs.cow_pos[g, int(cid)].tolist() == [x, y]
        assert obs.scores[g].tolist() == batch.scores[g].tolist()
    assert obs.step == batch.step_index


def random_state(batch: WorldBatch, gen: np.random.Generator) -> dict[str, np.ndarray]:
    """Agents on distinct free cells, cows on free cells (some sharing), some hidden."""
    agents, cows = [], []
    for cfg in batch.configs:
        free = [(x, y) for x in range(cfg.width) for y in range(cfg.height)]
        free = [c for c in free if c not in set(cfg.obstacles)]
        pick = gen.permutation(len(free))
        agents.append([free[k] for k in pick[: batch.n_agents]])
        spots = [free[k] for k in pick[batch.n_agents : batch.n_agents + batch.n_cows]]
        twins = gen.integers(0, len(spots), 8)
        for a, b in zip(twins[:4], twins[4:], strict=True):
            spots[a] = spots[b]
        cows.append(spots)
    shown = gen.random((batch.n_games, batch.n_cows)) < 0.8
    return {"agent_pos": np.array(agents), "cow_pos": np.array(cows), "cow_shown": shown}


@pytest.mark.parametrize("los", [17, 7, 23])
@pytest.mark.parametrize("fog", [0.0, 0.3])
def test_observations_are_the_perceptions_in_random_states(los: int, fog: float) -> None:
    configs = [small_config(los, fog, ScoringProfile.MASSIM2011, s) for s in range(3)]
    batch = batch_of(configs)
    gen = np.random.default_rng(los)
    for step in range(12):
        state = random_state(batch, gen)
        batch.restore(step, state["agent_pos"], state["cow_pos"], state["cow_shown"])
        assert_observation_is_the_perceptions(batch)


@pytest.mark.parametrize("scoring", list(ScoringProfile))
def test_observations_are_the_perceptions_along_a_game(scoring: ScoringProfile) -> None:
    """Played steps: twins that separate, cows removed into corrals (protocol2008), fog."""
    configs = [small_config(17, 0.2, scoring, s) for s in range(3)]
    configs[1] = configs[1].with_changes(p_distort=0.0)  # fog in some games only
    configs = [
        c.with_changes(corrals=(Rect(0, 0, 12, 21), c.corrals[1])) if k == 2 else c
        for k, c in enumerate(configs)
    ]
    batch = batch_of(configs)
    picks = np.random.default_rng(2)
    while not batch.finished:
        assert_observation_is_the_perceptions(batch)
        batch.step(picks.integers(0, 9, (batch.n_games, batch.n_agents)))
    if scoring is ScoringProfile.PROTOCOL2008:
        assert not batch.cow_alive[2].all()  # removed cows were observed as gone


def test_observing_draws_the_same_fog_as_perceiving() -> None:
    cfg = small_config(17, 0.3, ScoringProfile.MASSIM2011, 5)
    a, b = batch_of([cfg]), batch_of([cfg])
    for _ in range(5):
        obs = a.observe()
        views = [b.perception(0, i) for i in range(b.n_agents)]
        again = b.observe()
        assert np.array_equal(obs.visible, again.visible)
        assert views[0] == a.perception(0, 0)
        acts = np.zeros((1, a.n_agents), dtype=np.intp)
        a.step(acts)
        b.step(acts)
        assert np.array_equal(a.cow_pos, b.cow_pos)
