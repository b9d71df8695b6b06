from __future__ import annotations

from itertools import pairwise

from hypothesis import given
from hypothesis import strategies as st

from herdteam.errors import FrameTooLarge, ProtocolError
from herdteam.protocol.framing import FrameBuffer, frame


def test_several_frames_in_one_chunk_and_terminator_alone() -> None:
    buf = FrameBuffer()
    assert buf.feed(b"<a/>\x00<b/>\x00<c") == [b"<a/>", b"<b/>"]
    assert buf.pending == 2
    assert buf.feed(b"/>") == []
    assert buf.feed(b"\x00") == [b"<c/>"]
    assert buf.pending == 0


def test_empty_frames_are_skipped() -> None:
    assert FrameBuffer().feed(b"\x00\x00x\x00\x00") == [b"x"]


def test_oversize_frame_is_an_item_in_its_place_and_loses_nothing_around_it() -> None:
    buf = FrameBuffer(max_frame=8)
    out = buf.feed(b"ok\x00" + b"x" * 20 + b"\x00after\x00")
    assert out[0] == b"ok" and out[2] == b"after" and len(out) == 3
    error = out[1]
    assert isinstance(error, FrameTooLarge) and isinstance(error, ProtocolError)
    assert error.raw.startswith(b"xxxxxxxx")


def test_two_oversize_frames_in_one_chunk_are_two_items() -> None:
    stream = b"a\x00" + b"x" * 9 + b"\x00b\x00" + b"y" * 9 + b"\x00c\x00"
    out = FrameBuffer(max_frame=4).feed(stream)
    assert [o if isinstance(o, bytes) else "big" for o in out] == [b"a", "big", b"b", "big", b"c"]


def test_endless_frame_is_capped_then_skipped_to_next_terminator() -> None:
    buf = FrameBuffer(max_frame=16)
    assert buf.feed(b"y" * 10) == []
    out = buf.feed(b"y" * 10)
    assert len(out) == 1 and isinstance(out[0], FrameTooLarge)
    assert buf.pending == 0  # did not grow
    assert buf.feed(b"y" * 1000) == []  # still discarding, still not growing
    assert buf.pending == 0
    assert buf.feed(b"yy\x00good\x00") == [b"good"]


def test_frame_appends_terminator() -> None:
    assert frame(b"<x/>") == b"<x/>\x00"


frames_st = st.lists(
    st.binary(min_size=1, max_size=40).map(lambda b: b.replace(b"\x00", b"")), max_size=12
)


@given(frames_st, st.lists(st.integers(min_value=0, max_value=400), max_size=30))
def test_any_chunking_yields_the_same_frames(frames: list[bytes], cuts: list[int]) -> None:
    frames = [f for f in frames if f]
    stream = b"".join(frame(f) for f in frames)
    points = sorted({c % (len(stream) + 1) for c in cuts} | {0, len(stream)})
    buf = FrameBuffer()
    out: list[bytes] = []
    for a, b in pairwise(points):
        out.extend(buf.feed(stream[a:b]))
    assert out == frames
    assert buf.pending == 0
