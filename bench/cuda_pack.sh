#!/usr/bin/env bash
# Prepares one GPU run (see docs/cuda.md): builds skelblend with the CUDA backend here (nvcc 13, sm_90,
# Release, tests and benches on) into build-cuda/, and gathers what the GPU machine needs into .devcarry/
# (ignored by git through .git/info/exclude; never committed): the binaries, libfmt (the device image
# has no Debian fmt), a few BVH clips in the SKELBLEND_DATA layout. Then run, on the device machine,
#   bash bench/cuda_run.sh            (with carry: [".devcarry"])
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=${BUILD_DIR:-build-cuda}
cmake -S . -B "$BUILD" -G Ninja -DCMAKE_BUILD_TYPE=Release -DSKELBLEND_CUDA=ON -DSKELBLEND_BUILD_TESTS=ON \
  -DSKELBLEND_BUILD_BENCH=ON > /dev/null
cmake --build "$BUILD" -j "$(nproc)"
rm -rf .devcarry
mkdir -p .devcarry/bin .devcarry/lib .devcarry/data/ganimator/Xia .devcarry/clips
cp "$BUILD/skelblend" "$BUILD/skelblend_tests" .devcarry/bin/
for b in "$BUILD"/bench/*; do [ -x "$b" ] && cp "$b" .devcarry/bin/; done
strip .devcarry/bin/* 2>/dev/null || true
cp -L /usr/lib/x86_64-linux-gnu/libfmt.so.9 .devcarry/lib/
DATA=${SKELBLEND_DATA:-../shared/data/bvh}
cp "$DATA/ganimator/Xia/normal.bvh" "$DATA/ganimator/Xia/proud.bvh" .devcarry/data/ganimator/Xia/
cp /usr/share/assimp/models/BVH/01_01.bvh /usr/share/assimp/models/BVH/01_03.bvh .devcarry/clips/
cp bench/*.py .devcarry/ 2>/dev/null || true
du -sh .devcarry
