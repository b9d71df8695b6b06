"""One agent's TCP connection to a MASSIM server: the only herdteam code with sockets.

An :class:`AgentLink` is a pump: it connects, writes what its
:class:`~herdteam.teamcore.session.ClientSession` says to write, feeds it what it reads,
and hands the session's events (stamped with their arrival time) to its team through a
callback. It reconnects on its own (protocol section 3.1) when the connection drops, a
send fails, or the session says the server stopped reading us: back off, connect,
authenticate again with a fresh session, and carry on (the server re-sends the running
sim-start). Wrong credentials are final. It never pings (real servers disable ping).

Latency: TCP_NODELAY on connect and TCP_QUICKACK after every read (Linux). A real
server writes each message's 0x00 terminator in a separate segment; with delayed ACKs
the client would hold its ACK ~40 ms every step.
"""

from __future__ import annotations

import asyncio
import contextlib
import functools
import logging
import os
import socket
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from herdteam.errors import FrameTooLarge
from herdteam.policy import AgentNote
from herdteam.protocol.codec import decode_server_message, encode
from herdteam.protocol.framing import DEFAULT_MAX_FRAME
from herdteam.protocol.messages import Content, Direction, Perception, RequestAction
from herdteam.recording import SessionWriter, Way
from herdteam.teamcore.session import (
    Authenticated,
    AuthFailed,
    BadFrame,
    ByeReceived,
    ClientSession,
    Requested,
    SessionEvent,
)

log = logging.getLogger("herdteam.runtime")

_QUICKACK = getattr(socket, "TCP_QUICKACK", None)


@functools.cache
def warm_codec() -> None:
    """Build the codec's lazily made tables now, once per process.

    The first perception decoded builds the fast path's cell tables (about 60 ms); in a
    match that lands on step 0, after the perception's arrival, and would eat into the
    first step's gathering."""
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


# --- what a link says besides the session's events ------------------------------------


@dataclass(frozen=True, slots=True)
class LinkUp:
    """Connected (not yet authenticated); ``conn`` counts connections from 1."""

    conn: int


@dataclass(frozen=True, slots=True)
class LinkDown:
    """The connection is gone; the link will reconnect."""

    reason: str


@dataclass(frozen=True, slots=True)
class LinkWaiting:
    """Cannot connect (the server is not up yet?); retrying in ``retry_in`` seconds."""

    reason: str
    retry_in: float


@dataclass(frozen=True, slots=True)
class LinkClosed:
    """The link is done for good (bye, auth failure, given up, or stopped)."""

    reason: str


