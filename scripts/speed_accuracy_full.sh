#!/usr/bin/env bash
# The full-scale speed–accuracy campaign (issue #35): `experiments/speed_accuracy.ron`,
# tier `full`, into results/full/runs. Resumable: run it again to go on where it
# stopped (finished records are kept and verified, a killed realisation is rerun).
# At low priority, so that builds and tests beside it keep the cores they need.
#
#   scripts/speed_accuracy_full.sh            # 2 realisations at a time
#   JOBS=1 scripts/speed_accuracy_full.sh     # leave a core free
#   ONLY=0..16 scripts/speed_accuracy_full.sh # a range of realisation indices
#
# Commit what landed with: git add results/full/runs/speed_accuracy/full
set -euo pipefail
cd "$(dirname "$0")/.."
make build
silo="${CARGO_TARGET_DIR:-target}/release/silo"
args=(run experiments/speed_accuracy.ron --tier full --out results/full/runs --jobs "${JOBS:-2}")
if [ -n "${ONLY:-}" ]; then
  args+=(--only "$ONLY")
fi
exec nice -n 19 "$silo" "${args[@]}"
