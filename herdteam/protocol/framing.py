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

    A frame that grows past ``max_frame`` bytes without a terminator raises
    :class:`FrameTooLarge` once; the buffer then discards bytes up to the next
    terminator, so the stream can recover (a server usually drops such a peer anyway).
    Empty frames (two terminators in a row) are skipped.
    """

    def __init__(self, max_frame: int = DEFAULT_MAX_FRAME) -> None:
        if max_frame <= 0:
            raise ValueError("max_frame must be positive")
        self.max_frame = max_frame
        self._buf = bytearray()
        self._discarding = False
        self._backlog = b""
        self._ready: list[bytes] = []

    @property
    def pending(self) -> int:
        """Bytes received that do not form a complete frame yet."""
        return len(self._buf)

    def feed(self, chunk: bytes = b"") -> list[bytes]:
        """Add a chunk; return the frames it completed (terminators stripped).

        On :class:`FrameTooLarge` nothing else is lost: the bytes after the oversize
        part stay queued, and the next call (``feed()`` with no data is fine) goes on
        with them.
        """
        if self._backlog:
            chunk = self._backlog + chunk
            self._backlog = b""
        frames: list[bytes] = []
        start = 0
        while True:
            end = chunk.find(TERMINATOR, start)
            if end < 0:
                try:
                    self._append(chunk[start:])
                except FrameTooLarge:
                    self._ready = frames
                    raise
                return frames
            piece = chunk[start:end]
            start = end + 1
            if self._discarding:
                self._discarding = False
                self._buf.clear()
                continue
            if len(self._buf) + len(piece) > self.max_frame:
                head = bytes(self._buf[:256]) + piece[:256]
                self._buf.clear()
                self._backlog = chunk[start:]
                self._ready = frames
                raise FrameTooLarge(f"frame longer than the {self.max_frame}-byte limit", head)
            if self._buf:
                self._buf += piece
                piece = bytes(self._buf)
                self._buf.clear()
            if piece:
                frames.append(piece)

    def take_ready(self) -> list[bytes]:
        """Frames completed before a :class:`FrameTooLarge` cut a ``feed`` short."""
        ready, self._ready = self._ready, []
        return ready

    def _append(self, rest: bytes) -> None:
        if self._discarding or not rest:
            return
        if len(self._buf) + len(rest) > self.max_frame:
            head = bytes(self._buf[:256]) + rest[:256]
            self._buf.clear()
            self._discarding = True
            raise FrameTooLarge(f"frame longer than the {self.max_frame}-byte limit", head)
        self._buf += rest


def frame(payload: bytes) -> bytes:
    """The wire form of one message: the payload and its 0x00 terminator."""
    return payload + TERMINATOR
