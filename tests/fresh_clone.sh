#!/usr/bin/env bash
# The README's first command as a newcomer runs it: `make reproduce` on a fresh clone
# of this repository's HEAD must exit 0, every committed tier must verify, and the
# clone's `git status` must stay clean — twice in a row. The first run regenerates the
# trajectories, which are not committed, and checks each rerun gives the committed
# record byte for byte (it fails otherwise). The clone builds in its own target folder,
# as a newcomer's would (a shared one races any build in this checkout).
set -euo pipefail
cd "$(dirname "$0")/.."
src=$PWD
unset CARGO_TARGET_DIR
tmp=$(mktemp -d /tmp/silo-fresh.XXXXXX)
trap 'rm -rf "$tmp"' EXIT
git clone -q "$src" "$tmp/c"
cd "$tmp/c"
for round in 1 2; do
  echo "fresh clone, make reproduce, round $round"
  start=$(date +%s)
  make -s reproduce >"$tmp/reproduce.$round.log" 2>&1 || {
    tail -40 "$tmp/reproduce.$round.log"
    echo "FAILED: make reproduce on a fresh clone (round $round)"
    exit 1
  }
  echo "  $(( $(date +%s) - start )) s"
  for tier in results/*/; do
    target/release/silo verify --strict "$tier" | tail -3
  done
  dirty=$(git status --porcelain)
  if [ -n "$dirty" ]; then
    echo "$dirty"
    echo "FAILED: make reproduce left the fresh clone's git status dirty (round $round)"
    exit 1
  fi
done
echo "fresh clone: make reproduce passed twice, every committed tier verified, git status clean"
