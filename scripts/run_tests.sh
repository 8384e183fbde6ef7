#!/usr/bin/env bash
# The project's test command (README, CI): set up .venv, lint, run the tests.
#
#   bash scripts/run_tests.sh [extra pytest arguments]
#
# 1. scripts/setup.sh (fast when already set up)
# 2. ruff check . (config: ruff.toml)
# 3. python -m pytest (config: pytest.ini; testpaths tests/ and ros_ws/src/*/test): the
#    tests on 2 workers, then the wall-clock ones alone (below)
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

# Two parts: the tests that do not depend on wall-clock time on JOBS parallel workers
# (pytest-xdist; --dist loadscope keeps a module's tests, and its module-scoped graph runs,
# on one worker), then the `wallclock` ones (real-time graphs, wall-clock bounds, paced
# publishing) alone, so that a parallel test's load does not decide them.
# HOOP_TEST_JOBS=0 runs the first part in this process too.
JOBS="${HOOP_TEST_JOBS:-2}"
echo "[tests] pytest -n $JOBS -m 'not wallclock' $*"
"$VENV/bin/python" -m pytest -n "$JOBS" --dist loadscope -m "not wallclock" "$@"
parallel_rc=$?
echo "[tests] pytest -m wallclock $*"
"$VENV/bin/python" -m pytest -m wallclock "$@"
wallclock_rc=$?
# Exit code 5: that part collected no test. A failure only if neither part ran any.
pytest_rc=0
for rc in $parallel_rc $wallclock_rc; do
    if [[ $rc -ne 0 && $rc -ne 5 ]]; then pytest_rc=$rc; fi
done
if [[ $parallel_rc -eq 5 && $wallclock_rc -eq 5 ]]; then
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
