"""Contest matches: several simulations on different maps over one connection session,
and the learning team's tables carried from one simulation to the next (in process and
over loopback TCP, with the same actions and scores either way)."""

from __future__ import annotations

import asyncio
import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from fake_massim.config import Account, Rect, TeamConfig, WorldConfig
from fake_massim.matches import match_map_names, match_worlds, simulation_seed
from fake_massim.server import MatchServer
from herdteam.cli import main
from herdteam.cli.play import TcpTeam, play_over_tcp
from herdteam.drivers.inprocess import play_inprocess_match
from herdteam.errors import ConfigError
from herdteam.learning.team import LearningTeamPolicy
from herdteam.policies import make_policy
from herdteam.policy import RandomPolicy, TeamPolicy
from herdteam.protocol.messages import Direction, Perception, SimStart
from herdteam.teamview import TeamView
from tests.massim_client import small_config

STEPS = 40


def _other_map(seed: int = 7) -> WorldConfig:
    """A 26x26 world whose teams have other names and accounts than small_config's."""
    base = small_config(steps=STEPS, team_size=3, p_fail=0.1, seed=seed)
    teams = tuple(
        TeamConfig(name, tuple(Account(f"{name}{i}", "pw") for i in (1, 2, 3)), team.starts)
        for name, team in zip(("green", "yellow"), base.teams, strict=True)
    )
    return base.with_changes(
        width=26, height=26, corrals=(Rect(0, 21, 4, 25), Rect(21, 0, 25, 4)), teams=teams,
        cows=(*base.cows, (18, 20), (20, 18), (22, 12)),
    )


def _worlds() -> tuple[WorldConfig, ...]:
    """Three simulations: the 20x20 world, the 26x26 one, the 20x20 one again."""
    small = small_config(steps=STEPS, team_size=3, p_fail=0.1, p_distort=0.1, seed=3)
    return match_worlds([small, _other_map(), small.with_changes(seed=5)])


class Recorder:
    """Wraps a policy: its actions and perceived scores per simulation, the sim-starts,
    and a learning policy's tables (Q, counts) just after each start and each end."""

    def __init__(self, inner: TeamPolicy) -> None:
        self.inner = inner
        self.name = inner.name
        self.sims: list[SimStart] = []
        self.actions: list[list[dict[str, Direction]]] = []
        self.scores: list[list[int]] = []
        self.at_start: list[tuple[np.ndarray, np.ndarray]] = []
        self.at_end: list[tuple[np.ndarray, np.ndarray]] = []

    def _tables(self) -> tuple[np.ndarray, np.ndarray]:
        assert isinstance(self.inner, LearningTeamPolicy)
        q, m = self.inner.tables()
        return q.copy(), m.copy()

    def start(self, sim: SimStart, agents: Sequence[str], rng: np.random.Generator) -> None:
        self.inner.start(sim, agents, rng)
        self.sims.append(sim)
        self.actions.append([])
        self.scores.append([])
        if isinstance(self.inner, LearningTeamPolicy):
            self.at_start.append(self._tables())

    def act(self, view: TeamView, perceptions: Mapping[str, Perception]) -> dict[str, Direction]:
        acts = self.inner.act(view, perceptions)
        self.actions[-1].append(dict(acts))
        self.scores[-1].append(max(p.score for p in perceptions.values()))
        return acts

    def end(self, score: int | None) -> None:
        self.inner.end(score)
        if isinstance(self.inner, LearningTeamPolicy):
            self.at_end.append(self._tables())


def _learning(transfer: bool = True) -> Recorder:
    return Recorder(make_policy("learning", {"fresh": True, "transfer": transfer}))


def _over_tcp(worlds: Sequence[WorldConfig], teams: list[Recorder], seeds: list[int]) -> Any:
    tcp = [TcpTeam(t, s) for t, s in zip(teams, seeds, strict=True)]
    result, _ = asyncio.run(asyncio.wait_for(play_over_tcp(worlds[0], tcp, worlds=worlds), 120))
    return result


# --- the match's maps, seeds and worlds -----------------------------------------------


