#!/usr/bin/env bash
# Create or update the project's virtual environment (.venv at the repo root).
#
#   bash scripts/setup.sh           # idempotent; fast no-op when nothing changed
#   bash scripts/setup.sh --clean   # delete .venv and build it again from scratch
#
# Steps:
#   1. check python3: >= 3.11 (the lock pins numpy 2.4, scipy 1.17, mujoco 4, which
#      need 3.11; it is resolved and tested for CPython 3.11)
#   2. create .venv if missing (or broken)
#   3. install pip/setuptools pinned in requirements.lock, then the whole lock
#   4. install every ros_ws/src/<pkg> that has a setup.py in editable mode
#      (--no-deps --no-build-isolation) and copy its data_files (package.xml,
#      ament index marker, config/...) into the venv prefix, as colcon would
#   5. write a .pth file so that every interpreter of the venv starts with
#      AMENT_PREFIX_PATH containing the venv prefix (needed by ament_index_python)
#      and, unless already set, ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST (DDS stays on
#      this machine: the simulation graph needs no network)
#   6. write a stamp (hash of the lock, this script and the packages' setup and
#      data files); the next run with the same hash skips steps 3-5
#
# Environment: PYTHON (interpreter to build the venv with, default python3),
# HOOP_VENV (venv path, default <repo>/.venv). Works without a TTY (CI=true).
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
PYTHON="${PYTHON:-python3}"
VENV="${HOOP_VENV:-$ROOT/.venv}"
LOCK="$ROOT/requirements.lock"
SRC="$ROOT/ros_ws/src"
STAMP="$VENV/.hoop-setup-stamp"
PTH_NAME="00_hoop_ament_prefix_path.pth"

log() { echo "[setup] $*"; }
die() { echo "[setup] ERROR: $*" >&2; exit 1; }

CLEAN=0
for arg in "$@"; do
    case "$arg" in
        --clean) CLEAN=1 ;;
        -h|--help) sed -n '2,21p' "${BASH_SOURCE[0]}"; exit 0 ;;
        *) die "unknown argument: $arg (see --help)" ;;
    esac
done

# Non-interactive pip everywhere (CI, Docker, no TTY).
export PIP_NO_INPUT=1 PIP_DISABLE_PIP_VERSION_CHECK=1
PIP_QUIET=(-q)
if [[ -n "${CI:-}" || ! -t 1 ]]; then
    export PIP_PROGRESS_BAR=off
fi

# --- 1. interpreter ------------------------------------------------------
command -v "$PYTHON" >/dev/null 2>&1 \
    || die "'$PYTHON' not found: install Python 3.11 or set PYTHON=/path/to/python3.11"
if ! "$PYTHON" -c 'import sys; sys.exit(0 if sys.version_info >= (3, 11) else 1)'; then
    die "Python >= 3.11 is required (requirements.lock pins numpy, scipy, mujoco releases that" \
        "need it), but '$PYTHON' is $("$PYTHON" -V 2>&1). Set PYTHON=/path/to/python3.11"
fi
PYVER="$("$PYTHON" -c 'import sys; print("%d.%d" % sys.version_info[:2])')"
log "interpreter: $(command -v "$PYTHON") (Python $("$PYTHON" -c 'import platform; print(platform.python_version())'))"
if [[ "$PYVER" != "3.11" ]]; then
    log "WARNING: requirements.lock was resolved and tested for CPython 3.11, not $PYVER;"
    log "         if a pinned wheel is missing for $PYVER, use PYTHON=python3.11."
fi
[[ -f "$LOCK" ]] || die "missing $LOCK"

# One setup at a time (run_tests.sh and run_main.sh may start together).
if command -v flock >/dev/null 2>&1; then
    exec 9>"$VENV.setup-lock"
    flock 9
fi

# --- 2. venv -------------------------------------------------------------
if [[ "$CLEAN" == 1 && -d "$VENV" ]]; then
    log "--clean: removing $VENV"
    rm -rf "$VENV"
fi
VPY="$VENV/bin/python"
if [[ -d "$VENV" ]] && ! "$VPY" -c 'import sys' >/dev/null 2>&1; then
    log "existing $VENV is broken (its python does not run): recreating it"
    rm -rf "$VENV"
fi
if [[ ! -d "$VENV" ]]; then
    log "creating venv $VENV"
    "$PYTHON" -m venv "$VENV" \
        || die "'$PYTHON -m venv' failed (on Debian/Ubuntu: apt-get install python3-venv)"
fi