LinkEvent = SessionEvent | LinkUp | LinkDown | LinkWaiting | LinkClosed
OnEvent = Callable[[str, LinkEvent, float], None]  # agent, event, arrival (clock time)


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
        options: LinkOptions,
        on_event: OnEvent,
        recording: Path | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.username = username
        self.password = password
        self.options = options
        self.on_event = on_event
        self.clock = clock
        self.recorder = SessionWriter(recording, username) if recording else None
        self.session: ClientSession | None = None
        self.conn = 0  # connection number, 1 for the first
        self.reconnects = 0  # connections after the first successful one
        self._attempts = 0  # connection attempts after the first (the limit counts these)
        self.ever_authenticated = False
        self.bad_frames = 0
        self._writer: asyncio.StreamWriter | None = None
        self._stop = False
        self._finished = False
        self._pause: asyncio.Future[None] | None = None
        warm_codec()

    # --- the team's side ------------------------------------------------------------------

    def send_action(self, request_id: str, direction: Direction) -> bool:
        """Write an action; False if this connection cannot answer that request."""
        writer, session = self._writer, self.session
        if writer is None or session is None or writer.transport.is_closing():
            return False
        if not session.may_answer(request_id):
            return False  # asked on an older connection, or already answered
        data = session.send_action(request_id, direction)
        try:
            writer.write(data)
        except (ConnectionError, RuntimeError) as exc:
            log.info("%s: send failed (%s); reconnecting", self.username, exc)
            self._drop()
            return False
        self._record(Way.SENT, data[:-1])
        return True

    def annotate(self, step: int, note: AgentNote) -> None:
        """Record the policy's note on this agent's decision at ``step`` (an annotation
        line; nothing without a recording, or once the link is closed)."""
        if self.recorder is not None:
            self.recorder.annotation(
                step, note.behaviour, note.target, note.herd, role=note.role
            )

    def stop(self) -> None:
        """End the link now, whatever it is doing (connected, connecting, backing off)."""
        self._stop = True
        self._drop()
        if self._pause is not None and not self._pause.done():
            self._pause.set_result(None)

    # --- the connection loop -----------------------------------------------------------

    async def run(self) -> None:
        """Connect and serve until bye, a final failure or :meth:`stop`."""
        delay = self.options.backoff_initial
        last_ok = self.clock()
        reason = "stopped"
        try:
            while not self._stop and not self._finished:
                if self.conn >= 1:
                    if self._attempts >= self.options.max_reconnects:
                        reason = "too many reconnects"
                        return
                    if self.clock() - last_ok > self.options.give_up_after:
                        reason = "server unreachable"
                        return
                    await self._sleep(delay)
                    delay = min(self.options.backoff_max, delay * 2)
                    if self._stop:
                        return
                    self._attempts += 1
                    self.reconnects += self.ever_authenticated
                if await self._one_connection(delay):
                    delay = self.options.backoff_initial
                    last_ok = self.clock()
            reason = "finished" if self._finished else "stopped"
        finally:
            self._emit(LinkClosed(reason))
            if self.recorder is not None:
                self.recorder.close()
                self.recorder = None  # a late decision's note has nowhere to go

    async def _sleep(self, seconds: float) -> None:
        """A back-off pause that :meth:`stop` ends at once."""
        loop = asyncio.get_running_loop()
        self._pause = loop.create_future()
        handle = loop.call_later(seconds, _resolve, self._pause)
        try:
            await self._pause
        finally:
            handle.cancel()
            self._pause = None

    async def _one_connection(self, next_delay: float) -> bool:
        """One connection's life; returns whether it authenticated."""
        self.conn += 1
        host, port = self.options.host, self.options.port
        try:
            async with asyncio.timeout(self.options.connect_timeout):
                reader, writer = await asyncio.open_connection(host, port, limit=1 << 20)
        except (OSError, TimeoutError) as exc:
            errno = getattr(exc, "errno", None)
            why = os.strerror(errno).lower() if errno else "timed out"
            log.info("%s: cannot connect to %s:%d (%s)", self.username, host, port, why)
            self._emit(LinkWaiting(f"cannot connect to {host}:{port} ({why})", next_delay))
            return False
        if self._stop:
            writer.close()
            return False
        session = ClientSession(
            self.username,
            self.password,
            max_frame=self.options.max_frame,
            ignored_moves_limit=self.options.ignored_moves_limit,
        )
        self.session, self._writer = session, writer
        sock = writer.get_extra_info("socket")
        with contextlib.suppress(OSError, AttributeError):
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        if self.recorder is not None:
            self.recorder.event("connect", self.conn, f"{host}:{port}")
        self._emit(LinkUp(self.conn))
        authenticated = False
        why = "closed"
        try:
            hello = session.hello()
            writer.write(hello)
            self._record(Way.SENT, hello[:-1])
            authenticated, why = await self._read_loop(session, reader, sock)
        except (ConnectionError, OSError) as exc:
            why = f"connection lost ({exc})"
            log.info("%s: %s", self.username, why)
        finally:
            session.close()
            self._writer = None
            writer.close()
            with contextlib.suppress(Exception):
                await writer.wait_closed()
            if self.recorder is not None:
                self.recorder.event("disconnect", self.conn)
            if not self._stop and not self._finished:
                self._emit(LinkDown(why))
        return authenticated

    async def _read_loop(
        self, session: ClientSession, reader: asyncio.StreamReader, sock: object
    ) -> tuple[bool, str]:
        authenticated = False
        while self._writer is not None and not self._stop:
            chunk = await reader.read(1 << 16)
            # the arrival is when the bytes came, before decoding: budgets and the
            # measured overhead include our own decoding time
            arrived = self.clock()
            if _QUICKACK is not None:
                with contextlib.suppress(OSError, AttributeError):
                    sock.setsockopt(socket.IPPROTO_TCP, _QUICKACK, 1)  # type: ignore[attr-defined]
            if not chunk:
                dropped = self._writer is None or self._stop
                return authenticated, "dropped" if dropped else "the server closed the connection"
            for event in session.receive_data(chunk):
                if isinstance(event, Authenticated):
                    authenticated = self.ever_authenticated = True
                self._on_session_event(event, arrived)
            if self._finished:
                return authenticated, "finished"
        return authenticated, "dropped"

    def _on_session_event(self, event: SessionEvent, arrived: float) -> None:
        if not (isinstance(event, BadFrame) and isinstance(event.error, FrameTooLarge)):
            self._record(Way.RECV, event.data)
        if isinstance(event, BadFrame):
            self.bad_frames += 1
            log.warning("%s: frame ignored: %s", self.username, event.error)
        elif isinstance(event, AuthFailed | ByeReceived):
            self._finished = True
        elif isinstance(event, Requested) and event.server_ignores_us:
            log.warning("%s: the server seems to ignore our actions; reconnecting", self.username)
            self._emit(event, arrived)
            self._drop()
            return
        self._emit(event, arrived)

    def _emit(self, event: LinkEvent, arrived: float | None = None) -> None:
        self.on_event(self.username, event, self.clock() if arrived is None else arrived)

    def _drop(self) -> None:
        writer = self._writer
        self._writer = None
        if writer is not None:
            writer.close()

    def _record(self, way: Way, data: bytes) -> None:
        if self.recorder is not None:
            self.recorder.frame(way, self.conn, data)


def _resolve(future: asyncio.Future[None]) -> None:
    if not future.done():
        future.set_result(None)
