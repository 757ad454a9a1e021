#!/usr/bin/env bash
# One GPU session's work in one call (docs/cuda.md records what each call showed): the card, the CUDA
# parity tests (SKELBLEND_REQUIRE_GPU=1: a skip fails), compute-sanitizer over the fast ones, then
# training speed CPU vs GPU on the demo clips, a full quick-preset training + blend on the GPU, and the
# kernel benchmarks with the PyTorch peer. Runs on the device machine from .devcarry/ (bench/cuda_pack.sh).
# STEPS="parity sanitize train demo bench" selects parts. Logs go to $OUT (or out/).
set -uo pipefail
cd "$(dirname "$0")/.."
OUT=${OUT:-out}
mkdir -p "$OUT"
C=.devcarry
export LD_LIBRARY_PATH=$PWD/$C/lib:${LD_LIBRARY_PATH:-}
export SKELBLEND_DATA=$PWD/$C/data
STEPS=${STEPS:-"parity sanitize train demo bench"}
has() { [[ " $STEPS " == *" $1 "* ]]; }
status=0
nvidia-smi --query-gpu=name,memory.total,driver_version,clocks.sm,clocks.max.sm --format=csv | tee "$OUT/card.txt"
nproc | sed 's/^/cpu cores: /' | tee -a "$OUT/card.txt"

if has parity; then
  echo "== skelblend selfcheck =="
  OMP_NUM_THREADS=2 $C/bin/skelblend selfcheck 2>&1 | tee "$OUT/selfcheck.txt" || status=1
  echo "== parity: skelblend_tests [cuda] =="
  SKELBLEND_REQUIRE_GPU=1 OMP_NUM_THREADS=2 timeout 200 $C/bin/skelblend_tests "[cuda]" -d yes > "$OUT/parity.log" 2>&1
  rc=$?; grep -v " s: " "$OUT/parity.log" | tail -120; echo "parity rc=$rc"; [ $rc -eq 0 ] || status=1
  sort -rn "$OUT/parity.log" | grep " s: " | head -5
fi
if has sanitize; then
  echo "== compute-sanitizer memcheck: fast [cuda] tests =="
  SKELBLEND_REQUIRE_GPU=1 OMP_NUM_THREADS=2 timeout 150 compute-sanitizer --tool memcheck --error-exitcode 9 \
    $C/bin/skelblend_tests "[cuda]~[slow]" > "$OUT/sanitizer.log" 2>&1
  rc=$?; tail -5 "$OUT/sanitizer.log"; echo "sanitizer rc=$rc"; [ $rc -eq 0 ] || status=1
fi
clips=("$C/clips/01_01.bvh@60:180" "$C/clips/01_03.bvh@150:270")
if has train; then
  echo "== training speed: quick preset, 40 iterations per group, CPU (16 and 2 threads) vs GPU =="
  for dev in cuda cpu16 cpu2; do
    case $dev in cuda) d=cuda; t=2;; cpu16) d=cpu; t=16;; cpu2) d=cpu; t=2;; esac
    s=$(date +%s.%N)
    OMP_NUM_THREADS=$t timeout 120 $C/bin/skelblend train "${clips[@]}" -o "/tmp/speed-$dev.skb" --preset quick \
      --iters 40 --device $d --force --quiet > "$OUT/train-$dev.log" 2>&1 || { status=1; tail -5 "$OUT/train-$dev.log"; }
    e=$(date +%s.%N)
    echo "$dev: $(awk "BEGIN{printf \"%.1f\", $e - $s}") s for 4 groups x 40 iterations" | tee -a "$OUT/speed.txt"
  done
fi
if has demo; then
  echo "== the demo's training on the GPU (quick preset, full) and a blend =="
  s=$(date +%s.%N)
  timeout 400 $C/bin/skelblend train "${clips[@]}" -o /tmp/demo.skb --preset quick --device auto --force 2>&1 \
    | tr '\r' '\n' | grep -v "^$" | tail -4 | tee "$OUT/demo.log"
  e=$(date +%s.%N)
  echo "demo training: $(awk "BEGIN{printf \"%.1f\", $e - $s}") s" | tee -a "$OUT/speed.txt"
  $C/bin/skelblend blend /tmp/demo.skb --map "0:90,smooth:30,1:90" -o "$OUT/demo-blend.bvh" --force 2>&1 | tail -3
  cp /tmp/demo.skb.log.jsonl "$OUT/demo.log.jsonl" 2>/dev/null || true
fi
if has bench; then
  echo "== kernel benchmarks =="
  for b in $C/bin/bench_cuda_*; do [ -x "$b" ] && timeout 120 "$b" 2>&1 | tee -a "$OUT/bench.txt"; done
  for p in $C/peer_*.py; do [ -f "$p" ] && PYTHONUNBUFFERED=1 timeout 120 python3 "$p" 2>&1 | tee -a "$OUT/bench.txt"; done
fi
echo "== summary =="; cat "$OUT/speed.txt" 2>/dev/null; echo "status=$status"
exit $status
