#!/usr/bin/env bash
# Installs the OpenGL libraries VTK (pyvista) needs for off-screen rendering on Debian/Ubuntu:
# the VTK wheel links no GL library and segfaults without one. Harmless where they are present;
# where they cannot be installed (no root, no apt) voxsinter falls back to matplotlib pictures.
set -u
if command -v apt-get >/dev/null 2>&1 && [ "$(id -u)" = 0 ]; then
  if ! dpkg -s libegl1 libgl1-mesa-dri >/dev/null 2>&1; then
    apt-get update -qq >/dev/null 2>&1 || true
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq libegl1 libgl1-mesa-dri >/dev/null 2>&1 \
      || echo "install-gl: could not install libegl1/libgl1-mesa-dri; 3-D views fall back to matplotlib"
  fi
else
  echo "install-gl: not root or no apt-get; skipping OpenGL libraries (3-D views may fall back to matplotlib)"
fi
exit 0
