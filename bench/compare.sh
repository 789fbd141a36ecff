#!/usr/bin/env bash
# Runs the experiment suite (online 30 runs x l in {100, 50}, the 8-config grid, the offline
# heatmaps over 10 seeds) with forceverify and with scikit-learn (bench/compare_sklearn.py) on
# the same data, checks that both give the same Table I / Table II numbers, and prints the
# times and their ratio.
#   bench/compare.sh [BUILD_DIR] [--data DIR_OR_CSV] [--runs R] [--seeds S] [--repeat N]
# Default data: the simulated cell (`forceverify simulate`, 704 trials) turned into a features
# CSV by `forceverify features`; both sides read that CSV (no filtering on the C++ side:
# --savgol off --reduce 1), so they classify identical vectors.
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=build
if [[ $# -gt 0 && $1 != --* ]]; then BUILD=$1; shift; fi
DATA="" RUNS=30 SEEDS=10 REPEAT=5
while [[ $# -gt 0 ]]; do
  case $1 in
    --data) DATA=$2; shift 2 ;;
    --runs) RUNS=$2; shift 2 ;;
    --seeds) SEEDS=$2; shift 2 ;;
    --repeat) REPEAT=$2; shift 2 ;;
    *) echo "compare.sh: unknown argument $1" >&2; exit 2 ;;
  esac
done
FV=$BUILD/forceverify
[[ -x $FV ]] || { echo "compare.sh: $FV not built (./run build)" >&2; exit 2; }
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
if [[ -z $DATA ]]; then
  "$FV" simulate --out "$TMP/sim" >/dev/null
  DATA=$TMP/sim
fi
if [[ -d $DATA ]]; then
  "$FV" features --data "$DATA" --out "$TMP/features.csv" >/dev/null
  FEATURES=$TMP/features.csv
else
  FEATURES=$DATA
fi
echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs), load $(cut -d' ' -f1-3 /proc/loadavg)"
echo "data: $FEATURES ($(($(wc -l <"$FEATURES") - 1)) trials)"

median() { sort -g | awk '{a[NR]=$1} END {print (NR%2 ? a[(NR+1)/2] : (a[NR/2]+a[NR/2+1])/2)}'; }
field() { sed -n "s/.*suite_seconds.* $1=\([0-9.]*\).*/\1/p"; }

: >"$TMP/cpp_total"; : >"$TMP/cpp_cpu"
for ((i = 0; i < REPEAT; i++)); do
  out=$("$FV" experiment suite --data "$FEATURES" --savgol off --reduce 1 --runs "$RUNS" \
        --seeds "$SEEDS" --quiet --report "$TMP/report" --no-figures)
  echo "$out" | field total >>"$TMP/cpp_total"
  echo "$out" | field cpu >>"$TMP/cpp_cpu"
done
CPP=$(median <"$TMP/cpp_total"); CPP_CPU=$(median <"$TMP/cpp_cpu")
echo "forceverify: median of $REPEAT: wall $CPP s, cpu $CPP_CPU s"

PY_OUT=$(/usr/bin/python3 bench/compare_sklearn.py --data "$FEATURES" --runs "$RUNS" --seeds "$SEEDS" \
         --check-report "$TMP/report")
echo "$PY_OUT" | grep -E "numbers:|suite_seconds"
PY=$(echo "$PY_OUT" | field total); PY_CPU=$(echo "$PY_OUT" | field cpu)
echo "scikit-learn: wall $PY s, cpu $PY_CPU s (one run)"
awk -v p="$PY" -v c="$CPP" -v pc="$PY_CPU" -v cc="$CPP_CPU" \
  'BEGIN {printf "ratio (scikit-learn / forceverify): wall %.0fx, cpu %.0fx\n", p / c, pc / cc}'
