"""Recordings (write, crash, read, import) and the ``herdteam replay`` command."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from herdteam.cli import main
from herdteam.errors import RecordingError
from herdteam.protocol import codec
from herdteam.protocol.messages import Action, Bye, Direction
from herdteam.recording import Frame, SessionWriter, Way, import_raw, load_any, read_session
from herdteam.replay import summarise


def test_writer_and_reader_round_trip_with_binary_frames(tmp_path: Path) -> None:
    path = tmp_path / "s.session.jsonl"
    with SessionWriter(path, "participant1", {"team": "x"}) as w:
        w.event("connect", 1, "127.0.0.1:1")
        w.frame(Way.RECV, 1, codec.encode(Bye(5)), 10.0)
        w.frame(Way.SENT, 1, b"\xff\xfe not utf-8", 11.0)
    s = read_session(path)
    assert s.account == "participant1" and not s.truncated
    frames = list(s.frames())
    assert [f.data for f in frames] == [codec.encode(Bye(5)), b"\xff\xfe not utf-8"]
    assert frames[0] == Frame(Way.RECV, 1, codec.encode(Bye(5)), 10.0)


def test_a_partial_last_line_is_tolerated_and_reported(tmp_path: Path) -> None:
    path = tmp_path / "s.session.jsonl"
    with SessionWriter(path, "a") as w:
        w.frame(Way.RECV, 1, codec.encode(Bye(1)))
    with path.open("a") as fh:
        fh.write('{"t": 1, "dir": "recv", "conn": 1, "xml": "<mess')  # crash mid-write
    s = read_session(path)
    assert len(list(s.frames())) == 1
    assert "incomplete" in s.truncated


def test_appending_to_an_existing_recording_keeps_one_header(tmp_path: Path) -> None:
    path = tmp_path / "s.session.jsonl"
    for n in (1, 2):
        with SessionWriter(path, "a") as w:
            w.frame(Way.SENT, n, codec.encode(Action(str(n), Direction.EAST)))
    s = read_session(path)
    assert s.connections == [1, 2]


@pytest.mark.parametrize(
    ("content", "words"),
    [
        (b"", "empty"),
        (b"{not json\n", "not a JSON line"),
        (b'{"format": "other"}\n', "header"),
        (b'{"format": "herdteam-session", "version": 99}\n', "version"),
        (b'{"format": "herdteam-session", "version": 1}\n{"dir": "up", "xml": ""}\n', "dir"),
        (b'{"format": "herdteam-session", "version": 1}\n{"dir": "recv"}\n', "xml"),
    ],
)
def test_bad_recordings_give_clear_errors(tmp_path: Path, content: bytes, words: str) -> None:
    path = tmp_path / "bad.session.jsonl"
    path.write_bytes(content)
    with pytest.raises(RecordingError) as info:
        read_session(path)
    assert words in str(info.value)


def test_import_pairs_actions_with_their_requests(transcripts: Path) -> None:
    s = import_raw(transcripts / "map70-200steps" / "participant1.conn1.recv")
    summary = summarise(s)
    assert summary.steps == 200
    assert all(line.action is not None for line in summary.step_lines)
    sent = (transcripts / "map70-200steps" / "participant1.conn1.sent").read_bytes()
    first_action = codec.decode_agent_message(sent.split(b"\x00")[1])
    assert isinstance(first_action, Action)
    assert summary.step_lines[0].action == first_action.direction.value
    assert summary.final_score == 0 and summary.sims[0].result == "lose"


def _replay_json(path: Path, capsys: pytest.CaptureFixture[str], *extra: str) -> dict:
    code = main(["replay", str(path), "--json", *extra])
    out = capsys.readouterr().out
    assert code == 0
    return json.loads(out)


def test_replay_map70_walks_200_steps(
    transcripts: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    got = _replay_json(transcripts / "map70-200steps" / "participant1.conn1.recv", capsys)
    assert (got["steps"], got["simulations"], got["errors"]) == (200, 1, 0)
    assert got["messages"] == 204 and got["final_score"] == 0


def test_replay_twosim_shows_two_simulations(
    transcripts: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    got = _replay_json(transcripts / "twosim70" / "botagent1.conn1.recv", capsys)
    assert got["simulations"] == 2 and got["steps"] == 16
    assert [s["sim_id"] for s in got["sims"]] == ["0", "10"]


def test_replay_probe_shows_reconnects_and_auth_failure(
    transcripts: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    probe = transcripts / "probe70"
    got = _replay_json(probe / "participant1.conn1.recv", capsys, "--all-connections")
    assert got["connections"] == 3
    assert got["auth_ok"] == 3
    assert got["simulations"] == 1  # the re-sent sim-start is the same simulation
    assert got["sent_errors"] >= 3  # the probe's garbage, unknown type and id-less action
    assert got["errors"] == 0
    failed = _replay_json(probe / "authfail-participant1.conn1.recv", capsys)
    assert failed["auth_failures"] == 1 and failed["steps"] == 0


def test_replay_text_output(transcripts: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["replay", str(transcripts / "fog70" / "participant1.conn1.recv")]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[-1].startswith("final: ") and "12 steps" in out[-1]
    assert any("unknown" in line and "-> " in line for line in out)


def test_replay_of_own_recording(tmp_path: Path, transcripts: Path) -> None:
    src = import_raw(transcripts / "twosim70" / "participant1.conn1.recv")
    path = tmp_path / "copy.session.jsonl"
    with SessionWriter(path, src.account) as w:
        for f in src.frames():
            w.frame(f.way, f.conn, f.data, f.time_ms)
    assert summarise(load_any(path)).steps == summarise(src).steps == 16


@pytest.mark.parametrize(
    ("make", "words"),
    [
        (lambda d: d / "missing.recv", "no such file"),
        (lambda d: d, "directory"),
        (
            lambda d: (
                (d / "junk.recv").write_bytes(b"\x01\x02garbage\x00more\x00") and d / "junk.recv"
            ),
            "no frame could be decoded",
        ),
        (
            lambda d: (
                (d / "half.recv").write_bytes(b'<?xml version="1.0"?><message type')
                and d / "half.recv"
            ),
            "no MASSIM frames",
        ),
    ],
)
def test_bad_files_exit_nonzero_without_traceback(tmp_path: Path, make, words: str) -> None:
    path = make(tmp_path)
    proc = subprocess.run(
        [sys.executable, "-m", "herdteam.cli", "replay", str(path)], capture_output=True, text=True
    )
    assert proc.returncode != 0
    assert "Traceback" not in proc.stderr
    assert words in proc.stderr


def test_truncated_stream_reports_and_fails(tmp_path: Path, transcripts: Path) -> None:
    raw = (transcripts / "fog70" / "participant1.conn1.recv").read_bytes()
    path = tmp_path / "cut.conn1.recv"
    path.write_bytes(raw[: len(raw) // 2])
    proc = subprocess.run(
        [sys.executable, "-m", "herdteam.cli", "replay", str(path), "--json"],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 1
    assert "truncated" in proc.stderr and "Traceback" not in proc.stderr
    assert json.loads(proc.stdout)["steps"] > 0


def test_replay_policy_diff_on_real_perceptions(
    transcripts: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = str(transcripts / "map70-200steps" / "participant1.conn1.recv")
    runs = []
    for _ in range(2):
        assert main(["replay", path, "--policy", "baseline", "--json", "--seed", "3"]) == 0
        runs.append(json.loads(capsys.readouterr().out))
    got = runs[0]
    assert got == runs[1]  # deterministic for a seed
    assert got["steps"] == got["compared"] == 200
    assert got["same"] + got["different"] == 200 and got["different"] == len(got["differences"])
    assert main(["replay", path, "--policy", "nope"]) == 1
    assert "unknown policy" in capsys.readouterr().err
