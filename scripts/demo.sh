#!/usr/bin/env bash
# The README's main command. Until the model lands (issue "Model and training") it installs what is
# missing, builds skelblend and runs the engine's self-check on this machine.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release -DSKELBLEND_BUILD_TESTS=OFF
cmake --build build -j "$(nproc)"
./build/skelblend selfcheck
echo "[demo] built build/skelblend; try: ./build/skelblend --help"
