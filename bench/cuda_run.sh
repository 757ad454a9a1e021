#!/usr/bin/env bash
# A whole GPU measurement in one call (docs/cuda.md has today's numbers). Runs on the device
# machine inside the carry folder that bench/cuda_pack.sh filled (this script is copied there):
#   cd .devcarry && bash cuda_run.sh
# Parts, chosen by STEPS (default "parity sanitize train demo bench"):
#   parity    selfcheck + the [cuda] parity tests (SKELBLEND_REQUIRE_GPU=1: a skip fails)
#   sanitize  compute-sanitizer memcheck over the fast [cuda] tests
#   train     training speed CPU vs GPU on the CMU demo clips (quick preset, 40 iterations per group)
#   demo      a full quick-preset training + blend on the GPU (CMU demo clips)
#   bench     the kernel benchmarks with the PyTorch peer
#   iteration (ITER_DEVICE=cuda: GPU only; PEER_MODES picks the peer's parts) whole-iteration bench on Joe's Salsa + Walk-In-Circle (12 s each, 360 frames): skelblend CPU
#             (2 threads) and GPU with an export, then the PyTorch peer (check, eager GPU, CUDA graph, CPU 2T)
#   fused     the fused training-step kernels against their composite paths (SKELBLEND_FUSED=0/1), eager and
#             with graphs, in turn, FUSED_ITERS (30) iterations; then the "cuda fused" and "cuda graph" tests
#   streams   the steps' two stages on two streams against in order (SKELBLEND_STAGE_STREAMS=1/0), eager
#             and with graphs, in turn, FUSED_ITERS (30) iterations; then the "cuda stream fork" and "cuda stage
#             streams" tests and compute-sanitizer memcheck over the first
#   profile   the kernel profile (bench_iteration --profile, GPU, paper preset, Joe pair, PROFILE_ITERS=20):
#             kernels and GPU milliseconds per iteration by training phase, kernel family and op
#   paper     the paper preset's GPU time extrapolated from the iteration step's GPU rows (or $PAPER_ITERS
#             iterations per group of its own)
#   quick     time to first blend: train --preset quick then blend, wall time, on the Joe pair, QUICK_RUNS (1)
#             times, with the CLI's defaults (CUDA graphs on) and its time report
#   graphs    CUDA-graph capture: its [cuda] parity tests, the iteration bench with SKELBLEND_CUDA_GRAPHS=1
#             (launches per iteration from the captured graph), and the quick train+blend eagerly
#             (SKELBLEND_CUDA_GRAPHS=0) against the quick step's model file
#   results   bench/results.sh's table on the GPU: RES_PRESET (quick) with RES_ITERS (300) iterations per group,
#             RES_JOBS (8) trainings at once, RES_SAMPLES (50) eval samples, TRAIN_TIMEOUT (240 s) per training;
#             the table lands in $OUT/results/results.md (docs/results.md takes it)
#   api       the embedding API on the GPU: a paper-preset Xia model (2 iterations), bench_api on the CPU
#             (2 threads) and with --device cuda on the same machine (the <10 ms blend goal), a CLI blend on cuda
#   concurrency several trainings sharing the one GPU: CONC_JOBS ("1 4 8") runs of train --preset quick with
#             CONC_ITERS (60) iterations per group on the Joe pair started at once; wall time and aggregate
#             iterations per second for each count; CONC_MPS=1 runs them again under CUDA MPS (a user-space
#             daemon in /tmp that lets the processes' kernels share the card instead of time-slicing it)
#   ganimator the public GANimator code (if carried) for $GAN_ITERS iterations on Walk-In-Circle
# Logs go to $OUT (or out/).
set -uo pipefail
C=$(cd "$(dirname "$0")" && pwd)
OUT=${OUT:-$C/out}
mkdir -p "$OUT"
export LD_LIBRARY_PATH=$C/lib:${LD_LIBRARY_PATH:-}
export SKELBLEND_DATA=$C/data
STEPS=${STEPS:-"parity sanitize train demo bench"}
has() { [[ " $STEPS " == *" $1 "* ]]; }
status=0
secs() { awk "BEGIN{printf \"%.2f\", $2 - $1}"; }
# The paper preset's GPU time from a bench_iteration log: 15000 x the sum of the groups' ms/iteration.
extrapolate() {
  awk -v what="$2" '/^cuda .*ms\/iteration/ {for (i=1;i<NF;i++) if ($(i+1)=="ms/iteration") t+=$i}
    END {printf "paper preset on the GPU%s, 4 groups x 15000 iterations, extrapolated: %.1f s (%.2f min)\n", what, t*15, t*15/60}' \
    "$1" | tee -a "$OUT/speed.txt"
}
# Time to first blend on the Joe pair: train --preset quick on the GPU, then blend; $1 names the run.
time_to_blend() {
  local s m e
  s=$(date +%s.%N)
  timeout 300 $C/bin/skelblend train "${joe[@]}" -o "/tmp/$1.skb" --preset quick --device cuda --force 2>&1 \
    | tr '\r' '\n' | grep -v "^$" | tail -4 | tee "$OUT/$1.log"
  m=$(date +%s.%N)
  $C/bin/skelblend blend "/tmp/$1.skb" --map "0:180,smooth:60,1:180" -o "$OUT/$1-blend.bvh" --force 2>&1 | tail -2
  e=$(date +%s.%N)
  echo "$1: train $(secs $s $m) s + blend $(secs $m $e) s = $(secs $s $e) s wall" | tee -a "$OUT/speed.txt"
}
nvidia-smi --query-gpu=name,memory.total,driver_version,clocks.sm,clocks.max.sm --format=csv | tee "$OUT/card.txt"
nproc | sed 's/^/cpu cores: /' | tee -a "$OUT/card.txt"
date -u | tee -a "$OUT/card.txt"

