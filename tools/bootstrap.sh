#!/usr/bin/env bash
# Installs what the build and the tests need, and nothing that is already there:
#   - Debian packages (apt-get), only those missing
#   - the Python venv .venv with the pinned versions of host/requirements.txt
# Quick when everything is present (a stamp file records the requirements' hash).
set -euo pipefail
cd "$(dirname "$0")/.."

DEBS=(build-essential cmake ninja-build pkg-config libcmocka-dev libeigen3-dev
      gcc-arm-none-eabi libnewlib-arm-none-eabi binutils-arm-none-eabi qemu-system-arm
      clang libclang-rt-14-dev cppcheck clang-tidy openocd)

missing=()
for p in "${DEBS[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "bootstrap: installing Debian packages: ${missing[*]}"
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -q
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
fi

PY=${PYTHON:-python3}
req=host/requirements.txt
stamp=.venv/.requirements.sha256
want=$(sha256sum "$req" | cut -d' ' -f1)
if [ ! -x .venv/bin/python ] || [ "$(cat "$stamp" 2>/dev/null)" != "$want" ]; then
  echo "bootstrap: creating the Python venv (.venv) from $req"
  [ -x .venv/bin/python ] || "$PY" -m venv .venv
  .venv/bin/pip install -q --disable-pip-version-check -r "$req"
  echo "$want" > "$stamp"
fi
# this checkout's package, editable (its compiled parts come from build/host: make build); the command
# dualarm-vdc, and `import dualarm_vdc` from any directory
if [ ! -x .venv/bin/dualarm-vdc ] || [ pyproject.toml -nt .venv/.package.stamp ] || \
   [ firmware/include/vdc/vdc_version.h -nt .venv/.package.stamp ]; then
  echo "bootstrap: installing this checkout's package into .venv (pip install -e .)"
  .venv/bin/pip install -q --disable-pip-version-check --no-deps --no-build-isolation -e .
  touch .venv/.package.stamp
fi
