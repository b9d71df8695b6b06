"""Tell which kind of recording a path is and turn it into a :class:`Game`.

- a folder: our team's ``<account>.session.jsonl[.gz]`` recordings (all of them);
- a file whose first line is a ``fake_massim.worldlog`` header: a world log;
- a file whose first line is a ``herdteam-session`` header: one agent's recording;
- a file whose first line is a world-trace line (``step``, ``grid``, ``agents``...);
- a file that starts with XML: a raw ``.recv`` stream (with its ``.sent`` beside it).

gzip is unpacked first. Anything else is a one-line :class:`RecordingError`.
"""

from __future__ import annotations

import gzip
import json
import zlib
from collections.abc import Callable
from pathlib import Path

from fake_massim.worldlog import FORMAT as WORLD_LOG_FORMAT
from herdteam.errors import RecordingError
from herdteam.recording import FORMAT as SESSION_FORMAT
from herdteam.recording import Session, head_of_file, import_raw, is_gzip, read_session
from herdteam.view.game import Game, SourceKind, check_game
from herdteam.view.sessions import game_from_sessions
from herdteam.view.worlds import game_from_world_log, game_from_world_trace, is_world_trace

SESSION_GLOBS = ("*.session.jsonl", "*.session.jsonl.gz")


def detect(path: Path) -> SourceKind:
    if path.is_dir():
        return SourceKind.TEAM_SESSIONS
    if not path.exists():
        raise RecordingError(f"{path}: no such file or folder")
    head = head_of_file(path)
    if not head.strip():
        raise RecordingError(f"{path}: empty file")
    stripped = head.lstrip()
    if stripped.startswith((b"<?xml", b"<message")):
        return SourceKind.RAW_STREAM
    if stripped.startswith(b"{"):
        first = _first_json(path)
        if isinstance(first, dict) and first.get("format") == WORLD_LOG_FORMAT:
            return SourceKind.WORLD_LOG
        if isinstance(first, dict) and first.get("format") == SESSION_FORMAT:
            return SourceKind.TEAM_SESSIONS
        if is_world_trace(first):
            return SourceKind.WORLD_TRACE
    raise RecordingError(
        f"{path}: not a recording herdteam view knows (a world log, a world trace, "
        "session recordings or a raw .recv stream)"
    )


FIRST_LINE_LIMIT = 4 << 20  # a world trace's first line (all obstacles and cows) is ~20 KB


def _first_json(path: Path) -> object:
    """The first line as JSON. A header cut off mid-line (a writer killed at once) is
    still told by its format name, so the reader can say what is wrong with it."""
    try:
        opener = gzip.open if is_gzip(path) else open
        with opener(path, "rb") as fh:
            line = fh.readline(FIRST_LINE_LIMIT)
    except (OSError, EOFError, zlib.error) as exc:
        raise RecordingError(f"{path}: cannot read ({exc})") from None
    try:
        return json.loads(line)
    except ValueError:
        pass
    text = line.decode("utf-8", "replace")
    for fmt in (WORLD_LOG_FORMAT, SESSION_FORMAT):
        if f'"format": "{fmt}"' in text or f'"format":"{fmt}"' in text:
            return {"format": fmt}
    return None


def load_game(path: Path, sim: int = 1) -> Game:
    path = Path(path)
    kind = detect(path)
    if kind is SourceKind.WORLD_LOG:
        if is_gzip(path):
            raise RecordingError(f"{path}: a gzip-compressed world log: unpack it first (gunzip)")
        if sim != 1:
            raise RecordingError(
                "--sim: a world log holds one simulation (the server writes .sim<N> files)"
            )
        game = _guard(path, lambda: game_from_world_log(path))
    elif kind is SourceKind.WORLD_TRACE:
        if sim != 1:
            raise RecordingError("--sim: a world trace holds one simulation")
        # fake_massim.traces lets some malformed first lines through as ValueError
        game = _guard(path, lambda: game_from_world_trace(path))
    elif kind is SourceKind.RAW_STREAM:
        session = import_raw(path, all_connections=True)
        game = game_from_sessions([session], sim, kind)
        _warn_truncated(game, [session])
    else:
        sessions = _team_sessions(path)
        game = game_from_sessions(sessions, sim, kind)
        _warn_truncated(game, sessions)
    check_game(game)
    return game


def _team_sessions(path: Path) -> list[Session]:
    if not path.is_dir():
        return [read_session(path)]
    files = sorted({p for g in SESSION_GLOBS for p in path.glob(g)})
    if not files:
        raise RecordingError(
            f"{path}: no *.session.jsonl or *.session.jsonl.gz recordings in the folder"
        )
    sessions = [read_session(p) for p in files]
    accounts = [s.account for s in sessions]
    if len(set(accounts)) != len(accounts):
        raise RecordingError(
            f"{path}: several recordings of one account ({sorted(accounts)}); give one file"
        )
    return sessions


def _warn_truncated(game: Game, sessions: list[Session]) -> None:
    for s in sessions:
        if s.truncated:
            game.warnings.append(f"{s.source}: truncated: {s.truncated}")
        if s.skipped:
            game.warnings.append(
                f"{s.source}: {s.skipped} annotation line(s) of a newer version skipped"
            )


def _guard(path: Path, read: Callable[[], Game]) -> Game:
    """Run a reader; what a broken file raises besides RecordingError becomes one line."""
    try:
        game = read()
    except RecordingError:
        raise
    except (OSError, ValueError, KeyError, TypeError, IndexError, OverflowError) as exc:
        raise RecordingError(f"{path}: unreadable ({type(exc).__name__}: {exc})") from None
    except (EOFError, zlib.error) as exc:  # a .gz file cut short or damaged inside
        raise RecordingError(f"{path}: truncated or damaged gzip file ({exc})") from None
    return game
