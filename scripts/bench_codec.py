"""Benchmark: real 289-cell-class perceptions decoded (and encoded) per second, one core.

Usage: python scripts/bench_codec.py [--repeats 7]
Uses map70-200steps/participant1.conn1.recv from ../shared/transcripts (200 perceptions,
153-289 cells each). Reports the median rate over the repeats.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _machine import machine

from herdteam.protocol import codec

ROOT = Path(__file__).resolve().parents[1]
STREAM = ROOT.parent / "shared" / "transcripts" / "map70-200steps" / "participant1.conn1.recv"


def _each(fn: object, items: list) -> None:  # type: ignore[type-arg]
    for item in items:
        fn(item)  # type: ignore[operator]


def _tree(frame: bytes) -> object:
    return codec._decode_server_tree(codec._parse(frame), frame)


def _each(fn: Callable[[Any], object], items: Sequence[Any]) -> None:
    for item in items:
        fn(item)


def _tree(frame: bytes) -> object:
    return codec._decode_server_tree(codec._parse(frame), frame)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7)
    args = ap.parse_args()
    if not STREAM.exists():
        print(f"bench_codec: {STREAM} not found (../shared is absent)", file=sys.stderr)
        return 1
    frames = [f for f in STREAM.read_bytes().split(b"\x00") if b"request-action" in f[:200]]
    # 289-cell perceptions (agent away from the border) from every recording, 200 of them
    pool = [
        f
        for path in sorted(STREAM.parents[1].glob("*/*.recv"))
        for f in path.read_bytes().split(b"\x00")
        if f.count(b"<cell ") == 289
    ]
    full = (pool * (200 // max(1, len(pool)) + 1))[:200]
    msgs = [codec.decode_server_message(f) for f in frames]
    rates = {"decode (all)": [], "decode (289-cell only)": [], "tree parser only": [], "encode": []}
    for _ in range(args.repeats):
        for name, work in (
            # Results are dropped at once, as a client drops them: keeping 200 messages
            # alive per run would measure the garbage collector rather than the codec.
            ("decode (all)", lambda: _each(codec.decode_server_message, frames)),
            ("decode (289-cell only)", lambda: _each(codec.decode_server_message, full)),
            ("tree parser only", lambda: _each(_tree, frames)),
            ("encode", lambda: _each(codec.encode, msgs)),
        ):
            n = len(full) if "289" in name else len(frames)
            t = time.perf_counter()
            work()
            rates[name].append(n / (time.perf_counter() - t))
    print(f"machine: {machine()}")
    print(
        f"{len(frames)} perceptions of map70-200steps; {len(pool)} distinct 289-cell ones "
        f"from all recordings; {args.repeats} repeats"
    )
    for name, values in rates.items():
        print(f"  {name:<24} median {statistics.median(values):>9,.0f} msgs/s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
