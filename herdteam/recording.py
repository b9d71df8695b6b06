"""Session recordings: the project's own on-disk format, and an importer for raw streams.

Format (``*.session.jsonl``): JSON lines, UTF-8, appended and flushed frame by frame
while a game runs, so a crash loses at most the line being written (the reader
tolerates a partial last line and says so). The first line is a header::

    {"format": "herdteam-session", "version": 1, "account": "participant1", ...}

then one object per frame or event::

    {"t": 1797131034066.0, "dir": "recv", "conn": 1, "xml": "<?xml ..."}
    {"t": ..., "dir": "sent", "conn": 1, "b64": "..."}    # a frame that is not UTF-8
    {"t": ..., "event": "connect", "conn": 2, "detail": "127.0.0.1:12300"}
    {"t": ..., "annotate": 1, "step": 12, "behaviour": "group_herding",
     "role": "herding", "target": [14, 60], "herd": ["3", "17"]}  # optional, see Annotation

``t`` is wall-clock epoch milliseconds (null when unknown, e.g. imported ``.sent``
frames). A recording may be gzip-compressed (``.session.jsonl.gz``); the reader
unpacks it. Raw recordings as in ``shared/transcripts`` (``<account>.conn<n>.recv``,
``.sent``, ``.recvchunks``) are imported into the same :class:`Session` shape.
"""

from __future__ import annotations

import base64
import json
import re
import time
import zlib
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from enum import Enum
from pathlib import Path
from typing import IO, Any

from herdteam.errors import HerdteamError, RecordingError
from herdteam.protocol.codec import decode_agent_message, decode_server_message
from herdteam.protocol.messages import Action, RequestAction

FORMAT = "herdteam-session"
VERSION = 1


class Way(Enum):
    """Direction of a recorded frame, seen from the agent."""

    RECV = "recv"
    SENT = "sent"


@dataclass(frozen=True, slots=True)
class Frame:
    way: Way
    conn: int
    data: bytes
    time_ms: float | None = None


@dataclass(frozen=True, slots=True)
class Event:
    kind: str
    conn: int
    detail: str = ""
    time_ms: float | None = None


Entry = Frame | Event

#: Version of the annotation line this code writes and reads.
ANNOTATION_VERSION = 1
#: The behaviour names an annotation uses: the paper's six (``Behaviour`` names, lower case).
BEHAVIOUR_NAMES: tuple[str, ...] = (
    "solo_herding",
    "group_herding",
    "solo_following",
    "group_following",
    "solo_transferring",
    "group_transferring",
)


@dataclass(frozen=True, slots=True)
class Annotation:
    """What one agent's policy was doing at one step; optional, for viewers.

    A line ``{"annotate": 1, "step": N, ...}`` in the agent's own recording. Every field
    but ``step`` may be missing: ``behaviour`` (one of :data:`BEHAVIOUR_NAMES`, or any
    other name a policy uses), ``role`` (its part in the team: ``herding``, ``walking``,
    ``exploring``, ``guarding``, ``scouting`` or another name), ``target`` (the cell it
    heads or drives the herd to, e.g. its corral entrance) and ``herd`` (ids of the cows
    it works on). It holds until the agent's next annotation. ``position`` is the number
    of entries read before it, which places it among the frames (and so in its
    simulation).
    """

    step: int
    behaviour: str | None = None
    target: tuple[int, int] | None = None
    herd: tuple[str, ...] = ()
    time_ms: float | None = None
    position: int = 0
    role: str | None = None


@dataclass(slots=True)
class Session:
    """A recorded (or imported) session of one account, in time order."""

    account: str
    entries: list[Entry] = field(default_factory=list)
    source: str = ""
    truncated: str = ""  # why the end of the file was unusable ("" if it was fine)
    annotations: list[Annotation] = field(default_factory=list)
    skipped: int = 0  # annotation lines of a newer version, left out

    def frames(self, way: Way | None = None) -> Iterator[Frame]:
        for e in self.entries:
            if isinstance(e, Frame) and (way is None or e.way is way):
                yield e

    @property
    def connections(self) -> list[int]:
        return sorted({e.conn for e in self.entries})


# --- writing -------------------------------------------------------------------------


