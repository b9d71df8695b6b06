#!/usr/bin/env bash
# Reproduces herdteam/data/qtables-contest.npz, the shipped Q-tables, byte for byte: trains
# the bundled plan (configs/train-contest.toml) from empty tables and installs the result.
#
#   scripts/train_contest.sh [--check] [herdteam train options, e.g. --jobs 2]
#
# --check trains into a scratch folder and compares with the shipped file, changing
# nothing: the same bytes, or at another commit the same tables (every Q-value and count;
# the header's provenance, which names the commit, aside). The tables depend on the code:
# to get the shipped file's, run at the commit it records or at one whose play is the
# same (the golden traces say so), with a clean tree (`herdteam tables` prints the
# commit; the script warns when HEAD differs). --jobs does not change the result. The run
# is resumable: after an interruption
# run the script again and it goes on from its last checkpoint.
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${BIN:-.venv/bin}
SHIPPED=herdteam/data/qtables-contest.npz
PLAN=configs/train-contest.toml
CHECK=0
if [ "${1:-}" = "--check" ]; then
    CHECK=1
    shift
fi
OUT=runs/train-contest
[ "$CHECK" = 1 ] && OUT=runs/train-contest-check

head=$(git rev-parse HEAD 2>/dev/null || echo unknown)
if [ -f "$SHIPPED" ]; then
    recorded=$("$BIN/herdteam" tables "$SHIPPED" --json |
        "$BIN/python" -c 'import json, sys; print(json.load(sys.stdin)["provenance"].get("git_commit"))')
    if [ "$recorded" != "$head" ]; then
        echo "train_contest: note: the shipped file was trained at $recorded, HEAD is $head:" \
            "the bytes will match only if the code is the same" >&2
    fi
fi
if [ -n "$(git status --porcelain --untracked-files=no 2>/dev/null)" ]; then
    echo "train_contest: note: the tree has uncommitted changes; the file records that" >&2
fi

export HERDTEAM_PROGRESS=${HERDTEAM_PROGRESS:-1}
"$BIN/herdteam" train --plan "$PLAN" --out "$OUT" --resume "$@"
if [ "$CHECK" = 1 ]; then
    if cmp -s "$OUT/qtables.npz" "$SHIPPED"; then
        echo "train_contest: $OUT/qtables.npz is byte for byte $SHIPPED"
    elif "$BIN/python" - "$OUT/qtables.npz" "$SHIPPED" <<'PY'
# The header records the commit the tables were trained at, so a check at a later commit
# differs in those bytes even when the code plays the same: then compare the tables.
import sys
import numpy as np
from herdteam.learning.knowledge import read_npz
(_, a), (_, b) = read_npz(sys.argv[1]), read_npz(sys.argv[2])
same = a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)
sys.exit(0 if same else 1)
PY
    then
        echo "train_contest: $OUT/qtables.npz holds the same tables as $SHIPPED" \
            "(every Q-value and count; only the header's provenance differs)"
    else
        echo "train_contest: $OUT/qtables.npz differs from $SHIPPED" >&2
        exit 1
    fi
else
    cp "$OUT/qtables.npz" "$SHIPPED"
    echo "train_contest: wrote $SHIPPED ($(wc -c <"$SHIPPED") bytes)"
    "$BIN/herdteam" tables "$SHIPPED"
fi
