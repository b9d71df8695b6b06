"""`herdteam view` inputs: each kind is recognised and shows what it recorded; bad input is
one line; annotations in recordings are read (and tolerated by the other readers)."""

from __future__ import annotations

import gzip
import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from herdteam.cli import main
from herdteam.errors import RecordingError
from herdteam.recording import BEHAVIOUR_NAMES, SessionWriter, read_session
from herdteam.replay import summarise
from herdteam.view.encode import decode_positions, game_json
from herdteam.view.game import ABSENT, SourceKind
from herdteam.view.load import detect, load_game
from herdteam.view.page import render_page
from tests.conftest import SHARED, need_shared
from tests.viewdata import RecordedGame, play_and_record

TRACES = SHARED / "world-traces"


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> RecordedGame:
    return play_and_record(tmp_path_factory.mktemp("view-game"))


def _need_traces() -> Path:
    if not TRACES.is_dir():
        pytest.skip(f"real-server world traces not found at {TRACES} (../shared is absent)")
    return TRACES


def test_behaviour_names_are_the_papers_six() -> None:
    from herdteam.learning.behaviours import BEHAVIOURS

    assert tuple(b.name.lower() for b in BEHAVIOURS) == BEHAVIOUR_NAMES


def test_world_log_game_holds_every_position_and_score(recorded: RecordedGame) -> None:
    game = load_game(recorded.world_log)
    assert game.kind is SourceKind.WORLD_LOG and game.first_seen is None
    assert game.frames == len(recorded.agents) == 81
    assert game.teams == ("red", "blue")
    for t in (0, 1, 40, 80):
        assert [tuple(c) for c in game.agent_pos[t].tolist()] == recorded.agents[t]
        assert game.scores[t].tolist() == list(recorded.scores[t])
        shown = {game.cow_ids[i]: tuple(c) for i, c in enumerate(game.cow_pos[t].tolist())}
        assert shown == recorded.cows[t]
    # and the page's stream carries exactly these positions
    data = game_json(game)
    import base64

    pos = decode_positions(base64.b64decode(data["stream"]), game.frames, 6 + 9, 24)
    assert (pos == game.positions()).all()


def test_a_world_log_without_the_initial_state_starts_at_its_first_step(
    recorded: RecordedGame, tmp_path: Path
) -> None:
    lines = recorded.world_log.read_text().splitlines(keepends=True)
    cut = tmp_path / "late.jsonl"
    cut.write_text(lines[0] + "".join(lines[4:]))  # played 0..2 missing
    game, full = load_game(cut), load_game(recorded.world_log)
    assert game.frames == full.frames
    assert (game.positions()[3:] == full.positions()[3:]).all()
    assert (game.positions()[:3] == full.positions()[3]).all()
    assert game.warnings == [f"{cut}: the log starts at step 3"]


def test_team_recordings_show_what_the_team_saw(recorded: RecordedGame) -> None:
    game = load_game(recorded.sessions)
    assert game.kind is SourceKind.TEAM_SESSIONS
    assert game.frames == len(recorded.seen) == 80  # the final state is never perceived
    assert game.teams == ("red", "blue")
    assert [a.name for a in game.agents[:3]] == list(recorded.accounts)
    assert game.first_seen is not None
    for t in (0, 7, 79):
        assert [tuple(c) for c in game.agent_pos[t, :3].tolist()] == recorded.agents[t][:3]
        shown = {
            game.cow_ids[i]: tuple(c)
            for i, c in enumerate(game.cow_pos[t].tolist())
            if c[0] != ABSENT
        }
        assert shown == recorded.seen_cows[t]
        ys, xs = np.nonzero((game.first_seen >= 0) & (game.first_seen <= t))
        seen = set(zip(xs.tolist(), ys.tolist(), strict=True))
        assert seen == recorded.seen[t]
        assert game.scores[t].tolist() == [recorded.scores[t][0], -1]  # theirs: not perceived
        # enemy agents: shown where our agents saw them
        enemies = {tuple(c) for c in game.agent_pos[t, 3:].tolist() if c[0] != ABSENT}
        truth = {c for c in recorded.agents[t][3:] if c in recorded.seen_now(t)}
        assert enemies == truth


def test_annotations_become_notes_that_hold_until_the_next(recorded: RecordedGame) -> None:
    game = load_game(recorded.sessions)
    assert game.behaviours[:6] == BEHAVIOUR_NAMES
    assert len(game.notes) == sum(len(v) for v in recorded.notes.values()) == 3 * 16
    for t in (0, 4, 5, 33, 79):
        current = game.notes_at(t)
        for slot, account in enumerate(recorded.accounts):
            want = [n for n in recorded.notes[account] if n.step <= t][-1]
            got = current[slot]
            assert game.behaviours[got.behaviour] == want.behaviour
            assert game.roles[got.role] == want.role
            assert got.target == want.target
            assert tuple(game.cow_ids[c] for c in got.herd) == want.herd


