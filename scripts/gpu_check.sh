#!/usr/bin/env bash
# One short end-to-end check on a machine with a GPU (under 10 minutes), everything written to one folder:
#   1. install carried wheels without network (.whl/*.whl: mujoco-core, mujoco (--no-deps), mujoco-mjx,
#      trimesh, etils, ... for the machine's Python) into /tmp/site, unless mujoco.mjx already imports;
#   2. the MJX-vs-CPU parity tests with JAX on the GPU;
#   3. bench/env.py --backend mjx at 4096 envs (policy steps/s vs the raw backend step);
#   4. an 8-minute teacher run with 4096 envs on MJX + CUDA learner, then its gad.evaluate table.
# Usage: bash scripts/gpu_check.sh [OUT_DIR]   (default: $OUT, else gpu_check/)
set -uo pipefail
cd "$(dirname "$0")/.."
out="${1:-${OUT:-gpu_check}}"
mkdir -p "$out"
export XLA_PYTHON_CLIENT_PREALLOCATE=false MUJOCO_GL=egl PYTHONUNBUFFERED=1
export MOTIONKIT_CACHE="${MOTIONKIT_CACHE:-/tmp/motionkit_cache}"
py="${PYTHON:-python3}"
{
  echo "== machine"; nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv 2>&1 | head -3
  $py -c "import jax, torch; print('jax', jax.__version__, jax.devices()); print('torch', torch.__version__, torch.cuda.is_available())"
} 2>&1 | tee "$out/machine.txt"
if ! $py -c "import mujoco.mjx" 2>/dev/null; then
  if ls .whl/*.whl >/dev/null 2>&1; then
    $py -m pip install -q --no-index --no-deps --no-compile --no-cache-dir --upgrade --target /tmp/site .whl/*.whl || exit 1
    export PYTHONPATH="/tmp/site:$PWD${PYTHONPATH:+:$PYTHONPATH}"
  else
    echo "mujoco.mjx is missing and no wheels are in .whl/" | tee "$out/error.txt"; exit 1
  fi
fi
export PYTHONPATH="$PWD${PYTHONPATH:+:$PYTHONPATH}"
echo "== parity (MJX on $($py -c 'import jax; print(jax.default_backend())') vs MuJoCo CPU)" | tee "$out/parity.txt"
timeout 240 $py -m pytest -q -p no:cacheprovider tests/gad/env/test_mjx.py 2>&1 | tee -a "$out/parity.txt"
echo "== bench" | tee "$out/bench.txt"
timeout 180 $py bench/env.py --backend mjx --envs 4096 --steps 50 --threads 16 2>&1 | tee -a "$out/bench.txt"
timeout 120 $py bench/env.py --backend cpu --envs 4096 --steps 20 --threads 16 2>&1 | tee -a "$out/bench.txt"
echo "== teacher, 8 minutes, 4096 envs, MJX + CUDA" | tee "$out/teacher.txt"
timeout 560 $py -m gad.train teacher --backend mjx --device cuda --envs 4096 --time-limit 480 \
  --log-dir "$out/teacher" 2>&1 | tail -40 | tee -a "$out/teacher.txt"
timeout 120 $py -m gad.evaluate "$out/teacher/last.pt" --json "$out/teacher_eval.json" 2>&1 | tee -a "$out/teacher.txt"
echo "done: $out"
