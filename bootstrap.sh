#!/usr/bin/env bash
# Installs what glconform and its tests need on a Debian or Ubuntu machine: Mesa (OSMesa, EGL, DRI drivers), a C
# compiler, Chromium for the report's browser test, and the Python package with its test extras, editable, in a
# virtual environment .venv/ of this checkout (the system Python is externally managed, PEP 668, so pip may not
# install into it). After it: .venv/bin/glconform and .venv/bin/python run everything.
set -euo pipefail
cd "$(dirname "$0")"

python=${GLCONFORM_PYTHON:-python3}  # the interpreter the environment is made from
venv=.venv

# libosmesa6-dev, libegl-dev, libgl-dev: headers and link names for the C programs `glconform repro` writes
packages=(libosmesa6 libosmesa6-dev libegl-mesa0 libegl1 libegl-dev libgl1-mesa-dri libgl1 libgl-dev gcc make chromium
          chromium-driver)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
# Debian and Ubuntu ship venv's pip bootstrap (ensurepip) separately, in python3-venv
if ! "$python" -c "import ensurepip, venv" >/dev/null 2>&1; then
  missing+=(python3-venv)
fi
if [ ${#missing[@]} -gt 0 ]; then
  sudo=""
  [ "$(id -u)" -eq 0 ] || sudo="sudo"
  echo "bootstrap: apt-get install ${missing[*]}"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq "${missing[@]}"
fi

# A virtual environment that no longer starts (its interpreter was removed or upgraded) is made again.
if ! "$venv/bin/python" -c "import sys" >/dev/null 2>&1; then
  echo "bootstrap: creating $venv with $("$python" -c 'import sys; print(sys.executable, sys.version.split()[0])')"
  rm -rf "$venv"
  "$python" -m venv "$venv"
fi
# The install is editable: code changes need nothing; a changed pyproject.toml (dependencies, entry points) does.
stamp="$venv/.glconform-pyproject"
if ! cmp -s pyproject.toml "$stamp" || ! "$venv/bin/python" -c "import glconform" >/dev/null 2>&1; then
  "$venv/bin/python" -m pip install -q --disable-pip-version-check -e '.[test]'
  cp pyproject.toml "$stamp"
fi
# The numba kernels (reference and comparator) go into numba's on-disk cache once (seconds), not into every test and run
# worker at the same time; when the cache is current this takes under a second.
"$venv/bin/python" -m glconform.compile
echo "bootstrap: ready: $venv/bin/glconform, $venv/bin/python -m pytest"
