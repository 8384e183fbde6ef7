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
# the pole, the arm's default scenario spin1.5_lh045, lockstep, the hoop estimated from
# the emulated camera) started from a launch state of SPEC §8 (the hand-launched hoop:
# LAUNCH_STATE below, inside the launch set L, with the pole at rest in its nominal pose
# and the arm at its nominal posture; the camera estimator starts cold, the arm holds
# the pole until the estimate is good) with the capture strategy (docs/capture.md, "The
# graph side": why this state), recorded to MCAP, its summary printed (with SPEC §8's
# capture verdict); then the report (figures like the paper's, the arm's, the capture
# transient against the limits, report.md with the verdict) written from the bag into
# $RUN_DIR/report. From the steady orbit instead: `bash scripts/run_main.sh --init`; the
# ideal pole on the paper's scenario: `bash scripts/run_main.sh --plant ideal --init`;
# truth samples: `--estimator truth_samples`.
LAUNCH_STATE=(psi=-0.018 z_o=0.29 theta=0.1 phi=-0.037 gamma_dot=1.18 psi_dot=0.41)
MAIN_CMD=(hoop-launch --out "$RUN_DIR" --plant talos_arm --capture on --init "${LAUNCH_STATE[@]}")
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
