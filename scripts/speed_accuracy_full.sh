#!/usr/bin/env bash
# The full-scale speed–accuracy campaign (issue #35): `experiments/speed_accuracy.ron`,
# tier `full`, into results/full/runs. Resumable: run it again to go on where it
# stopped (finished records are kept and verified, a killed realisation is rerun).
# At low priority, so that builds and tests beside it keep the cores they need.
#
#   scripts/speed_accuracy_full.sh            # 2 realisations at a time, in ORDER
#   JOBS=1 scripts/speed_accuracy_full.sh     # leave a core free
#   ORDER="0..64" scripts/speed_accuracy_full.sh  # plain index order, one `silo run`
#
# ORDER is a list of index ranges run one after another (`silo run --only`). The default
# is a pilot first: every paired knob on the two finished 0° references (replicas 0
# and 1), so that the partners' correlation and the paired scatter are measured before
# the rest is spent; then the 45° references and their knobs, then replicas 2 and 3,
# then the independent widths. Indices (from `Loaded::plan`): references a0 r0–3 = 0–3,
# a45 r0–3 = 4–7; then per variant 8 in the same order: p-dt0.1 8–15, p-dt0.2 16–23,
# p-dt0.4 24–31, p-young0.1 32–39, p-dt0.2-stop 40–47, width0.67-dt0.1 48–55,
# width0.5-dt0.1 56–63. A finished range is verified and skipped in seconds.
#
# Commit what landed with: git add results/full/runs/speed_accuracy/full
set -euo pipefail
cd "$(dirname "$0")/.."
make build
silo="${CARGO_TARGET_DIR:-target}/release/silo"
pilot="8..10 16..18 24..26 40..42 32..34"
a45="4..6 12..14 20..22 28..30 44..46 36..38"
rest="2..4 10..12 18..20 26..28 42..44 34..36 6..8 14..16 22..24 30..32 46..48 38..40"
order="${ORDER:-$pilot $a45 $rest 48..64}"
for range in $order; do
  echo "== speed_accuracy full: --only $range ($(date -u +%FT%TZ))"
  nice -n 19 "$silo" run experiments/speed_accuracy.ron --tier full --out results/full/runs \
    --jobs "${JOBS:-2}" --only "$range" ||
    echo "== silo run --only $range exited $?: a failed realisation (see its record) or the error above"
done
# One last pass over everything: writes SHA256SUMS once every realisation is done.
nice -n 19 "$silo" run experiments/speed_accuracy.ron --tier full --out results/full/runs \
  --jobs "${JOBS:-2}"