if has parity; then
  echo "== skelblend selfcheck =="
  OMP_NUM_THREADS=2 $C/bin/skelblend selfcheck 2>&1 | tee "$OUT/selfcheck.txt" || status=1
  echo "== parity: skelblend_tests [cuda] =="
  SKELBLEND_REQUIRE_GPU=1 OMP_NUM_THREADS=2 timeout ${PARITY_TIMEOUT:-300} $C/bin/skelblend_tests "${PARITY_TAGS:-[cuda]}" -d yes > "$OUT/parity.log" 2>&1
  rc=$?; grep -v " s: " "$OUT/parity.log" | tail -60; echo "parity rc=$rc"; [ $rc -eq 0 ] || status=1
  sort -rn "$OUT/parity.log" | grep " s: " | head -5
fi
if has sanitize; then
  echo "== compute-sanitizer memcheck: fast [cuda] tests =="
  SKELBLEND_REQUIRE_GPU=1 OMP_NUM_THREADS=2 timeout 150 compute-sanitizer --tool memcheck --error-exitcode 9 \
    $C/bin/skelblend_tests "[cuda]~[slow]" > "$OUT/sanitizer.log" 2>&1
  rc=$?; tail -5 "$OUT/sanitizer.log"; echo "sanitizer rc=$rc"; [ $rc -eq 0 ] || status=1
fi
clips=("$C/clips/01_01.bvh@60:180" "$C/clips/01_03.bvh@150:270")
joe=("$C/data/ganimator/Joe/Salsa-Dancing-6.bvh@0s:12s" "$C/data/ganimator/Joe/Walk-In-Circle.bvh@0s:12s")
if has train; then
  echo "== training speed: quick preset, 40 iterations per group, CPU (16 and 2 threads) vs GPU =="
  for dev in cuda cpu16 cpu2; do
    case $dev in cuda) d=cuda; t=2;; cpu16) d=cpu; t=16;; cpu2) d=cpu; t=2;; esac
    s=$(date +%s.%N)
    OMP_NUM_THREADS=$t timeout 120 $C/bin/skelblend train "${clips[@]}" -o "/tmp/speed-$dev.skb" --preset quick \
      --iters 40 --device $d --force --quiet > "$OUT/train-$dev.log" 2>&1 || { status=1; tail -5 "$OUT/train-$dev.log"; }
    e=$(date +%s.%N)
    echo "$dev: $(secs $s $e) s for 4 groups x 40 iterations" | tee -a "$OUT/speed.txt"
  done
fi
if has demo; then
  echo "== the demo's training on the GPU (quick preset, full) and a blend =="
  s=$(date +%s.%N)
  timeout 400 $C/bin/skelblend train "${clips[@]}" -o /tmp/demo.skb --preset quick --device auto --force 2>&1 \
    | tr '\r' '\n' | grep -v "^$" | tail -4 | tee "$OUT/demo.log"
  e=$(date +%s.%N)
  echo "demo training: $(secs $s $e) s" | tee -a "$OUT/speed.txt"
  $C/bin/skelblend blend /tmp/demo.skb --map "0:90,smooth:30,1:90" -o "$OUT/demo-blend.bvh" --force 2>&1 | tail -3
  cp /tmp/demo.skb.log.jsonl "$OUT/demo.log.jsonl" 2>/dev/null || true
