#!/usr/bin/env bash
# Python side of the test suite: a virtual environment with Pinocchio (PyPI `pin`, the independent
# forward-kinematics reference) and `example-robot-data` (real URDFs with STL/DAE meshes: Panda,
# UR5, ...). The scene tests (tests/scene_*.rs) find it through LDM_PYTHON (a python executable)
# or, by default, at .venv/bin/python in the repository, and FAIL (not skip) when it is missing.
#
#   bash scripts/setup-python.sh            # create .venv (idempotent: quick when already set up)
#   LDM_VENV=/some/dir bash scripts/setup-python.sh
set -euo pipefail
cd "$(dirname "$0")/.."
VENV="${LDM_VENV:-.venv}"
PY="${PYTHON:-python3}"

PIN_SPEC='pin>=4,<5'
ERD_SPEC='example-robot-data>=6,<7'

if [ -x "$VENV/bin/python" ] && "$VENV/bin/python" - <<'PYEOF' 2>/dev/null
import pinocchio, example_robot_data, sys
sys.exit(0 if pinocchio.__version__.startswith("4.") else 1)
PYEOF
then
    echo "setup-python: $VENV already has pinocchio and example-robot-data"
    exit 0
fi

echo "setup-python: creating $VENV with $PIN_SPEC and $ERD_SPEC"
"$PY" -m venv "$VENV"
"$VENV/bin/python" -m pip install --quiet --upgrade pip
"$VENV/bin/python" -m pip install --quiet "$PIN_SPEC" "$ERD_SPEC"
"$VENV/bin/python" - <<'PYEOF'
import pinocchio, example_robot_data
print("setup-python: pinocchio", pinocchio.__version__, "example_robot_data at",
      example_robot_data.getModelPath("panda_description/urdf/panda.urdf"))
PYEOF