# --- packages of the workspace -----------------------------------------------
PKGS=()
if [[ -d "$SRC" ]]; then
    for d in "$SRC"/*/; do
        d="${d%/}"
        [[ -f "$d/setup.py" ]] && PKGS+=("$d")
    done
fi

# Hash of everything that needs a reinstall when it changes: the lock, this
# script, the venv's Python version, and for each package every file except its
# Python package directories (editable: live) and its tests.
compute_hash() {
    "$VPY" - "$LOCK" "${BASH_SOURCE[0]}" "${PKGS[@]}" <<'EOF'
import hashlib
import os
import sys

h = hashlib.sha256(sys.version.encode())
for path in sys.argv[1:3]:
    h.update(path.encode() + b"\0" + open(path, "rb").read())
skip_dirs = {"test", "tests", "build", "__pycache__", ".pytest_cache", ".ruff_cache"}
for pkg in sys.argv[3:]:
    h.update(b"pkg\0" + pkg.encode())
    for dirpath, dirnames, filenames in os.walk(pkg):
        keep = []
        for d in sorted(dirnames):
            full = os.path.join(dirpath, d)
            if d in skip_dirs or d.endswith(".egg-info") or d.startswith("."):
                continue
            if dirpath == pkg and os.path.exists(os.path.join(full, "__init__.py")):
                continue  # Python package: installed editable, edits are live
            keep.append(d)
        dirnames[:] = keep
        for f in sorted(filenames):
            if f.endswith((".pyc", ".pyo")):
                continue
            full = os.path.join(dirpath, f)
            h.update(os.path.relpath(full, pkg).encode() + b"\0")
            with open(full, "rb") as fh:
                h.update(fh.read())
print(h.hexdigest())
EOF
}

SITE="$("$VPY" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')"
HASH="$(compute_hash)"
if [[ -f "$STAMP" && "$(cat "$STAMP")" == "$HASH" && -f "$SITE/$PTH_NAME" ]]; then
    log "up to date ($VENV, stamp ${HASH:0:12}): nothing to do"
    exit 0
fi
rm -f "$STAMP"

# --- 3. locked dependencies ----------------------------------------------------
pin_of() { grep -E "^$1==" "$LOCK" | head -n1 || true; }
BOOTSTRAP=()
for tool in pip setuptools; do
    p="$(pin_of "$tool")"
    [[ -n "$p" ]] && BOOTSTRAP+=("$p")
done
if [[ ${#BOOTSTRAP[@]} -gt 0 ]]; then
    log "installing build tools: ${BOOTSTRAP[*]}"
    "$VPY" -m pip install "${PIP_QUIET[@]}" "${BOOTSTRAP[@]}"
fi
log "installing $(grep -cE '^[A-Za-z0-9].*==' "$LOCK") pinned packages from requirements.lock (first time: 2-3 min)"
t0=$SECONDS
# --no-build-isolation: the only sdist (empy) builds with the pinned setuptools.
"$VPY" -m pip install "${PIP_QUIET[@]}" --no-build-isolation -r "$LOCK"
log "requirements installed in $((SECONDS - t0)) s"

# --- 4. workspace packages, editable ---------------------------------------------
# Drop editable installs whose source directory is gone.
"$VPY" - "$SRC" <<'EOF' | while read -r gone; do
import json
import os
import subprocess
import sys

out = subprocess.run([sys.executable, "-m", "pip", "list", "--editable", "--format=json"],
                     capture_output=True, text=True, check=True).stdout
for d in json.loads(out or "[]"):
    loc = d.get("editable_project_location") or ""
    if loc.startswith(sys.argv[1] + os.sep) and not os.path.exists(os.path.join(loc, "setup.py")):
        print(d["name"])
EOF
    log "uninstalling $gone (its source directory is gone)"
    "$VPY" -m pip uninstall -y -q "$gone"
done

if [[ ${#PKGS[@]} -gt 0 ]]; then
    EDITABLE=()
    for d in "${PKGS[@]}"; do EDITABLE+=(-e "$d"); done
    log "installing editable: $(for d in "${PKGS[@]}"; do printf '%s ' "$(basename "$d")"; done)"
    # (output kept for errors only: setuptools warns loudly about every editable build)
    if ! out="$("$VPY" -m pip install "${PIP_QUIET[@]}" --no-deps --no-build-isolation \
            "${EDITABLE[@]}" 2>&1)"; then
        echo "$out" >&2
        die "editable install failed"
    fi
    # Editable wheels carry no data_files: copy them into the prefix, as colcon does,
    # so ament_index_python finds the packages (share/<pkg>/package.xml, config/...).
    for d in "${PKGS[@]}"; do
        name="$(basename "$d")"
        rm -rf "${VENV:?}/share/$name"
        log "data files of $name -> $VENV/share/$name"
        if ! out="$(cd "$d" && "$VPY" setup.py -q install_data --install-dir "$VENV" 2>&1)"; then
            echo "$out" >&2
            die "install_data failed for $name"
        fi
    done
else
    log "no packages with a setup.py under $SRC (nothing to install editable)"
fi

# --- 5. AMENT_PREFIX_PATH at interpreter start-up -----------------------------------
log "writing $SITE/$PTH_NAME (AMENT_PREFIX_PATH += venv prefix; DDS discovery on localhost)"
cat > "$SITE/$PTH_NAME" <<'EOF'
import os, sys; _p = [x for x in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if x]; sys.prefix in _p or os.environ.__setitem__('AMENT_PREFIX_PATH', os.pathsep.join(_p + [sys.prefix]))
import os; os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
EOF
"$VPY" -c 'import os, sys; assert sys.prefix in os.environ["AMENT_PREFIX_PATH"].split(os.pathsep)' \
    || die "the .pth file did not set AMENT_PREFIX_PATH"

# --- 6. stamp ---------------------------------------------------------------------
echo "$HASH" > "$STAMP"
log "done: $VENV is ready (stamp ${HASH:0:12}). Use it with: source .venv/bin/activate"
