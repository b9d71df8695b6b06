"""The fake MASSIM server over real TCP on 127.0.0.1 with small scripted clients."""

from __future__ import annotations

import asyncio
import json
import logging
import statistics
from collections.abc import Awaitable, Callable
from typing import Any

import numpy as np
import pytest

from fake_massim.launch import spawn_server
from fake_massim.server import DropLog, MatchResult, MatchServer, ServerOptions
from herdteam.protocol.codec import encode
from herdteam.protocol.framing import frame
from herdteam.protocol.messages import (
    AuthRequest,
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
from tests.sync import HANG

TIMEOUT = 60


def run(coro: Awaitable[Any]) -> Any:
    return asyncio.run(asyncio.wait_for(coro, TIMEOUT))  # type: ignore[arg-type]


async def serve(
    config: Any, drops: DropLog | None = None, **opts: Any
) -> tuple[MatchServer, int, asyncio.Task[MatchResult]]:
    server = MatchServer(config, ServerOptions(host=HOST, port=0, **opts), drops=drops)
    port = await server.start()
    return server, port, asyncio.create_task(server.run())


async def until(predicate: Callable[[], bool], every: float = 0.002) -> None:
    """Wait on this loop until ``predicate`` holds (run() bounds the whole test)."""
    while not predicate():
        await asyncio.sleep(every)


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
            first = ""
            while (msg := await b.next()) is not None:
                got.append(msg)
                if isinstance(msg, RequestAction):
                    rid = msg.perception.request_id
                    if msg.perception.step == 0:
                        first = rid  # no answer until the server has given up on it
                    elif msg.perception.step == 1:
                        # step 1's request: step 0 ended (past timeout + grace, since b
                        # never answered it), so its answer now is late
                        b.act(first, Direction.EAST)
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
        server, port, task = await serve(config, ping=ping)  # starts once c logged in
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


@pytest.mark.slow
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


def test_drop_log_keeps_a_burst_per_kind_and_summarises_the_rest(caplog: Any) -> None:
    from fake_massim.server import DropLog

    drops = DropLog(burst=3, window=60.0)
    with caplog.at_level(logging.INFO, logger="fake_massim"):
        for i in range(100):
            drops.event("dropped: flooding", logging.WARNING, "client %d flooding; dropped", i)
        drops.event("bad frame", logging.INFO, "a bad frame")
        drops.flush()
    lines = [r.getMessage() for r in caplog.records]
    assert lines[:3] == [f"client {i} flooding; dropped" for i in range(3)]
    assert "a bad frame" in lines
    assert "97 more like that in 60 s: dropped: flooding" in lines
    assert len(lines) == 5


def test_drop_log_windows_end_on_its_own_clock(caplog: Any) -> None:
    now = [0.0]
    drops = DropLog(burst=1, window=10.0, clock=lambda: now[0])
    with caplog.at_level(logging.INFO, logger="fake_massim"):
        for t in (0.0, 1.0, 9.9, 10.0, 10.5):
            now[0] = t
            drops.event("bad frame", logging.INFO, "bad frame at %.1f", t)
    lines = [r.getMessage() for r in caplog.records]
    assert lines == ["bad frame at 0.0", "2 more like that in 10 s: bad frame", "bad frame at 10.0"]


async def _flood(port: int, stop: asyncio.Event, counts: dict[str, int]) -> None:
    """Bad clients in a loop until ``stop``: idle, garbage, endless-frame, wrong-password."""
    idle: list[asyncio.StreamWriter] = []
    kinds = ("idle", "garbage", "endless", "password")
    n = 0
    while not stop.is_set():
        kind = kinds[n % len(kinds)]
        n += 1
        try:
            r, w = await asyncio.open_connection(HOST, port)
        except OSError:
            await asyncio.sleep(0.01)
            continue
        counts[kind] = counts.get(kind, 0) + 1
        if kind == "idle":
            idle.append(w)
            if len(idle) > 50:
                idle.pop(0).close()
        elif kind == "garbage":
            w.write(b"\x00this is <not xml\x00" * 3)
        elif kind == "endless":
            w.write(b"<" * 80_000)  # never terminated: an oversize frame
        else:
            w.write(frame(encode(AuthRequest("red1", "wrong"))))
        await asyncio.sleep(0.002)
    for w in idle:
        w.close()


@pytest.mark.slow
def test_a_flood_of_bad_clients_neither_floods_the_log_nor_breaks_shutdown(caplog: Any) -> None:
    config = small_config(steps=120, teams=1, team_size=1, step_timeout_ms=1000, grace_ms=100)
    handler_calls: list[dict[str, Any]] = []

    async def main() -> tuple[MatchResult, list, dict[str, int]]:
        asyncio.get_running_loop().set_exception_handler(
            lambda loop, ctx: handler_calls.append(ctx)
        )
        # a clock that never moves: one log window however long the test takes on a
        # loaded machine (the window's end is the clock's business, tested above)
        drops = DropLog(clock=lambda: 0.0)
        server, port, task = await serve(config, drops, auth_timeout=0.2, max_frame=65536)
        good = clients_for(config, port)[0]
        stop = asyncio.Event()
        counts: dict[str, int] = {}
        flooder = asyncio.create_task(_flood(port, stop, counts))
        await until(lambda: sum(counts.values()) >= 20)  # the flood runs before good comes

        async def slow_player() -> list:
            got = []
            answered = 0
            await good.connect()
            while (msg := await good.next()) is not None:
                got.append(msg)
                if isinstance(msg, RequestAction):
                    # a slow match, paced by the flood (not by a sleep that assumes its
                    # speed): two more bad clients, and one more dropped, every two steps
                    answered += 1
                    await until(
                        lambda n=answered: sum(counts.values()) >= 20 + 2 * n
                        and server.result.dropped_clients >= n // 2
                    )
                    good.act(msg.perception.request_id, Direction.EAST)
            return got

        got = await slow_player()
        result = await task  # the server closes while bad clients are still connected
        stop.set()
        await flooder
        await asyncio.sleep(0.1)
        return result, got, counts

    with caplog.at_level(logging.INFO, logger="fake_massim"):
        result, got, counts = run(main())
    assert sum(isinstance(m, RequestAction) for m in got) == 120
    assert result.missed_actions == 0
    bad = sum(counts.values())
    assert bad > 200 and result.dropped_clients > 50, (counts, result.dropped_clients)
    records = [r for r in caplog.records if r.name == "fake_massim"]
    # A burst of 5 per kind per 10 s window, plus one summary per kind and window.
    assert len(records) < 80, len(records)
    assert any("more like that" in r.getMessage() for r in records)
    assert not handler_calls, handler_calls
    assert not any(r.exc_info for r in caplog.records)


@pytest.mark.slow
def test_the_cli_shuts_down_cleanly_with_bad_clients_still_connected(tmp_path: Any) -> None:
    from fake_massim.tomlconfig import config_to_toml

    config = small_config(steps=150, teams=1, team_size=1, step_timeout_ms=500, grace_ms=50)
    path = tmp_path / "small.toml"
    path.write_text(config_to_toml(config))
    proc, port = spawn_server(path, "--json", "-v")

    async def main() -> dict[str, int]:
        stop = asyncio.Event()
        counts: dict[str, int] = {}
        flooder = asyncio.create_task(_flood(port, stop, counts))
        good = clients_for(config, port)[0]
        await good.connect()
        answered = 0
        while (msg := await good.next()) is not None:
            if isinstance(msg, RequestAction):
                # a slow match, paced by the flood: one more bad client every step
                answered += 1
                await until(lambda n=answered: sum(counts.values()) >= n)
                good.act(msg.perception.request_id, Direction.EAST)
        # The server is exiting now; keep hammering it until its process is gone.
        limit = asyncio.get_running_loop().time() + HANG
        while proc.poll() is None and asyncio.get_running_loop().time() < limit:
            await asyncio.sleep(0.02)
        stop.set()
        await flooder
        return counts

    try:
        counts = run(main())
        out, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err[-2000:]
    assert json.loads(out)["steps"] == 150
    assert sum(counts.values()) > 100
    for bad in ("Traceback", "CancelledError", "Exception in callback", "exception was never"):
        assert bad not in err, err[-3000:]
    assert len(err.splitlines()) < 150  # -v: connections and steps, throttled


def test_pacing_spreads_a_teams_perceptions_like_the_recording(tmp_path: Any) -> None:
    from fake_massim.pacing import load_pacing

    spread = tmp_path / "pacing.json"
    spread.write_text(json.dumps({"offsets_ms": [[0, 60, 120], [120, 0, 60]]}))
    pacing = load_pacing(str(spread))
    config = small_config(steps=12, teams=1, team_size=3, step_timeout_ms=1000, grace_ms=50)

    async def main() -> list[list[tuple[float, int, int]]]:
        server, port, task = await serve(config, pacing=pacing)
        clients = clients_for(config, port)
        loop = asyncio.get_running_loop()
        seen: list[list[tuple[float, int, int]]] = [[] for _ in clients]

        async def play(i: int, c: Client) -> None:
            await c.connect()
            while (msg := await c.next()) is not None:
                if isinstance(msg, RequestAction):
                    p = msg.perception
                    seen[i].append((loop.time(), msg.timestamp, p.deadline))
                    c.act(p.request_id)  # answer at once: the step must still wait for all

        await asyncio.gather(*(play(i, c) for i, c in enumerate(clients)))
        await task
        return seen

    seen = run(main())
    assert all(len(s) == 12 for s in seen)
    # The server stamps each perception when it sends it; the first of a step goes at once.
    # Held-back perceptions never go early (lower bounds per step), but a loaded machine can
    # send one late, so the drawn spacing is checked on the median over the steps.
    offsets = []
    for step in range(12):
        stamps = sorted(s[step][1] for s in seen)
        offsets.append([t - stamps[0] for t in stamps])
        assert offsets[-1][1] >= 58 and offsets[-1][2] >= 118, (step, offsets[-1])
        for _, stamp, deadline in (s[step] for s in seen):
            assert deadline == stamp + 1000  # each its own timestamp plus the timeout
    middle, last = (statistics.median(o[k] for o in offsets) for k in (1, 2))
    assert 58 <= middle < 100 and 118 <= last < 160, (middle, last)  # 60 and 120 ms, as drawn


def test_the_bundled_real_pacing_is_what_the_recording_says() -> None:
    from fake_massim.pacing import load_pacing

    pacing = load_pacing("real")
    spreads = pacing.offsets.max(axis=1) * 1000
    assert pacing.offsets.shape == (700, 6)
    assert 4 < float(np.median(spreads)) < 12  # median 7 ms apart
    assert 900 < float(spreads.max()) < 1300  # at most 1.1 s
    rng = np.random.default_rng(1)
    assert pacing.draw(rng, 6).shape == (6,) and pacing.draw(rng, 9).shape == (9,)


def test_bad_pacing_files_are_config_errors(tmp_path: Any) -> None:
    from fake_massim.pacing import load_pacing
    from herdteam.errors import ConfigError

    for text in ("{", '{"offsets_ms": []}', '{"offsets_ms": [[1, -2]]}', '{"x": 1}'):
        (tmp_path / "p.json").write_text(text)
        with pytest.raises(ConfigError):
            load_pacing(str(tmp_path / "p.json"))
    with pytest.raises(ConfigError, match="cannot read"):
        load_pacing(str(tmp_path / "missing.json"))
