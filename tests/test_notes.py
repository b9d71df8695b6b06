"""The policies' notes (what each agent was doing: behaviour, role, target, herd) on their
way from the team core to the recordings (live play over loopback TCP), the world logs
(the in-process driver and the bundled server) and the page."""

from __future__ import annotations

import asyncio
import itertools
import json
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from fake_massim.core import World, simulation_rng
from fake_massim.worldlog import (
    WorldAnnotation,
    WorldLogWriter,
    iter_world_log,
    read_world_log,
)
from herdteam.baseline import BaselinePolicy
from herdteam.cli import main
from herdteam.cli.play import TcpTeam, play_over_tcp
from herdteam.drivers.inprocess import play_inprocess
from herdteam.errors import RecordingError
from herdteam.policies import make_policy
from herdteam.policy import AgentNote, RandomPolicy, notes_of
from herdteam.protocol.messages import Direction, Perception
from herdteam.recording import BEHAVIOUR_NAMES, read_session
from herdteam.teamview import TeamView
from herdteam.view.load import load_game
from tests.massim_client import small_config
from tests.test_teamcore import AGENTS, SIM, Clock, Scripted, request, run_decision

# --- the team core hands them out with the actions --------------------------------------


class Noting(Scripted):
    """Scripted moves, and the notes a test sets for the next decision."""

    def __init__(self) -> None:
        super().__init__()
        self.next_notes: dict[str, AgentNote] = {}
        self.broken = False

    def notes(self) -> dict[str, AgentNote]:
        if self.broken:
            raise RuntimeError("a bug in notes()")
        return dict(self.next_notes)


def _core(policy: Scripted) -> Any:
    from herdteam.teamcore.team import TeamCore

    core = TeamCore(AGENTS, policy, clock=Clock())
    for agent in AGENTS:
        core.sim_started(agent, SIM)
    return core


def _step(core: Any, step: int) -> dict[str, AgentNote | None]:
    for agent in AGENTS:
        core.perceived(agent, request(step))
    run_decision(core)
    sends = core.take_sends()
    assert [s.step for s in sends] == [step] * len(AGENTS)
    return {s.agent: s.note for s in sends}


def test_the_core_hands_out_each_agents_note_with_its_action_when_it_changed() -> None:
    policy = Noting()
    core = _core(policy)
    herding = AgentNote("group_herding", "herding", (3, 4), ("7", "9"))
    exploring = AgentNote(None, "exploring", (10, 2))
    policy.next_notes = {a: herding for a in AGENTS[:3]} | {a: exploring for a in AGENTS[3:]}
    assert _step(core, 0) == {a: policy.next_notes[a] for a in AGENTS}
    assert _step(core, 1) == dict.fromkeys(AGENTS)  # the same notes: nothing new
    policy.next_notes["a2"] = exploring
    del policy.next_notes["a6"]  # a policy with notes that leaves an agent out clears it
    got = _step(core, 2)
    assert got == {**dict.fromkeys(AGENTS), "a2": exploring, "a6": AgentNote()}
    # a new simulation starts the notes afresh: every agent's first one comes again
    core.sim_ended("a1", _end())
    for agent in AGENTS:
        core.sim_started(agent, SIM)
    got = _step(core, 0)
    assert got == {a: policy.next_notes.get(a) for a in AGENTS}  # a6's empty note: nothing


def _end() -> Any:
    from herdteam.protocol.messages import SimEnd, SimResult

    return SimEnd(3, SimResult.WIN)


def test_no_notes_from_a_policy_without_them_a_fallback_or_a_failing_notes() -> None:
    assert notes_of(Scripted()) == {} and notes_of(RandomPolicy()) == {}
    plain = _core(Scripted())
    assert _step(plain, 0) == dict.fromkeys(AGENTS)
    policy = Noting()
    policy.next_notes = {a: AgentNote("solo_herding") for a in AGENTS}
    policy.broken = True
    core = _core(policy)
    for agent in AGENTS:
        core.perceived(agent, request(0))
    run_decision(core)
    sends = core.take_sends()  # the notes failed, the actions go out all the same
    assert [s.direction for s in sends] == [Direction.EAST] * 6
    assert not any(s.fallback or s.note for s in sends)
    # a straggler's fallback carries no note
    core.perceived("a1", request(0))
    (late,) = core.take_sends()
    assert late.fallback and late.note is None


# --- live play: the learning team over loopback TCP -------------------------------------


