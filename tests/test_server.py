"""The fake MASSIM server over real TCP on 127.0.0.1 with small scripted clients."""

from __future__ import annotations

import asyncio
from collections.abc import Awaitable, Callable
from typing import Any

import pytest

from fake_massim.launch import spawn_server
from fake_massim.server import MatchResult, MatchServer, ServerOptions
from herdteam.protocol.codec import encode
from herdteam.protocol.messages import (
    AuthResponse,
    AuthResult,
    Bye,
    Direction,
    Ping,
    Pong,
    RequestAction,
    SimEnd,
    SimStart,
)
from tests.massim_client import HOST, Client, small_config

TIMEOUT = 60


def run(coro: Awaitable[Any]) -> Any:
    return asyncio.run(asyncio.wait_for(coro, TIMEOUT))  # type: ignore[arg-type]


async def serve(config: Any, **opts: Any) -> tuple[MatchServer, int, asyncio.Task[MatchResult]]:
    server = MatchServer(config, ServerOptions(host=HOST, port=0, **opts))
    port = await server.start()
    return server, port, asyncio.create_task(server.run())


async def play_all(client: Client, policy: Callable[[RequestAction], Direction | None]) -> list:
    """Answer every request with ``policy`` (None: no answer) until EOF; return messages."""
    got = []
    while True:
        msg = await client.next()
        if msg is None:
            return got
        got.append(msg)
        if isinstance(msg, RequestAction):
            d = policy(msg)
            if d is not None:
                client.act(msg.perception.request_id, d)


def clients_for(config: Any, port: int) -> list[Client]:
    return [Client(a.username, a.password, port) for t in config.teams for a in t.accounts]


def test_whole_match_two_simulations_with_ids_like_the_real_server() -> None:
    config = small_config(steps=5, simulations=2)

    async def main() -> tuple[MatchResult, list[list]]:
        server, port, task = await serve(config, loose=True)
        clients = clients_for(config, port)
        for c in clients:
            await c.connect()
        logs = await asyncio.gather(*(play_all(c, lambda m: Direction.EAST) for c in clients))
        return await task, logs

    result, logs = run(main())
    assert result.steps == 10 and len(result.simulations) == 2
    assert result.missed_actions == 0
    for log in logs:
        kinds = [type(m).__name__ for m in log]
        assert kinds == [
            "AuthResponse",
            "SimStart",
            *["RequestAction"] * 5,
            "SimEnd",
            "SimStart",
            *["RequestAction"] * 5,
            "SimEnd",
            "Bye",
        ]
        starts = [m for m in log if isinstance(m, SimStart)]
        assert [s.sim_id for s in starts] == ["0", "7"]
        ids = [m.perception.request_id for m in log if isinstance(m, RequestAction)]
        assert ids == ["1", "2", "3", "4", "5", "8", "9", "10", "11", "12"]
        steps = [m.perception.step for m in log if isinstance(m, RequestAction)]
        assert steps == [0, 1, 2, 3, 4] * 2
        assert starts[0].line_of_sight == 17


def test_wire_bytes_have_the_real_servers_shape() -> None:
    config = small_config(steps=2, teams=1, team_size=1)

    async def main() -> Client:
        server, port, task = await serve(config, loose=True)
        c = clients_for(config, port)[0]
        await c.connect()
        await play_all(c, lambda m: Direction.SKIP)
        await task
        return c

    c = run(main())
    assert c.raw[0].startswith(b'<?xml version="1.0" encoding="UTF-8"?><message timestamp="')
    assert c.raw[0].endswith(b'type="auth-response"><authentication result="ok"/></message>')
    assert (
        b'<simulation corralx0="0" corralx1="4" corraly0="15" corraly1="19" gsizex="20"' in c.raw[1]
    )
    assert b'\n<cell x="0" y="0">\n<agent type="ally"/>\n</cell>\n' in c.raw[2]
    assert c.raw[-1].endswith(b'type="bye"/>\n')