fi
if has bench; then
  echo "== kernel benchmarks =="
  for b in $C/bin/bench_cuda_*; do [ -x "$b" ] && timeout 120 "$b" 2>&1 | tee -a "$OUT/bench.txt"; done
  PYTHONUNBUFFERED=1 timeout 120 python3 $C/peer_torch_skeleton_conv.py 2>&1 | tee -a "$OUT/bench.txt"
fi
if has iteration; then
  echo "== whole iteration: skelblend (CPU 2 threads, GPU) with export, then the PyTorch peer =="
  mkdir -p /tmp/sb-iter
  OMP_NUM_THREADS=2 timeout ${ITER_TIMEOUT:-240} $C/bin/bench_iteration "${joe[@]}" --preset paper --device ${ITER_DEVICE:-all} \
    --iters ${ITER_ITERS:-200} --cpu-iters ${ITER_CPU_ITERS:-1} --warmup 1 --export /tmp/sb-iter 2>&1 | tee "$OUT/iteration.txt"
  [ ${PIPESTATUS[0]} -eq 0 ] || status=1
  cp /tmp/sb-iter/meta.json "$OUT/iteration-meta.json" 2>/dev/null
  PYTHONUNBUFFERED=1 timeout ${PEER_TIMEOUT:-240} python3 $C/peer_torch_iteration.py /tmp/sb-iter --iters ${PEER_ITERS:-20} --warmup 3 \
    --cpu-threads 2 --cpu-iters ${ITER_CPU_ITERS:-1} --modes ${PEER_MODES:-check,gpu,graph,cpu} 2>&1 | tee "$OUT/peer-iteration.txt"
  [ ${PIPESTATUS[0]} -eq 0 ] || status=1
fi
# One binary, a switch in the environment: bench_iteration with $1=0 and $1=1, eager and under graphs, each
# twice in turn; the ms/iteration lines go to $OUT/$2.
switch_ab() {
  local var=$1 log="$OUT/$2" graphs round v
  for graphs in 0 1; do
    for round in 1 2; do
      for v in 0 1; do
        echo "-- $var=$v SKELBLEND_CUDA_GRAPHS=$graphs (round $round)" | tee -a "$log"
        env "$var=$v" SKELBLEND_CUDA_GRAPHS=$graphs OMP_NUM_THREADS=2 timeout 120 $C/bin/bench_iteration \
          "${joe[@]}" --preset paper --device cuda --iters ${FUSED_ITERS:-30} --warmup 2 2>&1 |
          grep "ms/iteration" | grep -v min | tee -a "$log"
      done
    done
  done
}
if has fused; then
  # The fused training-step kernels against the composite paths they replace (engine/fusion.h); then the
  # fused paths' own [cuda] tests.
  echo "== fused against composite paths: bench_iteration, paper preset, Joe pair, GPU =="
  switch_ab SKELBLEND_FUSED fused.txt
  SKELBLEND_REQUIRE_GPU=1 timeout 300 $C/bin/skelblend_tests "cuda fused*,cuda graph*" 2>&1 | tail -3 | tee -a "$OUT/fused.txt"
  [ ${PIPESTATUS[0]} -eq 0 ] || status=1
fi
if has streams; then
  # engine/stream_fork.h: the stages of a group forked onto two streams or in order; then the fork's tests
  # and compute-sanitizer memcheck over the first.
  echo "== stage streams against in order: bench_iteration, paper preset, Joe pair, GPU =="
  switch_ab SKELBLEND_STAGE_STREAMS streams.txt
  SKELBLEND_REQUIRE_GPU=1 timeout 300 $C/bin/skelblend_tests "cuda stream fork*,cuda stage streams*" 2>&1 | tail -3 | tee -a "$OUT/streams.txt"
  [ ${PIPESTATUS[0]} -eq 0 ] || status=1
  SKELBLEND_REQUIRE_GPU=1 timeout 200 compute-sanitizer --tool memcheck --error-exitcode 9 $C/bin/skelblend_tests \
    "cuda stream fork*" 2>&1 | tail -2 | tee -a "$OUT/streams.txt"
  [ ${PIPESTATUS[0]} -eq 0 ] || status=1