class SessionWriter:
    """Appends frames and events to a recording file, flushing each line."""

    def __init__(self, path: Path, account: str, meta: dict[str, Any] | None = None) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fresh = not self.path.exists() or self.path.stat().st_size == 0
        self._fh: IO[str] | None = self.path.open("a", encoding="utf-8")
        if fresh:
            header = {"format": FORMAT, "version": VERSION, "account": account}
            header["created_ms"] = time.time() * 1000.0
            header.update(meta or {})
            self._write(header)

    def frame(self, way: Way, conn: int, data: bytes, time_ms: float | None = None) -> None:
        rec: dict[str, Any] = {"t": _now(time_ms), "dir": way.value, "conn": conn}
        try:
            rec["xml"] = data.decode("utf-8")
        except UnicodeDecodeError:
            rec["b64"] = base64.b64encode(data).decode("ascii")
        self._write(rec)

    def event(self, kind: str, conn: int, detail: str = "", time_ms: float | None = None) -> None:
        self._write({"t": _now(time_ms), "event": kind, "conn": conn, "detail": detail})

    def annotation(
        self,
        step: int,
        behaviour: str | None = None,
        target: tuple[int, int] | None = None,
        herd: Sequence[str] = (),
        time_ms: float | None = None,
        *,
        role: str | None = None,
    ) -> None:
        """Record what the policy was doing at ``step`` (see :class:`Annotation`)."""
        rec: dict[str, Any] = {"t": _now(time_ms), "annotate": ANNOTATION_VERSION, "step": step}
        if behaviour is not None:
            rec["behaviour"] = behaviour
        if role is not None:
            rec["role"] = role
        if target is not None:
            rec["target"] = [int(target[0]), int(target[1])]
        if herd:
            rec["herd"] = [str(c) for c in herd]
        self._write(rec)

    def _write(self, rec: dict[str, Any]) -> None:
        if self._fh is None:
            raise RecordingError(f"recording {self.path} is closed")
        self._fh.write(json.dumps(rec, ensure_ascii=False, separators=(",", ":")) + "\n")
        self._fh.flush()

    def close(self) -> None:
        if self._fh is not None:
            self._fh.close()
            self._fh = None

    def __enter__(self) -> SessionWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _now(time_ms: float | None) -> float:
    return time.time() * 1000.0 if time_ms is None else time_ms


# --- reading -------------------------------------------------------------------------


def read_session(path: Path) -> Session:
    """Read a ``.session.jsonl`` recording; RecordingError if it is not one."""
    path = Path(path)
    raw = read_bytes(path)
    lines = raw.split(b"\n")
    tail = lines.pop() if lines else b""
    session = Session(account="", source=str(path))
    if tail.strip():
        session.truncated = f"the last line ({len(tail)} bytes) is incomplete and was skipped"
    if not lines:
        raise RecordingError(f"{path}: empty file, not a herdteam session recording")
    header = _json_line(path, 1, lines[0])
    if not isinstance(header, dict) or header.get("format") != FORMAT:
        raise RecordingError(f"{path}: line 1 is not a herdteam-session header")
    if header.get("version") != VERSION:
        raise RecordingError(f"{path}: unsupported recording version {header.get('version')!r}")
    session.account = str(header.get("account", ""))
    for number, line in enumerate(lines[1:], start=2):
        if not line.strip():
            continue
        rec = _json_line(path, number, line)
        if isinstance(rec, dict) and "annotate" in rec:
            _annotation(session, f"{path}:{number}", rec)
        else:
            session.entries.append(_entry(path, number, rec))
    return session


def _annotation(session: Session, where: str, rec: dict[str, Any]) -> None:
    version = rec["annotate"]
    if not isinstance(version, int) or version < 1:
        raise RecordingError(f"{where}: 'annotate' must be a version number")
    if version > ANNOTATION_VERSION:
        session.skipped += 1  # a newer writer's line: tolerated, not understood
        return
    try:
        step = rec["step"]
        if isinstance(step, bool) or not isinstance(step, int):
            raise TypeError("'step' must be an integer")
        behaviour = rec.get("behaviour")
        role = rec.get("role")
        target = rec.get("target")
        herd = rec.get("herd", [])
        if not isinstance(herd, list):
            raise TypeError("'herd' must be a list of cow ids")
        t = rec.get("t")
        session.annotations.append(
            Annotation(
                step=step,
                behaviour=None if behaviour is None else str(behaviour),
                target=None if target is None else (int(target[0]), int(target[1])),
                herd=tuple(str(c) for c in herd),
                time_ms=float(t) if isinstance(t, int | float) else None,
                position=len(session.entries),
                role=None if role is None else str(role),
            )
        )
    except (KeyError, TypeError, ValueError, IndexError) as exc:
        raise RecordingError(f"{where}: bad annotation line ({exc})") from None


