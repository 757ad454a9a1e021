#!/usr/bin/env bash
# ctest entry `blender_addon`: builds the add-on zip and runs tests/blender/test_addon.py in Blender
# without a window (blender -b), with a throw-away user scripts dir so the installed copy is tested.
# Usage: run_test.sh SKELBLEND_EXE [BLENDER]. Exit 77 (ctest: skipped) with the reason when Blender or
# the data is missing, unless CI=true, where that fails (exit 1) instead.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
exe="${1:?usage: run_test.sh SKELBLEND_EXE [BLENDER]}"
blender="${2:-$(command -v blender || true)}"
skip() {
  if [ "${CI:-}" = "true" ]; then
    echo "[blender test] CI=true but $1" >&2
    exit 1
  fi
  echo "[blender test] skipped: $1"
  exit 77
}
[ -n "$blender" ] && [ -x "$blender" ] ||
  skip "blender not found (Debian: apt-get install --no-install-recommends blender; scripts/setup.sh does it)"
# The shared clips, as tests/support/data.h looks for them; then Debian's assimp test models.
data=""
for d in "${SKELBLEND_DATA:-}" "$root/../shared/data/bvh" ../shared/data/bvh shared/data/bvh; do
  [ -n "$d" ] && [ -f "$d/ganimator/Xia/normal.bvh" ] && { data="$(cd "$d" && pwd)"; break; }
done
if [ -z "$data" ] && [ -f /usr/share/assimp/models/BVH/01_01.bvh ]; then data=/usr/share/assimp/models/BVH; fi
[ -n "$data" ] || skip "no BVH data (set SKELBLEND_DATA to shared/data/bvh, or install assimp-testmodels)"
work="$(mktemp -d "${TMPDIR:-/tmp}/skelblend-blender.XXXXXX")"
trap 'rm -rf "$work"' EXIT
zip="$(bash "$root/scripts/blender_addon.sh" "$work/dist")"
mkdir -p "$work/scripts/addons"
export BLENDER_USER_SCRIPTS="$work/scripts" BLENDER_USER_CONFIG="$work/config" OMP_NUM_THREADS="${OMP_NUM_THREADS:-2}"
# No PATH lookup of skelblend: the test sets the add-on's preference to the binary under test.
"$blender" -b --factory-startup --python-exit-code 1 --python "$here/test_addon.py" -- \
  --zip "$zip" --skelblend "$exe" --data "$data" --work "$work"
