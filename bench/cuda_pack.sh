#!/usr/bin/env bash
# Prepares one GPU run (see docs/cuda.md): builds skelblend with the CUDA backend here (nvcc 13, sm_90,
# Release, tests and benches on) into $BUILD_DIR (default build-cuda), and gathers what the GPU machine
# needs into $DEST (default .devcarry; ignored by git, never committed): the binaries (stripped), libfmt
# (the device image has no Debian fmt, Assimp or its draco and minizip), BVH clips in the SKELBLEND_DATA layout (the tests' Xia pair, the
# whole-iteration bench's Joe pair, bench/results.sh's pairs), the Python peers and results.sh and bench/cuda_run.sh itself, and, when
# GANIMATOR_SRC names a checkout of the public GANimator code, its Python files and one Joe clip (to time it
# on the device; copied to the carry folder only, never into this repository). Then, on the device machine,
#   cd $DEST && bash cuda_run.sh            (with carry: [$DEST])
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=${BUILD_DIR:-build-cuda}
DEST=${DEST:-.devcarry}
if [ "${NO_BUILD:-0}" != 1 ]; then
  cmake -S . -B "$BUILD" -G Ninja -DCMAKE_BUILD_TYPE=Release -DSKELBLEND_CUDA=ON -DSKELBLEND_BUILD_TESTS=ON \
    -DSKELBLEND_BUILD_BENCH=ON > /dev/null
  cmake --build "$BUILD" -j "$(nproc)"
fi
rm -rf "$DEST"
mkdir -p "$DEST/bin" "$DEST/lib" "$DEST/data/ganimator/Xia" "$DEST/data/ganimator/Joe" "$DEST/clips"
cp "$BUILD/skelblend" "$BUILD/skelblend_tests" "$DEST/bin/"
for b in "$BUILD"/bench/*; do [ -f "$b" ] && [ -x "$b" ] && cp "$b" "$DEST/bin/"; done
strip "$DEST"/bin/* 2>/dev/null || true
cp -L /usr/lib/x86_64-linux-gnu/libfmt.so.9 "$DEST/lib/"
# Assimp (FBX / glTF / Collada reading) and the two libraries it needs that the device image lacks.
for l in libassimp.so.5 libdraco.so.7 libminizip.so.1; do cp -L "/usr/lib/x86_64-linux-gnu/$l" "$DEST/lib/"; done
DATA=${SKELBLEND_DATA:-../shared/data/bvh}
cp "$DATA/ganimator/Xia/normal.bvh" "$DATA/ganimator/Xia/proud.bvh" "$DEST/data/ganimator/Xia/"
cp "$DATA/ganimator/Joe/Salsa-Dancing-6.bvh" "$DATA/ganimator/Joe/Walk-In-Circle.bvh" "$DEST/data/ganimator/Joe/"
cp /usr/share/assimp/models/BVH/01_01.bvh /usr/share/assimp/models/BVH/01_03.bvh "$DEST/clips/"
# The clips of bench/results.sh's pairs (its `results` step), read from that script's table.
for f in $(sed -n 's/^  "[a-z_]*|[a-z0-9]*|\([^|]*\)|\([^"]*\)"$/\1 \2/p' bench/results.sh | tr ' ' '\n' | sed 's/@.*//'); do
  mkdir -p "$DEST/data/$(dirname "$f")" && cp "$DATA/$f" "$DEST/data/$f"
done
cp bench/*.py bench/cuda_run.sh bench/results.sh "$DEST/"
if [ -n "${GANIMATOR_SRC:-}" ]; then
  # A bare git mirror or a work tree: export the Python files and the clip it trains on.
  mkdir -p "$DEST/ganimator"
  if [ -d "$GANIMATOR_SRC/objects" ] || [ -f "$GANIMATOR_SRC/HEAD" ]; then
    git --git-dir="$GANIMATOR_SRC" archive HEAD -- '*.py' data/Joe/Walk-In-Circle.bvh | tar -x -C "$DEST/ganimator"
  else
    (cd "$GANIMATOR_SRC" && tar -c $(find . -name '*.py') data/Joe/Walk-In-Circle.bvh) | tar -x -C "$DEST/ganimator"
  fi
fi
du -sh "$DEST"