GZIP_MAGIC = b"\x1f\x8b"


def _gunzip(path: Path, data: bytes) -> bytes:
    """Unpack a gzip file (all members). A cut-off file gives what could be unpacked,
    so the reader then sees an incomplete last line and says so."""
    out: list[bytes] = []
    while data:
        unpacker = zlib.decompressobj(wbits=31)
        try:
            out.append(unpacker.decompress(data))
        except zlib.error as exc:
            raise RecordingError(f"{path}: not a readable gzip file ({exc})") from None
        if not unpacker.eof:
            break
        data = unpacker.unused_data
    return b"".join(out)


def read_bytes(path: Path) -> bytes:
    """The file's bytes, unpacked if it is gzip."""
    data = _read_raw(path)
    return _gunzip(path, data) if data.startswith(GZIP_MAGIC) else data


def is_gzip(path: Path) -> bool:
    try:
        with Path(path).open("rb") as fh:
            return fh.read(2) == GZIP_MAGIC
    except OSError as exc:
        raise RecordingError(f"{path}: cannot read ({exc.strerror})") from None


def head_of_file(path: Path, size: int = 4096) -> bytes:
    """About the first ``size`` bytes of a file, unpacked if it is gzip (to tell kinds apart)."""
    try:
        with Path(path).open("rb") as fh:
            head = fh.read(size)
    except OSError as exc:
        raise RecordingError(f"{path}: cannot read ({exc.strerror})") from None
    if not head.startswith(GZIP_MAGIC):
        return head
    try:
        return zlib.decompressobj(wbits=31).decompress(head)
    except zlib.error as exc:
        raise RecordingError(f"{path}: not a readable gzip file ({exc})") from None


def _read_raw(path: Path) -> bytes:
    try:
        return path.read_bytes()
    except FileNotFoundError:
        raise RecordingError(f"{path}: no such file") from None
    except IsADirectoryError:
        raise RecordingError(f"{path}: is a directory, expected a recording file") from None
    except OSError as exc:
        raise RecordingError(f"{path}: cannot read ({exc.strerror})") from None


def _json_line(path: Path, number: int, line: bytes) -> Any:
    try:
        return json.loads(line)
    except (ValueError, UnicodeDecodeError):
        raise RecordingError(f"{path}:{number}: not a JSON line") from None


def _entry(path: Path, number: int, rec: Any) -> Entry:
    where = f"{path}:{number}"
    if not isinstance(rec, dict):
        raise RecordingError(f"{where}: expected a JSON object")
    t = rec.get("t")
    time_ms = float(t) if isinstance(t, int | float) else None
    conn = rec.get("conn", 1)
    if not isinstance(conn, int):
        raise RecordingError(f"{where}: 'conn' must be an integer")
    if "event" in rec:
        return Event(str(rec["event"]), conn, str(rec.get("detail", "")), time_ms)
    try:
        way = Way(rec.get("dir"))
    except ValueError:
        raise RecordingError(f"{where}: 'dir' must be 'recv' or 'sent'") from None
    if isinstance(rec.get("xml"), str):
        data = rec["xml"].encode("utf-8")
    elif isinstance(rec.get("b64"), str):
        try:
            data = base64.b64decode(rec["b64"], validate=True)
        except ValueError:
            raise RecordingError(f"{where}: 'b64' is not valid base64") from None
    else:
        raise RecordingError(f"{where}: a frame needs 'xml' or 'b64'")
    return Frame(way, conn, data, time_ms)


# --- importing raw streams -----------------------------------------------------------

_CONN_NAME = re.compile(r"^(?P<account>.+?)\.conn(?P<n>\d+)\.recv$")


