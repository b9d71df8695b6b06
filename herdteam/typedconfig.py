"""One small typed loader for configuration dataclasses (TOML tables in, dataclasses out).

The accepted keys and their types come from the dataclass's fields, so a new field is a
new key with no code here: ``bool``, ``int``, ``float`` (an int is fine), ``str``,
``Path``, an ``Enum`` (by value, any case), a nested dataclass (a sub-table), ``X | None``
(as ``X``: TOML has no null), ``tuple[X, ...]`` / ``list[X]`` (a TOML array), and any
other type through a converter the caller passes. A field may declare a range in its
metadata (:func:`in_range`). Every error is a :class:`~herdteam.errors.ConfigError`
naming the key, and the file with :func:`load_toml`::

    policy.gamma: must be in [0, 1), got 1.5
    team.toml: timing: unknown key(s) 'gather_ms' (known: fallback, max_budget_ms, ...)

The dataclass's own ``__post_init__`` checks what involves several fields.
"""

from __future__ import annotations

import dataclasses
import math
import re
import tomllib
import types
import typing
from collections.abc import Callable, Iterable, Mapping
from enum import Enum
from pathlib import Path
from typing import Any, TypeVar

from herdteam.errors import ConfigError

T = TypeVar("T")
Converter = Callable[[Any, str], Any]  # (raw value, where) -> value


def in_range(
    lo: float | None = None,
    hi: float | None = None,
    *,
    lo_open: bool = False,
    hi_open: bool = False,
) -> dict[str, Any]:
    """Field metadata: the value must lie in the range (``None``: unbounded)."""
    return {"range": (lo, hi, lo_open, hi_open)}


#: Names that are safe as file names and unambiguous in a table.
_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.+-]*")


def check_name(name: str, where: str) -> str:
    """``name`` if it is a safe file name (a league's policies and maps, a team's
    recordings folder); else a ConfigError naming ``where``."""
    if not _NAME.fullmatch(name):
        raise ConfigError(
            f"{where}: the name {name!r} must be letters, digits and _ . + - (no spaces)"
        )
    return name


def load_toml(path: Path | str) -> dict[str, Any]:
    """A TOML file's document; ConfigError naming the file for anything unreadable."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such file") from None
    except IsADirectoryError:
        raise ConfigError(f"{path}: is a directory, expected a TOML file") from None
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read ({exc.strerror})") from None
    except UnicodeDecodeError:
        raise ConfigError(f"{path}: not UTF-8 text") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML: {exc}") from None


def field_names(cls: type, only: Iterable[str] | None = None) -> list[str]:
    names = [f.name for f in dataclasses.fields(cls) if f.init]
    return names if only is None else [n for n in names if n in set(only)]


def scalar_fields(cls: type) -> list[str]:
    """The fields a TOML scalar can set: bool, int, float, str, Path or an Enum."""
    hints = typing.get_type_hints(cls)
    out = []
    for name in field_names(cls):
        kind = _strip_none(hints[name])
        if kind in (bool, int, float, str, Path) or (
            isinstance(kind, type) and issubclass(kind, Enum)
        ):
            out.append(name)
    return out


def coerce_fields(
    cls: type,
    table: Any,
    where: str,
    *,
    only: Iterable[str] | None = None,
    converters: Mapping[Any, Converter] | None = None,
) -> dict[str, Any]:
    """Check a table against ``cls``'s fields (``only`` these); the typed keyword arguments."""
    if not isinstance(table, dict):
        raise ConfigError(_at(where, f"must be a table, got {table!r}"))
    known = field_names(cls, only)
    unknown = sorted(set(table) - set(known))
    if unknown:
        names = ", ".join(map(repr, unknown))
        raise ConfigError(_at(where, f"unknown key(s) {names} (known: {', '.join(sorted(known))})"))
    hints = typing.get_type_hints(cls)
    meta = {f.name: f.metadata for f in dataclasses.fields(cls)}
    out = {}
    for key, raw in table.items():
        at = f"{where}.{key}" if where else key
        value = _coerce(hints[key], raw, at, converters or {})
        bounds = meta[key].get("range")
        if bounds is not None:
            _check_range(value, bounds, at)
        out[key] = value
    return out


def from_table(
    cls: type[T],
    table: Any,
    where: str,
    *,
    base: T | None = None,
    converters: Mapping[Any, Converter] | None = None,
    **fixed: Any,
) -> T:
    """A ``cls`` from a TOML table (over ``base``'s values if given; the ``fixed`` keyword
    arguments are given, not read: the table may not set those keys)."""
    only = [name for name in field_names(cls) if name not in fixed]
    kwargs = coerce_fields(cls, table, where, only=only, converters=converters)
    kwargs.update(fixed)
    if base is not None:
        return dataclasses.replace(base, **kwargs)  # type: ignore[type-var]
    missing = [
        f.name
        for f in dataclasses.fields(cls)  # type: ignore[arg-type]
        if f.init
        and f.name not in kwargs
        and f.default is dataclasses.MISSING
        and f.default_factory is dataclasses.MISSING
    ]
    if missing:
        raise ConfigError(_at(where, f"missing key(s) {', '.join(map(repr, missing))}"))
    return cls(**kwargs)


