"""Benchmark: steps per second of fake_massim's MatchServer serving 12 agents over loopback.

The 2008 map (configs/map2008.toml: 70x70, 100 cows, two teams of six). The server runs
in its own process (``python -m fake_massim.cli ... --json``); this process runs 12 lean
clients on raw non-blocking sockets in one ``selectors`` loop. They answer every
request-action at once, taking its id with a regex instead of decoding the perception,
and set TCP_NODELAY and TCP_QUICKACK (Linux) after every read, so the figure is the
server's. It is the server's own ``steps_per_second`` (first step to last, connection
set-up excluded); the client-side rate is printed beside it.

    .venv/bin/python scripts/bench_server.py [--steps 1000] [--repeats 5] [--profile]

Reference: a real MASSIM server on this kind of machine: about 11 steps/s with plain
clients, 21-26 steps/s with TCP_QUICKACK clients. Target for the fake: >= 250 steps/s.
``--profile`` runs one match with the server under cProfile and prints where its time
goes, including the share of the world core (World.perception / World.step).
"""

from __future__ import annotations

import argparse
import os
import pstats
import re
import selectors
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from _machine import machine  # noqa: E402

from fake_massim.launch import server_result, spawn_server  # noqa: E402
from fake_massim.tomlconfig import load_config  # noqa: E402
from herdteam.protocol.codec import encode  # noqa: E402
from herdteam.protocol.messages import MOVES, Action, AuthRequest  # noqa: E402

CONFIG = ROOT / "configs" / "map2008.toml"
HOST = "127.0.0.1"  # loopback only
_QUICKACK = getattr(socket, "TCP_QUICKACK", None)
# The request's id: attributes are written in alphabetical order, so ``id`` follows
# ``deadline`` inside <perception ...>; cows carry an upper-case ``ID`` and never match.
_REQUEST_ID = re.compile(rb'<perception deadline="\d+" id="([^"]+)"')


@dataclass(slots=True)
class LeanClient:
    """One agent: a socket, a byte buffer, a fixed cycle of moves."""

    username: str
    sock: socket.socket
    turn: int
    buf: bytes = b""
    answered: int = 0
    done: bool = False
    first: float = 0.0
    last: float = 0.0

    def on_readable(self) -> None:
        chunk = self.sock.recv(1 << 17)
        # after every read, as a latency-aware real client does (Linux resets QUICKACK)
        self.sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        if _QUICKACK is not None:
            self.sock.setsockopt(socket.IPPROTO_TCP, _QUICKACK, 1)
        if not chunk:
            self.done = True
            return
        data = self.buf + chunk
        *frames, self.buf = data.split(b"\x00")
        out = []
        for f in frames:
            if b'type="request-action"' in f[:160]:
                m = _REQUEST_ID.search(f, 0, 400)
                if m is None:
                    raise RuntimeError(f"{self.username}: request without an id: {f[:300]!r}")
                move = MOVES[(self.turn + self.answered) % len(MOVES)]
                out.append(encode(Action(m.group(1).decode(), move)) + b"\x00")
                self.answered += 1
                self.last = time.perf_counter()
                if self.answered == 1:
                    self.first = self.last
            elif b'type="bye"' in f[:160]:
                self.done = True
        if out:
            self.sock.sendall(b"".join(out))


@dataclass(slots=True)
class MatchFigures:
    server_rate: float  # the server's own steps/s
    client_rate: float  # steps/s between the first and the last request seen here
    cpu_rate: float | None  # steps per CPU-second of the server process (user + system)
    steps: int
    missed: int


