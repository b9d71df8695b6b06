"""What the learning team knows between simulations: its Q-tables, per state space.

A :class:`Knowledge` holds one :class:`TableSet` (every agent's Q-tables and own-visit
counts) per *state space* the team has played in, the epsilon clock (the steps it learned
in) and a header: where the tables came from (``provenance``: the command, seeds, plan and
git commit of the training run) and the exploration rate to play them with in a contest.
A state space is a :class:`TableKey`: d, a, the grid side and the tables' layout. A 70x70
and a 100x100 map have different ones (Eq. 3's bin counts follow the grid side), so a
team trained on both carries two table sets and takes the one that fits each simulation.

File format (version 2; numpy ``.npz``, deflated, with fixed zip timestamps so the same
knowledge always gives the same bytes)::

    header                  JSON: version, trained_steps, contest_epsilon, provenance,
                            entries: [{key fields..., "distinct": k}, ...]
    e<i>.q                  the entry's k distinct per-agent Q-tables (k x B x S x A),
                            float64, or float32 for a shipped file (``precision``)
    e<i>.which              agents: which distinct table each agent holds (int16)
    e<i>.m_at, e<i>.m       the nonzero own-visit counts: flat indices and values

With transfer on, all six agents hold the same merged Q-table after every step, so a
file stores it once. Version-1 files (:mod:`herdteam.learning.qtable_io`) load as one
entry. Files are written through :func:`herdteam.files.atomic_write`.
"""

from __future__ import annotations

import contextlib
import io
import json
import zipfile
from collections.abc import Iterator, Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import IO, Any

import numpy as np
import numpy.typing as npt

from herdteam.errors import QTableFileError
from herdteam.files import atomic_write
from herdteam.learning import qtable_io

FORMAT_VERSION = 2
HEADER = "header"
_ZIP_TIME = (1980, 1, 1, 0, 0, 0)  # fixed: the same tables give the same bytes
PRECISIONS = {"float64": np.float64, "float32": np.float32}
#: the grid side of a table that fits every map (TableKey.every_grid)
EVERY_GRID = 0
#: provenance key: the epsilon clock when the team saved the tables after playing on
PLAYED_TO = "learned_in_play_to_step"

#: Other files of ours in the same .npz layout, by their header's kind (herdteam train's
#: checkpoint is experiments.training.state.KIND, a layer above this one)
_KINDS = {
    "herdteam-train-checkpoint": "a training checkpoint (herdteam train; its tables are "
    "qtables.npz beside it)",
}

FloatArray = npt.NDArray[np.float64]
CountArray = npt.NDArray[np.int64]