def test_late_answers_are_skipped_wrong_ids_ignored_first_answer_wins() -> None:
    config = small_config(
        steps=4, teams=1, team_size=2, step_timeout_ms=300, grace_ms=100, p_fail=0.0
    )

    async def main() -> tuple[MatchResult, list, list]:
        server, port, task = await serve(config)
        a, b = clients_for(config, port)
        await a.connect()
        await b.connect()

        async def slowpoke() -> list:
            got = []
            while (msg := await b.next()) is not None:
                got.append(msg)
                if isinstance(msg, RequestAction):
                    rid = msg.perception.request_id
                    if msg.perception.step == 0:
                        await asyncio.sleep(0.6)  # past timeout + grace
                        b.act(rid, Direction.EAST)
                    elif msg.perception.step == 1:
                        b.act("999", Direction.EAST)  # wrong id: ignored
                    else:
                        b.act(rid, Direction.SOUTH)  # first answer wins
                        b.act(rid, Direction.NORTH)
            return got

        got_a, got_b = await asyncio.gather(play_all(a, lambda m: Direction.SKIP), slowpoke())
        return await task, got_a, got_b

    result, _, got_b = run(main())
    assert result.missed_actions == 2  # step 0 too late, step 1 wrong id
    positions = [m.perception.position for m in got_b if isinstance(m, RequestAction)]
    start = positions[0]
    assert positions[1] == start and positions[2] == start  # late and wrong id: no move
    assert positions[3] == (start[0], start[1] + 1)  # south won over north


def test_reconnect_gets_the_same_sim_start_then_the_next_request() -> None:
    config = small_config(steps=8, teams=1, team_size=2, step_timeout_ms=400, grace_ms=50)

    async def main() -> tuple[MatchResult, Client, list, list]:
        server, port, task = await serve(config)
        a, b = clients_for(config, port)
        await a.connect()
        await b.connect()
        first = []
        while True:
            msg = await b.next()
            first.append(msg)
            if isinstance(msg, RequestAction) and msg.perception.step == 2:
                break
        sim_start_bytes = b.raw[1]
        await b.close()
        b2 = Client(b.username, b.password, port)
        await b2.connect()
        got_a, again = await asyncio.gather(
            play_all(a, lambda m: Direction.SKIP), play_all(b2, lambda m: Direction.SKIP)
        )
        assert b2.raw[1] == sim_start_bytes  # byte for byte, old timestamp
        return await task, b2, first, again

    result, b2, first, again = run(main())
    assert isinstance(again[0], AuthResponse) and again[0].result is AuthResult.OK
    assert isinstance(again[1], SimStart)
    steps = [m.perception.step for m in again if isinstance(m, RequestAction)]
    assert steps[0] >= 3 and steps[-1] == 7
    assert result.steps == 8 and result.logins == 3


def test_second_login_replaces_the_first() -> None:
    config = small_config(steps=3, teams=1, team_size=2)

    async def main() -> tuple[list, list]:
        server, port, task = await serve(config)
        acc1, acc2 = clients_for(config, port)
        first = Client(acc1.username, acc1.password, port)
        await first.connect()
        assert isinstance(await first.next(), AuthResponse)
        second = Client(acc1.username, acc1.password, port)
        await second.connect()
        rest_first = []
        while (msg := await first.next()) is not None:  # closed by the server
            rest_first.append(msg)
        await acc2.connect()
        got, _ = await asyncio.gather(
            play_all(second, lambda m: Direction.SKIP), play_all(acc2, lambda m: Direction.SKIP)
        )
        await task
        return rest_first, got

    rest_first, got = run(main())
    assert rest_first == []
    assert isinstance(got[0], AuthResponse)
    assert sum(isinstance(m, RequestAction) for m in got) == 3


def test_wrong_password_gets_fail_and_the_socket_closes() -> None:
    config = small_config(steps=1, teams=1, team_size=1)

    async def main() -> list:
        server, port, task = await serve(config)
        bad = Client("red1", "nope", port)
        await bad.connect()
        got = [await bad.next(), await bad.next()]
        task.cancel()
        await server.close()
        return got

    got = run(main())
    assert got[0] == AuthResponse(AuthResult.FAIL, got[0].timestamp) and got[1] is None


@pytest.mark.parametrize("ping", [True, False])
def test_ping_pong_switchable(ping: bool) -> None:
    config = small_config(steps=1, teams=1, team_size=1)

    async def main() -> list:
        server, port, task = await serve(config, ping=ping, start_wait=0.5)
        c = clients_for(config, port)[0]
        await c.connect()
        c.send_raw(encode(Ping("hello")))
        got = await play_all(c, lambda m: Direction.SKIP)
        await task
        return got

    pongs = [m for m in run(main()) if isinstance(m, Pong)]
    assert pongs == ([Pong("hello", pongs[0].timestamp)] if ping else [])


