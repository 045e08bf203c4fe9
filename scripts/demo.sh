#!/usr/bin/env bash
# The main job, end to end, on data the project makes itself (README command 1).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
. .venv/bin/activate
export MUJOCO_GL="${MUJOCO_GL:-egl}"
python scripts/demo.py "$@"
