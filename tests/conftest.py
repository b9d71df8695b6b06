"""Shared fixtures: the read-only reference data in ../shared (skip clearly if absent)."""

from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared"
TRANSCRIPTS = SHARED / "transcripts"


def need_shared() -> Path:
    if not TRANSCRIPTS.is_dir():
        pytest.skip(f"reference transcripts not found at {TRANSCRIPTS} (../shared is absent)")
    return TRANSCRIPTS


@pytest.fixture
def transcripts() -> Path:
    return need_shared()