def _at(where: str, text: str) -> str:
    return f"{where}: {text}" if where else text


def check_ranges(obj: Any, where: str = "") -> None:
    """Check the :func:`in_range` fields of a dataclass instance (for ``__post_init__``,
    so objects built in code obey the same ranges as loaded ones)."""
    for f in dataclasses.fields(obj):
        bounds = f.metadata.get("range")
        value = getattr(obj, f.name)
        if bounds is not None and value is not None:
            _check_range(value, bounds, f"{where}.{f.name}" if where else f.name)


# --- values ------------------------------------------------------------------------------


def _strip_none(kind: Any) -> Any:
    args = typing.get_args(kind)
    if typing.get_origin(kind) in (typing.Union, types.UnionType) and type(None) in args:
        rest = [a for a in args if a is not type(None)]
        return rest[0] if len(rest) == 1 else typing.Union[tuple(rest)]  # noqa: UP007
    return kind


def coerce(kind: Any, raw: Any, where: str) -> Any:
    """One value checked and converted to ``kind`` (the loader's rules for a field)."""
    return _coerce(kind, raw, where, {})


def _coerce(kind: Any, raw: Any, where: str, converters: Mapping[Any, Converter]) -> Any:
    kind = _strip_none(kind)
    if kind in converters:
        return converters[kind](raw, where)
    origin = typing.get_origin(kind)
    if kind in (list, tuple):
        if not isinstance(raw, list):
            raise ConfigError(f"{where}: must be a list, got {raw!r}")
        return raw
    if origin in (tuple, list):
        args = typing.get_args(kind)
        if not isinstance(raw, list):
            raise ConfigError(f"{where}: must be a list, got {raw!r}")
        item = args[0] if args else Any
        items = [_coerce(item, v, f"{where}[{i}]", converters) for i, v in enumerate(raw)]
        return tuple(items) if origin is tuple else items
    if origin is dict or kind is dict:
        if not isinstance(raw, dict):
            raise ConfigError(f"{where}: must be a table, got {raw!r}")
        return dict(raw)
    if kind is Any:
        return raw
    if kind is bool:
        if not isinstance(raw, bool):
            raise ConfigError(f"{where}: must be true or false, got {raw!r}")
        return raw
    if kind is int:
        if isinstance(raw, bool) or not isinstance(raw, int):
            raise ConfigError(f"{where}: must be an integer, got {raw!r}")
        return raw
    if kind is float:
        if isinstance(raw, bool) or not isinstance(raw, int | float):
            raise ConfigError(f"{where}: must be a number, got {raw!r}")
        return float(raw)
    if kind is str:
        if not isinstance(raw, str):
            raise ConfigError(f"{where}: must be a string, got {raw!r}")
        return raw
    if kind is Path:
        if isinstance(raw, Path):
            return raw
        if not isinstance(raw, str) or not raw:
            raise ConfigError(f"{where}: must be a path string, got {raw!r}")
        return Path(raw)
    if isinstance(kind, type) and issubclass(kind, Enum):
        return _enum(kind, raw, where)
    if isinstance(kind, type) and dataclasses.is_dataclass(kind):
        return from_table(kind, raw, where, converters=converters)
    raise ConfigError(f"{where}: cannot be set from a file")  # pragma: no cover - a bug


def _enum(kind: type[Enum], raw: Any, where: str) -> Enum:
    if isinstance(raw, kind):
        return raw
    for member in kind:
        if isinstance(raw, str) and str(member.value).lower() == raw.lower():
            return member
    options = ", ".join(repr(m.value) for m in kind)
    raise ConfigError(f"{where}: must be one of {options}, got {raw!r}")


def _check_range(value: Any, bounds: tuple[Any, Any, bool, bool], where: str) -> None:
    lo, hi, lo_open, hi_open = bounds
    if isinstance(value, float) and not math.isfinite(value):
        raise ConfigError(f"{where}: must be a finite number, got {value!r}")
    bad_lo = lo is not None and (value <= lo if lo_open else value < lo)
    bad_hi = hi is not None and (value >= hi if hi_open else value > hi)
    if bad_lo or bad_hi:
        if lo is not None and hi is not None:
            text = f"in {'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"
        elif lo is not None:
            text = f"{'>' if lo_open else '>='} {lo:g}"
        else:
            text = f"{'<' if hi_open else '<='} {hi:g}"
        raise ConfigError(f"{where}: must be {text}, got {value!r}")
