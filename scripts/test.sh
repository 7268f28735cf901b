#!/usr/bin/env bash
# Run the whole test suite (sets up .venv first when needed). Extra arguments go to pytest.
set -euo pipefail
cd "$(dirname "$0")/.."
VENV=${GRASPCLIP_VENV:-.venv}
[ -x "$VENV/bin/graspclip" ] || bash scripts/setup.sh
export MUJOCO_GL=${MUJOCO_GL:-egl}
exec "$VENV/bin/python" -m pytest -q "$@"
