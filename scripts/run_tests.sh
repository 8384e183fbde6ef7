#!/usr/bin/env bash
# The project's test command (README, CI): set up .venv, lint, run the tests.
#
#   bash scripts/run_tests.sh [extra pytest arguments]
#
# 1. scripts/setup.sh (fast when already set up)
# 2. ruff check . (config: ruff.toml)
# 3. python -m pytest (config: pytest.ini; testpaths tests/ and ros_ws/src/*/test)
# Exit status: non-zero if ruff or pytest fails, or if pytest collected no test.
set -uo pipefail
# DDS discovery stays on this machine (the graph needs no network).
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${HOOP_VENV:-$ROOT/.venv}"
cd "$ROOT"

bash scripts/setup.sh || { echo "[tests] ERROR: scripts/setup.sh failed" >&2; exit 1; }
export PATH="$VENV/bin:$PATH" VIRTUAL_ENV="$VENV"

echo "[tests] ruff check ."
"$VENV/bin/ruff" check .
ruff_rc=$?

echo "[tests] pytest $*"
"$VENV/bin/python" -m pytest "$@"
pytest_rc=$?
if [[ $pytest_rc -eq 5 ]]; then
    echo "[tests] ERROR: pytest collected no tests (exit code 5): check pytest.ini testpaths" >&2
    pytest_rc=1
fi

if [[ $ruff_rc -ne 0 ]]; then
    echo "[tests] FAILED: ruff check reported problems (exit $ruff_rc, see above)" >&2
fi
if [[ $pytest_rc -ne 0 ]]; then
    echo "[tests] FAILED: pytest exit code $pytest_rc" >&2
fi
# (nothing printed on success: pytest's summary stays the closing line)
if [[ $ruff_rc -ne 0 || $pytest_rc -ne 0 ]]; then
    exit 1
fi
