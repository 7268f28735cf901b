#!/usr/bin/env bash
# Create .venv and install graspclip with everything the tests and the demo need.
# Idempotent: a second run only re-installs graspclip itself (editable, fast).
#
# PyTorch: on a machine without a GPU we first try PyTorch's CPU-only wheels, so that a
# multi-GB CUDA build is not pulled in. If that index cannot be reached (offline mirrors,
# firewalls), we fall back to the default index. GPU users: install the torch/torchvision
# build for your CUDA version into the venv first (see README); setup keeps a working torch.
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON=${PYTHON:-python3}
VENV=${GRASPCLIP_VENV:-.venv}
CPU_INDEX=${GRASPCLIP_TORCH_CPU_INDEX:-https://download.pytorch.org/whl/cpu}
TORCH_SPEC=("torch>=2.2,<3" "torchvision>=0.17,<1")

[ -x "$VENV/bin/python" ] || "$PYTHON" -m venv "$VENV"
PY="$VENV/bin/python"
pip_q() { "$PY" -m pip install --disable-pip-version-check -q "$@" 2>&1 | grep -v "^WARNING: Location" || true; }
torch_ok() { "$PY" -c "import torch, torchvision" >/dev/null 2>&1; }

if ! torch_ok; then
  if ! command -v nvidia-smi >/dev/null 2>&1; then
    echo "setup: trying PyTorch CPU wheels from $CPU_INDEX"
    # Only that index (no local config), so a broken mix from other indexes cannot sneak in.
    PIP_CONFIG_FILE=/dev/null "$PY" -m pip install -q --retries 0 --timeout 20 \
      --index-url "$CPU_INDEX" "${TORCH_SPEC[@]}" >/dev/null 2>&1 || true
  fi
  if ! torch_ok; then
    echo "setup: CPU wheels unavailable; installing torch and torchvision from the default index"
    pip_q --upgrade "${TORCH_SPEC[@]}"
  fi
  torch_ok || { echo "setup: torch/torchvision still do not import; see README 'Installing PyTorch'" >&2; exit 1; }
fi

pip_q -e ".[dev,clip,serve,onnx,browser]"

# The CUDA build of torch brings triton, which bundles its own LLVM; loaded next to Mesa's llvmpipe
# (headless MuJoCo rendering) it segfaults the process. Without a GPU triton is never used.
if ! command -v nvidia-smi >/dev/null 2>&1 && "$PY" -m pip show triton >/dev/null 2>&1; then
  echo "setup: removing triton (GPU-only; clashes with Mesa's LLVM used for rendering)"
  "$PY" -m pip uninstall -y -q triton
fi
"$VENV/bin/graspclip" --version
