#!/usr/bin/env bash
# Regenerates the results table of docs/results.md (issue 9): for each pair of real clips, the crossfade
# baseline and five trained variants (ganimator preset, unconditioned, FiLM, all stages conditioned,
# skelblend default), all scored by `skelblend eval` on the same blend map against the same clips.
#
#   bench/results.sh SKELBLEND PRESET ITERS [OUTDIR]
#
# SKELBLEND  the skelblend binary (a CUDA build trains on the GPU when one is present)
# PRESET     the preset of every trained row but ganimator (quick | paper); ITERS iterations per group for
#            every row (ganimator's included), so all rows of a table share preset and iteration count
# OUTDIR     where models, JSON reports, logs, the plot and results.md go (default results-out)
# Environment: JOBS trainings/evaluations at once (default 2), SAMPLES eval samples (default 200),
# DATA the shared BVH folder (default ../shared/data/bvh), MAP the blend map (default 0:50,smooth:10,1:50),
# PAIRS a space-separated subset of the pair names below (default all), TRAIN_TIMEOUT seconds after which a
# training is interrupted (SIGINT: the model is saved as it is and its row is marked; default none).
# The table itself is written by bench/results_table.py (python3) from the JSON reports; without python3
# the reports stay in OUTDIR and the table can be made later: python3 results_table.py OUTDIR.
set -euo pipefail
SB=${1:?usage: results.sh SKELBLEND PRESET ITERS [OUTDIR]}
PRESET=${2:?preset}
ITERS=${3:?iterations per group}
OUTDIR=${4:-results-out}
JOBS=${JOBS:-2}
SAMPLES=${SAMPLES:-200}
DATA=${DATA:-../shared/data/bvh}
MAP=${MAP:-0:50,smooth:10,1:50}
HERE=$(cd "$(dirname "$0")" && pwd)
SB=$(cd "$(dirname "$SB")" && pwd)/$(basename "$SB")
mkdir -p "$OUTDIR"
OUTDIR=$(cd "$OUTDIR" && pwd)

# name | family | clip A | clip B (train's cut syntax; 30 fps frames)
ALL_PAIRS=(
  "xia_normal_proud|cmu31|ganimator/Xia/normal.bvh|ganimator/Xia/proud.bvh"
  "bandai_walk_normal_tired|bandai21|bandai-namco-1/dataset-1_walk_normal_001.bvh|bandai-namco-1/dataset-1_walk_tired_001.bvh@0:200"
  "mixamo_salsa_gangnam|mixamo24|ganimator/Joe/Salsa-Dancing-6.bvh@0:200|ganimator/Malcolm/Gangnam-Style.bvh@0:200"
  "cmu_walk_strut|cmu31|deep-motion-editing/blender_rendering/example.bvh|deep-motion-editing/xia_test/strutting_01_000.bvh"
)
# row | train arguments
ROWS=(
  "ganimator|--preset ganimator"
  "unconditioned|--preset $PRESET --set cond_stages=none"
  "film|--preset $PRESET --set cond_type=film"
  "all_stages|--preset $PRESET --set cond_stages=all"
  "skelblend|--preset $PRESET"
)
# nproc honours OMP_NUM_THREADS, so the machine's cores are counted without it (and before it is set below).
CORES=$(env -u OMP_NUM_THREADS -u OMP_THREAD_LIMIT nproc)
THREADS=$(( CORES / JOBS )); [ "$THREADS" -ge 1 ] || THREADS=1
export OMP_NUM_THREADS=$THREADS

throttle() { while [ "$(jobs -rp | wc -l)" -ge "$JOBS" ]; do wait -n || true; done; }
selected() { [ -z "${PAIRS:-}" ] && return 0; for p in $PAIRS; do [ "$p" = "$1" ] && return 0; done; return 1; }

echo "$PRESET" >"$OUTDIR/preset"
echo "$ITERS" >"$OUTDIR/iters"
cat >"$OUTDIR/run.txt" <<INFO
command: bench/results.sh $(basename "$SB") $PRESET $ITERS   (JOBS=$JOBS SAMPLES=$SAMPLES MAP=$MAP)
date: $(date -u +%Y-%m-%dT%H:%M:%SZ)
host: $CORES cores, $THREADS threads per job; GPU: $(nvidia-smi --query-gpu=name --format=csv,noheader 2>/dev/null | head -1 || echo none)
INFO

