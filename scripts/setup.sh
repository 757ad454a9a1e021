#!/usr/bin/env bash
# Installs what skelblend needs from Debian packages, only what is missing. As root it runs apt-get;
# otherwise it prints the exact command to run. Extra package names may be passed as arguments
# (the demo adds assimp-testmodels for its default CMU clips; .ci/run adds blender for the add-on's
# headless test, docs/blender.md).
set -euo pipefail
# nlohmann-json3-dev reads JSON (model files, maps); libassimp-dev reads FBX, glTF and Collada clips.
# nodejs/npm install the viewer's pinned three.js (npm ci, below); chromium runs the viewer tests headless.
packages=(build-essential cmake ninja-build libeigen3-dev libfmt-dev nlohmann-json3-dev libassimp-dev catch2 nodejs
  npm chromium "$@")
# The viewer's three.js modules (docs/viewer.md), from the committed lockfile, once npm is there.
viewer_modules() {
  local dir
  dir="$(cd "$(dirname "$0")/.." && pwd)/viewer"
  [ -f "$dir/node_modules/three/package.json" ] && { echo "[setup] viewer modules present"; return 0; }
  command -v npm >/dev/null 2>&1 || return 0
  echo "[setup] npm ci --prefix $dir"
  npm ci --prefix "$dir" --no-audit --no-fund --ignore-scripts
}
missing=()
for p in "${packages[@]}"; do
  # node, npm, chromium or blender installed some other way (nodesource, npm's own upgrade, blender.org's
  # tarball on PATH) count as present
  case "$p" in nodejs) cmd=node ;; npm | chromium | blender) cmd=$p ;; *) cmd= ;; esac
  [ -n "$cmd" ] && command -v "$cmd" >/dev/null 2>&1 && continue
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "[setup] all packages present: ${packages[*]}"
  viewer_modules
  exit 0
fi
echo "[setup] missing: ${missing[*]}"
if [ "$(id -u)" -eq 0 ]; then
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}"
  viewer_modules
else
  echo "[setup] run as root: sudo apt-get update && sudo apt-get install -y ${missing[*]}" >&2
  exit 1
fi
