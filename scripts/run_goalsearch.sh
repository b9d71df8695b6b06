#!/usr/bin/env bash
# Regenerates the goal-search results of docs/goalsearch.md: the seven methods (Figs. 16-18,
# Tables 4-6, the no-sharing twins, the ablations of [2]), the D_th x K sweep of [2]
# (configs/goalsearch-ref2-sweep.toml), the figures in docs/figures/ and the generated
# blocks of docs/goalsearch.md (scripts/goalsearch_report.py). Resumable: rerun after an
# interruption and the finished trials are kept.
# Usage: scripts/run_goalsearch.sh [OUT_DIR] [TRIALS] [JOBS] [EXTRA ARGS for every run...]
#   OUT_DIR/ holds the methods, OUT_DIR-sweep/ the sweep points.
#   JOBS: worker processes (default 1); HERDTEAM_SWEEP: executor options, as in
#   scripts/reproduce_results.sh (with --executor ray, leave JOBS out: the cluster's CPUs).
#   GOALSEARCH_SWEEP=0 skips the sweep (about 2 CPU-hours at 40 trials, 4.5 before the speed
#   work on [2]; the methods take about 1).
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:-runs/goalsearch}
TRIALS=${2:-40}
JOBS=${3:-}
EXTRA=("${@:4}")
SWEEP_OUT="$OUT-sweep"
PY=${PYTHON:-.venv/bin/python}
read -r -a SWEEP <<< "${HERDTEAM_SWEEP:-}"
COMMON=(--episodes 500 --trials "$TRIALS" ${JOBS:+--jobs "$JOBS"}
  --config configs/goalsearch-fig15.toml --config configs/goalsearch-ref2.toml)
for method in proposed proposed-faithful independent independent-faithful \
    ref2 ref2-no-replay ref2-no-sharing; do
  "$PY" -m herdteam.cli experiment goal-search --method "$method" --out "$OUT" \
    "${COMMON[@]}" "${SWEEP[@]}" "${EXTRA[@]}"
done
if [ "${GOALSEARCH_SWEEP:-1}" != 0 ]; then
  # Our default point is the same config and seeds as the ref2 run above: start from its
  # trials (the runner checks each file's method, seed, episodes and config digest, and
  # recomputes any that do not match).
  default="$SWEEP_OUT/dist_threshold=0.3,replay_steps=10/trials/ref2"
  mkdir -p "$default" && cp -n "$OUT"/trials/ref2/trial-*.json "$default"/ 2>/dev/null || true
  "$PY" -m herdteam.cli experiment goal-search --method ref2 \
    --sweep configs/goalsearch-ref2-sweep.toml --out "$SWEEP_OUT" \
    "${COMMON[@]}" "${SWEEP[@]}" "${EXTRA[@]}"
fi
"$PY" -m herdteam.cli plot "$OUT"
mkdir -p docs/figures
cp "$OUT"/goalsearch-*.png docs/figures/
"$PY" scripts/goalsearch_report.py --main "$OUT" --sweep "$SWEEP_OUT"
echo "done: figures in docs/figures/goalsearch-*.png, tables in docs/goalsearch.md"
