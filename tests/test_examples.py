"""The examples in docs/commands.md and docs/policies.md run as they stand."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent


def example(doc: Path, marker: str) -> str:
    """The code block that follows ``<!-- example: marker -->`` in ``doc``."""
    text = doc.read_text(encoding="utf-8")
    found = re.search(rf"<!-- example: {re.escape(marker)} -->\n```\w*\n(.*?)```", text, re.S)
    assert found is not None, f"{doc.name}: no example {marker!r}"
    return found.group(1)


def _run(cmd: list[str], cwd: Path, timeout: float = 300) -> subprocess.CompletedProcess[str]:
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, cwd=cwd)


@pytest.mark.slow
def test_the_commands_doc_q_learning_example_runs(tmp_path: Path) -> None:
    pytest.importorskip("pettingzoo", reason="the optional extra 'rl' is not installed")
    script = tmp_path / "qlearn.py"
    script.write_text(example(ROOT / "docs" / "commands.md", "independent Q-learning"))
    out = _run([sys.executable, str(script)], tmp_path)
    assert out.returncode == 0, out.stderr
    found = re.fullmatch(r"300 steps: (\d+) states learned, team return -?\d+\n", out.stdout)
    assert found is not None, out.stdout
    assert int(found.group(1)) > 6  # every agent met several states


@pytest.mark.slow
def test_the_policy_doc_writes_checks_and_plays_a_policy(tmp_path: Path) -> None:
    doc = ROOT / "docs" / "policies.md"
    code = example(doc, "policy")
    assert len(code.splitlines()) <= 30
    (tmp_path / "mypolicy.py").write_text(code)
    commands = [line.split() for line in example(doc, "commands").splitlines() if line]
    outputs = []
    for cmd in commands:  # the console script, from the module's folder, as the doc says
        cmd = [str(BIN / cmd[0]), *cmd[1:]]
        cmd = [("20" if a == "200" else a) for a in cmd]  # shorter games for the test
        out = _run(cmd, tmp_path)
        assert out.returncode == 0, (cmd, out.stderr)
        outputs.append(out.stdout)
    check, match, league = outputs
    assert check.startswith("policy mypolicy:TowardsCows passed: ")
    assert "ours (participant, mypolicy:TowardsCows)" in match and "theirs" in match
    assert "TowardsCows" in league and "baseline" in league