def test_world_log_annotations_become_the_same_notes_as_the_recordings(tmp_path: Path) -> None:
    rec = play_and_record(tmp_path, world_notes=True)
    world, team = load_game(rec.world_log), load_game(rec.sessions)
    assert len(world.notes) == len(team.notes) == 3 * 16

    def described(game: Any, t: int) -> dict[str, tuple[Any, ...]]:
        return {
            game.agents[slot].name: (
                game.behaviours[n.behaviour], game.roles[n.role], n.target,
                tuple(game.cow_ids[c] for c in n.herd),
            )
            for slot, n in game.notes_at(t).items()
        }

    for t in (0, 4, 5, 17, 79):
        assert described(world, t) == described(team, t)
        assert set(described(world, t)) == set(rec.accounts)


def test_annotation_lines_are_optional_versioned_and_tolerated(tmp_path: Path) -> None:
    path = tmp_path / "a.session.jsonl"
    with SessionWriter(path, "a") as w:
        w.annotation(3, "group_herding", (4, 5), ["7", "9"], time_ms=1.0, role="herding")
        w.annotation(4)  # nothing known: a bare step
    with path.open("a") as fh:
        fh.write(json.dumps({"annotate": 2, "step": 5, "new": "thing"}) + "\n")
    session = read_session(path)
    assert session.entries == []  # not frames, so replay and the rest never see them
    assert [(a.step, a.behaviour, a.role, a.target, a.herd) for a in session.annotations] == [
        (3, "group_herding", "herding", (4, 5), ("7", "9")),
        (4, None, None, None, ()),
    ]
    assert session.skipped == 1 and summarise(session).errors == 0
    with path.open("a") as fh:
        fh.write(json.dumps({"annotate": 1, "step": "x"}) + "\n")
    with pytest.raises(RecordingError, match="bad annotation"):
        read_session(path)


def test_gzip_recordings_read_like_plain_ones(recorded: RecordedGame, tmp_path: Path) -> None:
    folder = tmp_path / "gz"
    folder.mkdir()
    for p in recorded.sessions.iterdir():
        (folder / (p.name + ".gz")).write_bytes(gzip.compress(p.read_bytes()))
    plain, packed = load_game(recorded.sessions), load_game(folder)
    assert (plain.positions() == packed.positions()).all() and plain.notes == packed.notes
    # cut-off gzip: what could be unpacked is read, and the page says it was truncated
    one = folder / f"{recorded.accounts[0]}.session.jsonl.gz"
    one.write_bytes(one.read_bytes()[:-40])
    assert read_session(one).truncated
    assert any("truncated" in w for w in load_game(folder).warnings)


def test_real_server_world_trace() -> None:
    traces = _need_traces()
    game = load_game(traces / "br700-2.jsonl.gz")
    assert game.kind is SourceKind.WORLD_TRACE
    assert game.frames == 701 and game.teams == ("participant", "bot")
    assert game.scores[-1].tolist() == [23, 13]
    assert len(game.obstacles) == 200 and len(game.cow_ids) == 100
    assert sum(c[0] != ABSENT for c in game.cow_pos[0].tolist()) == 96  # four stacked, hidden
    assert game.corrals[0] is not None and (game.corrals[0].x0, game.corrals[0].y1) == (0, 69)


@pytest.mark.slow
def test_our_recordings_of_that_game_agree_with_the_servers_trace() -> None:
    """s700-baseline-vs-random is br700-2 as our agents received it: every position our
    team's page shows at step N is the server's at step N."""
    _need_traces()
    team = load_game(need_shared() / "s700-baseline-vs-random")
    world = load_game(TRACES / "br700-2.jsonl.gz")
    assert team.frames == 700
    names = [a.name for a in world.agents]
    ours = [names.index(a.name) for a in team.agents if a.team == 0]
    assert len(ours) == 6
    assert (team.agent_pos[:, :6] == world.agent_pos[:700, ours]).all()
    cow_of = {c: i for i, c in enumerate(world.cow_ids)}
    for t in (0, 100, 350, 699):
        for i, cow in enumerate(team.cow_ids):
            if team.cow_pos[t, i, 0] != ABSENT:
                assert (team.cow_pos[t, i] == world.cow_pos[t, cow_of[cow]]).all()
    assert (team.scores[:, 0] == world.scores[:700, 0]).all()


