#!/usr/bin/env bash
# Lint, type-check and run the tests (README command 2). Real-data tests use $MOTIONKIT_SHARED_DATA.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
. .venv/bin/activate
export MUJOCO_GL="${MUJOCO_GL:-egl}"
ruff check motionkit gad tests bench scripts
ruff format --check motionkit gad tests bench scripts
mypy
python -m pytest "$@"
