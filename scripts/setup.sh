#!/usr/bin/env bash
# Create .venv and install motionkit + gad with everything the demo and the tests need
# (the MJX backend, extra `gpu`, is left out: its parity tests skip without it, see README).
set -euo pipefail
cd "$(dirname "$0")/.."
if [ ! -x .venv/bin/python ]; then
  python3 -m venv .venv
fi
. .venv/bin/activate
python -m pip install -q --upgrade pip
# CPU torch first: a bare torch requirement would pull a multi-GB CUDA build. Where pip's index is plain PyPI,
# TORCH_INDEX_URL=https://download.pytorch.org/whl/cpu picks the CPU wheel.
python -m pip install -q torch==2.13.0 ${TORCH_INDEX_URL:+--index-url "$TORCH_INDEX_URL"}
python -m pip install -q -e ".[viz,ray,dev]"
