#!/usr/bin/env bash
# Installs what locotest needs on a fresh Debian machine: the system packages (apt-get, only when one
# is missing), a virtual environment in .venv and the package itself. Safe to run again.
set -euo pipefail
cd "$(dirname "$0")/.."

# the core's packages, the renderer's (EGL and OSMesa on Mesa's software rasteriser) and the browser of the
# viewer's test, then each adapter's own (cpp/locotest/engines/<name>/debian-packages, one a line)
VIZ_DEBS="libegl1 libegl-mesa0 libgl1-mesa-dri libosmesa6 chromium chromium-driver"
DEBS="g++ pkg-config libeigen3-dev nlohmann-json3-dev $VIZ_DEBS $(cat cpp/locotest/engines/*/debian-packages 2>/dev/null | tr '\n' ' ')"
PY=${PYTHON:-python3}
missing=""
for p in $DEBS; do
  dpkg -s "$p" >/dev/null 2>&1 || missing="$missing $p"
done
# a Python that can make a virtual environment: Debian ships venv and ensurepip apart from python3
if ! command -v "$PY" >/dev/null 2>&1; then
  missing="$missing python3 python3-venv python3-dev"
else
  "$PY" -c "import venv, ensurepip" >/dev/null 2>&1 || missing="$missing python3-venv"
  # the extension builds against Python.h, which Debian ships in python3-dev
  "$PY" -c "import os, sys, sysconfig; sys.exit(not os.path.exists(os.path.join(sysconfig.get_paths()['include'], 'Python.h')))" \
    || missing="$missing python3-dev"
fi
if [ -n "$missing" ]; then
  echo "locotest: installing Debian packages:$missing"
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq $missing
fi

if [ ! -x .venv/bin/python ]; then
  echo "locotest: creating .venv"
  "$PY" -m venv .venv
fi
.venv/bin/python -m pip install -q --upgrade pip
# the MuJoCo pin is pyproject.toml's (build-system.requires and dependencies say the same version)
MUJOCO_PIN=$(grep -o -m 1 '"mujoco==[0-9][0-9.]*"' pyproject.toml | tr -d '"' || true)
[ -n "$MUJOCO_PIN" ] || { echo "locotest: no mujoco==X.Y.Z pin in pyproject.toml" >&2; exit 1; }
# MuJoCo 4 split the wheel into mujoco, mujoco-core and mujoco-studio: upgrading a 3.x mujoco in place lets pip
# delete files mujoco-core has just written, so a 3.x one is uninstalled first
mujoco_now=$(.venv/bin/python -m pip show mujoco 2>/dev/null | sed -n 's/^Version: //p' || true)
case "$mujoco_now" in
  [0-3].*) echo "locotest: uninstalling mujoco $mujoco_now before $MUJOCO_PIN"; .venv/bin/python -m pip uninstall -q -y mujoco ;;
esac
# build requirements live in the venv so the build directory can be reused between installs
# PhysX's headers and libsapien.so come from the pinned sapien wheel (the physx adapters link it)
SAPIEN_PIN=$(grep -o -m 1 '"sapien==[0-9][0-9.]*"' pyproject.toml | tr -d '"' || true)
[ -n "$SAPIEN_PIN" ] || { echo "locotest: no sapien==X.Y.Z pin in pyproject.toml" >&2; exit 1; }
.venv/bin/python -m pip install -q "scikit-build-core>=0.10" "pybind11==3.1.0" "$MUJOCO_PIN" "$SAPIEN_PIN" cmake ninja
# the test suite's hooks (locotest._testing) are built here, for the tests; a plain `pip install .` leaves them out.
# The drake extra is the drake engine's wheel (drake==1.51.1 with Mosek, pydot, PyYAML: docs/engines.md, ## drake)
.venv/bin/python -m pip install -q --no-build-isolation -C cmake.define.LOCOTEST_BUILD_TESTING=ON \
  ".[${LOCOTEST_EXTRAS:-test},drake]"
