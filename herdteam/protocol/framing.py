"""Zero-terminated framing of the MASSIM byte stream (sans-I/O).

Every message on the wire is a UTF-8 XML document followed by one 0x00 byte. A real
server writes the document and the terminator separately, so a reader sees arbitrary
cuts: several frames in one chunk, one frame over many chunks, a terminator alone.
:class:`FrameBuffer` hides all of that: feed it whatever ``recv`` returned and it hands
back the complete frames, in order.
"""

from __future__ import annotations

from herdteam.errors import FrameTooLarge

DEFAULT_MAX_FRAME = 1 << 20  # 1 MiB: a 289-cell perception is about 10 KiB
TERMINATOR = b"\x00"


class FrameBuffer:
    """Accumulates stream chunks and yields complete frames.

    A frame that grows past ``max_frame`` bytes without a terminator comes out, in its
    place in the stream, as a :class:`FrameTooLarge` item (holding its first bytes) instead
    of a frame; the buffer then discards bytes up to the next terminator, so the stream
    recovers and no frame before or after it is lost (as websockets returns protocol
    errors as events). Empty frames (two terminators in a row) are skipped.
    """

    def __init__(self, max_frame: int = DEFAULT_MAX_FRAME) -> None:
        if max_frame <= 0:
            raise ValueError("max_frame must be positive")
        self.max_frame = max_frame
        self._buf = bytearray()
        self._discarding = False

    @property
    def pending(self) -> int:
        """Bytes received that do not form a complete frame yet."""
        return len(self._buf)

    def feed(self, chunk: bytes) -> list[bytes | FrameTooLarge]:
        """Add a chunk; return what it completed, in order: frames (terminators
        stripped) and a :class:`FrameTooLarge` for each frame over the cap."""
        out: list[bytes | FrameTooLarge] = []
        start = 0
        while True:
            end = chunk.find(TERMINATOR, start)
            if end < 0:
                self._append(chunk[start:], out)
                return out
            piece = chunk[start:end]
            start = end + 1
            if self._discarding:
                self._discarding = False
                self._buf.clear()
                continue
            if len(self._buf) + len(piece) > self.max_frame:
                out.append(self._too_large(piece))
                continue
            if self._buf:
                self._buf += piece
                piece = bytes(self._buf)
                self._buf.clear()
            if piece:
                out.append(piece)

    def _append(self, rest: bytes, out: list[bytes | FrameTooLarge]) -> None:
        if self._discarding or not rest:
            return
        if len(self._buf) + len(rest) > self.max_frame:
            out.append(self._too_large(rest))
            self._discarding = True  # until the terminator of this frame
            return
        self._buf += rest

    def _too_large(self, piece: bytes) -> FrameTooLarge:
        head = bytes(self._buf[:256]) + piece[:256]
        self._buf.clear()
        return FrameTooLarge(f"frame longer than the {self.max_frame}-byte limit", head)


def frame(payload: bytes) -> bytes:
    """The wire form of one message: the payload and its 0x00 terminator."""
    return payload + TERMINATOR
