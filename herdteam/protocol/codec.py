"""Sans-I/O codec: frame bytes <-> typed messages (no sockets anywhere).

``decode_server_message`` / ``decode_agent_message`` take one frame (the bytes between
two 0x00 terminators) and return a frozen message from :mod:`.messages`, or raise
:class:`~herdteam.errors.ProtocolError` with the raw bytes and a readable reason; no
other exception escapes. ``encode`` renders any message the way a real MASSIM server
(or client) writes it, so the fake server's bytes look like the recordings.

Leniency, as real servers require: root attribute ``type`` or ``Type``; ``ID`` or ``id``
for cows; agent ``type`` or ``Type``; ``result="loose"`` means a loss; ``lineOfSight`` is
optional; ids are strings; cells may hold several children; off-grid cells are absent;
unknown elements and attributes are ignored and only the first of repeated elements
counts (the protocol's section 4.1).

Hardening: a frame must not carry a DTD (``<!DOCTYPE``/``<!ENTITY``), so there is
nothing to expand (billion laughs, quadratic blow-up) and nothing external to fetch;
the lxml parser is also set not to resolve entities nor touch the network.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from typing import Any, TypeVar

import numpy as np
from lxml import etree

from herdteam.errors import ProtocolError
from herdteam.protocol import cells as _cells
from herdteam.protocol.messages import (
    Action,
    AgentMessage,
    AuthRequest,
    AuthResponse,
    AuthResult,
    Bye,
    Content,
    Direction,
    Message,
    Perception,
    Ping,
    Pong,
    RequestAction,
    ServerMessage,
    SimEnd,
    SimResult,
    SimStart,
)

XML_HEADER = b'<?xml version="1.0" encoding="UTF-8"?>'
MAX_PAYLOAD = 100  # ping payload limit of the protocol (section 3.4.9)

_PARSER = etree.XMLParser(
    resolve_entities=False,
    no_network=True,
    load_dtd=False,
    dtd_validation=False,
    huge_tree=False,
    collect_ids=False,
    remove_comments=True,
    remove_pis=True,
)
_DECL = re.compile(rb"\A\s*<\?xml[^>]*?encoding=[\"']([A-Za-z0-9._-]+)[\"']")
_INT = re.compile(r"-?[0-9]{1,18}")

# Case-insensitive action names plus the synonyms a real server accepts.
_ACTION_NAMES: dict[str, Direction] = {d.value: d for d in Direction}
_ACTION_NAMES.update(
    {
        "up": Direction.NORTH,
        "down": Direction.SOUTH,
        "left": Direction.WEST,
        "right": Direction.EAST,
        "upright": Direction.NORTHEAST,
        "upleft": Direction.NORTHWEST,
        "downright": Direction.SOUTHEAST,
        "downleft": Direction.SOUTHWEST,
    }
)


def action_direction(name: str) -> Direction | None:
    """The move an action name means to a real server (case-insensitive, synonyms), or None."""
    return _ACTION_NAMES.get(name.strip().lower())


# --- parsing helpers -----------------------------------------------------------------


def _parse(frame: bytes) -> Any:
    """Parse one frame into its root element, hardened; raise ProtocolError."""
    if not isinstance(frame, bytes | bytearray | memoryview):
        raise ProtocolError(f"expected bytes, got {type(frame).__name__}")
    frame = bytes(frame)
    if not frame.strip():
        raise ProtocolError("empty frame", frame)
    if b"<!DOCTYPE" in frame or b"<!ENTITY" in frame:
        raise ProtocolError("DTDs and entity declarations are not allowed", frame)
    decl = _DECL.match(frame)
    if decl and decl.group(1).lower().replace(b"_", b"-") not in (b"utf-8", b"utf8"):
        enc = decl.group(1).decode("ascii", "replace")
        raise ProtocolError(f"declared encoding {enc!r}; the protocol requires UTF-8", frame)
    try:
        frame.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ProtocolError(f"not valid UTF-8 at byte {exc.start}", frame) from None
    try:
        root = etree.fromstring(frame, _PARSER)
    except etree.XMLSyntaxError as exc:
        raise ProtocolError(f"not well-formed XML: {exc.msg}", frame) from None
    except (ValueError, TypeError) as exc:  # lxml's own input checks
        raise ProtocolError(f"unparseable frame: {exc}", frame) from None
    if root is None:
        raise ProtocolError("no root element", frame)
    if root.tag != "message":
        raise ProtocolError(f"root element is <{root.tag}>, expected <message>", frame)
    return root


class _Fields:
    """Attribute access that turns every problem into a ProtocolError for this frame."""

    def __init__(self, frame: bytes) -> None:
        self.frame = frame

    def child(self, parent: Any, tag: str) -> Any:
        el = parent.find(tag)  # first occurrence wins (protocol section 4.1)
        if el is None:
            raise ProtocolError(f"<{parent.tag}> lacks a <{tag}> element", self.frame)
        return el

    def text(self, el: Any, *names: str) -> str:
        for name in names:
            value = el.get(name)
            if value is not None:
                return str(value)
        raise ProtocolError(f"<{el.tag}> lacks the attribute {names[0]!r}", self.frame)

    def integer(self, el: Any, name: str) -> int:
        value = self.text(el, name).strip()
        if not _INT.fullmatch(value):
            raise ProtocolError(f"<{el.tag} {name}={value!r}> is not an integer", self.frame)
        return int(value)

    def optional_int(self, el: Any, name: str) -> int | None:
        return None if el.get(name) is None else self.integer(el, name)

    def enum(self, el: Any, name: str, choices: dict[str, Any]) -> Any:
        value = self.text(el, name)
        try:
            return choices[value.strip().lower()]
        except KeyError:
            allowed = ", ".join(sorted(choices))
            raise ProtocolError(
                f"<{el.tag} {name}={value!r}>: expected one of {allowed}", self.frame
            ) from None


def _message_type(root: Any, frame: bytes) -> str:
    kind = root.get("type", root.get("Type"))
    if kind is None:
        raise ProtocolError("<message> has no type attribute", frame)
    return str(kind).strip().lower()


# --- server -> agent -----------------------------------------------------------------

_AUTH = {"ok": AuthResult.OK, "fail": AuthResult.FAIL}
_RESULTS = {"win": SimResult.WIN, "draw": SimResult.DRAW, "lose": SimResult.LOSE}
_RESULTS["loose"] = SimResult.LOSE  # a real server's spelling
_SIDES = {"ally": True, "enemy": False}


def _sim_start(root: Any, f: _Fields, ts: int) -> SimStart:
    sim = f.child(root, "simulation")
    return SimStart(
        sim_id=f.text(sim, "id"),
        opponent=f.text(sim, "opponent"),
        steps=f.integer(sim, "steps"),
        gsizex=f.integer(sim, "gsizex"),
        gsizey=f.integer(sim, "gsizey"),
        corralx0=f.integer(sim, "corralx0"),
        corralx1=f.integer(sim, "corralx1"),
        corraly0=f.integer(sim, "corraly0"),
        corraly1=f.integer(sim, "corraly1"),
        line_of_sight=f.optional_int(sim, "lineOfSight"),
        timestamp=ts,
    )


def _cell_flags(cell: Any, f: _Fields) -> tuple[int, str | None]:
    flags = 0
    cow_id: str | None = None
    for child in cell:
        tag = child.tag
        if not isinstance(tag, str):
            continue
        if tag == "empty":
            flags |= Content.EMPTY
        elif tag == "obstacle":
            flags |= Content.OBSTACLE
        elif tag == "unknown":
            flags |= Content.UNKNOWN
        elif tag == "cow":
            flags |= Content.COW
            if cow_id is None:
                cow_id = f.text(child, "ID", "id")
        elif tag == "agent":
            ally = f.enum(child, "type" if child.get("type") is not None else "Type", _SIDES)
            flags |= Content.ALLY if ally else Content.ENEMY
        elif tag == "corral":
            ally = f.enum(child, "type" if child.get("type") is not None else "Type", _SIDES)
            flags |= Content.CORRAL_ALLY if ally else Content.CORRAL_ENEMY
        # anything else (switch, fence, ...) belongs to later scenarios: ignored
    return flags, cow_id


def _tree_cells(perception: Any, f: _Fields) -> _cells.CellArrays:
    seen: set[tuple[int, int]] = set()
    xs: list[int] = []
    ys: list[int] = []
    flags_list: list[int] = []
    cows: list[tuple[int, str]] = []
    for cell in perception.iterchildren("cell"):
        rx, ry = f.integer(cell, "x"), f.integer(cell, "y")
        if not (-2000 < rx < 2000 and -2000 < ry < 2000):
            raise ProtocolError(f"cell offset ({rx}, {ry}) out of range", f.frame)
        if (rx, ry) in seen:
            continue  # first occurrence wins
        seen.add((rx, ry))
        flags, cow_id = _cell_flags(cell, f)
        if cow_id is not None:
            cows.append((len(xs), cow_id))
        xs.append(rx)
        ys.append(ry)
        flags_list.append(flags)
    return (
        np.array(xs, dtype=np.int64),
        np.array(ys, dtype=np.int64),
        np.array(flags_list, dtype=np.uint8),
        cows,
    )


def _perception_from(attrs: Any, cells: _cells.CellArrays, f: _Fields) -> Perception:
    posx, posy = f.integer(attrs, "posx"), f.integer(attrs, "posy")
    rxs, rys, flags, cow_refs = cells
    if not (-30000 < posx < 30000 and -30000 < posy < 30000):
        raise ProtocolError("agent position out of range", f.frame)
    xs = rxs + posx
    ys = rys + posy
    cows = tuple((cid, int(xs[i]), int(ys[i])) for i, cid in cow_refs)
    return Perception.build(
        step=f.integer(attrs, "step"),
        request_id=f.text(attrs, "id"),
        deadline=f.integer(attrs, "deadline"),
        posx=posx,
        posy=posy,
        score=f.integer(attrs, "score"),
        xs=xs,
        ys=ys,
        contents=flags,
        cows=cows,
    )


def _fast_request_action(frame: bytes) -> RequestAction | None:
    """The canonical-shape fast path (see :mod:`.cells`); None means "use the tree"."""
    start = frame.find(b"<cell ")
    if start < 0:
        return None
    end = frame.rfind(b"</cell>\n")
    if end < start:
        return None
    end += len(b"</cell>\n")
    head, tail = frame[:start], frame[end:]
    tag_start = head.rfind(b"<")
    if not head[tag_start:].startswith(b"<perception ") or head.count(b"<perception") != 1:
        return None
    if not tail.lstrip().startswith(b"</perception>"):
        return None
    decoded = _cells.fast_cells(frame[start:end])
    if decoded is None:
        return None
    try:
        root = _parse(head + tail)  # the envelope alone: small, fully checked
    except ProtocolError:
        return None  # let the tree parser report it, with the whole frame
    f = _Fields(frame)
    if _message_type(root, frame) != "request-action":
        return None
    perception = f.child(root, "perception")
    if len(perception):
        return None
    return RequestAction(_perception_from(perception, decoded, f), f.integer(root, "timestamp"))


def _request_action(root: Any, f: _Fields, ts: int) -> RequestAction:
    perception = f.child(root, "perception")
    return RequestAction(_perception_from(perception, _tree_cells(perception, f), f), ts)


def _decode_server_tree(root: Any, frame: bytes) -> ServerMessage:
    f = _Fields(frame)
    kind = _message_type(root, frame)
    ts = f.integer(root, "timestamp")
    if kind == "request-action":
        return _request_action(root, f, ts)
    if kind == "auth-response":
        return AuthResponse(f.enum(f.child(root, "authentication"), "result", _AUTH), ts)
    if kind == "sim-start":
        return _sim_start(root, f, ts)
    if kind == "sim-end":
        res = f.child(root, "sim-result")
        return SimEnd(f.integer(res, "score"), f.enum(res, "result", _RESULTS), ts)
    if kind == "bye":
        return Bye(ts)
    if kind == "pong":
        return Pong(f.text(f.child(root, "payload"), "value"), ts)
    raise ProtocolError(f"unknown server message type {kind!r}", frame)


def decode_server_message(frame: bytes) -> ServerMessage:
    """Decode one server-to-agent frame."""
    if isinstance(frame, bytes) and b'type="request-action"' in frame[:200]:
        fast = _guard(_fast_request_action, frame)
        if fast is not None:
            return fast
    return _guard(lambda fr: _decode_server_tree(_parse(fr), fr), frame)


# --- agent -> server -----------------------------------------------------------------


def _decode_agent_tree(root: Any, frame: bytes) -> AgentMessage:
    f = _Fields(frame)
    kind = _message_type(root, frame)
    if kind == "action":
        el = f.child(root, "action")
        name = f.text(el, "type")
        direction = action_direction(name)
        if direction is None:
            raise ProtocolError(f"unknown action {name!r}", frame)
        return Action(f.text(el, "id"), direction)
    if kind == "auth-request":
        el = f.child(root, "authentication")
        return AuthRequest(f.text(el, "username"), f.text(el, "password"))
    if kind == "ping":
        value = f.text(f.child(root, "payload"), "value")
        if len(value) > MAX_PAYLOAD:
            raise ProtocolError(f"ping payload longer than {MAX_PAYLOAD} characters", frame)
        return Ping(value)
    raise ProtocolError(f"unknown agent message type {kind!r}", frame)


def decode_agent_message(frame: bytes) -> AgentMessage:
    """Decode one agent-to-server frame (what a server reads)."""
    return _guard(lambda fr: _decode_agent_tree(_parse(fr), fr), frame)


def decode_message(frame: bytes) -> Message:
    """Decode a frame of either direction (for replays and tools)."""
    root = _guard(_parse, frame)
    kind = _guard(lambda fr: _message_type(root, fr), frame)
    if kind in ("action", "auth-request", "ping"):
        return decode_agent_message(frame)
    return decode_server_message(frame)


_T = TypeVar("_T")


def _guard(fn: Callable[[bytes], _T], frame: bytes) -> _T:
    """Run a decoding step; anything unexpected becomes a ProtocolError."""
    try:
        return fn(frame)
    except ProtocolError:
        raise
    except (ValueError, TypeError, KeyError, IndexError, OverflowError, AttributeError) as exc:
        raw = bytes(frame) if isinstance(frame, bytes | bytearray | memoryview) else b""
        raise ProtocolError(f"undecodable frame: {exc}", raw) from None


# --- encoding ------------------------------------------------------------------------


def _attrs(pairs: dict[str, object]) -> bytes:
    """Attributes sorted by name, as a real server writes them."""
    parts = []
    for key in sorted(pairs):
        value = _cells._escape_attr(str(pairs[key]))
        parts.append(f'{key}="{value}"')
    return " ".join(parts).encode("utf-8")


def _envelope(kind: str, timestamp: int | None, body: bytes, newline: bool = True) -> bytes:
    attrs: dict[str, object] = {"type": kind}
    if timestamp is not None:
        attrs["timestamp"] = timestamp
    if not body:
        return XML_HEADER + b"<message " + _attrs(attrs) + b"/>\n"
    sep = b"\n" if newline else b""
    end = b"\n" if newline else b""
    return XML_HEADER + b"<message " + _attrs(attrs) + b">" + sep + body + sep + b"</message>" + end


def _encode_perception(p: Perception) -> bytes:
    cow_ids: dict[int, str] = {}
    if p.cows:
        cow_at: dict[tuple[int, int], str] = {}
        for cow_id, x, y in p.cows:
            cow_at.setdefault((x, y), cow_id)  # the first listed cow of a cell
        xs, ys = p.xs.tolist(), p.ys.tolist()
        for i in np.flatnonzero(p.mask(Content.COW)).tolist():
            cid = cow_at.get((xs[i], ys[i]))
            if cid is not None:
                cow_ids[i] = cid
    rxs = p.xs.astype(np.int64) - p.posx
    rys = p.ys.astype(np.int64) - p.posy
    body = _cells.render_cells(rxs, rys, p.contents, cow_ids)
    # attributes in alphabetical order; only the id is a string that may need escaping
    head = b'<perception deadline="%d" id="%s" posx="%d" posy="%d" score="%d" step="%d">\n' % (
        p.deadline,
        _cells._escape_attr(p.request_id).encode("utf-8"),
        p.posx,
        p.posy,
        p.score,
        p.step,
    )
    return head + body + b"</perception>"


def _encode_server(msg: ServerMessage) -> bytes:
    if isinstance(msg, RequestAction):
        return _envelope("request-action", msg.timestamp, _encode_perception(msg.perception))
    if isinstance(msg, AuthResponse):
        body = b"<authentication " + _attrs({"result": msg.result.value}) + b"/>"
        return _envelope("auth-response", msg.timestamp, body, newline=False)
    if isinstance(msg, SimStart):
        sim: dict[str, object] = {
            "corralx0": msg.corralx0,
            "corralx1": msg.corralx1,
            "corraly0": msg.corraly0,
            "corraly1": msg.corraly1,
            "gsizex": msg.gsizex,
            "gsizey": msg.gsizey,
            "id": msg.sim_id,
            "opponent": msg.opponent,
            "steps": msg.steps,
        }
        if msg.line_of_sight is not None:
            sim["lineOfSight"] = msg.line_of_sight
        return _envelope("sim-start", msg.timestamp, b"<simulation " + _attrs(sim) + b"/>")
    if isinstance(msg, SimEnd):
        body = b"<sim-result " + _attrs({"result": msg.result.value, "score": msg.score}) + b"/>"
        return _envelope("sim-end", msg.timestamp, body)
    if isinstance(msg, Bye):
        return _envelope("bye", msg.timestamp, b"")
    return _envelope("pong", msg.timestamp, b"<payload " + _attrs({"value": msg.payload}) + b"/>")


def encode(msg: Message, *, loose: bool = False) -> bytes:
    """Render a message as one frame payload (without the 0x00 terminator).

    ``loose=True`` writes a lost simulation as ``result="loose"``, as the real server
    does (a compatibility switch of the fake server).
    """
    if isinstance(msg, AuthRequest):
        # a real client writes username before password (not alphabetical)
        user = _cells._escape_attr(msg.username).encode()
        pw = _cells._escape_attr(msg.password).encode()
        body = b'<authentication username="' + user + b'" password="' + pw + b'"'

        return XML_HEADER + b'\n<message type="auth-request">' + body + b"/></message>"
    if isinstance(msg, Action):
        body = b"<action " + _attrs({"id": msg.request_id, "type": msg.direction.value})
        return XML_HEADER + b'\n<message type="action">' + body + b"/></message>"
    if isinstance(msg, Ping):
        body = b"<payload " + _attrs({"value": msg.payload})
        return XML_HEADER + b'\n<message type="ping">' + body + b"/></message>"
    data = _encode_server(msg)
    if loose and isinstance(msg, SimEnd) and msg.result is SimResult.LOSE:
        data = data.replace(b'result="lose"', b'result="loose"', 1)
    return data
