"""One agent's client session on one connection: a state machine in the style of h11.

:class:`ClientSession` turns received bytes into typed :data:`SessionEvent` objects and
the team's actions into bytes to write, and refuses what the protocol does not allow us
to send (:class:`~herdteam.errors.LocalProtocolError`: an action for a request we were
not asked or already answered, anything before authentication or after closing). It
owns the framing and the codec; the driver owns the socket, the clock and recording::

    CONNECTING --auth ok--> AUTHENTICATED --sim-start--> IN_SIMULATION --sim-end-->
    BETWEEN_SIMULATIONS --sim-start--> IN_SIMULATION ...   (bye, EOF, auth fail: CLOSED)

It also watches for a server that stopped reading us (real servers do that after one bad
frame): moves keep going out, the position never changes although the target cell was
seen empty. After ``ignored_moves_limit`` such steps in a row the request event says so
(``server_ignores_us``), and the driver reconnects.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

from herdteam.errors import FrameTooLarge, LocalProtocolError, ProtocolError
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
    SimEnd,
    SimStart,
)


class State(Enum):
    CONNECTING = "connecting"  # connected, credentials sent, no answer yet
    AUTHENTICATED = "authenticated"  # logged in, no simulation running
    IN_SIMULATION = "in simulation"
    BETWEEN_SIMULATIONS = "between simulations"
    CLOSED = "closed"


# --- events: what the server said, one per received frame (``data`` is that frame) ----


@dataclass(frozen=True, slots=True)
class Authenticated:
    data: bytes


@dataclass(frozen=True, slots=True)
class AuthFailed:
    data: bytes


@dataclass(frozen=True, slots=True)
class SimStarted:
    sim: SimStart
    data: bytes


@dataclass(frozen=True, slots=True)
class Requested:
    request: RequestAction
    data: bytes
    server_ignores_us: bool = False


@dataclass(frozen=True, slots=True)
class SimEnded:
    end: SimEnd
    data: bytes


@dataclass(frozen=True, slots=True)
class ByeReceived:
    data: bytes


@dataclass(frozen=True, slots=True)
class BadFrame:
    """A frame we could not decode, or one too large (``data``: its first bytes)."""

    error: ProtocolError
    data: bytes


@dataclass(frozen=True, slots=True)
class Ignored:
    """A well-formed message that makes no sense now (e.g. a request before login)."""

    reason: str
    data: bytes


SessionEvent = (
    Authenticated
    | AuthFailed
    | SimStarted
    | Requested
    | SimEnded
    | ByeReceived
    | BadFrame
    | Ignored
)


class ClientSession:
    """The protocol state of one connection of one account (sans-I/O)."""

    def __init__(
        self,
        username: str,
        password: str,
        *,
        max_frame: int = DEFAULT_MAX_FRAME,
        ignored_moves_limit: int = 12,
    ) -> None:
        self.username = username
        self.password = password
        self.state = State.CONNECTING
        self._frames = FrameBuffer(max_frame)
        self._open_request: str | None = None  # the request id we may still answer
        self._watch = _IgnoredMovesWatch(ignored_moves_limit)
        self._hello_sent = False

    # --- what we send --------------------------------------------------------------------

    def hello(self) -> bytes:
        """The bytes to write first on a new connection: the authentication request."""
        if self.state is not State.CONNECTING or self._hello_sent:
            raise LocalProtocolError(f"{self.username}: authentication already sent")
        self._hello_sent = True
        return frame(encode(AuthRequest(self.username, self.password)))

    def may_answer(self, request_id: str) -> bool:
        return self.state is not State.CLOSED and request_id == self._open_request

    def send_action(self, request_id: str, direction: Direction) -> bytes:
        """The bytes of our answer to request ``request_id``; one answer per request."""
        if self.state is State.CLOSED:
            raise LocalProtocolError(f"{self.username}: the session is closed")
        if self.state is State.CONNECTING:
            raise LocalProtocolError(f"{self.username}: not authenticated yet")
        if request_id != self._open_request:
            raise LocalProtocolError(
                f"{self.username}: no open request {request_id!r} (open: {self._open_request!r})"
            )
        self._open_request = None
        self._watch.sent(direction)
        return frame(encode(Action(request_id, direction)))

    def close(self) -> None:
        """We close the connection (or it is gone): nothing more may be sent."""
        self.state = State.CLOSED
        self._open_request = None

    # --- what we receive -----------------------------------------------------------------

    def receive_data(self, chunk: bytes) -> list[SessionEvent]:
        """Feed received bytes (b"" is EOF); the events of the frames they completed."""
        if not chunk:
            self.close()
            return []
        events: list[SessionEvent] = []
        for item in self._frames.feed(chunk):
            if isinstance(item, FrameTooLarge):
                events.append(BadFrame(item, item.raw))
            elif self.state is not State.CLOSED:
                events.append(self._on_frame(item))
        return events

    def _on_frame(self, data: bytes) -> SessionEvent:
        try:
            msg = decode_server_message(data)
        except ProtocolError as exc:
            return BadFrame(exc, data)
        if isinstance(msg, AuthResponse):
            if self.state is not State.CONNECTING:
                return Ignored("a second authentication response", data)
            if msg.result is AuthResult.OK:
                self.state = State.AUTHENTICATED
                return Authenticated(data)
            self.state = State.CLOSED
            return AuthFailed(data)
        if self.state is State.CONNECTING:
            return Ignored(f"{type(msg).__name__} before authentication", data)
        if isinstance(msg, RequestAction):
            self._open_request = msg.perception.request_id
            return Requested(msg, data, self._watch.perceived(msg))
        if isinstance(msg, SimStart):
            self.state = State.IN_SIMULATION
            self._open_request = None
            self._watch.reset()
            return SimStarted(msg, data)
        if isinstance(msg, SimEnd):
            self.state = State.BETWEEN_SIMULATIONS
            self._open_request = None
            return SimEnded(msg, data)
        if isinstance(msg, Bye):
            self.close()
            return ByeReceived(data)
        return Ignored(f"{type(msg).__name__} is not for us", data)


class _IgnoredMovesWatch:
    """Detects a server that reads nothing from us any more: we keep sending moves, the
    position never changes. With a 10% failure rate, ``limit`` genuinely failed moves in
    a row into cells seen free is ~1e-12."""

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
        if not _seen_free(p, (p.posx + move.dx, p.posy + move.dy)):
            return False  # blocked for a reason we can see: not evidence
        self._ignored += 1
        return self._ignored >= self.limit


def _seen_free(p: Perception, target: tuple[int, int]) -> bool:
    """The target cell was perceived and held nothing at all."""
    hit = (p.xs == target[0]) & (p.ys == target[1])
    if not hit.any():
        return False
    return bool((p.contents[hit] == Content.EMPTY).all())
