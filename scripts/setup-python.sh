#!/usr/bin/env bash
# Python side of the test suite: a virtual environment with rosbags, cyclonedds, catkin_pkg, Pinocchio (PyPI `pin`, the independent
# forward-kinematics reference) and `example-robot-data` (real URDFs with STL/DAE/OBJ meshes:
# Panda, UR5, ...; a data-only package whose files land in
# site-packages/cmeel.prefix/share/example-robot-data). The scene tests (tests/scene_*.rs) find it
# through LDM_PYTHON (a python executable) or, by default, .venv/bin/python in the repository, and
# FAIL (they are not skipped) when it is missing.
#
#   bash scripts/setup-python.sh            # create .venv (idempotent: quick when already set up)
#   LDM_VENV=/some/dir bash scripts/setup-python.sh
set -euo pipefail
cd "$(dirname "$0")/.."
VENV="${LDM_VENV:-.venv}"
PY="${PYTHON:-python3}"

PIN_SPEC='pin>=4,<5'
ERD_SPEC='example-robot-data>=6,<7'
# rosbag2 writer/reader independent of ours (fixture bags, reading our output bags back).
ROSBAGS_SPEC='rosbags>=0.11,<0.12'
# Eclipse Cyclone DDS (the DDS behind rmw_cyclonedds): the interop peer of the node tests.
CYCLONE_SPEC='cyclonedds>=11,<12'
# The package.xml parser of colcon, rosdep and bloom (tests/ros_package.rs).
CATKIN_SPEC='catkin_pkg>=1,<2'

# Prints the example-robot-data folder and exits 0 when the venv is complete.
check() {
    "$VENV/bin/python" - <<'PYEOF'
import os, sys, sysconfig
import pinocchio
if not pinocchio.__version__.startswith("4."):
    sys.exit(f"pinocchio {pinocchio.__version__} is not 4.x")
erd = os.path.join(sysconfig.get_paths()["purelib"], "cmeel.prefix", "share", "example-robot-data")
if not os.path.isdir(os.path.join(erd, "robots", "panda_description")):
    sys.exit(f"example-robot-data not found at {erd}")
import rosbags, cyclonedds, catkin_pkg  # noqa: F401  (import checks only)
print(f"setup-python: pinocchio {pinocchio.__version__}, example-robot-data at {erd}")
PYEOF
}

if [ -x "$VENV/bin/python" ] && check 2>/dev/null; then
    exit 0
fi

echo "setup-python: creating $VENV with $PIN_SPEC, $ERD_SPEC, $ROSBAGS_SPEC, $CYCLONE_SPEC, $CATKIN_SPEC"
"$PY" -m venv "$VENV"
"$VENV/bin/python" -m pip install --quiet --disable-pip-version-check "$PIN_SPEC" "$ERD_SPEC" "$ROSBAGS_SPEC" "$CYCLONE_SPEC" "$CATKIN_SPEC"
check
