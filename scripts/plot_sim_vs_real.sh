#!/usr/bin/env bash
# Draws docs/img/sim_vs_real.png: Fz of real recordings (read in place, never copied) next to
# simulated traces of the default simulated cell, three of each class, with gnuplot.
# Usage: scripts/plot_sim_vs_real.sh [FORCEVERIFY_BINARY] [REAL_DIR] [OUT_PNG]
#   defaults: build/forceverify, ${FV_SHARED_DIR:-../shared}/data/fera, docs/img/sim_vs_real.png
# Also prints the statistics table of docs/SIMULATOR.md (scripts/sim_vs_real_stats.py).
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${1:-build/forceverify}
REAL=${2:-${FV_SHARED_DIR:-../shared}/data/fera}
OUT=${3:-docs/img/sim_vs_real.png}
if [[ -n ${FV_SIM_DIR:-} ]]; then  # an existing `forceverify simulate --seed 1` output
  SIM=$FV_SIM_DIR
else
  SIM=$(mktemp -d)
  trap 'rm -rf "$SIM"' EXIT
  "$BIN" simulate --out "$SIM" --seed 1 >/dev/null
fi
mkdir -p "$(dirname "$OUT")"

pick() {  # pick <every> <offset> <count> files...: every n-th file (no ls | head: pipefail)
  local every=$1 offset=$2 count=$3 i=0 n=0
  shift 3
  for f in "$@"; do
    if (( i % every == offset && n < count )); then echo "$f"; n=$((n + 1)); fi
    i=$((i + 1))
  done
}
real_pos=$(pick 4 1 3 "$REAL"/*_True.csv)
real_neg=$(pick 4 0 3 "$REAL"/FERA*_False.csv)
sim_pos=$(pick 1 0 3 "$SIM"/*_True.csv)
sim_neg=$(pick 1 0 3 "$SIM"/*_False.csv)

plot_files() {  # gnuplot plot clause for a list of files
  local first=1 out="" f
  for f in $1; do
    [[ $first == 1 ]] || out+=", "
    out+="'$f' using 1:4 with lines lw 1.2 title '$(basename "$f" .csv)'"
    first=0
  done
  echo "$out"
}

gnuplot <<GP
set terminal pngcairo size 1400,900 font 'Sans,10'
set output '$OUT'
set datafile separator ','
set key top right font ',8' noenhanced
set grid
set xrange [0:2]
set yrange [-20:50]
set xlabel 'time [s]'
set ylabel 'Fz [N]'
set multiplot layout 2,2 title 'Fz of insertions: real recordings (top) vs simulated cell, seed 1, difficulty 0.5 (bottom)'
set title 'real, positive (hole up, seated deeper)'
plot $(plot_files "$real_pos")
set title 'real, negative (hole down, sits higher)'
plot $(plot_files "$real_neg")
set title 'simulated, positive'
plot $(plot_files "$sim_pos")
set title 'simulated, negative'
plot $(plot_files "$sim_neg")
unset multiplot
GP
echo "wrote $OUT" >&2
/usr/bin/python3 scripts/sim_vs_real_stats.py "$REAL" "$SIM"
