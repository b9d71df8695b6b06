"""WorldConfig validation, TOML configs and the real server's XML config."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
from lxml import etree

from fake_massim.config import Account, Rect, ScoringProfile, TeamConfig, WorldConfig
from fake_massim.massimxml import _parser, load_server_config, load_server_configs
from fake_massim.tomlconfig import config_to_toml, load_config
from herdteam.cowmodel import CowWeights
from herdteam.errors import ConfigError

ROOT = Path(__file__).parents[1]
CONFIGS = ROOT / "configs"
SHARED = Path(__file__).parents[1].parent / "shared"
SERVERCONFIG = SHARED / "reference" / "massim2008-conf" / "serverconfig.xml"
needs_shared = pytest.mark.skipif(
    not SERVERCONFIG.exists(), reason=f"the shared reference data is absent ({SHARED})"
)


def base(**kw: Any) -> dict[str, Any]:
    fields: dict[str, Any] = dict(
        width=10,
        height=10,
        obstacles=((5, 5),),
        corrals=(Rect(0, 0, 2, 2), Rect(7, 7, 9, 9)),
        teams=(TeamConfig("a", (Account("a1", "1"),), ((4, 4),)),),
        cows=((3, 3),),
    )
    fields.update(kw)
    return fields


def test_valid_config_and_helpers() -> None:
    cfg = WorldConfig(**base())
    assert cfg.n_agents == 1 and cfg.scoring is ScoringProfile.MASSIM2011
    assert cfg.check_password("a1", "1") and not cfg.check_password("a1", "2")
    assert not cfg.check_password("nobody", "1")
    assert cfg.account("a1") == (0, Account("a1", "1"))
    assert "1" not in repr(Account("a1", "1")).split("password")[1]
    assert (cfg.step_timeout_ms, cfg.grace_ms, cfg.simulations) == (4000, 500, 1)


@pytest.mark.parametrize(
    ("kw", "field"),
    [
        ({"width": -1}, "width"),
        ({"height": 0}, "height"),
        ({"width": 151}, "width"),
        ({"cows": ((3, 3),) * 100}, "cows"),  # more cows than free cells
        ({"cows": ((5, 5),)}, r"cows\[0\]"),  # on an obstacle
        ({"cows": ((10, 3),)}, r"cows\[0\]"),  # off the grid
        ({"corrals": (Rect(0, 0, 2, 2), Rect(8, 8, 10, 9))}, r"corrals\[1\]"),
        ({"corrals": (Rect(0, 0, 2, 2), Rect(2, 2, 3, 3))}, "corrals"),  # overlap
        ({"corrals": (Rect(3, 0, 2, 2), Rect(7, 7, 9, 9))}, r"corrals\[0\]"),
        ({"line_of_sight": 16}, "line_of_sight"),
        ({"p_fail": 1.5}, "p_fail"),
        ({"p_distort": -0.1}, "p_distort"),
        ({"steps": 0}, "steps"),
        ({"cow_period": 0}, "cow_period"),
        ({"step_timeout_ms": -4}, "step_timeout_ms"),
        ({"simulations": 0}, "simulations"),
        ({"teams": ()}, "teams"),
        ({"teams": (TeamConfig("a", (Account("a1", "1"),), ((5, 5),)),)}, r"teams\[0\]\.starts"),
        ({"teams": (TeamConfig("a", (Account("a1", "1"),), ((3, 3),)),)}, r"teams\[0\]\.starts"),
        ({"teams": (TeamConfig("a", (Account("a1", "1"),), ()),)}, r"teams\[0\]\.starts"),
        (
            {
                "teams": (
                    TeamConfig("a", (Account("x", "1"),), ((4, 4),)),
                    TeamConfig("b", (Account("x", "1"),), ((6, 6),)),
                )
            },
            r"teams\[1\]\.accounts\[0\]\.username",
        ),
    ],
)
def test_invalid_configs_name_the_field(kw: dict[str, Any], field: str) -> None:
    with pytest.raises(ConfigError, match=field):
        WorldConfig(**base(**kw))


def test_wrong_weight_sign_is_refused() -> None:
    with pytest.raises(ConfigError, match="agent"):
        WorldConfig(**base(weights=CowWeights(agent=200.0)))


# --- TOML ---------------------------------------------------------------------------------


@pytest.mark.parametrize(("n", "cows", "obstacles"), [(1, 130, 160), (2, 400, 160), (3, 400, 600)])
def test_scenario_configs(n: int, cows: int, obstacles: int) -> None:
    cfg = load_config(CONFIGS / f"scenario{n}.toml")
    assert (cfg.width, cfg.height, len(cfg.cows), len(cfg.obstacles)) == (100, 100, cows, obstacles)
    assert cfg.steps == 50_000
    assert [t.name for t in cfg.teams] == ["herdteam"]
    assert cfg.teams[0].size == 6
    assert cfg.corrals == (Rect(0, 80, 19, 99), Rect(80, 0, 99, 19))
    both = load_config(CONFIGS / f"scenario{n}.toml", include_optional=True)
    assert [t.name for t in both.teams] == ["herdteam", "opponent"]
    assert both.cows == cfg.cows and both.teams[0] == cfg.teams[0]
    assert both.teams[1].accounts[0] == Account("opponent1", "1")


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "c.toml"
    path.write_text(text)
    return path


MINIMAL = """
steps = 10
[map]
width = 20
height = 20
cows = 5
obstacles = 5
corral_width = 4
[[teams]]
name = "t"
agents = 2
"""


def test_minimal_toml(tmp_path: Path) -> None:
    cfg = load_config(write(tmp_path, MINIMAL))
    assert cfg.teams[0].accounts == (Account("t1", "1"), Account("t2", "2"))
    assert cfg.corrals[0] == Rect(0, 16, 3, 19)


@pytest.mark.parametrize(
    ("edit", "field"),
    [
        (("steps = 10", "steps = 10\ncolour = 1"), "colour"),
        (("[map]", "[map]\nfoo = 2"), r"map.*foo"),
        (('name = "t"', 'name = "t"\nbar = 2'), r"teams\[0\].*bar"),
        (("cows = 5", "cows = 1000"), "map.cows"),
        (("width = 20", "width = -20"), "map.width"),
        (("steps = 10", 'steps = 10\nscoring = "best"'), "scoring"),
        (("steps = 10", "steps = 10\n[cow_weights]\nagent = 5.0"), "agent"),
        (("steps = 10", "steps = 10\n[cow_weights]\nspeed = 5.0"), "speed"),
        (("steps = 10", 'steps = "ten"'), "steps"),
        (("agents = 2", "agents = 2\nstarts = [[1, 1], [2, 2]]"), r"teams\[0\]\.starts"),
        (
            (
                "corral_width = 4",
                "corrals = [{x0 = 0, y0 = 0, x1 = 3, y1 = 3}, "
                "{x0 = 18, y0 = 18, x1 = 21, y1 = 19}]",
            ),
            r"corrals\[1\]",
        ),
        (("steps = 10", "steps = 10\n[map2]"), "map2"),
    ],
)
def test_bad_toml_names_the_field(tmp_path: Path, edit: tuple[str, str], field: str) -> None:
    text = MINIMAL.replace(*edit)
    with pytest.raises(ConfigError, match=field):
        load_config(write(tmp_path, text))


def test_broken_toml_and_missing_file(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_config(write(tmp_path, "steps = = 3"))
    with pytest.raises(ConfigError, match=r"nope\.toml: no such file"):
        load_config(tmp_path / "nope.toml")


def test_explicit_toml_round_trip(tmp_path: Path) -> None:
    cfg = WorldConfig(**base(scoring=ScoringProfile.PROTOCOL2008, seed=4, name='odd "name"'))
    path = write(tmp_path, config_to_toml(cfg, header="test"))
    assert load_config(path) == cfg


# --- the real server's XML --------------------------------------------------------------


@needs_shared
def test_serverconfig_xml() -> None:
    cfg = load_server_config(SERVERCONFIG)
    assert (cfg.width, cfg.height, len(cfg.cows), len(cfg.obstacles)) == (70, 70, 100, 200)
    assert cfg.corrals == (Rect(0, 55, 14, 69), Rect(55, 0, 69, 14))
    assert cfg.steps == 700 and cfg.line_of_sight == 17
    assert [t.name for t in cfg.teams] == ["participant", "bot"]
    assert cfg.teams[0].starts == ((6, 35), (8, 35), (10, 35), (12, 35), (14, 35), (16, 35))
    assert cfg.teams[1].starts[0] == (63, 35)
    assert cfg.teams[0].accounts[0] == Account("participant1", "1")
    assert cfg.teams[1].accounts[5] == Account("botagent6", "6")
    assert (cfg.step_timeout_ms, cfg.grace_ms) == (4000, 500)
    assert cfg.weights == CowWeights()
    assert cfg.cows[40] == (7, 39) and cfg.cows[85] == (13, 28)  # ids = array indices
    swapped = load_server_config(SERVERCONFIG, team_order=["bot", "participant"], steps=9)
    assert swapped.teams[0].name == "bot" and swapped.teams[0].starts[0] == (6, 35)
    assert swapped.steps == 9
    single = load_server_config(SERVERCONFIG, team_order=["participant"])
    assert len(single.teams) == 1


@needs_shared
def test_map2008_toml_is_the_xml_map() -> None:
    toml_cfg = load_config(CONFIGS / "map2008.toml")
    xml_cfg = load_server_config(SERVERCONFIG, name="map2008")
    # The XML's fog (10 / 2^31, about 5e-9 per cell) is written as none in the TOML.
    assert xml_cfg.p_distort == pytest.approx(10 / 2**31)
    assert toml_cfg == xml_cfg.with_changes(p_distort=0.0)


def test_map2008_toml_alone() -> None:
    cfg = load_config(CONFIGS / "map2008.toml")
    assert (cfg.width, len(cfg.cows), len(cfg.obstacles), cfg.n_agents) == (70, 100, 200, 12)


XML = """<?xml version="1.0"?>
<conf><match><simulation id="s"><configuration xmlns:meta="http://www.tu-clausthal.de/"
  sizex="10" sizey="10" maxNumberOfSteps="5" numberOfAgents="2" lineOfSight="5">
  <array item0="1" item1="2" meta:length="2" meta:name="agentPositionX"/>
  <array item0="1" item1="2" meta:length="2" meta:name="agentPositionY"/>
  <array item0="5" meta:length="1" meta:name="cowPositionX"/>
  <array item0="5" meta:length="1" meta:name="cowPositionY"/>
  <array meta:length="0" meta:name="obstaclePositionX"/>
  <array meta:length="0" meta:name="obstaclePositionY"/>
  <array item0="0" item1="1" meta:length="2" meta:name="stable1X"/>
  <array item0="8" item1="9" meta:length="2" meta:name="stable1Y"/>
  <array item0="8" item1="9" meta:length="2" meta:name="stable2X"/>
  <array item0="0" item1="1" meta:length="2" meta:name="stable2Y"/>
