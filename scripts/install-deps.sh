#!/usr/bin/env bash
# Install the Debian 12 packages eyelens needs, only those that are missing (apt-get is slow:
# libsundials-dev alone pulls ~155 packages). Pass extra package names as arguments.
# scripts/check-fresh-debian.sh runs this on a minimal Debian 12 (debootstrap) to keep the list whole.
set -euo pipefail
pkgs=(
  python3 python3-venv python3-dev   # a stock Debian has python3 without venv/ensurepip or Python.h
  build-essential                    # make and g++
  ca-certificates                    # pip and apt over https
  libeigen3-dev libsuitesparse-dev libsundials-dev libgtest-dev
  libopenblas0-pthread               # registers itself as libblas.so.3/liblapack.so.3: CHOLMOD's BLAS
  libglu1-mesa libgl1 libxcursor1 libxft2 libxinerama1 libgomp1   # what the gmsh wheel loads
  "$@")
command -v cmake >/dev/null 2>&1 || pkgs+=(cmake)   # any cmake >= 3.18 on PATH will do
missing=()
for p in "${pkgs[@]}"; do
  dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all Debian packages present"
  exit 0
fi
SUDO=()
if [ "$(id -u)" -ne 0 ]; then
  if ! command -v sudo >/dev/null 2>&1; then
    echo "install-deps: missing ${missing[*]}; not root and no sudo: install them as root (apt-get install)" >&2
    exit 1
  fi
  SUDO=(sudo)
fi
echo "install-deps: installing ${missing[*]}"
"${SUDO[@]}" apt-get update -q
"${SUDO[@]}" env DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends "${missing[@]}"
