#!/usr/bin/env bash
# Regenerates the goal-search results (Figs. 16-18, Tables 4-6) and copies the small
# outputs into docs/. Resumable: rerun after an interruption and finished trials are kept.
# Usage: scripts/run_goalsearch.sh [OUT_DIR] [TRIALS] [JOBS]
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:-runs/goalsearch}
TRIALS=${2:-40}
JOBS=${3:-2}
PY=${PYTHON:-.venv/bin/python}
for method in proposed independent ref2; do
  "$PY" -m herdteam.goalsearch.cli experiment goal-search --method "$method" \
    --episodes 500 --trials "$TRIALS" --jobs "$JOBS" --out "$OUT" \
    --config configs/goalsearch-fig15.toml --config configs/goalsearch-ref2.toml
done
"$PY" -m herdteam.goalsearch.cli plot "$OUT"
mkdir -p docs/figures docs/goalsearch-results
cp "$OUT"/goalsearch-*.png docs/figures/
cp "$OUT"/goalsearch-tables.md "$OUT"/*-steps.csv docs/goalsearch-results/
echo "done: $OUT -> docs/figures/goalsearch-*.png, docs/goalsearch-results/"
