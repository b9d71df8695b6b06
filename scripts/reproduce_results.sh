#!/usr/bin/env bash
# Regenerates every number and figure in docs/results.md and docs/transfer.md.
#
#   scripts/reproduce_results.sh [SEEDS] [STEPS]
#
# Each worker plays up to 16 games at once (--batch, the default; a game's results do not
# depend on it). Defaults: 10 seeds of 50,000 steps per herding condition (Table 3's eight conditions and
# the two extra ones of Fig. 14), under the real server's scoring (massim2011) and under
# the protocol documents' (protocol2008); the transfer study (configs/transfer-study.toml,
# docs/transfer.md); and the goal-search study (scripts/run_goalsearch.sh: 40 trials per
# method and sweep point, docs/goalsearch.md).
# Every run is resumable: run the script again after an interruption and it goes on.
# On a 2-core machine each 100-game herding table takes about 16 min (docs/benchmarks.md).
# HERDTEAM_SWEEP holds executor options for every sweep, e.g. to run them on a Ray
# cluster: HERDTEAM_SWEEP="--executor ray --address HEAD:6379" (docs/commands.md, "Sweeps on a cluster").
set -euo pipefail
cd "$(dirname "$0")/.."
SEEDS="${1:-10}"
STEPS="${2:-50000}"
OUT="runs/table3"
BIN=.venv/bin
export HERDTEAM_PROGRESS=1
read -r -a SWEEP <<< "${HERDTEAM_SWEEP:-}"

# Table 3's eight conditions and Fig. 14's two without heuristics, seed by seed, under the
# protocol documents' scoring (a cow entering the corral scores and leaves): the main table
"$BIN/herdteam" experiment herding --preset table3 --scoring protocol2008 \
    --steps "$STEPS" --seeds "$SEEDS" --out runs/protocol2008 "${SWEEP[@]}"
"$BIN/herdteam" experiment compare runs/protocol2008
"$BIN/herdteam" plot runs/protocol2008
# ... and under the real server's scoring (a cow counts while it stands in the corral)
"$BIN/herdteam" experiment herding --preset table3 --steps "$STEPS" --seeds "$SEEDS" \
    --out "$OUT" "${SWEEP[@]}"
"$BIN/herdteam" experiment compare "$OUT"
# ... and with the learning team's corral north-east (docs/results.md, Section 1.6.1)
"$BIN/herdteam" experiment herding --preset table3 --scoring protocol2008 --corral ne \
    --steps "$STEPS" --seeds "$SEEDS" --out runs/table3-ne "${SWEEP[@]}"
# ... and north-east under the real server's scoring
"$BIN/herdteam" experiment herding --preset table3 --corral ne \
    --steps "$STEPS" --seeds "$SEEDS" --out runs/table3-ne-massim2011 "${SWEEP[@]}"
# The package's tuned learning defaults (docs/learning.md), 3 seeds, scenarios 1 and 2
"$BIN/herdteam" experiment herding --scenario 1 2 --state-space 2 --variant tuned \
    --steps "$STEPS" --seeds 3 --out runs/tuned "${SWEEP[@]}"

# The transfer study: where Eq. 5 sharing helps, hurts or does nothing (docs/transfer.md)
"$BIN/herdteam" experiment transfer-study --resume --out runs/transfer-study "${SWEEP[@]}"
# ... and its extension: the budget line to 20,000 steps, scenarios 2 and 3
"$BIN/herdteam" experiment transfer-study --design configs/transfer-extension.toml --resume \
    --out runs/transfer-extension "${SWEEP[@]}"
# ... and the budget line to the paper's 50,000 steps (scenario 1, three arms)
"$BIN/herdteam" experiment transfer-study --design configs/transfer-50k.toml --resume \
    --out runs/transfer-50k "${SWEEP[@]}"
# ... and where the team can herd: the corral north-east (scenarios 1 and 2)
"$BIN/herdteam" experiment transfer-study --design configs/transfer-corral.toml --resume \
    --out runs/transfer-corral "${SWEEP[@]}"
"$BIN/python" scripts/make_transfer_md.py runs/transfer-study --extension runs/transfer-extension \
    --paper-budget runs/transfer-50k --corral runs/transfer-corral

# The cooperative goal search (Tables 4-6, Figs 16-18, the no-sharing twins, the ablations
# and the D_th x K sweep of [2]); it also fills the generated blocks of docs/goalsearch.md
if [ -x scripts/run_goalsearch.sh ]; then
    scripts/run_goalsearch.sh runs/goalsearch 40 1
fi

"$BIN/python" scripts/make_results_md.py --herding runs/protocol2008 --goalsearch runs/goalsearch \
    --table herding-tuned=runs/tuned --table herding-massim2011="$OUT" \
    --table herding-ne=runs/table3-ne --table herding-ne-massim2011=runs/table3-ne-massim2011
