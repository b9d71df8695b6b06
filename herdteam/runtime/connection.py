"""One agent's TCP connection to a MASSIM server: the only herdteam code with sockets.

An :class:`AgentLink` connects, authenticates, reads frames, decodes them (sans-I/O
codec) and hands typed events to its team through a queue; the team calls
:meth:`AgentLink.send_action`. It reconnects on its own (protocol section 3.1) when the
connection drops, a send fails, or the server seems to have stopped listening to us:
back off, connect, authenticate again, and carry on (the server re-sends the running
sim-start). Wrong credentials are final: an :class:`AuthFailedEvent` and no retry.
It never pings, so it cannot depend on pong (real servers disable ping).

Latency: TCP_NODELAY on connect and TCP_QUICKACK after every read (Linux). A real
server writes each message's 0x00 terminator in a separate segment; with delayed ACKs
the client would hold its ACK ~40 ms every step.
"""

from __future__ import annotations

import asyncio
import contextlib
import functools
import logging
import socket
import time
from dataclasses import dataclass
from pathlib import Path

from herdteam.errors import FrameTooLarge, ProtocolError
from herdteam.protocol.codec import decode_server_message, encode
from herdteam.protocol.framing import DEFAULT_MAX_FRAME, FrameBuffer, frame
from herdteam.protocol.messages import (
    Action,
    AuthRequest,
    AuthResponse,
    AuthResult,
    Bye,
    Content,
    Direction,
    Perception,
    RequestAction,
    ServerMessage,
    SimEnd,
    SimStart,
)
from herdteam.recording import SessionWriter, Way

log = logging.getLogger("herdteam.runtime")

_QUICKACK = getattr(socket, "TCP_QUICKACK", None)


@functools.cache
def warm_codec() -> None:
    """Build the codec's lazily made tables now, once per process.

    The first perception decoded builds the fast path's cell tables (about 60 ms); in a
    match that lands on step 0, after the perception's arrival, and the gathering
    timeout then decides the step without the other agents (fallbacks for them)."""
    cell = Perception.build(
        step=0,
        request_id="1",
        deadline=0,
        posx=0,
        posy=0,
        score=0,
        xs=[0],
        ys=[0],
        contents=[int(Content.EMPTY)],
    )
    decode_server_message(encode(RequestAction(cell, 0)))


# --- events a link hands to its team ---------------------------------------------------


@dataclass(frozen=True, slots=True)
class SimStartEvent:
    agent: str
    sim: SimStart


@dataclass(frozen=True, slots=True)
class RequestEvent:
    agent: str
    request: RequestAction
    arrived: float  # time.monotonic() at arrival: budgets are measured locally


@dataclass(frozen=True, slots=True)
class SimEndEvent:
    agent: str
    end: SimEnd


@dataclass(frozen=True, slots=True)
class ByeEvent:
    agent: str


@dataclass(frozen=True, slots=True)
class AuthFailedEvent:
    agent: str


@dataclass(frozen=True, slots=True)
class LinkClosedEvent:
    """The link gave up for good (bye, auth failure, or stopped)."""

    agent: str
    reason: str


LinkEvent = (
    SimStartEvent | RequestEvent | SimEndEvent | ByeEvent | AuthFailedEvent | LinkClosedEvent
)


@dataclass(frozen=True, slots=True)
class LinkOptions:
    host: str = "127.0.0.1"
    port: int = 12300
    connect_timeout: float = 5.0
    backoff_initial: float = 0.2
    backoff_max: float = 5.0
    max_reconnects: int = 1000  # per link, over the whole run
    give_up_after: float = 120.0  # seconds without a successful connection
    max_frame: int = DEFAULT_MAX_FRAME
    # the server "stopped listening" if our moves seem ignored for this many steps
    ignored_moves_limit: int = 12