@dataclass(frozen=True, slots=True)
class TableKey:
    """A state space: what a Q-table's cells mean. Tables load only where it matches."""

    d: int
    a: int
    grid_side: int
    n_states: int
    behaviours: tuple[str, ...]
    n_actions: int
    action_frame: str
    agents: int

    @property
    def every_grid(self) -> bool:
        """A table for every map (grid side ``EVERY_GRID``): the contest layer's crew
        table, whose states do not depend on the grid. It is looked up apart from the
        behaviour tables (neither is a misfit of the other)."""
        return self.grid_side == EVERY_GRID

    def describe(self) -> str:
        if self.every_grid:
            return f"the crew table ({self.n_states} states, {self.n_actions} crews)"
        return (
            f"grid side {self.grid_side} (d={self.d}, a={self.a}, {self.n_states} states, "
            f"{self.agents} agents)"
        )

    def to_json(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_json(cls, raw: Mapping[str, Any]) -> TableKey:
        values = {k: raw[k] for k in cls.__dataclass_fields__}
        values["behaviours"] = tuple(values["behaviours"])
        return cls(**values)

    def settings(self) -> tuple[tuple[str, Any], ...]:
        """The fields that come from the team's settings, not from the map or the number
        of accounts."""
        return (
            ("d", self.d),
            ("a", self.a),
            ("behaviours", self.behaviours),
            ("n_actions", self.n_actions),
            ("action_frame", self.action_frame),
        )


@dataclass(eq=False, slots=True)
class TableSet:
    """Every agent's Q-tables and own-visit counts in one state space."""

    q: FloatArray  # agents x behaviours x states x actions
    m: CountArray  # the same shape

    def __post_init__(self) -> None:
        if self.q.shape != self.m.shape or self.q.ndim != 4:
            raise QTableFileError(f"Q-tables {self.q.shape} and counts {self.m.shape} differ")

    def copy(self) -> TableSet:
        return TableSet(self.q.copy(), self.m.copy())

    @classmethod
    def empty(cls, key: TableKey) -> TableSet:
        shape = (key.agents, len(key.behaviours), key.n_states, key.n_actions)
        return cls(np.zeros(shape, dtype=np.float64), np.zeros(shape, dtype=np.int64))


@dataclass(eq=False, slots=True)
class Knowledge:
    """The team's table sets by state space, its epsilon clock and the file's header."""

    entries: dict[TableKey, TableSet] = field(default_factory=dict)
    trained_steps: int = 0
    contest_epsilon: float | None = None  # the exploration rate to play these tables with
    provenance: dict[str, Any] = field(default_factory=dict)

    def get(self, key: TableKey) -> TableSet | None:
        return self.entries.get(key)

    def put(self, key: TableKey, tables: TableSet) -> None:
        self.entries[key] = tables

    def copy(self) -> Knowledge:
        return Knowledge(
            {k: t.copy() for k, t in self.entries.items()},
            self.trained_steps,
            self.contest_epsilon,
            json.loads(json.dumps(self.provenance)),
        )

    def lookup(self, key: TableKey, source: object = "the tables") -> TableSet | None:
        """The tables for ``key``, or None if this knowledge has none for that grid and
        team size; a knowledge made with other settings (d, a, behaviours ...) is an error
        naming the field, as it would never fit."""
        found = self.entries.get(key)
        others = [k for k in self.entries if k.every_grid == key.every_grid]
        if found is not None or not others:
            return found
        want = dict(key.settings())
        if any(dict(k.settings()) == want for k in others):
            return None  # the same team settings, only not for this grid or team size
        got = others[0]
        for name, value in got.settings():
            if value != want[name]:
                raise QTableFileError(
                    f"Q-table file {source} does not fit: {name} is {value!r} in the file "
                    f"but {want[name]!r} now (use another --qtables file or the same settings)"
                )
        return None

    def visited(self) -> int:
        """Cells (agent, behaviour, state, action) with a nonzero own-visit count."""
        return sum(int(np.count_nonzero(t.m)) for t in self.entries.values())

    def summary(self) -> dict[str, Any]:
        """A short JSON description (for ``herdteam match --json`` and the logs)."""
        return {
            "trained_steps": self.trained_steps,
            "contest_epsilon": self.contest_epsilon,
            "grid_sides": sorted(k.grid_side for k in self.entries if not k.every_grid),
            "crew_table": any(k.every_grid for k in self.entries),
            "visited_cells": self.visited(),
            "git_commit": self.provenance.get("git_commit"),
            "command": self.provenance.get("command"),
        }


# --- arrays <-> knowledge (shared by the table files and the trainer's checkpoints) -----


def to_arrays(
    knowledge: Knowledge, prefix: str = "", precision: str = "float64"
) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """The knowledge as a JSON header and named arrays (``prefix`` before every name)."""
    dtype = PRECISIONS[precision]
    arrays: dict[str, np.ndarray] = {}
    entries = []
    for i, key in enumerate(sorted(knowledge.entries, key=_sort_key)):
        t = knowledge.entries[key]
        distinct, which = _distinct(t.q)
        at = np.flatnonzero(t.m)
        name = f"{prefix}e{i}."
        arrays[name + "q"] = np.stack(distinct).astype(dtype)
        arrays[name + "which"] = np.asarray(which, dtype=np.int16)
        arrays[name + "m_at"] = at.astype(np.int64 if t.m.size >= 2**31 else np.int32)
        arrays[name + "m"] = t.m.reshape(-1)[at]
        entries.append({**key.to_json(), "distinct": len(distinct)})
    header = {
        "version": FORMAT_VERSION,
        "trained_steps": knowledge.trained_steps,
        "contest_epsilon": knowledge.contest_epsilon,
        "provenance": knowledge.provenance,
        "precision": precision,
        "entries": entries,
    }
    return header, arrays


def from_arrays(
    header: Mapping[str, Any],
    arrays: Mapping[str, np.ndarray],
    prefix: str = "",
    source: object = "",
) -> Knowledge:
    """The inverse of :func:`to_arrays`; QTableFileError for anything inconsistent."""
    try:
        knowledge = Knowledge(
            trained_steps=int(header["trained_steps"]),
            contest_epsilon=_opt_float(header.get("contest_epsilon")),
            provenance=dict(header.get("provenance") or {}),
        )
        for i, raw in enumerate(header["entries"]):
            key = TableKey.from_json(raw)
            name = f"{prefix}e{i}."
            distinct = np.asarray(arrays[name + "q"], dtype=np.float64)
            which = np.asarray(arrays[name + "which"], dtype=np.int64)
            shape = (key.agents, len(key.behaviours), key.n_states, key.n_actions)
            if distinct.shape[1:] != shape[1:] or which.shape != (key.agents,):
                raise QTableFileError(f"{source}: entry {i} does not fit its state space")
            _check_entry(source, i, distinct, which, arrays[name + "m_at"], shape)
            q = distinct[which]
            m = np.zeros(shape, dtype=np.int64)
            at = np.asarray(arrays[name + "m_at"], dtype=np.int64)
            values = np.asarray(arrays[name + "m"], dtype=np.int64)
            if (values < 0).any():
                raise QTableFileError(f"{source}: negative visit counts")
            m.reshape(-1)[at] = values
            knowledge.put(key, TableSet(q, m))
    except QTableFileError:
        raise
    except (KeyError, TypeError, ValueError, IndexError) as exc:
        raise QTableFileError(f"{source}: Q-table file content is unreadable ({exc})") from None
    return knowledge


def _check_entry(
    source: object, i: int, q: FloatArray, which: Any, at: Any, shape: tuple[int, ...]
) -> None:
    """Values a table may hold: finite Q-values, and indices into the entry's tables
    and cells (numpy would take a negative index from the end, silently)."""
    if not np.isfinite(q).all():
        raise QTableFileError(f"{source}: entry {i} holds NaN or infinite Q-values")
    which = np.asarray(which)
    if which.size and (which.min() < 0 or which.max() >= len(q)):
        raise QTableFileError(f"{source}: entry {i}: agents' table indices out of range")
    at = np.asarray(at)
    if at.size and (at.min() < 0 or at.max() >= int(np.prod(shape))):
        raise QTableFileError(f"{source}: entry {i}: visit-count indices out of range")


def _sort_key(key: TableKey) -> tuple[Any, ...]:
    return tuple(json.dumps(v) for v in key.to_json().values())


def _distinct(q: FloatArray) -> tuple[list[FloatArray], list[int]]:
    distinct: list[FloatArray] = []
    which = []
    for table in q:
        for j, seen in enumerate(distinct):
            if np.array_equal(seen, table):
                which.append(j)
                break
        else:
            which.append(len(distinct))
            distinct.append(table)
    return distinct, which


def _opt_float(value: Any) -> float | None:
    return None if value is None else float(value)


# --- npz files with fixed bytes -----------------------------------------------------------


def write_npz(fh: IO[bytes], header: Mapping[str, Any], arrays: Mapping[str, np.ndarray]) -> None:
    """An ``.npz`` file numpy reads (``np.load``) whose bytes depend only on the content."""
    with zipfile.ZipFile(fh, "w", compression=zipfile.ZIP_DEFLATED) as z:
        items = [(HEADER, np.array(json.dumps(header, sort_keys=True))), *arrays.items()]
        for name, array in items:
            buf = io.BytesIO()
            np.lib.format.write_array(buf, np.require(array, requirements="C"), allow_pickle=False)
            info = zipfile.ZipInfo(f"{name}.npy", date_time=_ZIP_TIME)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            z.writestr(info, buf.getvalue(), compresslevel=9)


@contextlib.contextmanager
def _reading(path: Path) -> Iterator[None]:
    """Any failure to read ``path`` as an ``.npz`` file as one QTableFileError."""
    try:
        yield
    except QTableFileError:
        raise
    except FileNotFoundError:
        raise QTableFileError(f"{path}: no such Q-table file") from None
    except IsADirectoryError:
        raise QTableFileError(f"{path}: is a directory, not a Q-table file") from None
    except (OSError, ValueError, KeyError, zipfile.BadZipFile, EOFError) as exc:
        raise QTableFileError(f"cannot read Q-table file {path}: {exc}") from None


def _header(path: Path, raw: Any) -> dict[str, Any]:
    try:
        header = json.loads(str(raw))
    except ValueError as exc:
        raise QTableFileError(f"Q-table file {path}: unreadable header ({exc})") from None
    if not isinstance(header, dict):
        raise QTableFileError(f"Q-table file {path}: unreadable header")
    return header


def _check_npz(path: Path) -> None:
    """A file that is no zip archive at all is no Q-table file (np.load would take it
    for pickled data and suggest loading it unsafely)."""
    with _reading(path):
        if Path(path).is_file() and not zipfile.is_zipfile(path):
            raise QTableFileError(f"{path}: not a Q-table file (not an .npz archive)")


def read_npz(path: Path) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """The header ({} if none) and every other array of an ``.npz`` file."""
    _check_npz(path)
    with _reading(path), np.load(Path(path), allow_pickle=False) as z:
        arrays = {name: z[name] for name in z.files}
    raw = arrays.pop(HEADER, None)
    return ({} if raw is None else _header(path, raw)), arrays


def save(path: Path, knowledge: Knowledge, precision: str = "float64") -> None:
    """Write ``knowledge`` to ``path`` atomically (float32 Q-values for a shipped file);
    a file that cannot be written is a one-line QTableFileError."""
    header, arrays = to_arrays(knowledge, precision=precision)
    try:
        atomic_write(Path(path), lambda fh: write_npz(fh, header, arrays))
    except OSError as exc:
        raise QTableFileError(
            f"cannot write Q-table file {exc.filename or path}: {exc.strerror or exc}"
        ) from None


def load(path: Path) -> Knowledge:
    """A knowledge file (version 2), or a version-1 Q-table file as one entry."""
    header, arrays = read_npz(path)
    if not header and "meta" in arrays:
        return _from_v1(qtable_io.load(path))
    if "kind" in header:  # a Q-table file's header has no kind; a train checkpoint's has
        what = _KINDS.get(header["kind"], f"a {header['kind']!r} file")
        raise QTableFileError(f"{path}: {what}, not a Q-table file")
    if header.get("version") != FORMAT_VERSION:
        raise QTableFileError(
            f"Q-table file {path}: format version {header.get('version')}, "
            f"expected {FORMAT_VERSION}"
        )
    return from_arrays(header, arrays, source=path)


def read_header(path: Path) -> dict[str, Any]:
    """A knowledge file's header alone (the contest epsilon, provenance, entries)."""
    _check_npz(path)
    with _reading(path), np.load(Path(path), allow_pickle=False) as z:
        if HEADER in z.files:
            return _header(path, z[HEADER])
        if "meta" in z.files:  # version 1
            meta = qtable_io.QTableMeta.from_json(str(z["meta"]))
            return {"version": meta.version, "trained_steps": meta.trained_steps}
    raise QTableFileError(f"{path}: not a Q-table file (no header)")


def key_of(meta: qtable_io.QTableMeta, n_states: int) -> TableKey:
    return TableKey(
        meta.d,
        meta.a,
        meta.grid_side,
        n_states,
        tuple(meta.behaviours),
        meta.n_actions,
        meta.action_frame,
        meta.agents,
    )


def _from_v1(data: qtable_io.QTableFile) -> Knowledge:
    key = key_of(data.meta, data.q.shape[2])
    return Knowledge({key: TableSet(data.q, data.m)}, data.meta.trained_steps)
