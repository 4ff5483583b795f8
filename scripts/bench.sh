#!/usr/bin/env bash
# Side-by-side benchmark against Mesa's llvmpipe (../shared/peers/llvmpipe.sh) in one run:
# for each scene prefix (default: s4), the peer's median ms, Tessel's median ms (30 timed
# frames after 5 warm-up ones, setup untimed, as SCENES.md prescribes) and the ratio; for S1
# scenes also both images' PSNR against the exact reference (whole / near / mid / far, dB), for
# S2 both images' misclassified ground pixels over the exact (ray-cast) shadow's.
#   scripts/bench.sh [PREFIX...]
# ROUNDS=N repeats the whole comparison N times, the two renderers taking turns, and ends with
# each scene's median over the rounds and every round's ratio (this host's wall clock moves by
# ±20 % between identical runs, for both renderers). Each row also gives the ratio of the two
# renderers' fastest frames (min ms), which interference from the host's other tenants moves
# far less than the medians.
set -euo pipefail
cd "$(dirname "$0")/.."
peers=${TESSEL_PEERS:-../shared/peers}
target=${CARGO_TARGET_DIR:-target}
prefixes=("$@")
[ ${#prefixes[@]} -gt 0 ] || prefixes=(s4)
cargo build --release -q -p tessel-server -p tessel-tests --bin tessel --bin s1_score --bin s2_score
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
rounds=${ROUNDS:-1}
printf '%-22s %10s %10s %8s %9s  %s\n' scene llvmpipe_ms tessel_ms ratio min_ratio "psnr llvmpipe | tessel (whole near mid far)"
for round in $(seq "$rounds"); do
for prefix in "${prefixes[@]}"; do
  bash "$peers/llvmpipe.sh" --only "$prefix" --save "$tmp/peer" 2>/dev/null > "$tmp/peer.txt"
  while read -r name median peer_min _; do
    scene="fixtures/bench/$name.json"
    [ -f "$scene" ] || { printf '%-22s %10s %10s %8s\n' "$name" "$median" "-" "-"; continue; }
    "$target/release/tessel" render "$scene" -o "$tmp/$name.png" --frames 30 --warm 5 --timings "$tmp/$name.json"
    ours=$(python3 -c "import json,sys; print('%.1f' % json.load(open(sys.argv[1]))['median_ms'])" "$tmp/$name.json")
    ours_min=$(python3 -c "import json,sys; print('%.2f' % json.load(open(sys.argv[1]))['min_ms'])" "$tmp/$name.json")
    ratio=$(python3 -c "import sys; print('%.2f' % (float(sys.argv[1]) / float(sys.argv[2])))" "$ours" "$median")
    min_ratio=$(python3 -c "import sys; print('%.2f' % (float(sys.argv[1]) / float(sys.argv[2])))" "$ours_min" "$peer_min")
    psnr=""
    case "$name" in
      s1_coarse_*|s1_fine_*)
        variant=${name#s1_}; variant=${variant%%_*}
        theirs=$("$target/release/s1_score" "$variant" "$tmp/peer/gl_$name.png" | cut -d' ' -f2-)
        mine=$("$target/release/s1_score" "$variant" "$tmp/$name.png" | cut -d' ' -f2-)
        psnr="$theirs | $mine" ;;
      s2_*)
        # The ground's shadow against the ray-cast one: misclassified pixels / shadow pixels.
        theirs=$("$target/release/s2_score" "$tmp/peer/gl_$name.png" | cut -d' ' -f4)
        mine=$("$target/release/s2_score" "$tmp/$name.png" | cut -d' ' -f4)
        psnr="shadow misclassified $theirs | $mine" ;;
    esac
    printf '%-22s %10.1f %10s %8s %9s  %s\n' "$name" "$median" "$ours" "$ratio" "$min_ratio" "$psnr"
    echo "$name $median $ours $peer_min $ours_min" >> "$tmp/rounds.txt"
  done < "$tmp/peer.txt"
done
done
if [ "$rounds" -gt 1 ]; then
  echo "median over $rounds rounds (per-round ratios), then the fastest frames' ratio over all rounds:"
  python3 - "$tmp/rounds.txt" <<'PY'
import collections, statistics, sys
runs = collections.defaultdict(list)
for line in open(sys.argv[1]):
    name, peer, ours, peer_min, ours_min = line.split()
    runs[name].append((float(peer), float(ours), float(peer_min), float(ours_min)))
for name, v in runs.items():
    peer, ours = statistics.median(r[0] for r in v), statistics.median(r[1] for r in v)
    each = " ".join("%.2f" % (r[1] / r[0]) for r in v)
    fastest = min(r[3] for r in v) / min(r[2] for r in v)
    print("%-22s %10.1f %10.1f %8.2f  (%s)  min %.2f" % (name, peer, ours, ours / peer, each, fastest))
PY
fi
