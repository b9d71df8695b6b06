"""scripts/ablation_league.py writes its league into the named block of a document."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "scripts" / "ablation_league.py"


def _run(tmp_path: Path, doc: Path, block: str) -> subprocess.CompletedProcess[str]:
    cmd = [sys.executable, str(SCRIPT), "--seeds", "1", "--steps", "8",
           "--variant", "learning", "--variant", "learning-blank",
           "--out", str(tmp_path / "out"), "--doc", str(doc), "--block", block]
    return subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=300)


def test_the_league_goes_into_the_named_block_and_nowhere_else(tmp_path: Path) -> None:
    doc = tmp_path / "doc.md"
    doc.write_text(
        "<!-- BEGIN ablation -->\nold 2008\n<!-- END ablation -->\n"
        "<!-- BEGIN ablation-contest100 -->\nold 100\n<!-- END ablation-contest100 -->\n",
        encoding="utf-8",
    )
    done = _run(tmp_path, doc, "ablation-contest100")
    assert done.returncode == 0, done.stderr
    text = doc.read_text(encoding="utf-8")
    assert "old 2008" in text and "old 100" not in text
    block = text.split("<!-- BEGIN ablation-contest100 -->")[1]
    assert "| `learning-blank` |" in block
    assert block.count("| `learning` |") == 2  # the table and the table by corral


def test_a_document_without_the_block_is_a_one_line_error(tmp_path: Path) -> None:
    doc = tmp_path / "doc.md"
    doc.write_text("no markers here\n", encoding="utf-8")
    done = _run(tmp_path, doc, "ablation-contest100")
    assert done.returncode != 0
    assert "has no 'ablation-contest100' block markers" in done.stderr
    assert "Traceback" not in done.stderr
    assert doc.read_text(encoding="utf-8") == "no markers here\n"
