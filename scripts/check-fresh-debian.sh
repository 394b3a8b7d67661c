#!/usr/bin/env bash
# Check scripts/install-deps.sh against a minimal Debian 12: build one with debootstrap (minbase:
# essential and required packages only, no python3, compiler or make), run the script in it by
# chroot, then check that a venv can be made, make/g++/cmake run, Python.h is there, CHOLMOD's
# libblas.so.3 is OpenBLAS, and the core's CMake configuration finds every library.
# Needs root, debootstrap and network; ~1 GiB in ROOT. Not part of `make test`.
#   scripts/check-fresh-debian.sh [ROOT]     (default /tmp/eyelens-deb12; reused when it exists)
set -euo pipefail
root=${1:-/tmp/eyelens-deb12}
repo=$(cd "$(dirname "$0")/.." && pwd)
[ "$(id -u)" -eq 0 ] || { echo "check-fresh-debian: needs root (debootstrap, chroot)" >&2; exit 1; }
command -v debootstrap >/dev/null || { echo "check-fresh-debian: needs debootstrap (apt-get install debootstrap)" >&2; exit 1; }
# The mirror apt already uses, else Debian's redirector.
mirror=$(grep -rhoE '(URIs:|deb) +https?://[^ ]+/debian/?( |$)' /etc/apt/sources.list /etc/apt/sources.list.d 2>/dev/null \
         | awk '{print $2}' | head -n1 || true)
mirror=${mirror:-http://deb.debian.org/debian}
if [ ! -x "$root/usr/bin/apt-get" ]; then
  echo "check-fresh-debian: debootstrap --variant=minbase bookworm $root $mirror"
  debootstrap --variant=minbase bookworm "$root" "$mirror" >/dev/null
fi
echo "check-fresh-debian: the fresh system lacks:"
chroot "$root" bash -c 'for c in python3 make g++ cmake; do command -v $c >/dev/null || echo "  command $c"; done'
cp /etc/resolv.conf "$root/etc/resolv.conf"
mkdir -p "$root/src"
tar -C "$repo" -cf - scripts CMakeLists.txt cpp | tar -C "$root/src" -xf -
mountpoint -q "$root/proc" || mount -t proc proc "$root/proc"
trap 'umount "$root/proc" 2>/dev/null || true' EXIT
chroot "$root" /src/scripts/install-deps.sh
chroot "$root" bash -euo pipefail -c '
  python3 -m venv /tmp/venv && /tmp/venv/bin/python -m pip --version >/dev/null && echo "ok: python3 -m venv (with pip)"
  test -f "$(python3 -c "import sysconfig; print(sysconfig.get_paths()[\"include\"])")/Python.h" && echo "ok: Python.h"
  make --version | head -n1; g++ --version | head -n1; cmake --version | head -n1
  update-alternatives --query libblas.so.3-x86_64-linux-gnu | grep "^Value:"
  cmake -S /src -B /tmp/build -DEYELENS_TESTS=ON >/tmp/configure.log 2>&1 && echo "ok: cmake configure (Eigen, SUNDIALS, CHOLMOD, GoogleTest found)" \
    || { tail -n 20 /tmp/configure.log; exit 1; }
  /src/scripts/install-deps.sh'
