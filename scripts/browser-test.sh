#!/usr/bin/env bash
# The preview in a real browser: builds the preview (wasm) and the service, starts the service on
# a free loopback port, opens / in Debian's headless Chromium (installed here if missing),
# waits for the first render, takes a screenshot (out/browser-test.png) and checks its pixels
# and the page's console (web-ui/browser-test/test.mjs). Run by scripts/test.sh.
#
# TESSEL_BROWSER_PROFILE=release builds the wasm as the run command does (slower to build);
# the default is the dev profile, which has the same code and optimised dependencies.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
target=${CARGO_TARGET_DIR:-$root/target}

if ! [ -x /usr/bin/chromium ]; then
  echo "== installing Debian's chromium"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq >/dev/null
  apt-get install -y -qq chromium >/dev/null
fi
if ! [ -d web-ui/browser-test/node_modules/playwright-core ]; then
  echo "== installing playwright-core (npm; the browser is Debian's)"
  (cd web-ui/browser-test && npm ci --no-audit --no-fund --loglevel=error)
fi

dist="$target/browser-test-dist"
profile_flag=--dev
[ "${TESSEL_BROWSER_PROFILE:-dev}" = release ] && profile_flag=
echo "== building the preview (wasm) into $dist"
start=$(date +%s)
cargo run -q -p tessel-preview-build -- $profile_flag --out "$dist"
echo "   preview built in $(( $(date +%s) - start )) s"
cargo build -q -p tessel-server --bin tessel

log=$(mktemp)
TESSEL_PREVIEW_DIR="$dist" "$target/debug/tessel" serve --addr 127.0.0.1:0 >"$log" 2>&1 &
server=$!
cleanup() { kill "$server" 2>/dev/null || true; wait "$server" 2>/dev/null || true; rm -f "$log"; }
trap cleanup EXIT
url=
for _ in $(seq 1 100); do
  url=$(sed -n 's/^tessel: serving on \(http[^ ]*\).*/\1/p' "$log" | head -n 1)
  [ -n "$url" ] && break
  kill -0 "$server" 2>/dev/null || { cat "$log"; echo "the service did not start" >&2; exit 1; }
  sleep 0.1
done
[ -n "$url" ] || { cat "$log"; echo "the service printed no URL" >&2; exit 1; }
echo "== opening $url/ in headless chromium"
mkdir -p out
node web-ui/browser-test/test.mjs "$url/" out/browser-test.png
