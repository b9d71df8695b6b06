#!/usr/bin/env bash
# The timing-sensitive tests N times in a row beside CPU-bound jobs (docs/runtime.md,
# "Timing-sensitive tests"): one busy loop per core, killed at the end, a line per run
# with its result, duration and the load average, then the count of passing runs.
#
#   scripts/timing_stress.sh [RUNS [BUSY_LOOPS]]     (default 20 runs, one loop per core)
#
# Run from the repository root with its .venv; extra pytest arguments via PYTEST_ARGS.
set -u
runs=${1:-20}
loops=${2:-$(nproc)}
python=${PYTHON:-.venv/bin/python}
tests=(tests/test_executor.py tests/test_progress.py tests/test_runtime.py tests/test_server.py
       tests/test_codec_bombs.py tests/test_view_browser.py)

hogs=()
for _ in $(seq "$loops"); do
    python3 -c 'while True: pass' &
    hogs+=("$!")
done
trap 'kill "${hogs[@]}" 2>/dev/null' EXIT

echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)"
echo "busy loops: $loops; tests: ${tests[*]}"
passed=0
for i in $(seq "$runs"); do
    start=$(date +%s)
    log=$(mktemp)
    if "$python" -m pytest -q -p no:cacheprovider ${PYTEST_ARGS:-} "${tests[@]}" >"$log" 2>&1; then
        passed=$((passed + 1))
        verdict=pass
    else
        verdict=FAIL
    fi
    summary=$(grep -E '^[0-9]+ (passed|failed)|^(FAILED|ERROR) ' "$log" | tr '\n' ' ')
    echo "run $i: $verdict in $(( $(date +%s) - start )) s; load $(cut -d' ' -f1-3 /proc/loadavg); $summary"
    if [ "$verdict" = FAIL ]; then
        cp "$log" "${TMPDIR:-/tmp}/timing-stress-run$i.log"
        echo "  (its output: ${TMPDIR:-/tmp}/timing-stress-run$i.log)"
    fi
    rm -f "$log"
done
echo "$passed of $runs runs passed"
[ "$passed" -eq "$runs" ]
