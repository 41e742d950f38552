# The peers' set-up and runs, shared by `make bench-peer` (benches/peer/run.sh) and
# `make bench-discharge` (benches/discharge/run.sh): source it from the repository root
# after setting SIM and work. Installs LIGGGHTS, LAMMPS and Open MPI from Debian if
# missing; see run.sh for what each peer's input is and how LAMMPS's damping is set.
SILO=${CARGO_TARGET_DIR:-target}/release/silo
FIXTURE=benches/fixtures/silo_5k_flowing.bin
if ! command -v liggghts >/dev/null 2>&1 || ! command -v lmp >/dev/null 2>&1 || ! command -v mpirun >/dev/null 2>&1; then
  echo "installing LIGGGHTS, LAMMPS and Open MPI from Debian"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq && apt-get install -y -qq liggghts lammps openmpi-bin >/dev/null
fi
# The caller sets SIM (simulated seconds a run) and makes $work (a scratch folder).
cp benches/peer/in.silo_flow benches/peer/in.silo_flow.lammps benches/peer/floor.stl "$work/"
"$SILO" peer-data "$FIXTURE" "$work/silo.data"
dt=$(awk 'BEGIN { pi = 3.141592653589793; r = 0.5e-3; g = 1e8 / 3; printf "%.10e", 0.1 * pi * r * sqrt(2500 / g) / (0.1631 * 0.5 + 0.8766) }')
steps=$(awk -v s="$SIM" -v dt="$dt" 'BEGIN { printf "%d", s / dt + 0.5 }')
# LAMMPS's tsuji restitution input whose damping factor is LIGGGHTS's at e = 0.5 (see above).
lammps_e=$(awk 'BEGIN { e = 0.5; l = log(e); t = sqrt(5) * (-l) / sqrt(l * l + 3.141592653589793^2)
  lo = 0; hi = 1; for (i = 0; i < 60; i++) { m = (lo + hi) / 2
    a = 1.2728 - 4.2783*m + 11.087*m^2 - 22.348*m^3 + 27.467*m^4 - 18.022*m^5 + 4.8218*m^6
    if (a > t) lo = m; else hi = m }
  printf "%.9f", lo }')
lammps_xgt=$(awk 'BEGIN { printf "%.9f", sqrt(2 / 3) }')

liggghts_run() { # $1 = processes; prints "grain-steps/s deleted/s"
  local np=$1 log="$work/log.$1"
  (cd "$work" && mpirun --allow-run-as-root --oversubscribe -np "$np" liggghts -in in.silo_flow \
      -var steps "$steps" -var dt "$dt" -log "$log" > "$work/screen.$1" 2>&1)
  thermo_rates "$log"
}
thermo_rates() { # $1 = a LIGGGHTS or LAMMPS log with "step atoms ke" thermo lines
  awk -v dt="$dt" '
    /^Loop time of/ { loop = $4; nsteps = $9 }
    $1 ~ /^[0-9]+$/ && NF == 3 { if (n == 0) first = $2; last = $2; s[n] = $1; a[n] = $2; n++ }
    END {
      gs = 0; for (i = 1; i < n; i++) gs += (s[i] - s[i-1]) * 0.5 * (a[i] + a[i-1]);
      printf "%.4f %.1f\n", gs / loop / 1e6, (first - last) / (nsteps * dt)
    }' "$1"
}
lammps_run() { # $1 = processes; prints "grain-steps/s deleted/s"
  local np=$1 log="$work/lammps.log.$1"
  (cd "$work" && mpirun --allow-run-as-root --oversubscribe -np "$np" lmp -in in.silo_flow.lammps \
      -var steps "$steps" -var dt "$dt" -var e "$lammps_e" -var xgt "$lammps_xgt" -log "$log" \
      > "$work/lammps.screen.$1" 2>&1)
  thermo_rates "$log"
}
silo_run() { # $1 = copies at once, $2 = threads each; prints "grain-steps/s (all copies) deleted/s"
  local n=$1 out="$work/silo.out"
  : > "$out"
  for _ in $(seq "$n"); do "$SILO" peer-run "$FIXTURE" --time "$SIM" --threads "$2" >> "$out" & done
  wait
  awk '{ for (i = 1; i < NF; i++) { if ($(i+1) == "M") gs += $i; if ($(i+1) == "grains/s") del = $i } }
       END { printf "%.4f %.1f\n", gs, del }' "$out"
}

