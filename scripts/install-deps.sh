#!/usr/bin/env bash
# Install the Debian packages eyelens needs, only those that are missing (apt-get is slow:
# libsundials-dev alone pulls ~155 packages). Pass extra package names as arguments.
set -euo pipefail
pkgs=(libeigen3-dev libsuitesparse-dev libsundials-dev libgtest-dev
      libglu1-mesa libgl1 libxcursor1 libxft2 libxinerama1 libgomp1 "$@")
command -v cmake >/dev/null 2>&1 || pkgs+=(cmake)
command -v g++ >/dev/null 2>&1 || pkgs+=(g++)
missing=()
for p in "${pkgs[@]}"; do
  dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all Debian packages present"
  exit 0
fi
echo "install-deps: installing ${missing[*]}"
SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO=sudo
$SUDO apt-get update -q
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
