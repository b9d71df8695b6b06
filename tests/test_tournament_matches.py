"""herdteam tournament --simulations N: a league of contest matches, its accounting (matches
by simulations won, MAPC 2008's points), its seeds, resume, TCP and its pages."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from herdteam.cli import main
from herdteam.cli.tournament import play_tcp_game
from herdteam.experiments.tournament.league import run_league
from herdteam.experiments.tournament.matches import MatchRecord
from herdteam.experiments.tournament.matchleague import markdown, tally
from herdteam.experiments.tournament.play import GameRecord, play_inprocess_game
from herdteam.experiments.tournament.spec import (
    Driver,
    Game,
    league_games,
    league_maps,
    league_policies,
)

MAP = """
name = "{name}"
[map]
kind = "random"
width = {side}
height = {side}
cows = 30
obstacles = 20
corral_width = 7
[[teams]]
name = "{a}"
agents = 3
[[teams]]
name = "{b}"
agents = 3
"""
FRESH = 'name = "fresh"\npolicy = "learning"\n[options]\nfresh = true\n'
STEPS = 40


@pytest.fixture(scope="module")
def files(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("match-league-files")
    (folder / "small.toml").write_text(MAP.format(name="small", side=24, a="red", b="blue"))
    (folder / "big.toml").write_text(MAP.format(name="big", side=32, a="green", b="yellow"))
    (folder / "fresh.toml").write_text(FRESH)
    return folder


def _maps(files: Path) -> list[str]:
    return [str(files / "small.toml"), str(files / "big.toml")]


def _games(files: Path, seeds: int = 1, driver: Driver = Driver.INPROCESS,
           steps: int = STEPS) -> list[Game]:
    policies = league_policies(["random", "baseline", str(files / "fresh.toml")])
    maps = league_maps(_maps(files), steps, 2)
    return league_games(policies, maps, range(seeds), steps, driver, simulations=2)


@pytest.fixture(scope="module")
def league(files: Path, tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, Any]]:
    out = tmp_path_factory.mktemp("match-league")
    games = _games(files)
    run = run_league(games, out, play_inprocess_game, show_progress=False)
    policies = league_policies(["random", "baseline", str(files / "fresh.toml")])
    return out, tally(policies, [], games, run.records)


def _records(out: Path) -> list[dict[str, Any]]:
    return [json.loads(p.read_text()) for p in sorted((out / "games").rglob("*.json"))]


def test_a_match_is_won_by_simulations_won(league: tuple[Path, Any]) -> None:
    out, _ = league
    records = _records(out)
    assert len(records) == 3 * 2  # three pairings, both sides
    for r in records:
        sims = r["simulations"]
        assert [s["settings"]["simulation"] for s in sims] == [1, 2]
        assert [s["settings"]["label"] for s in sims] == ["small", "big"]
        first, second = (t["policy"] for t in sims[0]["teams"])
        wins = {p: sum(s["winner"] == p for s in sims) for p in (first, second)}
        assert r["wins"] == wins
        expect = None if wins[first] == wins[second] else max(wins, key=wins.__getitem__)
        assert r["winner"] == expect
        for s in sims:
            a, b = s["teams"]
            assert s["winner"] == (None if a["score"] == b["score"] else
                                   a["policy"] if a["score"] > b["score"] else b["policy"])
            assert [t["team"] for t in s["teams"]] == ["red", "blue"]  # the first map's teams


def test_the_tally_counts_matches_points_and_cows(league: tuple[Path, Any]) -> None:
    out, result = league
    records = _records(out)
    assert result["simulations"] == 2 and result["matches"] == 6
    assert [m["label"] for m in result["maps"]] == ["small", "big"]
    decided = 0
    for p in result["pairings"]:
        a, b = p["a"], p["b"]
        mine = [r for r in records if (r["settings"]["a"]["name"], r["settings"]["b"]["name"])
                == (a, b)]
        assert p["matches"] == len(mine) == 2
        assert p["a_wins"] == sum(r["winner"] == a for r in mine)
        assert p["draws"] == sum(r["winner"] is None for r in mine)
        assert p["a_wins"] + p["draws"] + p["b_wins"] == 2
        sims = [s for r in mine for s in r["simulations"]]
        t = p["simulations"]
        assert t["simulations"] == 4 == t["a_wins"] + t["draws"] + t["b_wins"]
        assert p["a_points"] == 3 * t["a_wins"] + t["draws"]
        assert p["b_points"] == 3 * t["b_wins"] + t["draws"]
        a_cows = [next(x["score"] for x in s["teams"] if x["policy"] == a) for s in sims]
        assert t["a_cows_mean"] == pytest.approx(sum(a_cows) / 4, abs=1e-3)
        assert [x["simulations"] for x in p["by_simulation"]] == [2, 2]
        assert p["a_first"]["matches"] == p["b_first"]["matches"] == 1
        decided += t["a_wins"] + t["b_wins"]
    assert decided > 0, "every simulation a draw: the accounting was not tested"
    standings = result["standings"]
    for s in standings:
        assert s["matches"] == 4 and s["simulations"] == 8
        assert s["wins"] + s["draws"] + s["losses"] == 4
        assert s["contest_points"] == 3 * s["simulation_wins"] + s["simulation_draws"]
    order = [(-s["contest_points"], -s["cows"]) for s in standings]
    assert order == sorted(order)  # MAPC 2008's ranking: points, then cows
    text = markdown(result)
    assert text.startswith("League of random, baseline, fresh: 6 matches of 2 simulations")
    assert "| **random** | **baseline** | 2 |" in text
    assert "random, simulation 2 (big)" in text


def test_a_matchs_first_simulation_is_the_single_game(files: Path,
                                                      league: tuple[Path, Any]) -> None:
    out, _ = league
    policies = league_policies(["random", "baseline", str(files / "fresh.toml")])
    singles = league_games(policies, league_maps(_maps(files)[:1], STEPS), range(1), STEPS)
    run = run_league(singles, out / "singles", play_inprocess_game, show_progress=False)
    matches = run_league(_games(files), out, play_inprocess_game, show_progress=False)
    assert matches.played == 0  # all from the league's files
    for single, match in zip(run.records, matches.records, strict=True):
        assert isinstance(single, GameRecord) and isinstance(match, MatchRecord)
        assert match.simulations[0].teams == single.teams
        assert match.simulations[0].settings["world_seed"] == single.settings["world_seed"]
    worlds = {m.simulations[1].settings["world_seed"] for m in matches.records}
    assert len(worlds) == 1  # one league seed: the same second world from every side


def test_swapped_sides_swap_the_corrals_in_every_simulation(league: tuple[Path, Any]) -> None:
    out, _ = league
    by_side = {(r["settings"]["a"]["name"], r["settings"]["b"]["name"], r["settings"]["side"]): r
               for r in _records(out)}
    for (a, b, side), r in by_side.items():
        if side:
            continue
        swapped = by_side[(a, b, 1)]
        for s, t in zip(r["simulations"], swapped["simulations"], strict=True):
            corral = {x["policy"]: x["corral"] for x in s["teams"]}
            corral_swapped = {x["policy"]: x["corral"] for x in t["teams"]}
            assert corral[a] == corral_swapped[b] != corral[b] == corral_swapped[a]
            assert s["settings"]["world_seed"] == t["settings"]["world_seed"]


def test_tcp_matches_equal_in_process_matches(files: Path, tmp_path: Path) -> None:
    policies = league_policies(["random", "baseline"])
    maps = league_maps(_maps(files), 30, 2)
    local = league_games(policies, maps, range(1), 30, simulations=2)
    tcp = league_games(policies, maps, range(1), 30, Driver.TCP, simulations=2)
    over_tcp = run_league(tcp, tmp_path / "tcp", play_tcp_game, show_progress=False).records
    in_process = run_league(local, tmp_path / "local", play_inprocess_game,
                            show_progress=False).records
    assert all(isinstance(r, MatchRecord) for r in over_tcp)
    assert not any(r.disturbed for r in over_tcp), "fallbacks over TCP: the machine too slow?"
    for x, y in zip(over_tcp, in_process, strict=True):
        assert isinstance(x, MatchRecord) and isinstance(y, MatchRecord)
        assert [s.teams for s in x.simulations] == [s.teams for s in y.simulations]
        assert [s.steps for s in x.simulations] == [30, 30]
    assert {r.settings["driver"] for r in over_tcp} == {"tcp"}


def test_cli_json_pages_and_resume(files: Path, tmp_path: Path,
                                   capsys: pytest.CaptureFixture[str]) -> None:
    small, big = _maps(files)
    args = ["tournament", "--policy", "random", "--policy", "baseline", "--seeds", "1",
            "--steps", "15", "--simulations", "3", "--config", small, "--config", big,
            "--out", str(tmp_path / "out"), "--jobs", "1", "--view", str(tmp_path / "pages")]
    assert main([*args, "--json"]) == 0
    league = json.loads(capsys.readouterr().out)
    assert [m["label"] for m in league["maps"]] == ["small", "big", "small"]
    (p,) = league["pairings"]
    assert p["matches"] == 2 and p["simulations"]["simulations"] == 6
    assert json.loads((tmp_path / "out" / "league.json").read_text()) == league
    pages = sorted(p.name for p in (tmp_path / "pages").rglob("*.html"))
    assert pages == [f"seed0-{first}-first.sim{k}.html"
                     for first in ("baseline", "random") for k in (1, 2, 3)]
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "2 matches (0 played now, 2 from earlier runs)" in out
    assert "League of random, baseline: 2 matches of 3 simulations of 15 steps" in out


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--simulations", "0"], "at least one"),
        (["--simulations", "2", "--config", "map2008", "--config", "contest70", "--config",
          "contest100"], "given 3 times for 2 simulation"),
        (["--simulations", "2", "--config", "{dir}/big.toml", "--config", "map2008"],
         "teams of 6+6 agents"),
    ],
)
def test_bad_match_league_input_is_one_line(
    files: Path, extra: list[str], message: str, tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    argv = ["tournament", "--policy", "random", "--policy", "baseline", "--seeds", "1",
            "--steps", "5", "--out", str(tmp_path / "out"),
            *(e.replace("{dir}", str(files)) for e in extra)]
    assert main(argv) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("herdteam: error: ")
    assert message in err
    assert not (tmp_path / "out" / "games").exists()
