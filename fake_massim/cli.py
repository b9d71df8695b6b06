"""``fake-massim``: the bundled MASSIM-compatible server (placeholder until it lands)."""

from __future__ import annotations

import sys
from collections.abc import Sequence


def main(argv: Sequence[str] | None = None) -> int:
    print("fake-massim: not built yet", file=sys.stderr)
    return 1


if __name__ == "__main__":
    sys.exit(main())
