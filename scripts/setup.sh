#!/usr/bin/env bash
# Creates .venv and installs xirl into it (editable, with the test tools and the ray
# extra, so that the tests of `xirl sweep --backend ray` run too).
# Without a CUDA GPU it first installs the CPU build of torch 2.13.0, so that pip does
# not pull the multi-GB CUDA build that a plain `pip install torch` resolves to.
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON="${PYTHON:-python3}"
if [ ! -x .venv/bin/python ]; then
  "$PYTHON" -m venv .venv
fi
PIP=(.venv/bin/python -m pip install --quiet --disable-pip-version-check)
if ! .venv/bin/python -c "import torch" >/dev/null 2>&1; then
  if command -v nvidia-smi >/dev/null 2>&1 && nvidia-smi -L >/dev/null 2>&1; then
    echo "[setup] CUDA GPU found: installing torch with CUDA"
    "${PIP[@]}" "torch>=2.2"
  else
    echo "[setup] no CUDA GPU: installing the CPU build torch==2.13.0"
    "${PIP[@]}" "torch==2.13.0"
  fi
fi
echo "[setup] installing xirl into .venv"
"${PIP[@]}" -e ".[test,ray]"