class AgentLink:
    """A self-reconnecting connection for one account."""

    def __init__(
        self,
        username: str,
        password: str,
        events: asyncio.Queue[LinkEvent],
        options: LinkOptions,
        recording: Path | None = None,
    ) -> None:
        self.username = username
        self.password = password
        self.events = events
        self.options = options
        self.recorder = SessionWriter(recording, username) if recording else None
        self.conn = 0  # connection number, 1 for the first
        self.reconnects = 0
        self.ever_authenticated = False
        self.bad_frames = 0
        self._writer: asyncio.StreamWriter | None = None
        self._stop = False
        self._drop_now = False
        self._finished = False
        self._watch = _IgnoredMovesWatch(options.ignored_moves_limit)
        warm_codec()

    # --- the team's side ------------------------------------------------------------------

    def send_action(self, request_id: str, direction: Direction) -> bool:
        """Queue an action; False if there is no connection right now."""
        writer = self._writer
        if writer is None or writer.transport.is_closing():
            return False
        data = encode(Action(request_id, direction))
        try:
            writer.write(frame(data))
        except (ConnectionError, RuntimeError) as exc:
            log.info("%s: send failed (%s); reconnecting", self.username, exc)
            self._drop()
            return False
        self._record(Way.SENT, data)
        self._watch.sent(direction)
        return True

    def stop(self) -> None:
        self._stop = True
        self._drop()

    # --- the connection loop -----------------------------------------------------------

    async def run(self) -> None:
        """Connect and serve until bye, a final failure or :meth:`stop`."""
        delay = self.options.backoff_initial
        last_ok = time.monotonic()
        try:
            while not self._stop and not self._finished:
                if self.conn >= 1:
                    if self.reconnects >= self.options.max_reconnects:
                        await self._close_for_good("too many reconnects")
                        return
                    if time.monotonic() - last_ok > self.options.give_up_after:
                        await self._close_for_good("server unreachable")
                        return
                    await asyncio.sleep(delay)
                    delay = min(self.options.backoff_max, delay * 2)
                    self.reconnects += 1
                authenticated = await self._one_connection()
                if authenticated:
                    delay = self.options.backoff_initial
                    last_ok = time.monotonic()
        finally:
            if self.recorder is not None:
                self.recorder.close()

    async def _close_for_good(self, reason: str) -> None:
        self._finished = True
        await self.events.put(LinkClosedEvent(self.username, reason))

    async def _one_connection(self) -> bool:
        """One connection's life; returns whether it authenticated."""
        self.conn += 1
        try:
            reader, writer = await asyncio.wait_for(
                asyncio.open_connection(self.options.host, self.options.port, limit=1 << 20),
                self.options.connect_timeout,
            )
        except (OSError, TimeoutError) as exc:
            log.info(
                "%s: cannot connect to %s:%d (%s)",
                self.username,
                self.options.host,
                self.options.port,
                exc,
            )
            return False
        self._writer = writer
        self._drop_now = False
        self._watch.reset()
        sock = writer.get_extra_info("socket")
        with contextlib.suppress(OSError, AttributeError):
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        if self.recorder is not None:
            self.recorder.event("connect", self.conn, f"{self.options.host}:{self.options.port}")
        authenticated = False
        try:
            auth = encode(AuthRequest(self.username, self.password))
            writer.write(frame(auth))
            self._record(Way.SENT, auth)
            authenticated = await self._read_loop(reader, sock)
        except (ConnectionError, OSError) as exc:
            log.info("%s: connection lost (%s)", self.username, exc)
        finally:
            self._writer = None
            writer.close()
            with contextlib.suppress(Exception):
                await writer.wait_closed()
            if self.recorder is not None:
                self.recorder.event("disconnect", self.conn)
        return authenticated

    async def _read_loop(self, reader: asyncio.StreamReader, sock: object) -> bool:
        buf = FrameBuffer(self.options.max_frame)
        authenticated = False
        while not self._drop_now and not self._stop:
            chunk = await reader.read(1 << 16)
            # the arrival is when the bytes came, before decoding: budgets and the
            # runtime's measured overhead include our own decoding time
            arrived = time.monotonic()
            if _QUICKACK is not None:
                with contextlib.suppress(OSError, AttributeError):
                    sock.setsockopt(socket.IPPROTO_TCP, _QUICKACK, 1)  # type: ignore[attr-defined]
            if not chunk:
                if not self._finished:
                    log.info("%s: the server closed the connection", self.username)
                return authenticated
            try:
                frames = buf.feed(chunk)
            except FrameTooLarge as exc:
                frames = buf.take_ready()
                self.bad_frames += 1
                log.warning("%s: %s", self.username, exc)
            for data in frames:
                self._record(Way.RECV, data)
                outcome = await self._on_frame(data, arrived)
                if outcome == "authenticated":
                    authenticated = True
                    self.ever_authenticated = True
                elif outcome == "final":
                    return authenticated
        return authenticated

    async def _on_frame(self, data: bytes, arrived: float) -> str:
        try:
            msg: ServerMessage = decode_server_message(data)
        except ProtocolError as exc:
            self.bad_frames += 1
            log.warning("%s: undecodable frame ignored: %s", self.username, exc)
            return ""
        if isinstance(msg, AuthResponse):
            if msg.result is AuthResult.OK:
                return "authenticated"
            self._finished = True
            await self.events.put(AuthFailedEvent(self.username))
            return "final"
        if isinstance(msg, RequestAction):
            if self._watch.perceived(msg):
                log.warning(
                    "%s: the server seems to ignore our actions; reconnecting", self.username
                )
                self._drop()
            await self.events.put(RequestEvent(self.username, msg, arrived))
        elif isinstance(msg, SimStart):
            self._watch.reset()
            await self.events.put(SimStartEvent(self.username, msg))
        elif isinstance(msg, SimEnd):
            await self.events.put(SimEndEvent(self.username, msg))
        elif isinstance(msg, Bye):
            self._finished = True
            await self.events.put(ByeEvent(self.username))
            return "final"
        return ""

    def _drop(self) -> None:
        self._drop_now = True
        writer = self._writer
        if writer is not None:
            writer.close()

    def _record(self, way: Way, data: bytes) -> None:
        if self.recorder is not None:
            self.recorder.frame(way, self.conn, data)


class _IgnoredMovesWatch:
    """Detects a server that reads nothing from us any more (real servers do that after a
    bad frame): we keep sending moves, the position never changes. With a 10% failure
    rate, ``limit`` genuinely failed moves in a row into cells seen free is ~1e-12."""

    def __init__(self, limit: int) -> None:
        self.limit = limit
        self.reset()

    def reset(self) -> None:
        self._last: RequestAction | None = None
        self._move: Direction | None = None
        self._ignored = 0

    def sent(self, direction: Direction) -> None:
        self._move = direction

    def perceived(self, msg: RequestAction) -> bool:
        last, move = self._last, self._move
        self._last, self._move = msg, None
        if last is None or move is None or move is Direction.SKIP or self.limit <= 0:
            return False
        p, q = last.perception, msg.perception
        if (q.posx, q.posy) != (p.posx, p.posy) or q.step != p.step + 1:
            self._ignored = 0
            return False
        target = (p.posx + move.dx, p.posy + move.dy)
        if not _seen_free(p, target):
            return False  # blocked for a reason we can see: not evidence
        self._ignored += 1
        return self._ignored >= self.limit


def _seen_free(p: Perception, target: tuple[int, int]) -> bool:
    """The target cell was perceived and held nothing at all."""
    hit = (p.xs == target[0]) & (p.ys == target[1])
    if not hit.any():
        return False
    return bool((p.contents[hit] == Content.EMPTY).all())