</configuration><agents><agent team="x"/><agent team="y"/></agents></simulation>
</match><accounts><account username="u1" password="p" team="T"/>
<account username="u2" password="q" team="U" timeout="3000"/></accounts></conf>
"""


def xml_file(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "serverconfig.xml"
    path.write_text(text)
    return path


def test_small_xml(tmp_path: Path) -> None:
    cfg = load_server_config(xml_file(tmp_path, XML))
    assert [t.name for t in cfg.teams] == ["U", "T"]  # reverse order of appearance
    assert cfg.teams[0].starts == ((1, 1),) and cfg.step_timeout_ms == 4000
    assert len(load_server_configs(xml_file(tmp_path, XML))) == 1


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (('sizex="10"', ""), "sizex"),
        (('sizex="10"', 'sizex="ten"'), "sizex"),
        (
            (
                'item0="5" meta:length="1" meta:name="cowPositionX"',
                'meta:length="1" meta:name="cowPositionX"',
            ),
            "cowPosition.*item0",
        ),
        (
            (
                'item0="8" item1="9" meta:length="2" meta:name="stable1Y"',
                'item0="8" item1="19" meta:length="2" meta:name="stable1Y"',
            ),
            r"corrals\[0\]",
        ),
        (("</conf>", ""), "not well-formed"),
        (('<agent team="y"/>', ""), "agents"),
        (('username="u2"', ""), r"accounts\[1\]"),
    ],
)
def test_malformed_xml(tmp_path: Path, edit: tuple[str, str], message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        load_server_config(xml_file(tmp_path, XML.replace(*edit)))


def test_xml_external_entities_are_not_resolved(tmp_path: Path) -> None:
    secret = tmp_path / "secret.txt"
    secret.write_text("12")
    doctype = f'<!DOCTYPE conf [<!ENTITY e SYSTEM "{secret}">]>'
    text = XML.replace('<?xml version="1.0"?>', '<?xml version="1.0"?>' + doctype)
    with pytest.raises(ConfigError, match="external entity"):
        load_server_config(xml_file(tmp_path, text.replace('sizex="10"', 'sizex="&e;"')))
    # In element text the reference stays a reference: the file is never read.
    root = etree.fromstring(f"{doctype}<conf>&e;</conf>".encode(), _parser())
    assert "12" not in etree.tostring(root).decode()
