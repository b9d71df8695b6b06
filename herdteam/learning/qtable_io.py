"""Saving and loading the team's Q-tables and visit counts (atomic, versioned).

File format (numpy ``.npz``, compressed): ``meta`` (a JSON string), ``q`` (float64,
agents x behaviours x states x actions) and ``m`` (int64, same shape). ``meta`` records
the format version, d, a, the grid side R the state space was built for, the grid size,
the behaviour names, the action frame, the number of agents and ``trained_steps`` (the
epsilon schedule's clock). Loading with other settings is a :class:`QTableFileError`
that names the mismatching field; so is a truncated or foreign file.

Writes go to a temporary file in the same directory, are fsynced, then renamed over the
target, so a crash never leaves a half-written table behind.
"""

from __future__ import annotations

import json
import zipfile
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from herdteam.errors import QTableFileError
from herdteam.files import atomic_write

FORMAT_VERSION = 1
ACTION_FRAME = "herd-relative-9"


@dataclass(frozen=True, slots=True)
class QTableMeta:
    version: int
    d: int
    a: int
    grid_side: int
    width: int
    height: int
    behaviours: tuple[str, ...]
    n_actions: int
    action_frame: str
    agents: int
    trained_steps: int

    def to_json(self) -> str:
        return json.dumps(asdict(self), sort_keys=True)

    @classmethod
    def from_json(cls, text: str) -> QTableMeta:
        try:
            raw = json.loads(text)
            raw["behaviours"] = tuple(raw["behaviours"])
            return cls(**raw)
        except (ValueError, TypeError, KeyError) as exc:
            raise QTableFileError(f"Q-table file metadata is unreadable: {exc}") from exc


@dataclass(frozen=True, slots=True, eq=False)
class QTableFile:
    meta: QTableMeta
    q: npt.NDArray[np.float64]
    m: npt.NDArray[np.int64]


def save(path: Path, data: QTableFile) -> None:
    """Atomically write ``data`` to ``path`` (parent directories are created)."""
    path = Path(path)
    if data.q.shape != data.m.shape:
        raise ValueError("q and m differ in shape")
    atomic_write(
        path,
        lambda fh: np.savez_compressed(fh, meta=np.array(data.meta.to_json()), q=data.q, m=data.m),
    )


def load(path: Path) -> QTableFile:
    """Read a file written by :func:`save` (no compatibility check: see :func:`check`)."""
    try:
        with np.load(Path(path), allow_pickle=False) as z:
            meta = QTableMeta.from_json(str(z["meta"]))
            q = np.asarray(z["q"], dtype=np.float64)
            m = np.asarray(z["m"], dtype=np.int64)
    except QTableFileError:
        raise
    except (OSError, ValueError, KeyError, zipfile.BadZipFile, EOFError) as exc:
        raise QTableFileError(f"cannot read Q-table file {path}: {exc}") from exc
    if meta.version != FORMAT_VERSION:
        raise QTableFileError(
            f"Q-table file {path}: format version {meta.version}, expected {FORMAT_VERSION}"
        )
    expect = (meta.agents, len(meta.behaviours), q.shape[2] if q.ndim == 4 else -1, meta.n_actions)
    if q.ndim != 4 or q.shape != m.shape or q.shape != expect:
        raise QTableFileError(f"Q-table file {path}: arrays of shape {q.shape} do not fit meta")
    if (m < 0).any():
        raise QTableFileError(f"Q-table file {path}: negative visit counts")
    if not np.isfinite(q).all():
        raise QTableFileError(f"Q-table file {path}: NaN or infinite Q-values")
    return QTableFile(meta, q, m)


def check(path: Path, got: QTableMeta, want: QTableMeta) -> None:
    """Raise a clear error if a loaded table does not fit the current settings."""
    fields: list[tuple[str, Any, Any]] = [
        ("d", got.d, want.d),
        ("a", got.a, want.a),
        ("grid_side", got.grid_side, want.grid_side),
        ("behaviours", got.behaviours, want.behaviours),
        ("n_actions", got.n_actions, want.n_actions),
        ("action_frame", got.action_frame, want.action_frame),
        ("agents", got.agents, want.agents),
    ]
    for name, a, b in fields:
        if a != b:
            raise QTableFileError(
                f"Q-table file {path} does not fit: {name} is {a!r} in the file "
                f"but {b!r} now (use another --qtables file or the same settings)"
            )
