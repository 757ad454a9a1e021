#!/usr/bin/env bash
# Installs what skelblend needs from Debian packages, only what is missing. As root it runs apt-get;
# otherwise it prints the exact command to run. Extra package names may be passed as arguments
# (the demo adds assimp-testmodels for its default CMU clips).
set -euo pipefail
packages=(build-essential cmake ninja-build libeigen3-dev libfmt-dev catch2 "$@")
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "[setup] all packages present: ${packages[*]}"
  exit 0
fi
echo "[setup] missing: ${missing[*]}"
if [ "$(id -u)" -eq 0 ]; then
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}"
else
  echo "[setup] run as root: sudo apt-get update && sudo apt-get install -y ${missing[*]}" >&2
  exit 1
fi
