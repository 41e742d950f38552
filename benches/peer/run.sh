#!/usr/bin/env bash
# make bench-peer: the flowing silo_5k scene in LIGGGHTS 3.8 and in LAMMPS (Debian's,
# GRANULAR package), 1 and 2 MPI processes each, and in silo (1 and 2 threads, two
# 1-thread copies at once: a campaign's way of using 2 cores, and 3 threads: on a
# 2-core machine, more threads than cores), alternating, ROUNDS rounds, SIM seconds of simulated time
# each. Prints grain-steps per second, the grains deleted per second (the flow rate),
# and the ratios; the last two lines compare 1 thread with 1 process and 2 threads
# with 2 processes.
#
# LAMMPS's damping: `damping tsuji` gives eta_n = alpha(e) sqrt(m* k_n), k_n = 4/3 E* a,
# with Tsuji's polynomial alpha(e); LIGGGHTS (and silo, SPEC §3) use
# gamma_n = 2 sqrt(5/6) |beta| sqrt(S_n m*), S_n = 2 E* a = 3/2 k_n, beta from ln e: the
# same form, sqrt(m* k_n), with another factor (alpha(0.5) = 0.341 against
# sqrt(5) |beta(0.5)| = 0.482, so e = 0.5 in LAMMPS damps 29% less). The input gives
# LAMMPS the e whose alpha is LIGGGHTS's factor (0.367 for e = 0.5), and a tangential
# damping of sqrt(S_t/S_n) = sqrt(2/3) times the normal one, LIGGGHTS's. What still
# differs: LAMMPS's Coulomb test includes the tangential damping force and its normal
# force's magnitude includes the normal damping (LIGGGHTS compares the spring alone),
# its torque arm is R - delta/2 (LIGGGHTS: R), it rescales the tangential spring when
# rotating it into the contact plane, and the floor is a region (two slabs) instead of
# an STL mesh. So its flow rate is close to, not equal to, LIGGGHTS's.
set -euo pipefail
cd "$(dirname "$0")/../.."
SIM=${SIM:-0.05}
ROUNDS=${ROUNDS:-3}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
. benches/peer/lib.sh

cores=$(nproc)
over=3
declare -a l1 l2 m1 m2 s1 s2 c2 o2
for r in $(seq "$ROUNDS"); do
  l1+=("$(liggghts_run 1)"); m1+=("$(lammps_run 1)"); s1+=("$(silo_run 1 1)")
  l2+=("$(liggghts_run 2)"); m2+=("$(lammps_run 2)"); s2+=("$(silo_run 1 2)")
  c2+=("$(silo_run 2 1)"); o2+=("$(silo_run 1 "$over")")
  echo "round $r: liggghts 1p ${l1[-1]}, lammps 1p ${m1[-1]}, silo 1t ${s1[-1]}, liggghts 2p ${l2[-1]}, lammps 2p ${m2[-1]}, silo 2t ${s2[-1]}, silo 2x1t ${c2[-1]}, silo ${over}t ${o2[-1]}"
done
median() { printf '%s\n' "$@" | awk '{print $1}' | sort -g | awk '{a[NR]=$1} END {print (NR%2 ? a[(NR+1)/2] : (a[NR/2]+a[NR/2+1])/2)}'; }
rate() { printf '%s\n' "$@" | awk '{print $2}' | sort -g | awk '{a[NR]=$1} END {print a[int((NR+1)/2)]}'; }
L1=$(median "${l1[@]}"); L2=$(median "${l2[@]}"); M1=$(median "${m1[@]}"); M2=$(median "${m2[@]}")
S1=$(median "${s1[@]}"); S2=$(median "${s2[@]}"); C2=$(median "${c2[@]}"); O2=$(median "${o2[@]}")
echo "machine: $(nproc) cores, $(lscpu | sed -n 's/^Model name: *//p'); $SIM s simulated, dt = $dt s, $ROUNDS rounds, medians"
echo "LIGGGHTS 3.8.0, 1 process:  $L1 M grain-steps/s, $(rate "${l1[@]}") grains/s deleted"
echo "LIGGGHTS 3.8.0, 2 processes: $L2 M grain-steps/s, $(rate "${l2[@]}") grains/s deleted"
echo "LAMMPS, 1 process:           $M1 M grain-steps/s, $(rate "${m1[@]}") grains/s deleted"
echo "LAMMPS, 2 processes:         $M2 M grain-steps/s, $(rate "${m2[@]}") grains/s deleted"
echo "silo, 1 thread:              $S1 M grain-steps/s, $(rate "${s1[@]}") grains/s deleted"
echo "silo, 2 threads:             $S2 M grain-steps/s, $(rate "${s2[@]}") grains/s deleted"
echo "silo, 2 copies of 1 thread:  $C2 M grain-steps/s (both together), $(rate "${c2[@]}") grains/s deleted"
echo "silo, $over threads ($cores cores):   $O2 M grain-steps/s, $(rate "${o2[@]}") grains/s deleted"
awk -v l2="$L2" -v c2="$C2" 'BEGIN { printf "ratio silo 2 copies/liggghts 2 processes: %.2f\n", c2 / l2 }'
awk -v s2="$S2" -v o2="$O2" -v n="$over" 'BEGIN { printf "ratio silo %d threads/2 threads (oversubscribed): %.2f\n", n, o2 / s2 }'
awk -v m1="$M1" -v m2="$M2" -v s1="$S1" -v s2="$S2" 'BEGIN { printf "ratio silo/lammps: 1 core %.2f, 2 cores %.2f\n", s1 / m1, s2 / m2 }'
awk -v l1="$L1" -v l2="$L2" -v s1="$S1" -v s2="$S2" 'BEGIN { printf "ratio silo/liggghts: 1 core %.2f, 2 cores %.2f\n", s1 / l1, s2 / l2 }'
