#!/usr/bin/env bash
# Create .venv with warpsph and everything it uses (export, rendering, tests), on a fresh
# Debian 12 / Python 3.11 machine too. As root, also installs the system OpenGL libraries that
# off-screen rendering (VTK through EGL / Mesa llvmpipe) needs. Safe to run again.
set -euo pipefail
cd "$(dirname "$0")/.."
gl_packages="libegl1 libegl-mesa0 libgl1-mesa-dri"
if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null && ! dpkg -s $gl_packages >/dev/null 2>&1; then
  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $gl_packages >/dev/null
fi
python=${PYTHON:-python3}
[ -x .venv/bin/python ] || "$python" -m venv .venv
.venv/bin/python -m pip install -q --upgrade pip
.venv/bin/python -m pip install -q -e ".[export,render,batch,test]"