train_one() {  # pair row args...
  local pair=$1 row=$2; shift 2
  local d="$OUTDIR/$pair" t0 t1
  t0=$(date +%s.%N)
  local guard=()
  [ -n "${TRAIN_TIMEOUT:-}" ] && guard=(timeout -s INT "$TRAIN_TIMEOUT")
  local rc=0
  "${guard[@]}" "$SB" train "$@" -o "$d/$row.skb" --iters "$ITERS" --force >"$d/$row.train.txt" 2>&1 || rc=$?
  if [ "$rc" -eq 0 ] || [ "$rc" -eq 130 ]; then
    [ "$rc" -eq 130 ] && touch "$d/$row.interrupted"
    t1=$(date +%s.%N)
    echo "$t0 $t1" | awk '{printf "%.1f\n", $2 - $1}' >"$d/$row.seconds"
    sed -n 's/.*, on \(.*\)$/\1/p' "$d/$row.train.txt" | head -1 >"$d/$row.card"
  else
    echo "[results] training $pair/$row failed (see $d/$row.train.txt)" >&2
  fi
}

eval_one() {  # pair row
  local pair=$1 row=$2 d="$OUTDIR/$1"
  [ -f "$d/$row.skb" ] || return 0
  local plot=()
  [ "$row" = skelblend ] && plot=(--plot "$d/$row.svg")
  "$SB" eval "$d/$row.skb" --map "$MAP" --samples "$SAMPLES" --json "$d/$row.json" "${plot[@]}" --force \
    >"$d/$row.eval.txt" 2>&1 || echo "[results] eval $pair/$row failed (see $d/$row.eval.txt)" >&2
}

crossfade_one() {  # pair A B
  local pair=$1 a=$2 b=$3 d="$OUTDIR/$1"
  "$SB" crossfade "$DATA/$a" "$DATA/$b" --map "$MAP" --b-start 0 -o "$d/crossfade.bvh" --force >"$d/crossfade.txt" 2>&1 &&
    "$SB" eval --motion "$d/crossfade.bvh" --against "$DATA/$a" "$DATA/$b" --map "$MAP" --json "$d/crossfade.json" \
      --plot "$d/crossfade.svg" --force >"$d/crossfade.eval.txt" 2>&1 ||
    echo "[results] crossfade $pair failed (see $d/crossfade*.txt)" >&2
}

# Trainings first (the slow, GPU part), all pairs and rows interleaved up to JOBS at once.
for entry in "${ALL_PAIRS[@]}"; do
  IFS='|' read -r pair family a b <<<"$entry"
  selected "$pair" || continue
  mkdir -p "$OUTDIR/$pair"
  echo "$family" >"$OUTDIR/$pair/family"
  echo "$a -> $b" >"$OUTDIR/$pair/clips"
  for r in "${ROWS[@]}"; do
    IFS='|' read -r row args <<<"$r"
    throttle
    # shellcheck disable=SC2086  # args are words
    train_one "$pair" "$row" "$DATA/$a" "$DATA/$b" $args &
  done
done
wait
# Then every evaluation (CPU), and the crossfades.
for entry in "${ALL_PAIRS[@]}"; do
  IFS='|' read -r pair family a b <<<"$entry"
  selected "$pair" || continue
  throttle
  crossfade_one "$pair" "$a" "$b" &
  for r in "${ROWS[@]}"; do
    IFS='|' read -r row args <<<"$r"
    throttle
    eval_one "$pair" "$row" &
  done
done
wait
echo "finished: $(date -u +%Y-%m-%dT%H:%M:%SZ)" >>"$OUTDIR/run.txt"
if command -v python3 >/dev/null; then
  python3 "$HERE/results_table.py" "$OUTDIR" >"$OUTDIR/results.md"
  echo "[results] wrote $OUTDIR/results.md"
else
  echo "[results] no python3: run python3 bench/results_table.py $OUTDIR > results.md"
fi
