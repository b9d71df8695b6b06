"""Property tests: encode then decode gives back the same message, for every type."""

from __future__ import annotations

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from herdteam.protocol import codec
from herdteam.protocol.messages import (
    Action,
    AuthRequest,
    AuthResponse,
    AuthResult,
    Bye,
    Content,
    Direction,
    Perception,
    Ping,
    Pong,
    RequestAction,
    SimEnd,
    SimResult,
    SimStart,
)

# Characters XML 1.0 can carry (no C0 controls but tab/newline/return, no surrogates).
xml_text = st.text(
    alphabet=st.characters(
        blacklist_categories=("Cs",),
        blacklist_characters="".join(chr(c) for c in range(32) if c not in (9, 10, 13))
        + "\ufffe\uffff",
    ),
    max_size=30,
)
ints = st.integers(min_value=-(10**12), max_value=10**13)
small = st.integers(min_value=0, max_value=150)
cow_ids = st.from_regex(r"[A-Za-z0-9_.:-]{1,8}", fullmatch=True)

PLAIN = [
    Content.EMPTY,
    Content.OBSTACLE,
    Content.UNKNOWN,
    Content.ALLY,
    Content.ENEMY,
    Content.CORRAL_ALLY,
    Content.CORRAL_ENEMY,
    Content.ALLY | Content.CORRAL_ALLY,
    Content.ENEMY | Content.CORRAL_ENEMY,
]
WITH_COW = [
    Content.COW,
    Content.COW | Content.CORRAL_ALLY,
    Content.COW | Content.ALLY,
    Content.COW | Content.ENEMY | Content.CORRAL_ENEMY,
]


@st.composite
def perceptions(draw: st.DrawFn, radius: int = 8) -> Perception:
    posx, posy = draw(small), draw(small)
    offsets = draw(
        st.lists(
            st.tuples(st.integers(-radius, radius), st.integers(-radius, radius)),
            unique=True,
            max_size=40,
        )
    )
    xs, ys, contents, cows = [], [], [], []
    for rx, ry in offsets:
        has_cow = draw(st.booleans()) and draw(st.booleans())
        flags = draw(st.sampled_from(WITH_COW if has_cow else PLAIN))
        xs.append(posx + rx)
        ys.append(posy + ry)
        contents.append(int(flags))
        if has_cow:
            cows.append((draw(cow_ids), posx + rx, posy + ry))
    return Perception.build(
        step=draw(small),
        request_id=draw(st.from_regex(r"[0-9a-z]{1,6}", fullmatch=True)),
        deadline=draw(ints),
        posx=posx,
        posy=posy,
        score=draw(small),
        xs=xs,
        ys=ys,
        contents=contents,
        cows=cows,
    )


server_messages = st.one_of(
    st.builds(AuthResponse, st.sampled_from(AuthResult), ints),
    st.builds(
        SimStart,
        xml_text,
        xml_text,
        small,
        small,
        small,
        small,
        small,
        small,
        small,
        st.none() | small,
        ints,
    ),
    st.builds(RequestAction, perceptions(), ints),
    st.builds(RequestAction, perceptions(radius=40), ints),  # beyond the fast table
    st.builds(SimEnd, small, st.sampled_from(SimResult), ints),
    st.builds(Bye, ints),
    st.builds(Pong, xml_text, ints),
)
agent_messages = st.one_of(
    st.builds(AuthRequest, xml_text, xml_text),
    st.builds(Action, xml_text, st.sampled_from(Direction)),
    st.builds(Ping, xml_text),
)


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(server_messages)
def test_server_messages_round_trip(msg: object) -> None:
    raw = codec.encode(msg)  # type: ignore[arg-type]
    assert codec.decode_server_message(raw) == msg
    assert codec.decode_message(raw) == msg


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(agent_messages)
def test_agent_messages_round_trip(msg: object) -> None:
    raw = codec.encode(msg)  # type: ignore[arg-type]
    assert codec.decode_agent_message(raw) == msg
    assert codec.decode_message(raw) == msg


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(perceptions())
def test_fast_path_is_taken_for_canonical_perceptions(p: Perception) -> None:
    raw = codec.encode(RequestAction(p, 1))
    if len(p):
        fast = codec._fast_request_action(raw)
        assert fast is not None and fast.perception == p


def test_loose_switch_spells_a_loss_as_the_real_server() -> None:
    raw = codec.encode(SimEnd(3, SimResult.LOSE, 5), loose=True)
    assert b'result="loose"' in raw
    assert codec.decode_server_message(raw) == SimEnd(3, SimResult.LOSE, 5)


def test_lenient_forms_real_servers_use() -> None:
    raw = (
        b'<?xml version="1.0" encoding="UTF-8"?><message Type="request-action" timestamp="5">'
        b'<perception step="0" posx="3" posy="4" score="1" deadline="9" id="x7">'
        b'<cell x="0" y="0"><agent Type="ally"/><corral type="ally"/></cell>'
        b'<cell x="1" y="0"><cow id="c9"/><corral type="ally"/><switch/></cell>'
        b'<cell x="0" y="0"><obstacle/></cell>'  # repeated cell: first occurrence wins
        b"<extra/></perception><perception step='9' posx='0' posy='0' score='0'"
        b" deadline='0' id='no'/></message>"
    )
    msg = codec.decode_server_message(raw)
    assert isinstance(msg, RequestAction)
    p = msg.perception
    assert p.request_id == "x7" and p.position == (3, 4)
    assert p.contents.tolist() == [
        Content.ALLY | Content.CORRAL_ALLY,
        Content.COW | Content.CORRAL_ALLY,
    ]
    assert p.cows == (("c9", 4, 4),)


def test_action_names_are_case_insensitive_with_synonyms() -> None:
    for name, want in (
        ("NorthEast", Direction.NORTHEAST),
        ("up", Direction.NORTH),
        ("downleft", Direction.SOUTHWEST),
        ("SKIP", Direction.SKIP),
    ):
        raw = b'<message type="action"><action id="3" type="%s"/></message>' % name.encode()
        assert codec.decode_agent_message(raw) == Action("3", want)
