"""Our team under the real server's pacing: perceptions of a step spread up to 1.1 s apart.

On a real server the six perceptions of a step reached our team up to 1.1 s apart; with a
fixed 60 ms gather window the team sent 5-50 fallback moves a game there. The bundled
server's ``--pacing`` replays that spread; the team must wait for its perceptions for as
long as the deadline allows and so send no fallback at all. Real TCP on 127.0.0.1.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from herdteam.cli import main as herdteam_main


def _match(capsys: Any, *args: str) -> dict[str, Any]:
    code = herdteam_main(
        ["match", "--policy", "baseline", "--opponent", "random", "--no-record", "--json", *args]
    )
    assert code == 0
    out: dict[str, Any] = json.loads(capsys.readouterr().out)
    return out


@pytest.mark.slow
def test_no_fallbacks_under_the_recorded_real_server_pacing(capsys: Any) -> None:
    out = _match(capsys, "--pacing", "real", "--steps", "150")
    assert out["steps"] == 150
    for side in ("ours", "theirs"):
        assert out[side]["fallbacks"] == 0, out[side]
        assert out[side]["late_perceptions"] == 0
        assert out[side]["missed_deadlines"] == 0
    assert out["missed_deadlines"] == 0 and out["missed_deadlines_theirs"] == 0
    assert out["ours"]["gather_ms_max"] > 20.0  # the pacing really spread the perceptions


@pytest.mark.slow
def test_no_fallbacks_when_perceptions_come_a_second_apart(capsys: Any, tmp_path: Path) -> None:
    # The worst step of the recording, every step: the last perception 1.1 s after the first.
    spread = tmp_path / "slow.json"
    spread.write_text(json.dumps({"offsets_ms": [[0, 3, 9, 250, 640, 1100]]}))
    out = _match(capsys, "--pacing", str(spread), "--steps", "6")
    assert out["ours"]["fallbacks"] == 0 and out["theirs"]["fallbacks"] == 0
    assert out["ours"]["gather_ms_max"] > 1000.0
    assert out["missed_deadlines"] == 0


def test_a_bad_pacing_file_is_one_line(capsys: Any, tmp_path: Path) -> None:
    bad = tmp_path / "bad.json"
    bad.write_text("{}")
    code = herdteam_main(["match", "--pacing", str(bad), "--steps", "3", "--no-record"])
    err = capsys.readouterr().err
    assert code != 0 and "offsets_ms" in err and "Traceback" not in err
