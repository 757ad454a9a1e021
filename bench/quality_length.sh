#!/usr/bin/env bash
# Quality against training length (docs/results.md): for each pair of shared clips and each iteration
# count, a model trained with the quick preset's settings and that many iterations per group, scored by
# `skelblend eval` on one blend map, raw and delivered (the default robust foot fix, as blend writes it),
# then delivered with GANimator's fix (`--foot-fix ganimator`) for comparison; plus the crossfade of the
# same map. The table and a plot (OUTDIR/quality.svg) are written by bench/quality_table.py.
#
#   bench/quality_length.sh SKELBLEND OUTDIR ITERS...      e.g. build/skelblend q-out 300 1000 2500
#
# A model already at OUTDIR/PAIR/ITERS.skb is scored as it is (train elsewhere, e.g. on a GPU, and copy it
# there). Environment: SAMPLES eval samples (default 50), JOBS evaluations at once (default 2), DATA the
# shared BVH folder (default ../shared/data/bvh), PAIRS a subset of the pair names below, DEVICE the
# training device (default auto), EVAL_SETS extra eval arguments (e.g. "--set foot_fix_gate=1").
set -euo pipefail
SB=${1:?usage: quality_length.sh SKELBLEND OUTDIR ITERS...}
OUTDIR=${2:?outdir}
shift 2
[ $# -ge 1 ] || { echo "usage: quality_length.sh SKELBLEND OUTDIR ITERS..." >&2; exit 2; }
SAMPLES=${SAMPLES:-50}
JOBS=${JOBS:-2}
DATA=${DATA:-../shared/data/bvh}
HERE=$(cd "$(dirname "$0")" && pwd)
SB=$(cd "$(dirname "$SB")" && pwd)/$(basename "$SB")
mkdir -p "$OUTDIR"
OUTDIR=$(cd "$OUTDIR" && pwd)
CORES=$(env -u OMP_NUM_THREADS -u OMP_THREAD_LIMIT nproc)
THREADS=$(( CORES / JOBS )); [ "$THREADS" -ge 1 ] || THREADS=1
export OMP_NUM_THREADS=$THREADS

# name | clip A | clip B | seed | map
ALL_PAIRS=(
  "bandai_walk_dance|bandai-namco-1/dataset-1_walk_normal_001.bvh|bandai-namco-1/dataset-1_dance-short_normal_001.bvh@0:285|5|0:120,smooth:30,1:150"
  "xia_normal_proud|ganimator/Xia/normal.bvh|ganimator/Xia/proud.bvh|1337|0:50,smooth:10,1:50"
)
selected() { [ -z "${PAIRS:-}" ] && return 0; for p in $PAIRS; do [ "$p" = "$1" ] && return 0; done; return 1; }
throttle() { while [ "$(jobs -rp | wc -l)" -ge "$JOBS" ]; do wait -n || true; done; }

cat >"$OUTDIR/run.txt" <<INFO
command: bench/quality_length.sh $(basename "$SB") OUTDIR $*   (SAMPLES=$SAMPLES EVAL_SETS=${EVAL_SETS:-})
date: $(date -u +%Y-%m-%dT%H:%M:%SZ)
host: $CORES cores; GPU: $(nvidia-smi --query-gpu=name --format=csv,noheader 2>/dev/null | head -1 || echo none)
INFO

for entry in "${ALL_PAIRS[@]}"; do
  IFS='|' read -r pair a b seed map <<<"$entry"
  selected "$pair" || continue
  d="$OUTDIR/$pair"
  mkdir -p "$d"
  echo "$a -> $b, map $map" >"$d/clips"
  for n in "$@"; do
    [ -f "$d/$n.skb" ] && continue
    "$SB" train "$DATA/$a" "$DATA/$b" -o "$d/$n.skb" --preset quick --iters "$n" --seed "$seed" \
      --device "${DEVICE:-auto}" --force --quiet >"$d/$n.train.txt" 2>&1 ||
      echo "[quality] training $pair/$n failed (see $d/$n.train.txt)" >&2
  done
  throttle
  ( "$SB" crossfade "$DATA/$a" "$DATA/$b" --map "$map" --b-start 0 -o "$d/crossfade.bvh" --force >/dev/null 2>&1 &&
      "$SB" eval --motion "$d/crossfade.bvh" --against "$DATA/$a" "$DATA/$b" --map "$map" --json "$d/crossfade.json" \
        --force >/dev/null 2>&1 ) || echo "[quality] crossfade $pair failed" >&2 &
  for n in "$@"; do
    [ -f "$d/$n.skb" ] || continue
    for fix in robust ganimator; do
      throttle
      # shellcheck disable=SC2086  # EVAL_SETS are words
      "$SB" eval "$d/$n.skb" --map "$map" --samples "$SAMPLES" --foot-fix $fix ${EVAL_SETS:-} \
        --json "$d/$n.$fix.json" --force >"$d/$n.$fix.txt" 2>&1 || echo "[quality] eval $pair/$n $fix failed" >&2 &
    done
  done
done
wait
echo "finished: $(date -u +%Y-%m-%dT%H:%M:%SZ)" >>"$OUTDIR/run.txt"
python3 "$HERE/quality_table.py" "$OUTDIR" "$OUTDIR/quality.svg" >"$OUTDIR/quality.md"
echo "[quality] wrote $OUTDIR/quality.md and quality.svg"
