#!/usr/bin/env bash
# Regenerates the goal-search results (Figs. 16-18, Tables 4-6): runs the three methods,
# plots, and copies the figures to docs/figures/. Resumable: rerun after an interruption
# and the finished trials are kept. The tables are written to OUT/goalsearch-tables.md
# (copied by hand into docs/goalsearch.md).
# Usage: scripts/run_goalsearch.sh [OUT_DIR] [TRIALS] [JOBS]
# JOBS: worker processes (default 1); HERDTEAM_SWEEP: executor options, as in
# scripts/reproduce_results.sh (with --executor ray, leave JOBS out: the cluster's CPUs).
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:-runs/goalsearch}
TRIALS=${2:-40}
JOBS=${3:-}
PY=${PYTHON:-.venv/bin/python}
read -r -a SWEEP <<< "${HERDTEAM_SWEEP:-}"
for method in proposed proposed-faithful independent ref2; do
  "$PY" -m herdteam.cli experiment goal-search --method "$method" \
    --episodes 500 --trials "$TRIALS" ${JOBS:+--jobs "$JOBS"} --out "$OUT" \
    --config configs/goalsearch-fig15.toml --config configs/goalsearch-ref2.toml "${SWEEP[@]}"
done
"$PY" -m herdteam.cli plot "$OUT"
mkdir -p docs/figures
cp "$OUT"/goalsearch-*.png docs/figures/
echo "done: figures in docs/figures/goalsearch-*.png, tables in $OUT/goalsearch-tables.md"