fi
if has profile; then
  echo "== kernel profile: bench_iteration --profile, paper preset, Joe pair, GPU =="
  OMP_NUM_THREADS=2 timeout ${PROFILE_TIMEOUT:-300} $C/bin/bench_iteration "${joe[@]}" --preset paper --device cuda \
    --iters ${PROFILE_ITERS:-20} --warmup 2 --profile 2>&1 | tee "$OUT/profile.txt"
  [ ${PIPESTATUS[0]} -eq 0 ] || status=1
fi
if has paper; then
  # From the iteration step's GPU rows when it ran (its --iters timed iterations per group), else its own run.
  if ! grep -q "^cuda .*ms/iteration" "$OUT/iteration.txt" 2>/dev/null; then
    echo "== paper preset on the GPU: ${PAPER_ITERS:-200} iterations per group =="
    timeout 300 $C/bin/bench_iteration "${joe[@]}" --preset paper --device cuda --iters ${PAPER_ITERS:-200} --warmup 3 \
      2>&1 | tee "$OUT/iteration.txt"
  fi
  extrapolate "$OUT/iteration.txt" ""
fi
if has quick; then
  echo "== time to first blend: train --preset quick, then blend (Joe pair, GPU) =="
  for r in $(seq 1 ${QUICK_RUNS:-1}); do
    time_to_blend quick
  done
fi
if has graphs; then
  echo "== CUDA graphs: parity (replayed vs eager, bit for bit), then timings with capture on =="
  SKELBLEND_REQUIRE_GPU=1 OMP_NUM_THREADS=2 timeout 200 $C/bin/skelblend_tests "cuda graph*" -d yes 2>&1 | tail -25 | tee "$OUT/graph-parity.log"
  [ ${PIPESTATUS[0]} -eq 0 ] || status=1
  SKELBLEND_CUDA_GRAPHS=1 timeout 200 $C/bin/bench_iteration "${joe[@]}" --preset paper --device cuda \
    --iters ${ITER_ITERS:-200} --warmup 3 2>&1 | tee "$OUT/iteration-graphs.txt"
  [ ${PIPESTATUS[0]} -eq 0 ] || status=1
  extrapolate "$OUT/iteration-graphs.txt" " with CUDA graphs"
  SKELBLEND_CUDA_GRAPHS=0 time_to_blend quick-eager
  [ -f /tmp/quick.skb ] && { cmp -s /tmp/quick.skb /tmp/quick-eager.skb && echo "quick model files graphs vs eager: identical" || echo "quick model files graphs vs eager: DIFFER"; } | tee -a "$OUT/speed.txt"
fi
if has results; then
  echo "== results table (bench/results.sh) on the GPU: ${RES_PRESET:-quick}, ${RES_ITERS:-300} iterations per group =="
  s=$(date +%s.%N)
  JOBS=${RES_JOBS:-8} SAMPLES=${RES_SAMPLES:-50} TRAIN_TIMEOUT=${TRAIN_TIMEOUT:-240} DATA=$C/data \
    timeout ${RES_TIMEOUT:-540} bash $C/results.sh $C/bin/skelblend ${RES_PRESET:-quick} ${RES_ITERS:-300} "$OUT/results" 2>&1 | tail -20
  [ ${PIPESTATUS[0]} -eq 0 ] || status=1
  e=$(date +%s.%N)
  echo "results table: $(secs $s $e) s wall" | tee -a "$OUT/speed.txt"
  rm -f "$OUT"/results/*/*.skb "$OUT"/results/*/*.bvh  # models and motions stay on the device: only reports come back
fi
if has api; then
  echo "== embedding API: bench_api CPU (2 threads) vs --device cuda =="
  xia=$C/data/ganimator/Xia
  OMP_NUM_THREADS=2 timeout 120 $C/bin/skelblend train $xia/normal.bvh $xia/proud.bvh -o /tmp/api-bench.skb --preset paper \
    --iters 2 --set critic_steps=1 --force --quiet > "$OUT/api-train.log" 2>&1 || { status=1; tail -5 "$OUT/api-train.log"; }
  OMP_NUM_THREADS=2 timeout 120 $C/bin/bench_api /tmp/api-bench.skb 9 2>&1 | grep -v farm-bench | tee "$OUT/api-cpu.txt"
  OMP_NUM_THREADS=2 timeout 120 $C/bin/bench_api /tmp/api-bench.skb 9 --device cuda 2>&1 | grep -v farm-bench | tee "$OUT/api-cuda.txt"
  [ ${PIPESTATUS[0]} -eq 0 ] || status=1
  s=$(date +%s.%N)
  $C/bin/skelblend blend /tmp/api-bench.skb --map 0:150,smooth:30,1:120 -o "$OUT/api-cuda-blend.bvh" --force --device cuda 2>&1 | tail -2
  e=$(date +%s.%N)
  echo "CLI blend --device cuda (300 frames, whole process): $(secs $s $e) s wall" | tee -a "$OUT/speed.txt"
