"""herdteam tournament: the league's accounting, its sides, its seeds, resume, --jobs, TCP."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from herdteam.cli import main
from herdteam.cli.tournament import play_tcp_game
from herdteam.errors import ConfigError, QTableFileError
from herdteam.experiments.executor import LocalExecutor
from herdteam.experiments.jobs import Sink
from herdteam.experiments.tournament.league import (
    game_file,
    run_league,
    tally_league,
)
from herdteam.experiments.tournament.play import GameRecord, play_inprocess_game
from herdteam.experiments.tournament.spec import (
    Driver,
    Game,
    MapSpec,
    PolicySpec,
    game_seeds,
    league_games,
    league_maps,
    league_policies,
    policy_spec,
)

# A small generated world: games there are decided within a few dozen steps.
SMALL_MAP = """
name = "small"
[map]
kind = "random"
width = 30
height = 30
cows = 30
obstacles = 20
corral_width = 8
[[teams]]
name = "red"
agents = 3
[[teams]]
name = "blue"
agents = 3
"""
FROZEN = 'name = "frozen"\npolicy = "learning"\n[options]\nlearn = false\n'
STEPS = 80
SEEDS = 2


@pytest.fixture(scope="module")
def files(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("league-files")
    (folder / "small.toml").write_text(SMALL_MAP)
    (folder / "learning-frozen.toml").write_text(FROZEN)
    return folder


def _setup(
    files: Path, steps: int = STEPS, seeds: int = SEEDS
) -> tuple[list[PolicySpec], list[MapSpec], list[Game]]:
    policies = league_policies(["random", "baseline", str(files / "learning-frozen.toml")])
    maps = league_maps([str(files / "small.toml")], steps)
    return policies, maps, league_games(policies, maps, range(seeds), steps)


def _games(files: Path, steps: int = STEPS, seeds: int = SEEDS) -> list[Game]:
    return _setup(files, steps, seeds)[2]


def _league(files: Path, out: Path, workers: int = 1) -> dict[str, Any]:
    policies, maps, games = _setup(files)
    run = run_league(games, out, play_inprocess_game, executor=LocalExecutor(workers),
                     show_progress=False)
    return tally_league(policies, maps, games, run.records)


@pytest.fixture(scope="module")
def league(files: Path, tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, Any]]:
    out = tmp_path_factory.mktemp("league")
    return out, _league(files, out)


def _records(out: Path) -> list[dict[str, Any]]:
    return [json.loads(p.read_text()) for p in sorted((out / "games").rglob("*.json"))]


def test_every_pairing_accounts_for_all_its_simulations(league: tuple[Path, Any]) -> None:
    out, result = league
    records = _records(out)
    assert len(records) == 3 * SEEDS * 2  # three pairings, both sides
    assert [(p["a"], p["b"]) for p in result["pairings"]] == [
        ("random", "baseline"), ("random", "frozen"), ("baseline", "frozen")
    ]
    decided = 0
    for p in result["pairings"]:
        assert p["a_wins"] + p["draws"] + p["b_wins"] == p["simulations"] == SEEDS * 2
        for side in ("a_first", "b_first"):
            t = p[side]
            assert t["a_wins"] + t["draws"] + t["b_wins"] == t["simulations"] == SEEDS
        assert p["a_first"]["a_wins"] + p["b_first"]["a_wins"] == p["a_wins"]
        # recount from the game files themselves
        mine = [r for r in records if r["settings"]["a"]["name"] == p["a"]
                and r["settings"]["b"]["name"] == p["b"]]
        assert sum(r["winner"] == p["a"] for r in mine) == p["a_wins"]
        assert sum(r["winner"] is None for r in mine) == p["draws"]
        a_cows = [next(t["score"] for t in r["teams"] if t["policy"] == p["a"]) for r in mine]
        assert p["a_cows_mean"] == pytest.approx(sum(a_cows) / len(a_cows), abs=1e-3)
        low, high = p["a_cows_ci"]
        assert low <= p["a_cows_mean"] <= high
        decided += p["a_wins"] + p["b_wins"]
    assert decided > 0, "every game a draw: the accounting was not tested"
    for s in result["standings"]:
        assert s["wins"] + s["draws"] + s["losses"] == s["games"] == 2 * SEEDS * 2


def test_the_winner_is_the_higher_score_after_the_last_step(league: tuple[Path, Any]) -> None:
    out, _ = league
    for r in _records(out):
        first, second = r["teams"]
        if first["score"] == second["score"]:
            assert r["winner"] is None
        else:
            best = first if first["score"] > second["score"] else second
            assert r["winner"] == best["policy"]


def test_swapped_sides_swap_the_corrals(league: tuple[Path, Any]) -> None:
    out, result = league
    first_corral, second_corral = result["maps"][0]["corrals"]
    assert first_corral != second_corral
    by_game = {}
    for r in _records(out):
        s = r["settings"]
        by_game[(s["a"]["name"], s["b"]["name"], s["seed"], s["side"])] = r
    for (a, b, seed, side), r in by_game.items():
        if side == 1:
            continue
        swapped = by_game[(a, b, seed, 1)]
        # the corrals each team's sim-start gave it
        corral = {t["policy"]: t["corral"] for t in r["teams"]}
        corral_swapped = {t["policy"]: t["corral"] for t in swapped["teams"]}
        assert corral[a] == corral_swapped[b] == first_corral
        assert corral[b] == corral_swapped[a] == second_corral
        assert [t["policy"] for t in r["teams"]] == [a, b]
        assert [t["policy"] for t in swapped["teams"]] == [b, a]
        # the same world from both sides, the teams' seeds by side
        assert r["settings"]["world_seed"] == swapped["settings"]["world_seed"]
        assert r["settings"]["team_seeds"] != swapped["settings"]["team_seeds"]


def test_the_2008_map_sides_are_its_two_corners(tmp_path: Path) -> None:
    policies = league_policies(["random", "baseline"])
    games = league_games(policies, league_maps(None, 5), range(1), 5)
    run = run_league(games, tmp_path, play_inprocess_game, show_progress=False)
    a_first, b_first = ({t.policy: t for t in r.teams} for r in run.records)
    south_west, north_east = (0, 55, 14, 69), (55, 0, 69, 14)
    assert a_first["random"].corral == b_first["baseline"].corral == south_west
    assert a_first["baseline"].corral == b_first["random"].corral == north_east
    assert a_first["random"].team == b_first["baseline"].team == "participant"


def test_seed_rule() -> None:
    for seed in range(5):
        first, second = game_seeds("map2008", seed, 0), game_seeds("map2008", seed, 1)
        assert first.world == second.world
        assert len({*first.teams, *second.teams}) == 4
        assert first == game_seeds("map2008", seed, 0)  # a function of its arguments
    worlds = {game_seeds(m, s, 0).world for m in ("map2008", "small") for s in range(20)}
    assert len(worlds) == 40


def test_a_generated_map_is_new_per_seed_and_the_same_from_both_sides(files: Path) -> None:
    games = _games(files, steps=10, seeds=3)
    worlds = {(g.seed, g.side): g.world() for g in games if (g.a.name, g.b.name)
              == ("random", "baseline")}
    for seed in range(3):
        assert worlds[(seed, 0)] == worlds[(seed, 1)]
    assert len({worlds[(s, 0)].cows for s in range(3)}) == 3
    assert all(w.steps == 10 and w.simulations == 1 for w in worlds.values())


@pytest.mark.slow  # worker processes
def test_results_do_not_depend_on_jobs(files: Path, league: tuple[Path, Any],
                                       tmp_path: Path) -> None:
    out, one_job = league
    two_jobs = _league(files, tmp_path, workers=2)
    for result in (one_job, two_jobs):
        result.pop("game_seconds")
    assert two_jobs == one_job
    strip = [{k: v for k, v in r.items() if k != "seconds"} for r in _records(out)]
    assert [{k: v for k, v in r.items() if k != "seconds"} for r in _records(tmp_path)] == strip


def test_a_rerun_plays_only_the_games_not_finished(files: Path, tmp_path: Path) -> None:
    games = _games(files, steps=20, seeds=1)
    played: list[str] = []

    def counting(game: Game, sink: Sink) -> GameRecord:
        played.append(game.stem)
        return play_inprocess_game(game, sink)

    first = run_league(games, tmp_path, counting, show_progress=False)
    assert first.played == len(played) == len(games) == 6
    played.clear()
    again = run_league(games, tmp_path, counting, show_progress=False)
    assert again.played == 0 and played == []
    assert again.records == first.records
    game_file(tmp_path, games[1]).unlink()
    game_file(tmp_path, games[4]).write_text("{ damaged")
    third = run_league(games, tmp_path, counting, show_progress=False)
    assert sorted(played) == sorted([games[1].stem, games[4].stem])
    assert [r.teams for r in third.records] == [r.teams for r in first.records]
    # other settings (here the length) are other games
    played.clear()
    run_league(_games(files, steps=21, seeds=1), tmp_path, counting, show_progress=False)
    assert len(played) == 6


@pytest.mark.slow  # two 150-step games over TCP
def test_tcp_games_equal_in_process_games(tmp_path: Path) -> None:
    policies = league_policies(["random", "baseline"])
    maps = league_maps(None, 150)
    local = league_games(policies, maps, range(1), 150)
    tcp = league_games(policies, maps, range(1), 150, Driver.TCP)
    over_tcp = run_league(tcp, tmp_path / "tcp", play_tcp_game, show_progress=False).records
    in_process = run_league(local, tmp_path / "local", play_inprocess_game,
                            show_progress=False).records
    assert not any(r.disturbed for r in over_tcp), "fallbacks over TCP: the machine too slow?"
    assert [r.teams for r in over_tcp] == [r.teams for r in in_process]
    assert [r.steps for r in over_tcp] == [150, 150]
    assert sum(t.score for r in over_tcp for t in r.teams) > 0, "no cow herded: a weak check"
    assert {r.settings["driver"] for r in over_tcp} == {"tcp"}


def test_json_output_and_files(files: Path, tmp_path: Path,
                               capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "out"
    code = main([
        "tournament", "--policy", "baseline", "--policy", str(files / "learning-frozen.toml"),
        "--seeds", "2", "--steps", "40", "--config", str(files / "small.toml"),
        "--out", str(out), "--jobs", "1", "--json",
    ])
    assert code == 0
    league = json.loads(capsys.readouterr().out)
    (p,) = league["pairings"]
    assert (p["a"], p["b"], p["simulations"]) == ("baseline", "frozen", 4)
    for key in ("a_wins", "draws", "b_wins"):
        assert isinstance(p[key], int), key
    for key in ("a_cows_mean", "b_cows_mean"):
        assert isinstance(p[key], int | float), key
        low, high = p[key.replace("mean", "ci")]
        assert low <= p[key] <= high
    for side in ("a_first", "b_first"):
        assert p[side]["simulations"] == 2
        assert set(p[side]) >= {"a_wins", "draws", "b_wins", "a_cows_mean", "b_cows_mean"}
    assert list(p["maps"]) == ["small"]
    assert json.loads((out / "league.json").read_text()) == league
    markdown = (out / "league.md").read_text()
    assert "| **baseline** | **frozen** | 4 |" in markdown
    assert len(list((out / "games").rglob("*.json"))) == 4


def test_view_writes_every_games_page(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    view = tmp_path / "pages"
    args = ["tournament", "--policy", "random", "--policy", "baseline", "--seeds", "1",
            "--steps", "15", "--out", str(tmp_path / "out"), "--jobs", "1", "--view", str(view)]
    assert main(args) == 0
    pages = sorted(view.rglob("*.html"))
    assert [p.name for p in pages] == ["seed0-baseline-first.html", "seed0-random-first.html"]
    text = pages[1].read_text()
    assert "random vs baseline on map2008, seed 0" in text
    assert "random (participant)" in text
    pages[0].unlink()  # a page asked for and missing: that game is played again
    capsys.readouterr()
    assert main(args) == 0
    assert "1 played now" in capsys.readouterr().out
    assert pages[0].exists()


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--policy", "nosuch", "--policy", "random"], "not a registered policy"),
        (["--policy", "random"], "at least two policies"),
        (["--policy", "random", "--policy", "random"], "random given twice"),
        (["--policy", "{dir}/missing.toml", "--policy", "random"], "no such file"),
        (["--policy", "{dir}/broken.toml", "--policy", "random"], "not valid TOML"),
        (["--policy", "{dir}/unknown.toml", "--policy", "random"], "unknown policy 'nope'"),
        (["--policy", "{dir}/badopt.toml", "--policy", "random"], "unknown key(s) 'lern'"),
        (["--policy", "{dir}", "--policy", "random"], "is a directory"),
        (["--policy", "random", "--policy", "baseline", "--seeds", "0"], "at least one seed"),
        (["--policy", "random", "--policy", "baseline", "--first-seed", "-1"], "seeds are >= 0"),
        (["--policy", "random", "--policy", "baseline", "--config", "nomap"], "no such config"),
    ],
)
def test_bad_input_is_one_line(
    args: list[str], message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "broken.toml").write_text("policy = \n")
    (tmp_path / "unknown.toml").write_text('policy = "nope"\n')
    (tmp_path / "badopt.toml").write_text('policy = "learning"\n[options]\nlern = true\n')
    argv = ["tournament", *(a.replace("{dir}", str(tmp_path)) for a in args)]
    if "--seeds" not in argv:
        argv += ["--seeds", "1"]
    argv += ["--steps", "5", "--out", str(tmp_path / "out")]
    assert main(argv) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("herdteam: error: ")
    assert message in err
    assert not (tmp_path / "out" / "games").exists()


def test_policy_file_options(tmp_path: Path) -> None:
    from herdteam.learning import knowledge

    (tmp_path / "q").mkdir()
    knowledge.save(tmp_path / "q" / "tables.npz", knowledge.Knowledge())
    path = tmp_path / "q" / "shipped.toml"
    path.write_text('policy = "learning"\n[options]\nqtables = "tables.npz"\n')
    spec = policy_spec(str(path))
    assert spec.name == "shipped"  # the file's stem
    assert spec.options["qtables"] == str(tmp_path / "q" / "tables.npz")
    assert "tables_digest" in spec.identity()  # a retrained file is not served from cache
    path.write_text('policy = "learning"\n[options]\nsave_qtables = "t.npz"\n')
    with pytest.raises(ConfigError, match="never saves Q-tables"):  # league games never write
        policy_spec(str(path))
    path.write_text('policy = "learning"\n[options]\nqtables = "missing.npz"\n')
    with pytest.raises(QTableFileError, match="no such Q-table file"):
        policy_spec(str(path))
