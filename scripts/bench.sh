#!/usr/bin/env bash
# Side-by-side benchmark against Mesa's llvmpipe (../shared/peers/llvmpipe.sh) in one run:
# for each scene prefix (default: s4), the peer's median ms, Tessel's median ms (30 timed
# frames after 5 warm-up ones, setup untimed, as SCENES.md prescribes) and the ratio.
#   scripts/bench.sh [PREFIX...]
set -euo pipefail
cd "$(dirname "$0")/.."
peers=${TESSEL_PEERS:-../shared/peers}
prefixes=("$@")
[ ${#prefixes[@]} -gt 0 ] || prefixes=(s4)
cargo build --release -q -p tessel-server
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
printf '%-22s %10s %10s %8s\n' scene llvmpipe_ms tessel_ms ratio
for prefix in "${prefixes[@]}"; do
  bash "$peers/llvmpipe.sh" --only "$prefix" 2>/dev/null > "$tmp/peer.txt"
  while read -r name median _; do
    scene="fixtures/bench/$name.json"
    [ -f "$scene" ] || { printf '%-22s %10s %10s %8s\n' "$name" "$median" "-" "-"; continue; }
    "${CARGO_TARGET_DIR:-target}/release/tessel" render "$scene" -o "$tmp/$name.png" --frames 30 --warm 5 --timings "$tmp/$name.json"
    ours=$(python3 -c "import json,sys; print('%.1f' % json.load(open(sys.argv[1]))['median_ms'])" "$tmp/$name.json")
    ratio=$(python3 -c "import sys; print('%.2f' % (float(sys.argv[1]) / float(sys.argv[2])))" "$ours" "$median")
    printf '%-22s %10.1f %10s %8s\n' "$name" "$median" "$ours" "$ratio"
  done < "$tmp/peer.txt"
done
