#!/usr/bin/env bash
# Run the test suite (sets up .venv first when needed). Extra arguments go to pytest.
#   bash scripts/test.sh            everything (what CI runs)
#   bash scripts/test.sh --fast     without the tests marked slow (pytest -m "not slow"): the
#                                   training, benchmark, robot-sim and subprocess-CLI tests
set -euo pipefail
cd "$(dirname "$0")/.."
VENV=${GRASPCLIP_VENV:-.venv}
[ -x "$VENV/bin/graspclip" ] || bash scripts/setup.sh
export MUJOCO_GL=${MUJOCO_GL:-egl}
args=()
for arg in "$@"; do
  if [ "$arg" = --fast ]; then args+=(-m "not slow"); else args+=("$arg"); fi
done
exec "$VENV/bin/python" -m pytest -q ${args[@]+"${args[@]}"}
