"""scripts/equivalence.py: the old-against-new comparison of herding results (issue 21).

Synthetic result folders in the experiments' format (seed<k>.json with the settings,
seed<k>.csv with the success curve): the same curves are equivalent, shifted ones are not,
and the control splits each code's seeds in halves.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "scripts" / "equivalence.py"
COND = "s1-ss2-transfer-heur"


def _folder(root: Path, curves: list[np.ndarray]) -> Path:
    out = root / COND
    out.mkdir(parents=True)
    for seed, curve in enumerate(curves):
        (out / f"seed{seed}.json").write_text(json.dumps({"settings": {"seed": seed}}))
        rows = "\n".join(f"{i},{v:.4f}" for i, v in enumerate(curve))
        (out / f"seed{seed}.csv").write_text("step,success\n" + rows + "\n")
    return root


def _curves(seed: int, shift: float = 0.0) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    steps = np.arange(400, dtype=np.float64)
    return [np.minimum(100.0, steps / 8 * rng.uniform(0.8, 1.2) + shift) for _ in range(8)]


def _run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, str(SCRIPT), "--every", "100", *args],
        capture_output=True, text=True, cwd=ROOT,
    )


def test_the_same_results_are_equivalent_and_shifted_ones_are_not(tmp_path: Path) -> None:
    old = _folder(tmp_path / "old", _curves(1))
    same = _folder(tmp_path / "same", _curves(1))
    done = _run("--old", str(old), "--new", str(same))
    assert done.returncode == 0, done.stderr
    assert f"| {COND} | 8 |" in done.stdout and "| yes |" in done.stdout
    shifted = _folder(tmp_path / "shifted", _curves(1, shift=30.0))
    done = _run("--old", str(old), "--new", str(shifted), "--out", str(tmp_path / "eq.md"))
    assert done.returncode == 1
    assert "no (" in done.stdout and "of 4 checkpoints)" in done.stdout
    assert (tmp_path / "eq.md").read_text() == done.stdout


def test_the_control_compares_each_code_s_halves(tmp_path: Path) -> None:
    old = _folder(tmp_path / "old", _curves(2))
    new = _folder(tmp_path / "new", _curves(3))
    done = _run("--old", str(old), "--new", str(new), "--control")
    assert "The old code, seeds of its first half against its second half" in done.stdout
    assert "The new code, seeds of its first half against its second half" in done.stdout
    assert done.stdout.count(f"| {COND} | 4 |") == 2  # 8 seeds: halves of 4


def test_a_missing_folder_is_a_clear_error(tmp_path: Path) -> None:
    done = _run("--old", str(tmp_path / "nope"), "--new", str(tmp_path))
    assert done.returncode == 2 and "no such results folder" in done.stderr


def test_the_whole_curve_test_finds_a_shift_at_a_few_checkpoints_only(tmp_path: Path) -> None:
    """Two samples of one code pass the permutation gate; a shift confined to a stretch of
    the curve (what the pointwise columns cannot tell from chance) fails it."""
    old = _folder(tmp_path / "old", _curves(4))
    twin = _folder(tmp_path / "twin", _curves(5))
    done = _run("--old", str(old), "--new", str(twin), "--permutations", "300")
    assert done.returncode == 0, done.stdout
    p = float(done.stdout.splitlines()[2].rstrip(" |").rsplit("|", 1)[1])
    assert 0.05 <= p <= 1.0
    bumped = _curves(5)
    for c in bumped:
        c[100:200] += 25.0
    moved = _folder(tmp_path / "moved", bumped)
    done = _run("--old", str(old), "--new", str(moved), "--permutations", "300")
    assert done.returncode == 1
    p = float(done.stdout.splitlines()[2].rstrip(" |").rsplit("|", 1)[1])
    assert p < 0.05
    # the pointwise gates can be chosen instead, and a bad count is a clear error
    assert _run("--old", str(old), "--new", str(twin), "--gate", "overlap").returncode in (0, 1)
    bad = _run("--old", str(old), "--new", str(twin), "--permutations", "0")
    assert bad.returncode == 2 and "--permutations" in bad.stderr
