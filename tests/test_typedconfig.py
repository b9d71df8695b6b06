"""The one typed config loader and the four readers that use it."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from enum import Enum
from pathlib import Path

import pytest

from fake_massim.config import WorldConfig
from fake_massim.configs import bundled_path
from fake_massim.tomlconfig import _TOP, config_to_toml, load_config, parse_config
from herdteam.errors import ConfigError
from herdteam.typedconfig import check_ranges, from_table, in_range, load_toml, scalar_fields


class Colour(Enum):
    RED = "red"
    BLUE = "blue"


@dataclass(frozen=True)
class Inner:
    size: int = field(default=3, metadata=in_range(1, 9))


@dataclass(frozen=True)
class Outer:
    name: str
    ratio: float = field(default=0.5, metadata=in_range(0.0, 1.0, hi_open=True))
    colour: Colour = Colour.RED
    path: Path | None = None
    flags: tuple[bool, ...] = ()
    inner: Inner = field(default_factory=Inner)

    def __post_init__(self) -> None:
        check_ranges(self, "outer")


def test_fields_give_keys_types_and_ranges() -> None:
    got = from_table(
        Outer,
        {"name": "x", "ratio": 0, "colour": "BLUE", "path": "a/b", "flags": [True], "inner": {}},
        "outer",
    )
    assert got == Outer("x", 0.0, Colour.BLUE, Path("a/b"), (True,), Inner())
    assert isinstance(got.ratio, float)


@pytest.mark.parametrize(
    ("table", "message"),
    [
        ({"name": "x", "ratio": 1.0}, r"outer\.ratio: must be in \[0, 1\), got 1\.0"),
        ({"name": "x", "ratio": "half"}, r"outer\.ratio: must be a number"),
        ({"name": "x", "ratio": True}, r"outer\.ratio: must be a number"),
        ({"name": "x", "colour": "green"}, r"outer\.colour: must be one of 'red', 'blue'"),
        ({"name": "x", "flags": [1]}, r"outer\.flags\[0\]: must be true or false"),
        ({"name": "x", "inner": {"size": 10}}, r"outer\.inner\.size: must be in \[1, 9\]"),
        ({"name": "x", "inner": {"sise": 1}}, r"outer\.inner: unknown key\(s\) 'sise'"),
        ({"name": "x", "colur": "red"}, r"unknown key\(s\) 'colur' \(known: colour, flags"),
        ({"ratio": 0.1}, r"outer: missing key\(s\) 'name'"),
        ({"name": 3}, r"outer\.name: must be a string"),
    ],
)
def test_bad_values_name_the_key(table: dict[str, object], message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        from_table(Outer, table, "outer")


def test_objects_built_in_code_obey_the_same_ranges() -> None:
    with pytest.raises(ConfigError, match=r"outer\.ratio"):
        Outer("x", ratio=2.0)


def test_load_toml_names_the_file(tmp_path: Path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text("x = = 1")
    with pytest.raises(ConfigError, match=r"bad\.toml: not valid TOML"):
        load_toml(bad)
    with pytest.raises(ConfigError, match=r"none\.toml: no such file"):
        load_toml(tmp_path / "none.toml")


def test_every_scalar_world_field_is_a_top_level_toml_key() -> None:
    """A new WorldConfig field (e.g. a rules profile) is a TOML key with no extra code."""
    expected = {f for f in scalar_fields(WorldConfig)} - {"width", "height"}
    assert set(_TOP) == expected and {"scoring", "seed", "steps", "p_fail"} <= expected
    cfg = load_config(bundled_path("map2008"))
    text = config_to_toml(cfg)
    for key in _TOP:
        assert f"\n{key} = " in text or text.startswith(f"{key} = ")
    again = parse_config(__import__("tomllib").loads(text))
    assert dataclasses.astuple(again) == dataclasses.astuple(cfg)


def test_world_toml_refuses_an_unknown_key_with_the_known_ones(tmp_path: Path) -> None:
    path = tmp_path / "w.toml"
    path.write_text('stepz = 3\n[[teams]]\nname = "a"\nagents = 1\n')
    with pytest.raises(ConfigError, match=r"w\.toml: config: unknown key\(s\) 'stepz' \(known: "):
        load_config(path)