def test_match_maps_default_repeat_and_refuse_too_many() -> None:
    assert match_map_names([], 1, "map2008") == ["map2008"]
    assert match_map_names([], 3, "map2008") == ["map2008", "contest70", "contest100"]
    assert match_map_names([], 4, "x")[3] == "map2008"
    assert match_map_names(["a", "b"], 3, "x") == ["a", "b", "a"]
    with pytest.raises(ConfigError, match="given 3 times for 2 simulation"):
        match_map_names(["a", "b", "c"], 2, "x")
    with pytest.raises(ConfigError, match="at least one simulation"):
        match_map_names([], 0, "x")


def test_simulation_seeds() -> None:
    assert simulation_seed(11, 0) == 11  # the first simulation is the single game
    later = {simulation_seed(s, k) for s in range(10) for k in range(1, 4)}
    assert len(later) == 30 and all(v >= 0 for v in later)


def test_match_worlds_keep_each_map_with_the_first_teams() -> None:
    small, other = small_config(team_size=3), _other_map()
    first, second = match_worlds([small, other])
    assert first == small.with_changes(simulations=2)
    assert [t.accounts for t in second.teams] == [t.accounts for t in small.teams]
    assert [t.name for t in second.teams] == ["red", "blue"]
    assert (second.width, second.cows, second.corrals) == (26, other.cows, other.corrals)
    assert second.simulations == 2
    with pytest.raises(ConfigError, match=r"simulation 2 .* teams of 2\+2 agents"):
        match_worlds([small, small_config(team_size=2)])
    with pytest.raises(ConfigError, match="other accounts"):
        MatchServer(small, worlds=[small, other])  # not joined by match_worlds


# --- one session, several maps; learning carried across --------------------------------


def test_each_simulation_on_its_map_over_one_session() -> None:
    worlds = _worlds()
    teams = [Recorder(RandomPolicy()), Recorder(RandomPolicy())]
    result = _over_tcp(worlds, teams, [1, 2])
    assert [s.steps for s in result.simulations] == [STEPS] * 3
    for team in teams:
        assert [(s.gsizex, s.gsizey) for s in team.sims] == [(20, 20), (26, 26), (20, 20)]
        assert [len(a) for a in team.actions] == [STEPS] * 3
    assert teams[0].sims[1].corralx0 == 0 and teams[0].sims[1].corraly1 == 25


def _check_carried(team: Recorder, transfer: bool) -> None:
    """Simulation 3 (20x20 again) starts from the tables simulation 1 ended with, not
    from simulation 2's (26x26) nor afresh; simulation 2 starts empty (no 26x26 tables)."""
    (q1, m1), (q3, m3) = team.at_end[0], team.at_start[2]
    assert m1.sum() > 0 and not np.array_equal(q1, team.at_start[0][0]), "nothing learnt"
    assert team.at_start[1][1].sum() == 0
    assert not np.array_equal(m3, team.at_end[1][1])
    np.testing.assert_array_equal(m3, m1)
    if not transfer:
        np.testing.assert_array_equal(q3, q1)
        return
    # with Eq. 5 a start merges the tables it loads: as a policy handed them would
    policy = team.inner
    assert isinstance(policy, LearningTeamPolicy)
    reference = LearningTeamPolicy(policy.config)
    reference.start(team.sims[2], list(policy.agent_names), np.random.default_rng(0))
    reference.load_tables(q1, m1)
    np.testing.assert_array_equal(q3, reference.tables()[0])


@pytest.mark.parametrize("transfer", [False, True])
def test_learning_carries_its_tables_across_simulations(transfer: bool) -> None:
    worlds = _worlds()
    local = [_learning(transfer), Recorder(RandomPolicy())]
    play_inprocess_match(worlds, local, seeds=[11, 12])
    _check_carried(local[0], transfer)
    tcp = [_learning(transfer), Recorder(RandomPolicy())]
    _over_tcp(worlds, tcp, [11, 12])
    _check_carried(tcp[0], transfer)
    # the same match both ways: every action, every perceived score, every table
    for slot in (0, 1):
        assert tcp[slot].actions == local[slot].actions
        assert tcp[slot].scores == local[slot].scores
    for (a, b), (c, d) in zip(tcp[0].at_end, local[0].at_end, strict=True):
        np.testing.assert_array_equal(a, c)
        np.testing.assert_array_equal(b, d)