def _cpu_seconds(pid: int) -> float | None:
    """User + system CPU time of a live process (Linux /proc), None elsewhere.

    On a shared machine the wall-clock rate depends on the neighbours' load; the rate per
    CPU-second of the server is what it would do with a core of its own."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return None
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _start_server(steps: int, profile_out: Path | None) -> tuple[subprocess.Popen[str], int]:
    prefix = [sys.executable]
    if profile_out is not None:
        prefix += ["-m", "cProfile", "-o", str(profile_out)]
    args = ("--steps", str(steps), "--json", "--start-wait", "60")
    return spawn_server(CONFIG, *args, cwd=ROOT, python=prefix)


def _connect_all(port: int) -> list[LeanClient]:
    config = load_config(CONFIG)
    clients = []
    for turn, acc in enumerate(a for t in config.teams for a in t.accounts):
        sock = socket.create_connection((HOST, port), timeout=10)
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        sock.sendall(encode(AuthRequest(acc.username, acc.password)) + b"\x00")
        sock.setblocking(False)
        clients.append(LeanClient(acc.username, sock, turn))
    return clients


def _serve_clients(
    clients: list[LeanClient], time_limit: float, server_pid: int
) -> tuple[float | None, float | None]:
    """Play the match; the server's CPU seconds at the first request and at the last."""
    cpu_first: float | None = None
    sel = selectors.DefaultSelector()
    for c in clients:
        sel.register(c.sock, selectors.EVENT_READ, c)
    end = time.monotonic() + time_limit  # bounded: a stuck server cannot hang the bench
    try:
        while not all(c.done for c in clients):
            if time.monotonic() > end:
                raise RuntimeError(f"the match did not end within {time_limit:.0f} s")
            for key, _ in sel.select(timeout=1.0):
                client: LeanClient = key.data
                if not client.done:
                    client.on_readable()
                    if cpu_first is None and client.answered:
                        cpu_first = _cpu_seconds(server_pid)
                    if client.done:
                        sel.unregister(client.sock)
        return cpu_first, _cpu_seconds(server_pid)
    finally:
        sel.close()
        for c in clients:
            c.sock.close()


def run_match(steps: int, profile_out: Path | None = None) -> MatchFigures:
    proc, port = _start_server(steps, profile_out)
    try:
        clients = _connect_all(port)
        cpu_first, cpu_last = _serve_clients(clients, 30.0 + steps * 0.1, proc.pid)
        summary = server_result(proc)
    finally:
        proc.kill()
    answered = [c.answered for c in clients]
    if summary["steps"] != steps or min(answered) != steps:
        raise RuntimeError(f"incomplete match: {summary['steps']} steps, answers {answered}")
    span = max(c.last for c in clients) - min(c.first for c in clients)
    cpu = None if cpu_first is None or cpu_last is None else cpu_last - cpu_first
    return MatchFigures(
        server_rate=summary["steps"] / summary["seconds"],
        client_rate=(steps - 1) / span if span > 0 else 0.0,
        cpu_rate=(steps - 1) / cpu if cpu else None,
        steps=steps,
        missed=summary["missed_actions"],
    )


def print_profile(path: Path, steps: int) -> None:
    stats = pstats.Stats(str(path))
    # the world core's share: cumulative time of World.perception and World.step
    core = {"perception": 0.0, "step": 0.0}
    for (filename, _, name), row in stats.stats.items():  # type: ignore[attr-defined]
        if filename.endswith("fake_massim/core.py") and name in core:
            core[name] = row[3]
    total = stats.total_tt  # type: ignore[attr-defined]
    print(f"server profile over {steps} steps ({total:.2f} s of profiled time):")
    for name, seconds in core.items():
        print(
            f"  World.{name}: {seconds:.2f} s cumulative ({1e3 * seconds / steps:.3f} ms/step, "
            f"{100 * seconds / total:.0f}% of the server's profiled time)"
        )
    stats.sort_stats("tottime").print_stats(18)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=1000)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--profile", action="store_true", help="one match, server under cProfile")
    args = ap.parse_args()
    if args.steps < 2 or args.repeats < 1:
        ap.error("need --steps >= 2 and --repeats >= 1")
    print(f"machine: {machine()}")
    if args.profile:
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "server.prof"
            figures = run_match(args.steps, path)
            print(f"profiled match: {figures.server_rate:.0f} steps/s (slowed by cProfile)")
            print_profile(path, args.steps)
        return 0
    results = []
    for _ in range(args.repeats):
        results.append(run_match(args.steps))
    load = os.getloadavg()
    server = [r.server_rate for r in results]
    client = [r.client_rate for r in results]
    cpu = [r.cpu_rate for r in results if r.cpu_rate is not None]
    cpu_text = f"{statistics.median(cpu):.0f} steps per server CPU-second" if cpu else "n/a"
    print(
        f"map2008 (70x70, 100 cows), 12 agents over loopback, {args.steps} steps "
        f"x {args.repeats}: " + ", ".join(f"{r:.0f}" for r in server) + " steps/s"
    )
    print(
        f"median: {statistics.median(server):.0f} steps/s (server's own clock; target >= 250); "
        f"{statistics.median(client):.0f} steps/s seen by the clients; {cpu_text}; "
        f"missed actions {sum(r.missed for r in results)}; "
        f"load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f} on {os.cpu_count()} cores"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
