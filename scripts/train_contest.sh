#!/usr/bin/env bash
# Reproduces herdteam/data/qtables-contest.npz, the shipped Q-tables, byte for byte: trains
# the bundled plan (configs/train-contest.toml) from empty tables and installs the result.
#
#   scripts/train_contest.sh [--check] [herdteam train options, e.g. --jobs 2]
#
# --check trains into a scratch folder and compares with the shipped file (cmp), changing
# nothing. The bytes depend on the code: to get the shipped file's, run at the commit it
# records, with a clean tree (`herdteam tables` prints both; the script warns when HEAD
# differs). --jobs does not change the result. The run is resumable: after an interruption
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
    if cmp "$OUT/qtables.npz" "$SHIPPED"; then
        echo "train_contest: $OUT/qtables.npz is byte for byte $SHIPPED"
    else
        echo "train_contest: $OUT/qtables.npz differs from $SHIPPED" >&2
        exit 1
    fi
else
    cp "$OUT/qtables.npz" "$SHIPPED"
    echo "train_contest: wrote $SHIPPED ($(wc -c <"$SHIPPED") bytes)"
    "$BIN/herdteam" tables "$SHIPPED"
fi
