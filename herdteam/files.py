"""Writing files so that a reader (or a crash) sees the old content or the new, never half."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import IO

from herdteam.errors import ResultsError


def atomic_write(path: Path, data: bytes | str | Callable[[IO[bytes]], None]) -> None:
    """Write ``data`` (bytes, text as UTF-8, or a function writing to a binary file) to
    ``path`` through a temporary file beside it, flushed to disk, then renamed over it.
    Parent folders are created."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            if isinstance(data, str):
                fh.write(data.encode("utf-8"))
            elif isinstance(data, bytes):
                fh.write(data)
            else:
                data(fh)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def check_writable(path: Path, what: str, *, folder: bool = False) -> None:
    """Raise a one-line ResultsError now if ``path`` (a file, or with ``folder`` a folder
    to write files into) could not be written: a command that writes only at the end of
    long work checks first, so the work is not lost to a typo in a path.

    The check is a probe file made and removed in the folder that will hold ``path`` (or
    in its nearest existing ancestor, for folders still to be made); nothing else is
    created, and nothing existing is touched."""
    path = Path(path)
    try:
        if not folder and path.is_dir():
            raise ResultsError(f"cannot write {what} {path}: it is a folder")
        base = path if folder else path.parent
        while not base.exists():  # atomic_write and mkdir(parents=True) make the rest
            base = base.parent
        if not base.is_dir():
            raise ResultsError(f"cannot write {what} {path}: {base} is not a folder")
        _probe(base)
    except OSError as exc:
        raise ResultsError(f"cannot write {what} {path}: {exc.strerror or exc}") from None


def _probe(folder: Path) -> None:
    """Make and remove a file in ``folder`` (an OSError if it refuses one): a folder that
    exists may still refuse files (read-only, /proc)."""
    fd, probe = tempfile.mkstemp(prefix=".herdteam-probe-", dir=folder)
    os.close(fd)
    os.unlink(probe)


def make_out_folder(path: Path, flag: str = "--out") -> None:
    """Create the output folder ``path`` (and its parents) and make sure files can be
    written in it, before any long work; a ResultsError naming ``flag`` says why not."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise ResultsError(f"{flag} {path}: not a folder")
    try:
        path.mkdir(parents=True, exist_ok=True)
        _probe(path)
    except OSError as exc:
        raise ResultsError(f"{flag} {path}: cannot write there ({exc.strerror})") from None
