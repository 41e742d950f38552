#!/usr/bin/env bash
# make bench-peer: the flowing silo_5k scene in LIGGGHTS 3.8 (1 and 2 MPI processes)
# and in silo (1 and 2 threads, and two 1-thread copies at once: a campaign's way of
# using 2 cores), alternating, ROUNDS rounds, SIM seconds of simulated time each.
# Prints grain-steps per second, the grains deleted per second (the flow rate), and
# the ratios; the last line compares 1 thread with 1 process and 2 threads with 2
# processes.
set -euo pipefail
cd "$(dirname "$0")/../.."
SIM=${SIM:-0.05}
ROUNDS=${ROUNDS:-3}
SILO=target/release/silo
FIXTURE=benches/fixtures/silo_5k_flowing.bin
if ! command -v liggghts >/dev/null 2>&1 || ! command -v mpirun >/dev/null 2>&1; then
  echo "installing LIGGGHTS and Open MPI from Debian"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq && apt-get install -y -qq liggghts openmpi-bin >/dev/null
fi
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cp benches/peer/in.silo_flow benches/peer/floor.stl "$work/"
"$SILO" peer-data "$FIXTURE" "$work/silo.data"
dt=$(awk 'BEGIN { pi = 3.141592653589793; r = 0.5e-3; g = 1e8 / 3; printf "%.10e", 0.1 * pi * r * sqrt(2500 / g) / (0.1631 * 0.5 + 0.8766) }')
steps=$(awk -v s="$SIM" -v dt="$dt" 'BEGIN { printf "%d", s / dt + 0.5 }')

liggghts_run() { # $1 = processes; prints "grain-steps/s deleted/s"
  local np=$1 log="$work/log.$1"
  (cd "$work" && mpirun --allow-run-as-root --oversubscribe -np "$np" liggghts -in in.silo_flow \
      -var steps "$steps" -var dt "$dt" -log "$log" > "$work/screen.$1" 2>&1)
  awk -v dt="$dt" '
    /^Loop time of/ { loop = $4; nsteps = $9 }
    $1 ~ /^[0-9]+$/ && NF == 3 { if (n == 0) first = $2; last = $2; s[n] = $1; a[n] = $2; n++ }
    END {
      gs = 0; for (i = 1; i < n; i++) gs += (s[i] - s[i-1]) * 0.5 * (a[i] + a[i-1]);
      printf "%.4f %.1f\n", gs / loop / 1e6, (first - last) / (nsteps * dt)
    }' "$log"
}
silo_run() { # $1 = copies at once, $2 = threads each; prints "grain-steps/s (all copies) deleted/s"
  local n=$1 out="$work/silo.out"
  : > "$out"
  for _ in $(seq "$n"); do "$SILO" peer-run "$FIXTURE" --time "$SIM" --threads "$2" >> "$out" & done
  wait
  awk '{ for (i = 1; i < NF; i++) { if ($(i+1) == "M") gs += $i; if ($(i+1) == "grains/s") del = $i } }
       END { printf "%.4f %.1f\n", gs, del }' "$out"
}

declare -a l1 l2 s1 s2 c2
for r in $(seq "$ROUNDS"); do
  l1+=("$(liggghts_run 1)"); s1+=("$(silo_run 1 1)")
  l2+=("$(liggghts_run 2)"); s2+=("$(silo_run 1 2)"); c2+=("$(silo_run 2 1)")
  echo "round $r: liggghts 1p ${l1[-1]}, silo 1t ${s1[-1]}, liggghts 2p ${l2[-1]}, silo 2t ${s2[-1]}, silo 2x1t ${c2[-1]}"
done
median() { printf '%s\n' "$@" | awk '{print $1}' | sort -g | awk '{a[NR]=$1} END {print (NR%2 ? a[(NR+1)/2] : (a[NR/2]+a[NR/2+1])/2)}'; }
rate() { printf '%s\n' "$@" | awk '{print $2}' | sort -g | awk '{a[NR]=$1} END {print a[int((NR+1)/2)]}'; }
L1=$(median "${l1[@]}"); L2=$(median "${l2[@]}"); S1=$(median "${s1[@]}"); S2=$(median "${s2[@]}"); C2=$(median "${c2[@]}")
echo "machine: $(nproc) cores, $(lscpu | sed -n 's/^Model name: *//p'); $SIM s simulated, dt = $dt s, $ROUNDS rounds, medians"
echo "LIGGGHTS 3.8.0, 1 process:  $L1 M grain-steps/s, $(rate "${l1[@]}") grains/s deleted"
echo "LIGGGHTS 3.8.0, 2 processes: $L2 M grain-steps/s, $(rate "${l2[@]}") grains/s deleted"
echo "silo, 1 thread:              $S1 M grain-steps/s, $(rate "${s1[@]}") grains/s deleted"
echo "silo, 2 threads:             $S2 M grain-steps/s, $(rate "${s2[@]}") grains/s deleted"
echo "silo, 2 copies of 1 thread:  $C2 M grain-steps/s (both together), $(rate "${c2[@]}") grains/s deleted"
awk -v l2="$L2" -v c2="$C2" 'BEGIN { printf "ratio silo 2 copies/liggghts 2 processes: %.2f\n", c2 / l2 }'
awk -v l1="$L1" -v l2="$L2" -v s1="$S1" -v s2="$S2" 'BEGIN { printf "ratio silo/liggghts: 1 core %.2f, 2 cores %.2f\n", s1 / l1, s2 / l2 }'
