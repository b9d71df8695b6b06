#!/usr/bin/env bash
# The drift check: does the project still pass with the newest versions pyproject.toml
# allows? In a scratch venv, unpinned: ruff, mypy, lint-imports and `pytest -m "not slow"`.
# When everything passes, constraints.txt is refreshed from that venv (scripts/lock.sh), so
# CI moves to the new versions only once they are known to work. Run it at the start of
# each piece of work; a failure names the step, and the lock stays as it was.
#
#   scripts/check_latest.sh           check, and refresh the lock when it passes
#   scripts/check_latest.sh --keep    the same, keeping the scratch venv (its path is printed)
set -euo pipefail
cd "$(dirname "$0")/.."
EXTRAS="test,dev,plot,rl,cluster,fast"
keep=0
case "${1:-}" in
    "") ;;
    --keep) keep=1 ;;
    *) echo "usage: scripts/check_latest.sh [--keep]" >&2; exit 2 ;;
esac
scratch=$(mktemp -d)
if [ "$keep" = 0 ]; then trap 'rm -rf "$scratch"' EXIT; else echo "check: scratch venv $scratch/venv"; fi
venv="$scratch/venv"
step() { echo "check: $*"; }
fail() { echo "check: FAILED at: $1 (constraints.txt unchanged)" >&2; exit 1; }

step "installing the newest allowed versions (unpinned)"
python3 -m venv "$venv"
"$venv/bin/python" -m pip install --quiet --upgrade pip setuptools wheel || fail "pip upgrade"
"$venv/bin/python" -m pip install --quiet -e ".[$EXTRAS]" || fail "install"
"$venv/bin/python" -m pip list --format=freeze 2>/dev/null | grep -i -E '^(numpy|lxml|ruff|mypy|import-linter|pytest|ray|pettingzoo|gymnasium)==' | tr '\n' ' '
echo
step "ruff";         "$venv/bin/ruff" check . || fail "ruff"
step "mypy";         "$venv/bin/mypy" || fail "mypy"
step "lint-imports"; "$venv/bin/lint-imports" || fail "lint-imports"
step "pytest -m 'not slow'"
set +e
"$venv/bin/python" -m pytest -q -m "not slow" -p no:cacheprovider
rc=$?
set -e
# pytest exits 5 when it collects nothing: that is a failure too.
[ "$rc" = 0 ] || fail "pytest (exit $rc)"
scripts/lock.sh --from-venv "$venv"
step "passed: the newest versions work; constraints.txt refreshed (commit it if it changed)"
