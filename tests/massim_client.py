"""A small scripted MASSIM client for server tests (asyncio streams + the codec)."""

from __future__ import annotations

import asyncio
import contextlib
from dataclasses import dataclass, field

from fake_massim.config import Account, Rect, TeamConfig, WorldConfig
from herdteam.protocol.codec import decode_server_message, encode
from herdteam.protocol.framing import FrameBuffer, frame
from herdteam.protocol.messages import Action, AuthRequest, Direction, ServerMessage

HOST = "127.0.0.1"


def small_config(
    *, steps: int = 10, team_size: int = 2, teams: int = 2, **kw: object
) -> WorldConfig:
    """A 20x20 world with corrals in opposite corners and a few cows."""
    team_list = []
    starts = [((5, 5), (6, 5), (7, 5)), ((14, 14), (13, 14), (12, 14))]
    for t, name in enumerate(("red", "blue")[:teams]):
        accs = tuple(Account(f"{name}{i + 1}", str(i + 1)) for i in range(team_size))
        team_list.append(TeamConfig(name, accs, starts[t][:team_size]))
    kw.setdefault("p_distort", 0.0)
    return WorldConfig(
        width=20,
        height=20,
        obstacles=((10, 10), (10, 11)),
        corrals=(Rect(0, 15, 4, 19), Rect(15, 0, 19, 4)),
        teams=tuple(team_list),
        cows=((8, 8), (9, 9), (11, 8)),
        steps=steps,
        step_timeout_ms=kw.pop("step_timeout_ms", 2000),  # type: ignore[arg-type]
        grace_ms=kw.pop("grace_ms", 200),  # type: ignore[arg-type]
        **kw,  # type: ignore[arg-type]
    )


@dataclass
class Client:
    username: str
    password: str
    port: int
    reader: asyncio.StreamReader | None = None
    writer: asyncio.StreamWriter | None = None
    buf: FrameBuffer = field(default_factory=FrameBuffer)
    raw: list[bytes] = field(default_factory=list)
    backlog: list[bytes] = field(default_factory=list)

    async def connect(self, auth: bool = True) -> None:
        self.reader, self.writer = await asyncio.open_connection(HOST, self.port)
        if auth:
            self.send_raw(encode(AuthRequest(self.username, self.password)))

    def send_raw(self, payload: bytes, terminate: bool = True) -> None:
        assert self.writer is not None
        self.writer.write(frame(payload) if terminate else payload)

    def act(self, request_id: str, direction: Direction = Direction.SKIP) -> None:
        self.send_raw(encode(Action(request_id, direction)))

    async def next_frame(self, timeout: float = 10.0) -> bytes | None:
        """The next raw frame, or None at EOF."""
        assert self.reader is not None
        while not self.backlog:
            try:
                chunk = await asyncio.wait_for(self.reader.read(65536), timeout)
            except (ConnectionResetError, BrokenPipeError):
                return None  # dropped by the server: same as EOF for these tests
            if not chunk:
                return None
            self.backlog.extend(f for f in self.buf.feed(chunk) if isinstance(f, bytes))
        data = self.backlog.pop(0)
        self.raw.append(data)
        return data

    async def next(self, timeout: float = 10.0) -> ServerMessage | None:
        data = await self.next_frame(timeout)
        return None if data is None else decode_server_message(data)

    async def close(self) -> None:
        if self.writer is not None:
            self.writer.close()
            with contextlib.suppress(ConnectionError, OSError):
                await self.writer.wait_closed()
