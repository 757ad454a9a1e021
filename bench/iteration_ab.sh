#!/usr/bin/env bash
# A/B timing of whole CPU training iterations across builds: runs each bench_iteration binary in turn
# (A B C A B C ...), ROUNDS times, on the Joe pair (Salsa-Dancing-6 + Walk-In-Circle, 12 s each, paper
# preset, 2 threads), and prints the median and minimum ms/iteration per group and binary. Interleaving
# keeps the ratios meaningful when a shared VM's speed drifts during the call (docs/performance.md).
#   bench/iteration_ab.sh [-n ROUNDS] [-g GROUPS] OLD/bench_iteration NEW/bench_iteration ...
set -euo pipefail
ROUNDS=3 WHICH=0,1,2,3  # (not GROUPS: bash reserves that name)
while getopts "n:g:" o; do case $o in n) ROUNDS=$OPTARG ;; g) WHICH=$OPTARG ;; *) exit 2 ;; esac; done
shift $((OPTIND - 1))
[ $# -ge 1 ] || { echo "usage: $0 [-n ROUNDS] [-g GROUPS] BENCH_ITERATION..." >&2; exit 2; }
DATA=${SKELBLEND_DATA:-$(dirname "$0")/../../shared/data/bvh}
J=$DATA/ganimator/Joe
[ -f "$J/Salsa-Dancing-6.bvh" ] || { echo "$0: no Joe clips under $DATA (set SKELBLEND_DATA)" >&2; exit 2; }
LOG=$(mktemp)
trap 'rm -f "$LOG"' EXIT
for _ in $(seq "$ROUNDS"); do
  i=0
  for b in "$@"; do
    i=$((i + 1))
    OMP_NUM_THREADS=${OMP_NUM_THREADS:-2} "$b" "$J/Salsa-Dancing-6.bvh@0s:12s" "$J/Walk-In-Circle.bvh@0s:12s" \
      --preset paper --device cpu --cpu-iters 3 --warmup 1 --groups "$WHICH" 2>&1 |
      awk -v b="$i" '/^cpu  group/ {print b, $3, $6}' >> "$LOG"
  done
done
python3 - "$LOG" "$@" <<'PY'
import collections, statistics, sys
runs = collections.defaultdict(list)
for line in open(sys.argv[1]):
    b, g, ms = line.split()
    runs[(int(b), g)].append(float(ms))
names = sys.argv[2:]
print("| group | " + " | ".join(f"[{i + 1}] median / min ms" for i in range(len(names))) + " | [1] / last |")
print("|---|" + "---:|" * (len(names) + 1))
for g in sorted({g for _, g in runs}):
    med = [statistics.median(runs[(i + 1, g)]) for i in range(len(names))]
    cells = [f"{m:.1f} / {min(runs[(i + 1, g)]):.1f}" for i, m in enumerate(med)]
    print(f"| {g} | " + " | ".join(cells) + f" | {med[0] / med[-1]:.2f}x |")
for i, n in enumerate(names):
    print(f"[{i + 1}] {n}")
PY
