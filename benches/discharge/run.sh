#!/usr/bin/env bash
# make bench-discharge: one full-scale realisation (SPEC §2–6: 6000 grains, 60 d, D = 5.5 d,
# α = 0, pour → settle → discharge to 1000 grains) on one thread, its wall time,
# grain-steps and each phase's share, beside the same grain-steps at LIGGGHTS 3.8's rate
# on one process, measured here on the flowing 5000-grain fixture (the scene of `make
# bench-peer`, SIM seconds of it). About half an hour on one core.
set -euo pipefail
cd "$(dirname "$0")/../.."
SILO=${CARGO_TARGET_DIR:-target}/release/silo
SIM=${SIM:-0.02}
SEED=${SEED:-1}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
out="$work/drain.out"
. benches/peer/lib.sh
echo "machine: $(nproc) cores, $(lscpu | sed -n 's/^Model name: *//p')"
echo "silo drain --grains 6000 --outlet 5.5 --angle 0 --end 1000 --settle-max 2 --seed $SEED"
"$SILO" drain --grains 6000 --outlet 5.5 --angle 0 --end 1000 --settle-max 2 --seed "$SEED" | tee "$out"
total=$(awk -F'|' '$2 ~ /^ total / { gsub(/ /, "", $5); print $5 }' "$out")
wall=$(awk -F'|' '$2 ~ /^ total / { gsub(/ /, "", $4); print $4 }' "$out")
# LIGGGHTS's rate on one process (bench-peer's run, benches/peer/lib.sh).
rate=$(liggghts_run 1 | awk '{ print $1 }')
SIM="$SIM" awk -v gs="$total" -v w="$wall" -v r="$rate" 'BEGIN {
  printf "LIGGGHTS 3.8.0, 1 process: %.2f M grain-steps/s on the flowing fixture (%s s simulated)\n", r, ENVIRON["SIM"]
  printf "the same %.4e grain-steps at that rate: %.0f s (%.1f min), against silo'"'"'s %.0f s (%.1f min): %.2f times\n", gs, gs / (r * 1e6), gs / (r * 6e7), w, w / 60, gs / (r * 1e6) / w
}'
