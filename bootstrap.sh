#!/usr/bin/env bash
# Installs what glconform and its tests need on a Debian machine: Mesa (OSMesa, EGL, DRI drivers), a C compiler,
# Chromium for the report's browser test, and the Python package with its test extras (editable).
set -euo pipefail
cd "$(dirname "$0")"

packages=(libosmesa6 libegl-mesa0 libegl1 libgl1-mesa-dri libgl1 gcc make chromium chromium-driver)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  sudo=""
  [ "$(id -u)" -eq 0 ] || sudo="sudo"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq "${missing[@]}"
fi

python3 -m pip install -q -e '.[test]'