@pytest.fixture(scope="module")
def tcp_game(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The learning team (red) against the baseline (blue), 80 steps over loopback TCP,
    both recorded, with the server's world log."""
    folder = tmp_path_factory.mktemp("tcp-notes")
    config = small_config(steps=80, team_size=3, seed=3)
    teams = [
        TcpTeam(make_policy("learning", {"fresh": True}), 1, folder / "red"),
        TcpTeam(make_policy("baseline"), 2, folder / "blue"),
    ]
    run = play_over_tcp(config, teams, world_log=folder / "world.jsonl")
    result, stats = asyncio.run(asyncio.wait_for(run, 120))
    assert result.steps == 80 and stats[0].fallbacks == 0
    return folder


def _annotations(folder: Path) -> dict[str, list[tuple[Any, ...]]]:
    out = {}
    for path in sorted(folder.glob("*.session.jsonl")):
        session = read_session(path)
        out[session.account] = [(a.step, a.behaviour, a.role, a.target, a.herd)
                                for a in session.annotations]
    return out


def test_a_tcp_match_writes_annotation_lines_into_the_recordings(tcp_game: Path) -> None:
    header, _ = read_world_log(tcp_game / "world.jsonl")
    cows = set(header.cow_ids)
    red = _annotations(tcp_game / "red")
    assert sorted(red) == ["red1", "red2", "red3"]
    for agent, notes in red.items():
        assert len(notes) >= 5, agent
        steps = [n[0] for n in notes]
        assert steps == sorted(set(steps)) and steps[0] == 0  # one per step at most
        assert all(a[1:] != b[1:] for a, b in itertools.pairwise(notes)), (
            f"{agent}: an annotation line that repeats the one before"
        )
    every = [n for notes in red.values() for n in notes]
    behaviours = {n[1] for n in every} - {None}
    assert behaviours and behaviours <= set(BEHAVIOUR_NAMES)
    assert {"herding", "exploring"} <= {n[2] for n in every}
    herds = [n[4] for n in every if n[4]]
    assert herds and all(set(h) <= cows for h in herds)
    assert all(0 <= n[3][0] < 20 and 0 <= n[3][1] < 20 for n in every if n[3] is not None)
    # the baseline writes them too: herding (with a herd) or exploring, and a target
    blue = [n for notes in _annotations(tcp_game / "blue").values() for n in notes]
    assert {n[2] for n in blue} == {"herding", "exploring"}
    assert all(n[3] is not None for n in blue)
    assert all(n[1] in ("solo_herding", "group_herding") and set(n[4]) <= cows and n[4]
               for n in blue if n[2] == "herding")


def test_the_server_world_log_holds_the_same_notes_as_the_recordings(tcp_game: Path) -> None:
    logged: dict[str, list[tuple[Any, ...]]] = {}
    for item in iter_world_log(tcp_game / "world.jsonl"):
        if isinstance(item, WorldAnnotation):
            logged.setdefault(item.agent, []).append(
                (item.step, item.behaviour, item.role, item.target, item.herd)
            )
    recorded = {**_annotations(tcp_game / "red"), **_annotations(tcp_game / "blue")}
    assert logged == recorded
    # and the in-process driver hands out the very same notes for the same game
    config = small_config(steps=80, team_size=3, seed=3)
    local: dict[str, list[tuple[Any, ...]]] = {}

    def keep(agent: str, step: int, note: AgentNote) -> None:
        local.setdefault(agent, []).append(
            (step, note.behaviour, note.role, note.target, note.herd)
        )

    policies = [make_policy("learning", {"fresh": True}), make_policy("baseline")]
    play_inprocess(config, policies, seeds=[1, 2], on_note=keep)
    assert local == recorded


def test_the_page_of_the_world_log_shows_both_teams_notes(tcp_game: Path) -> None:
    game = load_game(tcp_game / "world.jsonl")
    total = sum(len(v) for v in _annotations(tcp_game / "red").values())
    total += sum(len(v) for v in _annotations(tcp_game / "blue").values())
    assert len(game.notes) == total
    assert {"herding", "exploring"} <= set(game.roles)
    assert {game.agents[n.slot].team for n in game.notes} == {0, 1}
    herded = [n for n in game.notes if n.herd]
    assert herded and all(0 <= c < len(game.cow_ids) for n in herded for c in n.herd)


# --- the in-process driver and the tournament's pages -----------------------------------

SMALL_MAP = """
name = "small"
[map]
kind = "random"
width = 24
height = 24
cows = 20
obstacles = 10
corral_width = 6
[[teams]]
name = "red"
agents = 3
[[teams]]
name = "blue"
agents = 3
"""


def _page_data(page: Path) -> dict[str, Any]:
    m = re.search(r'<script type="application/json" id="game-data">(.*?)</script>',
                  page.read_text(encoding="utf-8"), re.S)
    assert m, page
    data: dict[str, Any] = json.loads(m.group(1))
    return data


@pytest.mark.parametrize("simulations", [1, 2])
def test_an_inprocess_league_game_with_view_has_annotated_pages(
    tmp_path: Path, simulations: int
) -> None:
    small = tmp_path / "small.toml"
    small.write_text(SMALL_MAP)
    view = tmp_path / "pages"
    args = ["tournament", "--policy", "learning", "--policy", "baseline", "--seeds", "1",
            "--steps", "30", "--config", str(small), "--simulations", str(simulations),
            "--out", str(tmp_path / "out"), "--jobs", "1", "--view", str(view), "--json"]
    assert main(args) == 0
    pages = sorted(view.rglob("*.html"))
    assert len(pages) == 2 * simulations  # each pairing from both sides
    for page in pages:
        data = _page_data(page)
        notes = data["notes"]
        assert notes, page
        roles = {data["roles"][n[6]] for n in notes if n[6] >= 0}
        assert {"herding", "exploring"} & roles, (page, roles)
        slots = {n[1] for n in notes}
        assert {data["agents"][s]["team"] for s in slots} == {0, 1}  # both teams noted
        assert all(n[0] < data["frames"] for n in notes)


# --- the world log's annotation records -------------------------------------------------


def test_world_log_annotations_round_trip_and_bad_ones_are_one_line(tmp_path: Path) -> None:
    config = small_config(steps=5, team_size=2)
    world = World(config, simulation_rng(config))
    path = tmp_path / "world.jsonl"
    with WorldLogWriter.open(path, world) as log:
        log.record(world)
        log.annotate("red1", 0, "solo_herding", "herding", (3, 4), ["0", "2"])
        log.annotate(3, 0, role="exploring", target=(np.int64(9), np.int64(1)))  # blue2
        log.annotate("red1", 2)  # clears red1's note
        with pytest.raises(ValueError, match="no agent"):
            log.annotate("nobody", 1)
        with pytest.raises(ValueError, match="no agent"):
            log.annotate(9, 1)
        world.step({})
        log.record(world)
    with path.open("a") as fh:
        fh.write(json.dumps({"annotate": 2, "agent": "red1", "step": 1, "new": 1}) + "\n")
    items = [i for i in iter_world_log(path) if isinstance(i, WorldAnnotation)]
    assert items == [
        WorldAnnotation("red1", 0, "solo_herding", "herding", (3, 4), ("0", "2")),
        WorldAnnotation("blue2", 0, None, "exploring", (9, 1)),
        WorldAnnotation("red1", 2),
    ]  # the newer version's record is skipped
    _, snaps = read_world_log(path)
    assert [s.played for s in snaps] == [0, 1]
    game = load_game(path)
    assert [(n.step, n.slot) for n in game.notes] == [(0, 0), (0, 3), (2, 0)]
    assert game.roles[game.notes[1].role] == "exploring" and game.notes[1].behaviour == -1
    with path.open("a") as fh:
        fh.write(json.dumps({"annotate": 1, "agent": "red1", "step": "x"}) + "\n")
    with pytest.raises(RecordingError, match="unreadable world log line"):
        list(iter_world_log(path))


# --- the baseline's notes ---------------------------------------------------------------


class _Checked:
    """Wraps the baseline: after every act, its notes cover every agent it moved."""

    name = "checked"

    def __init__(self) -> None:
        self.inner = BaselinePolicy()
        self.notes_seen: list[dict[str, AgentNote]] = []

    def start(self, sim: Any, agents: Sequence[str], rng: np.random.Generator) -> None:
        self.inner.start(sim, agents, rng)

    def act(self, view: TeamView, perceptions: Mapping[str, Perception]) -> dict[str, Direction]:
        moves = self.inner.act(view, perceptions)
        self.notes_seen.append(self.inner.notes())
        assert set(self.notes_seen[-1]) == set(moves)
        return moves

    def end(self, score: int | None) -> None:
        self.inner.end(score)


def test_the_baseline_says_who_herds_which_cows_and_who_explores_where() -> None:
    config = small_config(steps=60, team_size=3, seed=3)
    checked = _Checked()
    noted = play_inprocess(config, [checked, RandomPolicy()], seeds=[2, 0], keep_actions=True)
    plain = play_inprocess(config, [BaselinePolicy(), RandomPolicy()], seeds=[2, 0],
                           keep_actions=True)
    assert noted.actions == plain.actions  # writing notes changes no move
    every = [n for notes in checked.notes_seen for n in notes.values()]
    assert {n.role for n in every} == {"herding", "exploring"}
    for n in every:
        assert n.target is not None and 0 <= n.target[0] < 20 and 0 <= n.target[1] < 20
        if n.role == "herding":
            assert n.behaviour in ("solo_herding", "group_herding") and n.herd
            assert set(n.herd) <= {"0", "1", "2"}
        else:
            assert n.behaviour is None and n.herd == ()
