#!/usr/bin/env bash
# The full tier's campaign (issue #36): the model check, then Figs. 4–5, 6–8 and 3 at
# tier `full`, into results/full/runs; then the analysis and verification of
# results/full. Resumable: run it again to go on where it stopped (finished records are
# kept and verified, a killed realisation is rerun). At low priority, so that builds
# and tests beside it keep the cores they need.
#
#   scripts/full_tier.sh                      # 2 realisations at a time
#   JOBS=1 scripts/full_tier.sh               # leave a core free
#   SILO=/path/to/silo scripts/full_tier.sh   # a copy of the release build, so that
#                                             # builds in this checkout do not replace it
#   EXPERIMENTS="fig3_discharge" scripts/full_tier.sh   # only these manifests
#
# The order is the Makefile's EXPERIMENTS_full (model_check first: the model is checked
# where the figures extrapolate it before they are spent). Cost, estimated in the
# manifests' comments and the #36 note: model check 1.8e11 grain-steps, Figs. 4–5
# 5.9e11, Figs. 6–8 1.1e11, Fig. 3 0.3e11; about 17 core-hours in all.
#
# Commit what landed with: git add results/full/runs/*/full (with their timings/).
set -euo pipefail
# One function, read whole before it runs: bash reads a script as it goes, so an edit
# to this file while a campaign runs would otherwise change the running loop.
main() {
  cd "$(dirname "$0")/.."
  local silo="${SILO:-}"
  if [ -z "$silo" ]; then
    make build
    silo="${CARGO_TARGET_DIR:-target}/release/silo"
  fi
  local order="${EXPERIMENTS:-model_check fig4_5_rates fig6_8_profiles fig3_discharge}"
  for e in $order; do
    echo "== $e full ($(date -u +%FT%TZ))"
    nice -n 19 "$silo" run "experiments/$e.ron" --tier full --out results/full/runs \
      --jobs "${JOBS:-2}" ||
      echo "== silo run $e exited $?: a failed realisation (see its record) or the error above"
  done
  nice -n 19 "$silo" analyse results/full
  nice -n 19 "$silo" verify results/full
}
main "$@"
