"""The real server's pacing: how far apart one team's perceptions of a step go out.

A real MASSIM server builds and writes the perceptions of a step one agent after another;
on loopback with two teams on two cores, the six perceptions of our team reached us a
median 7 ms apart, p99 144 ms, at most 1.1 s (``scripts/extract_pacing.py`` reads them off
our recordings into ``fake_massim/data/pacing-massim2011.json``). fake_massim sends all at
once unless given a :class:`Pacing`: then each step draws one recorded step per team and
delays each agent's perception by that step's offset for the agent's place in its team.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np
import numpy.typing as npt

from herdteam.errors import ConfigError

#: ``--pacing real``: the recorded spread of the real server.
BUILTIN = "real"
_BUILTIN_FILE = "pacing-massim2011.json"


@dataclass(frozen=True, slots=True, eq=False)
class Pacing:
    """Recorded per-step offsets in seconds, shape (steps, agents of a team)."""

    offsets: npt.NDArray[np.float64]
    source: str

    def draw(self, rng: np.random.Generator, team_size: int) -> npt.NDArray[np.float64]:
        """Delays (seconds) of a team's agents for one step, in account order."""
        row = self.offsets[int(rng.integers(len(self.offsets)))]
        if team_size <= len(row):
            return row[:team_size].copy()
        return row[rng.integers(0, len(row), team_size)]

    @property
    def max_delay(self) -> float:
        return float(self.offsets.max())


def parse_pacing(text: str, source: str) -> Pacing:
    try:
        data = json.loads(text)
        rows = np.array(data["offsets_ms"], dtype=np.float64)
    except (json.JSONDecodeError, KeyError, TypeError, ValueError) as exc:
        raise ConfigError(f"{source}: not a pacing file (need 'offsets_ms' rows): {exc}") from None
    if rows.ndim != 2 or rows.size == 0 or not np.isfinite(rows).all() or (rows < 0).any():
        raise ConfigError(f"{source}: 'offsets_ms' must be rows of non-negative numbers")
    if rows.max() > 60_000:
        raise ConfigError(f"{source}: an offset of {rows.max():.0f} ms is beyond any timeout")
    return Pacing(rows / 1000.0, source)


def load_pacing(spec: str) -> Pacing:
    """``real`` (the bundled recording) or the path of a JSON file of the same shape."""
    if spec == BUILTIN:
        text = resources.files("fake_massim").joinpath("data", _BUILTIN_FILE).read_text("utf-8")
        return parse_pacing(text, f"the bundled {_BUILTIN_FILE}")
    path = Path(spec)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(f"--pacing {spec}: cannot read: {exc.strerror}") from None
    return parse_pacing(text, str(path))


__all__ = ["BUILTIN", "Pacing", "load_pacing", "parse_pacing"]