def import_raw(recv_path: Path, *, all_connections: bool = False) -> Session:
    """Import a raw ``.recv`` stream (and its ``.sent``/``.recvchunks`` siblings).

    With ``all_connections``, every ``<account>.conn<n>.recv`` beside it joins, in
    connection order, so reconnects show as connections 1, 2, 3...
    """
    recv_path = Path(recv_path)
    m = _CONN_NAME.match(recv_path.name)
    account = m.group("account") if m else recv_path.name.removesuffix(".recv")
    paths = [recv_path]
    if all_connections and m:
        siblings = recv_path.parent.glob(f"{account}.conn*.recv")
        numbered = [(int(p.name.split(".conn")[1].split(".")[0]), p) for p in siblings]
        paths = [p for _, p in sorted(numbered)]
    session = Session(account=account, source=str(recv_path))
    for path in paths:
        pm = _CONN_NAME.match(path.name)
        conn = int(pm.group("n")) if pm else 1
        if conn > 1:
            session.entries.append(Event("connect", conn, "reconnect"))
        _import_connection(session, path, conn)
    return session


def _split_stream(path: Path, session: Session) -> list[bytes]:
    data = read_bytes(path)
    parts = data.split(b"\x00")
    tail = parts.pop()
    if tail.strip():
        session.truncated = f"{path.name}: {len(tail)} bytes after the last 0x00 terminator"
    return [p for p in parts if p]


def _chunk_times(path: Path, count: int) -> list[float | None]:
    """Arrival time of each frame, from the ``.recvchunks`` log if there is one."""
    chunks = path.with_name(path.name + "chunks")
    times: list[float | None] = []
    if chunks.exists():
        for line in chunks.read_text(encoding="utf-8", errors="replace").splitlines():
            fields = line.split()
            if len(fields) != 3:
                continue
            try:
                stamp, length, ends = float(fields[0]), int(fields[1]), fields[2] == "1"
            except ValueError:
                continue
            if ends and length >= 0:
                times.append(stamp)
    times.extend([None] * (count - len(times)))
    return times[:count]


def _import_connection(session: Session, recv_path: Path, conn: int) -> None:
    received = _split_stream(recv_path, session)
    times = _chunk_times(recv_path, len(received))
    sent_path = recv_path.with_name(recv_path.name[: -len(".recv")] + ".sent")
    sent = _split_stream(sent_path, session) if sent_path.exists() else []
    # .sent has no timing: keep both streams' order and put each action right after
    # the request it answers (by id); other sent frames stay where the stream puts them.
    request_pos = _request_positions(received)
    cursor = 0
    merged: list[Entry] = []
    for data in sent:
        target = _answered_request(data, request_pos, cursor)
        while cursor < len(received) and cursor <= target:
            merged.append(Frame(Way.RECV, conn, received[cursor], times[cursor]))
            cursor += 1
        merged.append(Frame(Way.SENT, conn, data, None))
    merged.extend(
        Frame(Way.RECV, conn, received[i], times[i]) for i in range(cursor, len(received))
    )
    session.entries.extend(merged)


def _request_positions(received: list[bytes]) -> dict[str, int]:
    positions: dict[str, int] = {}
    for i, data in enumerate(received):
        if b"request-action" not in data[:200]:
            continue
        try:
            msg = decode_server_message(data)
        except HerdteamError:
            continue
        if isinstance(msg, RequestAction):
            positions.setdefault(msg.perception.request_id, i)
    return positions


def _answered_request(data: bytes, request_pos: dict[str, int], cursor: int) -> int:
    """Index of the request a sent frame answers, or cursor-1 to stay in place."""
    try:
        msg = decode_agent_message(data)
    except HerdteamError:
        return cursor - 1
    if isinstance(msg, Action):
        return request_pos.get(msg.request_id, cursor - 1)
    return cursor - 1


def load_any(path: Path, *, all_connections: bool = False) -> Session:
    """A recording (``.jsonl``) or a raw ``.recv`` stream, by its content."""
    path = Path(path)
    if path.is_dir():
        raise RecordingError(f"{path}: is a directory, expected a recording or a .recv file")
    if not path.exists():
        raise RecordingError(f"{path}: no such file")
    if head_of_file(path).lstrip().startswith(b"{"):
        return read_session(path)
    return import_raw(path, all_connections=all_connections)


def load_folder(folder: Path) -> list[Session]:
    """Every ``*.session.jsonl[.gz]`` of a run folder (one team's accounts), by file name."""
    folder = Path(folder)
    paths = sorted([*folder.glob("*.session.jsonl"), *folder.glob("*.session.jsonl.gz")])
    if not paths:
        raise RecordingError(f"{folder}: no *.session.jsonl[.gz] recordings in this folder")
    return [read_session(p) for p in paths]
