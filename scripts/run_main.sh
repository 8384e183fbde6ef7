#!/usr/bin/env bash
# The project's main job: set up .venv, then run MAIN_CMD inside it.
#
#   bash scripts/run_main.sh [extra arguments passed on to MAIN_CMD]
#
# Results go to runs/<UTC timestamp>/ (runs/ is not committed).
set -euo pipefail
# DDS discovery stays on this machine (the graph needs no network).
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
RUN_DIR="runs/$(date -u +%Y%m%d-%H%M%S)"

# The main job: change it here, and only here. Runs from the repo root with the
# venv's bin/ first on PATH; "$@" is appended. The full ROS graph (TALOS's arm holding
# the pole, the arm's default scenario spin1.5_lh045 from its steady orbit, lockstep,
# the hoop estimated from the emulated camera, the graph's default: the estimator is
# handed the orbit's hoop state at the start, docs/arm.md) recorded to MCAP, its
# summary printed; then the report (figures like the paper's, the arm's, report.md)
# written from the bag into $RUN_DIR/report. The ideal pole on the paper's scenario:
# `bash scripts/run_main.sh --plant ideal`; truth samples: `--estimator truth_samples`.
MAIN_CMD=(hoop-launch --out "$RUN_DIR" --plant talos_arm)
REPORT_CMD=(hoop-report "$RUN_DIR")

VENV="${HOOP_VENV:-$ROOT/.venv}"
bash scripts/setup.sh
export PATH="$VENV/bin:$PATH" VIRTUAL_ENV="$VENV"

if [[ ! -x "$VENV/bin/${MAIN_CMD[0]}" ]] && ! command -v "${MAIN_CMD[0]}" >/dev/null 2>&1; then
    echo "[main] ERROR: '${MAIN_CMD[0]}' is not installed in $VENV (is its package's console_scripts entry there?)" >&2
    exit 127
fi
mkdir -p runs
echo "[main] ${MAIN_CMD[*]} $*"
"${MAIN_CMD[@]}" "$@"
echo "[main] ${REPORT_CMD[*]}"
"${REPORT_CMD[@]}"
