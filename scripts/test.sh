#!/usr/bin/env bash
# The README's test command: installs what is missing, builds (CPU, plus CUDA when nvcc is present) and
# runs the whole test suite with 2 OpenMP threads. Build directory: build/ (override with BUILD_DIR).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
BUILD_DIR=${BUILD_DIR:-build}
cmake -S . -B "$BUILD_DIR" -G Ninja -DCMAKE_BUILD_TYPE=Release -DSKELBLEND_BUILD_TESTS=ON ${CMAKE_ARGS:-}
cmake --build "$BUILD_DIR" -j "$(nproc)"
cd "$BUILD_DIR"
# One test at a time: each already runs 2 OpenMP threads, and oversubscribed spinning threads slow
# OpenMP kernels down by an order of magnitude.
OMP_NUM_THREADS=2 ctest --output-on-failure ${CTEST_ARGS:-}
