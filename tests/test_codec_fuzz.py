"""Fuzzing: nothing but ProtocolError ever escapes, and the fast path is never wrong."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from herdteam.errors import ProtocolError
from herdteam.protocol import codec
from tests.conftest import TRANSCRIPTS

DECODERS = (codec.decode_server_message, codec.decode_agent_message, codec.decode_message)


def _decode_all_ways(raw: bytes) -> None:
    for decode in DECODERS:
        try:
            decode(raw)
        except ProtocolError as exc:
            assert exc.reason
            assert exc.raw == raw[: ProtocolError.RAW_KEEP]


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.binary(max_size=600))
def test_random_bytes_raise_only_protocol_errors(raw: bytes) -> None:
    _decode_all_ways(raw)


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.text(alphabet='<>/="?! abcmesgty-0123456789\n', max_size=300))
def test_xmlish_text_raises_only_protocol_errors(text: str) -> None:
    _decode_all_ways(text.encode())


def _sample_frames() -> list[bytes]:
    if not TRANSCRIPTS.is_dir():
        return []
    data = (TRANSCRIPTS / "fog70" / "participant1.conn1.recv").read_bytes()
    return [f for f in data.split(b"\x00") if f]


def _mutate(raw: bytes, rng: np.random.Generator) -> bytes:
    buf = bytearray(raw)
    for _ in range(int(rng.integers(1, 4))):
        op = int(rng.integers(0, 5))
        at = int(rng.integers(0, max(1, len(buf))))
        digits = [i for i in range(at, min(len(buf), at + 400)) if 48 <= buf[i] <= 57]
        if op == 4 and digits:  # keeps the canonical shape: exercises the fast path
            buf[digits[0]] = int(rng.integers(48, 58))
        elif op == 0 and buf:
            buf[at] = int(rng.integers(0, 256))
        elif op == 1 and buf:
            del buf[at : at + int(rng.integers(1, 20))]
        elif op == 2:
            buf[at:at] = bytes(rng.choice(list(b'<>/"= \nxcelly-19&;!'), size=3).tolist())
        else:
            del buf[at:]
    return bytes(buf)


@pytest.mark.parametrize("seed", range(4))
def test_mutated_real_messages(seed: int) -> None:
    frames = _sample_frames()
    if not frames:
        pytest.skip(f"reference transcripts not found at {TRANSCRIPTS}")
    rng = np.random.default_rng(seed)
    accepted_fast = 0
    for i in range(600):
        raw = _mutate(frames[i % len(frames)], rng)
        _decode_all_ways(raw)
        try:
            fast = codec._fast_request_action(raw)
        except ProtocolError:
            continue
        if fast is not None:
            accepted_fast += 1
            # soundness: whatever the fast path accepts, the full parser reads the same
            assert codec._decode_server_tree(codec._parse(raw), raw) == fast
    assert accepted_fast > 0  # the check above really ran


def test_non_bytes_input_is_a_protocol_error() -> None:
    with pytest.raises(ProtocolError):
        codec.decode_server_message("<message/>")  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("raw", "words"),
    [
        (b"", "empty"),
        (b"<msg/>", "root element"),
        (b'<message type="sim-start" timestamp="1"/>', "simulation"),
        (b'<message type="teleport" timestamp="1"/>', "unknown server message type"),
        (b'<message timestamp="1"><bye/></message>', "no type"),
        (b'<message type="bye" timestamp="soon"/>', "not an integer"),
        (b'<message type="bye" timestamp="1_0"/>', "not an integer"),
        (
            b'<?xml version="1.0" encoding="ISO-8859-1"?><message type="bye" timestamp="1"/>',
            "UTF-8",
        ),
        (b'<message type="bye" timestamp="1">\xff\xfe</message>', "UTF-8"),
        (
            b'<message type="sim-end" timestamp="1"><sim-result score="1" result="meh"/></message>',
            "expected one of",
        ),
        (
            b'<message type="request-action" timestamp="1"><perception step="0" posx="1" posy="1"'
            b' score="0" deadline="2" id="1"><cell x="a" y="0"><empty/></cell></perception>'
            b"</message>",
            "not an integer",
        ),
    ],
)
def test_bad_input_has_a_readable_reason(raw: bytes, words: str) -> None:
    with pytest.raises(ProtocolError) as info:
        codec.decode_server_message(raw)
    assert words in info.value.reason
    assert info.value.raw == raw
