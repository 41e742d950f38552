#!/usr/bin/env bash
# make test-slurm: a real one-node Slurm cluster on this machine runs a smoke-tier
# campaign as a job array of 4 tasks; its merged SHA256SUMS must equal a local run's.
# Installs Debian's slurm-wlm and munge if missing; everything else (keys, spool,
# state, logs, sockets, outputs) stays in one temporary folder, removed at the end;
# the daemons are stopped by their PIDs, so nothing is left running.
set -euo pipefail
cd "$(dirname "$0")/../.."
SILO=${SILO:-$PWD/target/release/silo}
MANIFEST=$PWD/experiments/fig3_discharge.ron

if ! command -v slurmctld >/dev/null 2>&1 || ! command -v munged >/dev/null 2>&1; then
  echo "installing slurm-wlm and munge from Debian"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq && apt-get install -y -qq slurm-wlm munge >/dev/null
fi

T=$(mktemp -d /tmp/silo-slurm.XXXXXX)
chmod 700 "$T"
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  for p in "${pids[@]}"; do
    for _ in $(seq 50); do kill -0 "$p" 2>/dev/null || break; sleep 0.1; done
    kill -9 "$p" 2>/dev/null || true
  done
  rm -rf "$T"
}
trap cleanup EXIT
trap "exit 130" INT TERM HUP

host=$(hostname -s)
port=$(( 20000 + RANDOM % 20000 ))
mkdir -p "$T/state" "$T/spool" "$T/out" "$T/local"

# munge, with its own key and socket.
dd if=/dev/urandom of="$T/munge.key" bs=1024 count=1 status=none
chmod 400 "$T/munge.key"
munged --foreground --force --key-file="$T/munge.key" --socket="$T/munge.sock" \
  --pid-file="$T/munged.pid" --log-file="$T/munged.log" --seed-file="$T/munged.seed" > "$T/munged.stdout" 2>&1 &
pids+=($!)
for _ in $(seq 50); do [ -S "$T/munge.sock" ] && break; sleep 0.1; done

cat > "$T/slurm.conf" <<CONF
ClusterName=silotest
SlurmctldHost=$host(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
AuthInfo=socket=$T/munge.sock
CredType=cred/munge
SlurmctldPort=$port
SlurmdPort=$((port + 1))
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SchedulerType=sched/builtin
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
MpiDefault=none
MailProg=/bin/true
JobCompType=jobcomp/none
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
StateSaveLocation=$T/state
SlurmdSpoolDir=$T/spool
SlurmctldPidFile=$T/slurmctld.pid
SlurmdPidFile=$T/slurmd.pid
SlurmctldLogFile=$T/slurmctld.log
SlurmdLogFile=$T/slurmd.log
NodeName=$host NodeAddr=127.0.0.1 CPUs=$(nproc) State=UNKNOWN
PartitionName=silotest Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF=$T/slurm.conf
slurmctld -D -i -f "$SLURM_CONF" > "$T/slurmctld.stdout" 2>&1 &
pids+=($!)
slurmd -D -f "$SLURM_CONF" -N "$host" > "$T/slurmd.stdout" 2>&1 &
pids+=($!)
for _ in $(seq 100); do
  timeout 5 sinfo -h -o "%T" 2>/dev/null | grep -q -E "idle|mix" && break
  sleep 0.2
done
timeout 5 sinfo -h -o "%T" | grep -q -E "idle|mix" || { echo "Slurm did not come up"; tail -20 "$T"/slurm*.log; exit 1; }

# The campaign: 4 array tasks, then the final job; wait until the queue is empty.
"$SILO" campaign slurm "$MANIFEST" --tier smoke --out "$T/out" --tasks 4 --time 00:10:00 --submit | tail -1
for _ in $(seq 600); do
  [ -z "$(timeout 5 squeue -h 2>/dev/null || echo busy)" ] && break
  sleep 1
done
[ -z "$(squeue -h)" ] || { echo "jobs still queued after 10 minutes"; squeue; exit 1; }
"$SILO" campaign status "$T/out"

# The same tier run locally, in one process.
"$SILO" run "$MANIFEST" --tier smoke --out "$T/local" --jobs 2 2>/dev/null
a="$T/out/fig3_discharge/smoke/SHA256SUMS"
b="$T/local/fig3_discharge/smoke/SHA256SUMS"
[ -f "$a" ] || { echo "the campaign wrote no SHA256SUMS"; cat "$T"/out/fig3_discharge/smoke/slurm/*.out; exit 1; }
fin="$T/out/fig3_discharge/smoke/slurm/finish.out"
grep -q "files OK" "$fin" || { echo "the final job did not verify the folder"; cat "$fin"; exit 1; }
[ -f "$T/out/REPORT.md" ] || { echo "the final job did not analyse the folder"; cat "$fin"; exit 1; }
if cmp -s "$a" "$b"; then
  echo "slurm campaign (4 array tasks + final job) SHA256SUMS == local run: $(wc -l < "$a") files"
  echo "1 passed, 0 failed"
else
  diff "$a" "$b" || true
  echo "0 passed, 1 failed"
  exit 1
fi
