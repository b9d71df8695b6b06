"""Regenerate fake_massim/data/pacing-massim2011.json from our team's real-server recordings.

    python scripts/extract_pacing.py [../shared/transcripts/s700-baseline-vs-random]

For every step of the recorded game, the arrival time of each of the six agents' perceptions
relative to the first of the step, in milliseconds, in account order. ``fake-massim --pacing
real`` delays each agent's perception by the offsets of a randomly drawn recorded step.
"""

from __future__ import annotations

import gzip
import json
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "fake_massim" / "data" / "pacing-massim2011.json"
_STEP = re.compile(r' step="(\d+)"')


def arrivals(folder: Path) -> tuple[list[str], dict[int, dict[str, float]]]:
    files = sorted(folder.glob("*.session.jsonl.gz"))
    if not files:
        raise SystemExit(f"no *.session.jsonl.gz recordings in {folder}")
    accounts, steps = [], {}
    for path in files:
        with gzip.open(path, "rt", encoding="utf-8") as stream:
            header = json.loads(stream.readline())
            account = header["account"]
            accounts.append(account)
            for line in stream:
                obj = json.loads(line)
                xml = obj.get("xml", "")
                if obj.get("dir") == "recv" and "request-action" in xml:
                    step = int(_STEP.search(xml).group(1))
                    steps.setdefault(step, {})[account] = obj["t"]
    return accounts, steps


def main() -> int:
    folder = Path(sys.argv[1]) if len(sys.argv) > 1 else (
        ROOT.parent / "shared" / "transcripts" / "s700-baseline-vs-random"
    )
    accounts, steps = arrivals(folder)
    rows = []
    for step in sorted(steps):
        got = steps[step]
        if len(got) != len(accounts):
            continue
        first = min(got.values())
        rows.append([round(got[a] - first, 1) for a in accounts])
    OUT.write_text(json.dumps({
        "source": f"arrival times of {len(accounts)} agents' perceptions, {folder.name}, "
                  "recorded by herdteam from a real MASSIM server on loopback",
        "accounts": accounts,
        "offsets_ms": rows,
    }, separators=(",", ":")) + "\n", encoding="utf-8")
    print(f"wrote {OUT}: {len(rows)} steps", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
