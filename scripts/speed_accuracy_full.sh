#!/usr/bin/env bash
# The full-scale speed–accuracy campaign (issue #35): `experiments/speed_accuracy.ron`,
# tier `full`, into results/full/runs. Resumable: run it again to go on where it
# stopped (finished records are kept and verified, a killed realisation is rerun).
# At low priority, so that builds and tests beside it keep the cores they need.
#
#   scripts/speed_accuracy_full.sh            # 2 realisations at a time, in ORDER
#   JOBS=1 scripts/speed_accuracy_full.sh     # leave a core free
#   ORDER="0..88" scripts/speed_accuracy_full.sh  # plain index order, one `silo run`
#
# ORDER is a list of index ranges run one after another (`silo run --only`). The default
# is the order the campaign ran in: a pilot first (every paired knob on the two first 0°
# references, replicas 0 and 1, so that the partners' correlation and the paired
# scatter are measured before the rest is spent), then the 45° references and their
# knobs, then replicas 2 and 3, then the independent widths, then replicas 4 and 5 (the
# references, then the knobs that need them for a verdict, then the rest). Indices (from
# `Loaded::plan`; 6 replicas, the widths 4): references a0 r0–5 = 0–5, a45 r0–5 = 6–11;
# then per paired variant 12 in the same order: p-dt0.1 12–23, p-dt0.2 24–35,
# p-dt0.4 36–47, p-young0.1 48–59, p-dt0.2-stop 60–71; then per width 8 (a0 r0–3,
# a45 r0–3): width0.67-dt0.1 72–79, width0.5-dt0.1 80–87; then the combinations, 12
# each (6 replicas): p-young0.1-dt0.2 88–99, p-young0.1-dt0.4 100–111, width0.5-dt0.4
# 112–123; then dt0.4-own 124–135, 0.4 T_R from the pour on (the default ORDER's last
# pass runs these). A finished range is verified and
# skipped in seconds.
#
# Commit what landed with: git add results/full/runs/speed_accuracy/full
set -euo pipefail
# One function, read whole before it runs: bash reads a script as it goes, so an edit
# to this file while a campaign runs would otherwise change the running loop.
main() {
  cd "$(dirname "$0")/.."
  make build
  silo="${CARGO_TARGET_DIR:-target}/release/silo"
  pilot="0..2 12..14 24..26 36..38 60..62 48..50"
  a45="6..8 18..20 30..32 42..44 66..68 54..56"
  rest="2..4 14..16 26..28 38..40 62..64 50..52 8..10 20..22 32..34 44..46 68..70 56..58"
  r45="4..6 10..12 28..30 34..36 40..42 46..48 52..54 58..60 16..18 22..24 64..66 70..72"
  order="${ORDER:-$pilot $a45 $rest 72..88 $r45}"
  for range in $order; do
    echo "== speed_accuracy full: --only $range ($(date -u +%FT%TZ))"
    nice -n 19 "$silo" run experiments/speed_accuracy.ron --tier full --out results/full/runs \
      --jobs "${JOBS:-2}" --only "$range" ||
      echo "== silo run --only $range exited $?: a failed realisation (see its record) or the error above"
  done
  # One last pass over everything: writes SHA256SUMS once every realisation is done.
  nice -n 19 "$silo" run experiments/speed_accuracy.ron --tier full --out results/full/runs \
    --jobs "${JOBS:-2}"
}
main "$@"