def test_raw_streams_and_their_simulations(transcripts: Path) -> None:
    game = load_game(transcripts / "map70-200steps" / "participant1.conn1.recv")
    assert game.kind is SourceKind.RAW_STREAM and game.frames == 200
    expected = [
        json.loads(line)
        for line in (transcripts / "expected" / "map70-200steps--participant1.conn1.recv.jsonl")
        .read_text()
        .splitlines()
    ]
    steps = [e for e in expected if e.get("type") == "request-action"]
    assert [tuple(game.agent_pos[e["step"], 0].tolist()) for e in steps] == [
        (e["posx"], e["posy"]) for e in steps
    ]
    assert [int(game.scores[e["step"], 0]) for e in steps] == [e["score"] for e in steps]
    two = transcripts / "twosim70" / "participant1.conn1.recv"
    first, second = load_game(two), load_game(two, sim=2)
    assert first.simulations == second.simulations == 2
    assert first.frames == second.frames == 8 and "simulation 0" in first.title
    with pytest.raises(RecordingError, match="2 simulation"):
        load_game(two, sim=3)
    # reconnects: all three connections of probe70 make one game
    probe = load_game(transcripts / "probe70" / "participant1.conn1.recv")
    assert probe.frames > 50


def test_the_page_is_one_self_contained_file(recorded: RecordedGame) -> None:
    page = render_page(load_game(recorded.sessions))
    assert page.startswith("<!DOCTYPE html>")
    for outside in ("src=", "href=", "http://", "https://", "@import", "url("):
        assert outside not in page, outside
    assert "default-src 'none'" in page  # the browser is told to fetch nothing
    assert "<!--HERDVIEW" not in page
    data = page.split('id="game-data">', 1)[1].split("</script>", 1)[0]
    assert json.loads(data)["frames"] == 80


def test_a_title_cannot_break_out_of_the_page(recorded: RecordedGame) -> None:
    game = load_game(recorded.world_log)
    game.title = "</script><script>alert(1)</script> <!-- &"
    page = render_page(game)
    assert page.count("<script>") == 1  # the page's own
    assert "&lt;/script&gt;" in page


def test_view_command_writes_the_page_and_says_its_size(
    recorded: RecordedGame, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "sub" / "g.html"
    assert main(["view", str(recorded.world_log), "-o", str(out), "--png", "0,40,-1"]) == 0
    text = capsys.readouterr().out
    assert f"wrote {out} ({out.stat().st_size / 1024:.1f} KiB)" in text
    assert "fake_massim world log, 81 steps" in text
    for step in (0, 40, 80):
        png = tmp_path / "sub" / f"g.step{step}.png"
        assert png.read_bytes().startswith(b"\x89PNG") and f"wrote {png}" in text


# (gzip without a timestamp: the ids must be the same in every pytest-xdist worker)
@pytest.mark.parametrize(
    ("content", "words"),
    [
        (b"", "empty file"),
        (b"hello\n", "not a recording herdteam view knows"),
        (b'{"format": "fake_massim.worldlog", "version": 1}\n', "world log"),
        (b'{"format": "fake_massim.worldlog", "version": 1, "name": "x"', "empty world log"),
        (b'{"step": 0, "grid": [5, 5], "teams": [], "agents": [], "cows": 3}\n', "missing key"),
        (b'{"format": "herdteam-session", "version": 1, "account": "a"}\n', "no simulation"),
        (b"<?xml version='1.0'?><message type='bye'/>\x00", "no simulation"),
        (gzip.compress(b"\x00" * 100, mtime=0), "not a recording"),
        (b"\x1f\x8b garbage", "gzip"),
        (gzip.compress(b'{"format": "fake_massim.worldlog", "version": 1}\n', mtime=0), "gunzip"),
    ],
)
def test_bad_input_is_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], content: bytes, words: str
) -> None:
    path = tmp_path / "bad.jsonl"
    path.write_bytes(content)
    assert main(["view", str(path), "-o", str(tmp_path / "x.html")]) == 1
    err = capsys.readouterr().err
    assert err.startswith("herdteam: error: ") and err.count("\n") == 1, err
    assert words in err and "Traceback" not in err
    assert not (tmp_path / "x.html").exists()