fi
# MPS for the processes started after it: its own pipe and log folders (no root needed), stopped by mps_stop.
mps_start() {
  command -v nvidia-cuda-mps-control > /dev/null || { echo "no nvidia-cuda-mps-control"; return 1; }
  export CUDA_MPS_PIPE_DIRECTORY=/tmp/sb-mps-pipe CUDA_MPS_LOG_DIRECTORY=/tmp/sb-mps-log
  mkdir -p "$CUDA_MPS_PIPE_DIRECTORY" "$CUDA_MPS_LOG_DIRECTORY"
  nvidia-cuda-mps-control -d || { unset CUDA_MPS_PIPE_DIRECTORY CUDA_MPS_LOG_DIRECTORY; return 1; }
}
mps_stop() {
  echo quit | nvidia-cuda-mps-control 2> /dev/null
  unset CUDA_MPS_PIPE_DIRECTORY CUDA_MPS_LOG_DIRECTORY
  sleep 1
}
conc_modes=plain
[ "${CONC_MPS:-0}" = 1 ] && conc_modes="plain mps"
for mode in $conc_modes; do
if has concurrency; then
  if [ "$mode" = mps ]; then mps_start || break; fi
  echo "== trainings sharing one GPU ($mode): ${CONC_JOBS:-1 4 8} at once, ${CONC_ITERS:-60} iterations per group =="
  for n in ${CONC_JOBS:-1 4 8}; do
    s=$(date +%s.%N)
    pids=()
    for j in $(seq 1 "$n"); do
      OMP_NUM_THREADS=1 timeout 400 $C/bin/skelblend train "${joe[@]}" -o /tmp/conc-$n-$j.skb --preset quick \
        --iters ${CONC_ITERS:-60} --seed "$j" --device cuda --force --quiet > "$OUT/conc-$n-$j.log" 2>&1 &
      pids+=($!)
    done
    fails=0
    for p in "${pids[@]}"; do wait "$p" || fails=$((fails + 1)); done
    e=$(date +%s.%N)
    w=$(secs $s $e)
    its=$(awk -v n="$n" -v i="${CONC_ITERS:-60}" -v w="$w" 'BEGIN { printf "%.1f", n * 4 * i / w }')
    echo "concurrency $n ($mode): $w s wall for $n trainings x 4 groups x ${CONC_ITERS:-60} iterations = $its iterations/s in all ($fails failed)" | tee -a "$OUT/speed.txt"
    [ "$fails" -eq 0 ] || { status=1; tail -3 "$OUT"/conc-$n-*.log; }
  done
  if [ "$mode" = mps ]; then mps_stop; fi
fi
done
if has ganimator; then
  if [ -f "$C/ganimator/train.py" ]; then
    echo "== public GANimator code: ${GAN_ITERS:-100} iterations per group, Walk-In-Circle, cuda:0 =="
    (cd $C/ganimator && s=$(date +%s.%N) && PYTHONUNBUFFERED=1 timeout ${GAN_TIMEOUT:-90} python3 train.py --bvh_prefix=./data/Joe \
      --bvh_name=Walk-In-Circle --save_path=/tmp/ganimator-run --device=cuda:0 --num_iters=${GAN_ITERS:-100} 2>&1 \
      | tr '\r' '\n' | grep -v "^$" | tail -25; e=$(date +%s.%N); echo "ganimator: $(secs $s $e) s wall") | tee "$OUT/ganimator.txt"
  else
    echo "ganimator: not carried (GANIMATOR_SRC unset at pack time)" | tee "$OUT/ganimator.txt"
  fi
fi
echo "== summary =="; cat "$OUT/speed.txt" 2>/dev/null; echo "status=$status"
exit $status