def test_a_match_in_process_scores_as_over_tcp() -> None:
    """The default contest match (map2008, contest70, contest100), shortened."""
    from herdteam.cli.matches import load_match_worlds

    names, worlds = load_match_worlds((), 3, 4, 60)
    assert names == ["map2008", "contest70", "contest100"]
    tcp = [_learning(), Recorder(make_policy("baseline"))]
    result = _over_tcp(worlds, tcp, [5, 6])
    local = [_learning(), Recorder(make_policy("baseline"))]
    finals: list[list[int]] = [[0, 0] for _ in worlds]

    def tick(sim: int, step: int, world: Any) -> None:
        finals[sim][:] = world.scores[:2]

    play_inprocess_match(worlds, local, seeds=[5, 6], on_step=tick)
    assert [list(s.scores) for s in result.simulations] == finals
    assert sum(map(sum, finals)) > 0, "no cow herded: a weak check"
    assert tcp[0].actions == local[0].actions and tcp[1].actions == local[1].actions


# --- herdteam match --simulations ------------------------------------------------------

MAP = """
name = "{name}"
[map]
kind = "random"
width = {side}
height = {side}
cows = 25
obstacles = 10
corral_width = 6
[[teams]]
name = "{a}"
agents = 3
[[teams]]
name = "{b}"
agents = 3
"""


@pytest.fixture(scope="module")
def maps(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    folder = tmp_path_factory.mktemp("match-maps")
    small, big = folder / "small.toml", folder / "big.toml"
    small.write_text(MAP.format(name="small", side=20, a="red", b="blue"))
    big.write_text(MAP.format(name="big", side=28, a="green", b="yellow"))
    return small, big


def _match(maps: tuple[Path, Path], *extra: str) -> list[str]:
    small, big = maps
    return ["match", "--config", str(small), "--config", str(big), "--steps", "25",
            "--no-record", "--opponent", "random", *extra]


def test_match_json_reports_every_simulation(
    maps: tuple[Path, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    assert main([*_match(maps, "--simulations", "3", "--json")]) == 0
    out = json.loads(capsys.readouterr().out)
    sims = out["by_simulation"]
    small, big = (str(p) for p in maps)
    assert [s["config"] for s in sims] == [small, big, small]
    assert [s["steps"] for s in sims] == [25, 25, 25] and out["simulations"] == 3
    assert out["teams"] == {"ours": "red", "theirs": "blue"}  # the first map's, throughout
    wins = [s["winner"] for s in sims]
    won = out["simulations_won"]
    assert won == {"ours": wins.count("ours"), "theirs": wins.count("theirs"),
                   "draws": wins.count("draw")}
    assert out["points"]["ours"] == 3 * won["ours"] + won["draws"]
    assert out["points"]["theirs"] == 3 * won["theirs"] + won["draws"]
    expect = ("ours" if won["ours"] > won["theirs"] else
              "theirs" if won["theirs"] > won["ours"] else "draw")
    assert out["winner"] == expect  # by simulations won, not by cows
    assert out["score"]["ours"] == sum(s["score"]["ours"] for s in sims)
    for s in sims:
        ours, theirs = s["score"]["ours"], s["score"]["theirs"]
        assert s["winner"] == ("ours" if ours > theirs else "theirs" if theirs > ours else "draw")
    assert [s["result"] for s in out["ours"]["simulations"]] == [
        {"ours": "win", "theirs": "lose", "draw": "draw"}[w] for w in wins
    ]


def test_match_text_names_each_simulation(
    maps: tuple[Path, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    assert main([*_match(maps, "--simulations", "2")]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith(f"simulation 1 on {maps[0]}: ours ")
    assert lines[1].startswith(f"simulation 2 on {maps[1]}: ours ")
    assert lines[2].startswith("simulations won: ours ") and "points (3 a win" in lines[2]
    assert lines[3].startswith(f"match on {maps[0]}, {maps[1]}: ours (red, learning)")


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        ([], "--config given 2 times for 1 simulation(s)"),
        (["--simulations", "0"], "at least one simulation"),
        (["--simulations", "2", "--config", "{dir}/six.toml"], "given 3 times"),
        (["--simulations", "3", "--config", "{dir}/six.toml"], "teams of 6+6 agents"),
    ],
)
def test_bad_match_input_is_one_line(
    maps: tuple[Path, Path], extra: list[str], message: str, tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    (tmp_path / "six.toml").write_text(
        MAP.format(name="six", side=30, a="red", b="blue").replace("agents = 3", "agents = 6")
    )
    assert main([*_match(maps), *(e.replace("{dir}", str(tmp_path)) for e in extra)]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("herdteam: error: ")
    assert message in err
