"""Finding and loading world configs: a file (TOML or MASSIM XML) or a bundled name.

The configs the code needs (the 2008 contest map, the paper's three scenarios) ship inside
the package as ``fake_massim/data/*.toml`` and are read with :mod:`importlib.resources`,
so a normal (non-editable) install finds them; ``configs/`` in the source tree holds
links to the same files for users. ``--config map2008`` (or ``scenario1``) names one.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import Any

from fake_massim.config import WorldConfig
from herdteam.errors import ConfigError

DEFAULT_MATCH = "map2008"


def bundled_names() -> list[str]:
    """The names of the bundled world configs (file stems), sorted."""
    folder = resources.files("fake_massim") / "data"
    return sorted(
        p.name.removesuffix(".toml") for p in folder.iterdir() if p.name.endswith(".toml")
    )


def bundled_path(name: str) -> Path:
    """The file of a bundled world config; ConfigError naming the known ones otherwise."""
    stem = name.removesuffix(".toml")
    entry = resources.files("fake_massim") / "data" / f"{stem}.toml"
    if not entry.is_file():
        known = ", ".join(bundled_names())
        raise ConfigError(f"{name}: no such config file, nor a bundled config (bundled: {known})")
    # installed packages are plain directories (zip-safe is off), so this is a real path
    return Path(str(entry))


def resolve(spec: str | Path) -> Path:
    """``spec`` as an existing file, else as the name of a bundled config."""
    path = Path(spec)
    if path.exists():
        return path
    if path.parent == Path(".") and path.suffix in ("", ".toml"):
        return bundled_path(path.name)
    raise ConfigError(f"{path}: no such config file")


def load_any_config(spec: str | Path, **overrides: Any) -> WorldConfig:
    """A TOML config of ours, a real server's XML config (by suffix) or a bundled name."""
    path = resolve(spec)
    if path.suffix.lower() == ".xml":
        from fake_massim.massimxml import load_server_config

        return load_server_config(path, **overrides)
    from fake_massim.tomlconfig import load_config

    config = load_config(path)
    return config.with_changes(**overrides) if overrides else config