def test_bad_paths_and_options_are_one_line(
    recorded: RecordedGame, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    cases = [
        (["view", str(tmp_path / "missing")], "no such file"),
        (["view", str(tmp_path)], "no *.session.jsonl"),
        (["view", str(recorded.world_log), "--png", "5,x"], "--png"),
        (["view", str(recorded.world_log), "--png", "81"], "steps 0..80"),
        (["view", str(recorded.world_log), "--sim", "2"], "one simulation"),
        (["view", str(recorded.sessions), "--sim", "2"], "1 simulation"),
        (
            ["view", str(recorded.world_log), "-o", str(recorded.world_log / "x.html")],
            "cannot write",
        ),
    ]
    for argv, words in cases:
        assert main(argv) == 1, argv
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and words in err, (argv, err)


def test_detect_tells_the_kinds_apart(recorded: RecordedGame, transcripts: Path) -> None:
    assert detect(recorded.world_log) is SourceKind.WORLD_LOG
    assert detect(recorded.sessions) is SourceKind.TEAM_SESSIONS
    assert detect(next(recorded.sessions.iterdir())) is SourceKind.TEAM_SESSIONS
    assert detect(transcripts / "fog70" / "participant1.conn1.recv") is SourceKind.RAW_STREAM
    if TRACES.is_dir():
        assert detect(TRACES / "lr700-1.jsonl.gz") is SourceKind.WORLD_TRACE


def test_match_view_writes_the_page_of_the_game_played(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    page = tmp_path / "match.html"
    argv = ["match", "--steps", "12", "--policy", "random", "--opponent", "random"]
    runs = tmp_path / "runs"
    assert main([*argv, "--record-dir", str(runs), "--json", "--view", str(page)]) == 0
    captured = capsys.readouterr()
    result = json.loads(captured.out)  # --json: stdout stays one JSON object
    assert f"wrote {page}" in captured.err and "13 steps" in captured.err
    data = json.loads(page.read_text().split('id="game-data">', 1)[1].split("</script>", 1)[0])
    assert data["frames"] == result["steps"] + 1 == 13
    final = data["scores"][-1]
    assert final[1:] == [result["score"]["ours"], result["score"]["theirs"]]
    # the team's own recordings of that match (the runtime's recorder) show our agents
    # where the server's world log has them
    (folder,) = [p for p in runs.iterdir() if p.name.endswith("-participant")]
    team = load_game(folder)
    assert team.frames == 12
    assert [a.name for a in team.agents[:6]] == [a["name"] for a in data["agents"][:6]]
    import base64

    entities = len(data["agents"]) + len(data["cows"])
    world = decode_positions(base64.b64decode(data["stream"]), 13, entities, data["width"])
    assert (team.agent_pos[:, :6] == world[:12, :6]).all()


def _mutations() -> st.SearchStrategy[tuple[str, int, int, bytes]]:
    kinds = st.sampled_from(["world", "session", "trace-like"])
    return st.tuples(kinds, st.integers(0, 10**6), st.integers(0, 40), st.binary(max_size=8))


@settings(
    max_examples=120,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
@pytest.mark.slow
@given(_mutations())
def test_damaged_recordings_never_crash_the_viewer(
    recorded: RecordedGame,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    case: tuple[str, int, int, bytes],
) -> None:
    """Cut, overwrite or splice any input: `herdteam view` succeeds or says one line."""
    kind, where, cut, junk = case
    if kind == "world":
        data = recorded.world_log.read_bytes()
    elif kind == "session":
        data = (recorded.sessions / f"{recorded.accounts[0]}.session.jsonl").read_bytes()
    elif (TRACES / "br700-1.jsonl.gz").exists():  # three lines of a real trace
        data = b"\n".join(
            gzip.decompress((TRACES / "br700-1.jsonl.gz").read_bytes()).split(b"\n")[:3]
        )
    else:
        first = json.loads(recorded.world_log.read_text().splitlines()[1])
        data = json.dumps({"step": 0, "grid": [24, 20], "teams": ["a", "b"], **first}).encode()
    at = where % max(1, len(data))
    damaged = data[:at] + junk + data[at + cut :]
    path = tmp_path / "damaged.jsonl"
    path.write_bytes(damaged)
    code = main(["view", str(path), "-o", str(tmp_path / "d.html")])
    err = capsys.readouterr().err
    assert code in (0, 1)
    if code == 1:
        assert err.startswith("herdteam: error: ") and err.count("\n") == 1, err


@pytest.mark.parametrize(
    ("change", "words"),
    [
        ({"played": 10**9}, "out of range"),
        ({"played": -1}, "negative"),
        ({"agents": [[40000, 1]] * 6}, "unreadable"),
        ({"agents": [[30, 1]] * 6}, "off the 24x20 grid"),
    ],
)
def test_impossible_world_logs_are_refused(
    recorded: RecordedGame, tmp_path: Path, change: dict[str, object], words: str
) -> None:
    lines = recorded.world_log.read_text().splitlines()
    step = json.loads(lines[5])
    step.update(change)
    path = tmp_path / "w.jsonl"
    path.write_text("\n".join([*lines[:5], json.dumps(step), *lines[6:]]) + "\n")
    with pytest.raises(RecordingError, match=words):
        load_game(path)
    header = json.loads(lines[0])
    header["width"] = 10**6
    path.write_text("\n".join([json.dumps(header), *lines[1:]]) + "\n")
    with pytest.raises(RecordingError, match="impossible grid"):
        load_game(path)