def test_bad_clients_never_stop_a_good_one() -> None:
    config = small_config(steps=30, teams=1, team_size=2, step_timeout_ms=500, grace_ms=50)

    async def main() -> tuple[MatchResult, list, float]:
        server, port, task = await serve(config)
        good, evil = clients_for(config, port)
        await good.connect()
        await evil.connect()
        loop = asyncio.get_running_loop()
        t0 = loop.time()
        # connect-and-close, silent and half-open connections, a pre-auth garbage talker
        for _ in range(5):
            r, w = await asyncio.open_connection(HOST, port)
            w.close()
        silent = [await asyncio.open_connection(HOST, port) for _ in range(3)]
        r, w = await asyncio.open_connection(HOST, port)
        w.write(b"\x00garbage\x00<message/>\x00")

        async def evil_play() -> None:
            n = 0
            while (msg := await evil.next()) is not None:
                if isinstance(msg, RequestAction):
                    n += 1
                    if n == 3:
                        evil.send_raw(b"this is <not> xml")
                        evil.send_raw(b"<!DOCTYPE x [<!ENTITY a 'b'>]><message type='ping'/>")
                    if n == 5:
                        evil.send_raw(b"y" * 200_000, terminate=False)  # an endless frame
                    evil.act(msg.perception.request_id)

        got_good, _ = await asyncio.gather(play_all(good, lambda m: Direction.WEST), evil_play())
        result = await task
        for _, sw in silent:
            sw.close()
        w.close()
        return result, got_good, loop.time() - t0

    result, got_good, seconds = run(main())
    assert sum(isinstance(m, RequestAction) for m in got_good) == 30
    assert isinstance(got_good[-2], SimEnd) and isinstance(got_good[-1], Bye)
    assert result.bad_frames >= 2 and result.dropped_clients >= 1
    assert seconds < 25  # the evil client's absence costs at most timeout+grace a step


def test_flooding_client_is_dropped() -> None:
    config = small_config(steps=3, teams=1, team_size=1)

    async def main() -> MatchResult:
        server, port, task = await serve(config, max_frames_per_second=100, start_wait=3.0)
        c = clients_for(config, port)[0]
        await c.connect()
        for _ in range(2000):
            c.send_raw(encode(Ping("x")))
        while await c.next() is not None:
            pass
        return await task

    result = run(main())
    assert result.dropped_clients == 1


def test_cli_serves_the_2008_map_to_12_agents(tmp_path: Any) -> None:
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    proc, port = spawn_server(
        str(root / "configs/map2008.toml"),
        "--steps",
        "5",
        "--json",
    )
    try:
        from fake_massim.tomlconfig import load_config

        config = load_config(root / "configs/map2008.toml")

        async def main() -> list:
            cs = clients_for(config, port)
            for c in cs:
                await c.connect()
            return await asyncio.gather(*(play_all(c, lambda m: Direction.NORTH) for c in cs))

        logs = run(main())
        out, err = proc.communicate(timeout=30)
    finally:
        proc.kill()
    import json

    summary = json.loads(out)
    assert summary["steps"] == 5 and set(summary["scores"]) == {"participant", "bot"}
    assert len(logs) == 12 and all(isinstance(log[-1], Bye) for log in logs)


def test_a_client_that_stops_reading_is_dropped_not_waited_for() -> None:
    from fake_massim.server import _Client

    class Transport:
        def __init__(self) -> None:
            self.buffered = 0
            self.closed = False

        def is_closing(self) -> bool:
            return self.closed

        def get_write_buffer_size(self) -> int:
            return self.buffered

    class Writer:
        def __init__(self) -> None:
            self.transport = Transport()
            self.written: list[bytes] = []

        def get_extra_info(self, name: str) -> object:
            return ("127.0.0.1", 5)

        def write(self, data: bytes) -> None:
            self.written.append(data)
            self.transport.buffered += len(data)  # the peer reads nothing

        def close(self) -> None:
            self.transport.closed = True

    writer = Writer()
    client = _Client(writer, limit=10_000)  # type: ignore[arg-type]
    sent = 0
    while client.send(b"x" * 3000):
        sent += 1
    assert sent == 4  # 12,000 bytes queued: the fifth send finds the buffer over the limit
    assert client.stalled and client.closed and writer.transport.closed
    assert not client.send(b"more")  # never writes again


def test_serves_the_real_2008_server_config(transcripts: Any) -> None:
    xml = transcripts.parent / "reference" / "massim2008-conf" / "serverconfig.xml"
    from fake_massim.cli import load_any_config

    config = load_any_config(xml, steps=6)
    assert (config.width, config.height, len(config.cows)) == (70, 70, 100)
    assert [t.name for t in config.teams] == ["participant", "bot"]

    async def main() -> tuple[MatchResult, list]:
        server, port, task = await serve(config)
        cs = clients_for(config, port)
        for c in cs:
            await c.connect()
        logs = await asyncio.gather(*(play_all(c, lambda m: Direction.SOUTH) for c in cs))
        return await task, logs

    result, logs = run(main())
    assert result.steps == 6 and len(logs) == 12
    first = next(m for m in logs[0] if isinstance(m, RequestAction)).perception
    assert first.position == (6, 35)  # participant1's start, as in the recordings
