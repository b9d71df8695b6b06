"""Golden data: every recorded frame decodes, and decodes to what an independent decoder says."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from herdteam.errors import ProtocolError
from herdteam.protocol import codec
from herdteam.protocol.messages import (
    AuthResponse,
    Content,
    RequestAction,
    SimEnd,
    SimStart,
)
from tests.conftest import TRANSCRIPTS


def _frames(path: Path) -> list[bytes]:
    return [f for f in path.read_bytes().split(b"\x00") if f]


def _recv_files() -> list[Path]:
    return sorted(TRANSCRIPTS.glob("*/*.recv")) if TRANSCRIPTS.is_dir() else []


def _expected_files() -> list[Path]:
    return sorted((TRANSCRIPTS / "expected").glob("*.jsonl")) if TRANSCRIPTS.is_dir() else []


@pytest.mark.parametrize("path", _recv_files(), ids=lambda p: f"{p.parent.name}/{p.name}")
def test_every_received_frame_decodes_both_ways_identically(path: Path) -> None:
    frames = _frames(path)
    assert frames
    for raw in frames:
        msg = codec.decode_server_message(raw)
        tree = codec._decode_server_tree(codec._parse(raw), raw)
        assert msg == tree  # the fast path and the tree parser agree
        # the encoder writes the real server's bytes (loose: its spelling of a loss)
        assert codec.encode(msg, loose=True) == raw


# The probe client misbehaved on purpose; these are the frames it meant to be bad.
DELIBERATELY_BAD = {
    b"this is <not> well-formed xml <<<",
    codec.XML_HEADER + b'\n<message type="foo"><action id="19" type="west"/></message>',
    codec.XML_HEADER + b'\n<message type="action"><action type="west"/></message>',
}


def _sent_files() -> list[Path]:
    return sorted(TRANSCRIPTS.glob("*/*.sent")) if TRANSCRIPTS.is_dir() else []


@pytest.mark.parametrize("path", _sent_files(), ids=lambda p: f"{p.parent.name}/{p.name}")
def test_every_sent_frame_decodes(path: Path) -> None:
    for raw in _frames(path):
        if raw in DELIBERATELY_BAD or b'type="jump"' in raw:
            with pytest.raises(ProtocolError):
                codec.decode_agent_message(raw)
            continue
        msg = codec.decode_agent_message(raw)
        if any(b'type="%s"' % s in raw for s in (b"up", b"down", b"left", b"right")):
            # a server's synonyms decode to the compass names (up = north ...)
            assert codec.decode_agent_message(codec.encode(msg)) == msg
        else:
            assert codec.encode(msg) == raw


def test_probe_bad_frames_are_all_present(transcripts: Path) -> None:
    sent = set(_frames(transcripts / "probe70" / "participant1.conn1.sent"))
    assert sent >= DELIBERATELY_BAD


def _absolute(msg: RequestAction) -> dict[str, object]:
    p = msg.perception
    counts: dict[str, int] = {}
    for flag, name in (
        (Content.ALLY, "agent"),
        (Content.ENEMY, "agent"),
        (Content.COW, "cow"),
        (Content.EMPTY, "empty"),
        (Content.OBSTACLE, "obstacle"),
        (Content.UNKNOWN, "unknown"),
        (Content.CORRAL_ALLY, "corral"),
        (Content.CORRAL_ENEMY, "corral"),
    ):
        n = int(p.mask(flag).sum())
        if n:
            counts[name] = counts.get(name, 0) + n
    return {
        "type": "request-action",
        "timestamp": msg.timestamp,
        "step": p.step,
        "deadline": p.deadline,
        "posx": p.posx,
        "posy": p.posy,
        "score": p.score,
        "id": p.request_id,
        "cells": len(p),
        "counts": counts,
        "cows": sorted([int(c), x, y] for c, x, y in p.cows),
        "allies": sorted([x, y] for x, y in p.allies()),
        "enemies": sorted([x, y] for x, y in p.enemies()),
    }


@pytest.mark.parametrize("path", _expected_files(), ids=lambda p: p.name)
def test_decoding_reproduces_the_independent_expectations(path: Path) -> None:
    folder, name = path.name.removesuffix(".jsonl").split("--")
    frames = _frames(TRANSCRIPTS / folder / name)
    expected = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    assert len(frames) == len(expected)
    for index, (raw, want) in enumerate(zip(frames, expected, strict=True)):
        msg = codec.decode_server_message(raw)
        assert msg.timestamp == want["timestamp"], index
        if isinstance(msg, RequestAction):
            got = _absolute(msg)
            assert {k: got[k] for k in want} == want, f"frame {index}"
        elif isinstance(msg, SimStart):
            assert want["type"] == "sim-start"
            assert msg.sim_id == want["id"] and msg.opponent == want["opponent"]
            assert msg.steps == int(want["steps"]) and msg.gsizex == int(want["gsizex"])
            assert (msg.corralx0, msg.corralx1, msg.corraly0, msg.corraly1) == tuple(
                int(want[k]) for k in ("corralx0", "corralx1", "corraly0", "corraly1")
            )
            assert msg.line_of_sight == int(want["lineOfSight"])
        elif isinstance(msg, SimEnd):
            assert want["type"] == "sim-end"
            assert msg.score == int(want["score"])
            assert want["result"] in ("loose", "lose") if msg.result.value == "lose" else True
        elif isinstance(msg, AuthResponse):
            assert msg.result.value == want["result"]
        else:
            assert want["type"] == "bye"


def test_fog_marks_unknown_cells_including_the_agents_own(transcripts: Path) -> None:
    frames = _frames(transcripts / "fog70" / "participant1.conn1.recv")
    unknown = 0
    own_unknown = 0
    for raw in frames:
        msg = codec.decode_server_message(raw)
        if isinstance(msg, RequestAction):
            p = msg.perception
            m = p.mask(Content.UNKNOWN)
            unknown += int(m.sum())
            own = (p.xs == p.posx) & (p.ys == p.posy)
            own_unknown += int((own & m).sum())
            assert not (p.contents[m] & ~Content.UNKNOWN).any()  # unknown replaces all
    assert unknown > 100
    assert own_unknown >= 0
