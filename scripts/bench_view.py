"""Size and build time of the `herdteam view` page of a long game (and, where headless
Chromium is installed, how long the page takes to open and to seek).

The game: the 2008 map (70x70, 100 cows, 12 agents) played with random moves by
fake_massim.core in-process for --steps steps, its world log written as the server writes
it. Targets: a 50,000-step game gives a page that opens in a few seconds.

    .venv/bin/python scripts/bench_view.py [--steps 50000] [--repeats 3] [--no-browser]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from fake_massim.core import World, simulation_rng  # noqa: E402
from fake_massim.tomlconfig import load_config  # noqa: E402
from fake_massim.worldlog import WorldLogWriter  # noqa: E402
from herdteam.protocol.messages import ALL_DIRECTIONS  # noqa: E402
from herdteam.view.cli import view_recording  # noqa: E402
from scripts._machine import machine  # noqa: E402


def write_world_log(path: Path, steps: int, seed: int) -> None:
    cfg = load_config(ROOT / "configs" / "map2008.toml").with_changes(steps=steps, seed=seed)
    world = World(cfg, simulation_rng(cfg))
    picks = np.random.default_rng(seed).integers(0, 9, size=(steps, cfg.n_agents)).tolist()
    with WorldLogWriter.open(path, world) as log:
        log.record(world)
        for row in picks:
            world.step([ALL_DIRECTIONS[i] for i in row])
            log.record(world)


def open_in_browser(page: Path) -> tuple[float, float, float] | str:
    """(seconds until the page is ready, ms to seek to the middle, ms to seek to the end),
    or why the browser could not be used."""
    try:
        from tests.browser import BrowserUnavailable, start_chromium
    except ImportError as exc:
        return f"no browser driver ({exc})"
    try:
        driver = start_chromium(Path(tempfile.mkdtemp(prefix="bench-view-chromium-")))
    except BrowserUnavailable as exc:
        return str(exc)
    try:
        start = time.perf_counter()
        driver.get(page.as_uri())
        while not driver.execute_script("return !!(window.herdView && window.herdView.ready)"):
            if time.perf_counter() - start > 120:
                return "the page did not get ready within 120 s"
            time.sleep(0.01)
        ready = time.perf_counter() - start
        seek = (
            "const t0 = performance.now(); herdView.show(arguments[0]);"
            " return performance.now() - t0;"
        )
        frames = int(driver.execute_script("return herdView.frames"))
        middle = float(driver.execute_script(seek, frames // 2 + 37))
        end = float(driver.execute_script(seek, frames - 1))
        return ready, middle, end
    finally:
        driver.quit()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=50000)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--no-browser", action="store_true", help="skip the page-opening figures")
    args = ap.parse_args()
    print(f"machine: {machine()}")
    with tempfile.TemporaryDirectory(prefix="bench-view-") as tmp:
        log = Path(tmp) / "world.jsonl"
        start = time.perf_counter()
        write_world_log(log, args.steps, args.seed)
        print(
            f"world log: {args.steps} steps, {log.stat().st_size / 2**20:.1f} MiB, "
            f"written in {time.perf_counter() - start:.1f} s"
        )
        page = Path(tmp) / "game.html"
        seconds = []
        for _ in range(args.repeats):
            result = view_recording(log, page)
            seconds.append(result.seconds)
        size = page.stat().st_size
        print(
            f"page: {size / 2**20:.2f} MiB ({size / (args.steps + 1):.1f} bytes a step); "
            f"build (read the log, encode, write) median {statistics.median(seconds):.2f} s "
            f"over {args.repeats} (min {min(seconds):.2f}, max {max(seconds):.2f})"
        )
        if not args.no_browser:
            opened = open_in_browser(page)
            if isinstance(opened, str):
                print(f"browser: skipped: {opened}")
            else:
                ready, middle, end = opened
                print(
                    f"browser: page ready in {ready:.2f} s (headless Chromium, from disk); "
                    f"seek to the middle {middle:.1f} ms, to the end {end:.1f} ms"
                )
    print(f"load average: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")


if __name__ == "__main__":
    main()
