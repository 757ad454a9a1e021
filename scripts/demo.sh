#!/usr/bin/env bash
# The README's main command: installs what is missing (including Debian's assimp-testmodels, whose CMU
# clips are the default motions), builds skelblend, trains a `quick` model on one 4-second segment of
# each clip, blends them and prints where the model, the blend and its sidecar are.
#   CMU 01_01 (forward jumps) frames 60-179 at 30 fps  -> motion 0
#   CMU 01_03 (subject 01, trial 03)  frames 150-269   -> motion 1
# Timing (docs/performance.md): about 5 minutes of training on 2 CPU cores, plus the build; with a GPU and
# nvcc present the build includes the CUDA backend and --device auto trains on the GPU (docs/cuda.md).
# Every run writes into a new folder demo-output/run-N, so nothing earlier is overwritten.
# Own clips: DEMO_CLIPS="a.bvh@0:120 b.bvh@30:150" bash scripts/demo.sh
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh assimp-testmodels
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release -DSKELBLEND_BUILD_TESTS=OFF >/dev/null
cmake --build build -j "$(nproc)"
./build/skelblend selfcheck

BVH=/usr/share/assimp/models/BVH
read -r -a clips <<<"${DEMO_CLIPS:-$BVH/01_01.bvh@60:180 $BVH/01_03.bvh@150:270}"
n=1
while [ -e "demo-output/run-$n" ]; do n=$((n + 1)); done
out="demo-output/run-$n"
mkdir -p "$out"
export OMP_NUM_THREADS=${OMP_NUM_THREADS:-$(nproc)}
./build/skelblend train "${clips[@]}" -o "$out/model.skb" --preset quick --device auto
# 3 s of motion 0, a 1-second smoothstep transition, 3 s of motion 1.
./build/skelblend blend "$out/model.skb" --map "0:90,smooth:30,1:90" --seed 1 -o "$out/blend.bvh"
./build/skelblend inspect "$out/model.skb"
echo
echo "[demo] model:    $out/model.skb (training log $out/model.skb.log.jsonl)"
echo "[demo] blend:    $out/blend.bvh (open it in Blender or any BVH viewer)"
echo "[demo] sidecar:  $out/blend.json, contacts: $out/blend.contacts.csv"
