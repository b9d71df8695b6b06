"""The code version results were made with: the git commit of the source tree, if any."""

from __future__ import annotations

import subprocess
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


@dataclass(frozen=True, slots=True)
class CodeVersion:
    commit: str | None  # None: not a git checkout (an installed wheel) or no git
    dirty: bool | None  # tracked files differ from the commit (untracked files do not count)

    def short(self) -> str | None:
        return self.commit[:7] if self.commit else None


def _git(*args: str) -> str | None:
    try:
        out = subprocess.run(
            ["git", *args], cwd=ROOT, capture_output=True, text=True, timeout=10
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() if out.returncode == 0 else None


def code_version(*, exclude: tuple[str, ...] = ()) -> CodeVersion:
    """HEAD of the tree the package runs from, and whether tracked files are changed
    (``exclude``: paths relative to the root that do not count, e.g. the output file)."""
    if not (ROOT / ".git").exists():
        return CodeVersion(None, None)
    commit = _git("rev-parse", "HEAD")
    if commit is None:
        return CodeVersion(None, None)
    status = _git(
        "status", "--porcelain", "--untracked-files=no", "--", ".",
        *(f":(exclude){p}" for p in exclude),
    )
    return CodeVersion(commit, None if status is None else bool(status))
