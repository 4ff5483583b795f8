#!/usr/bin/env bash
# Runs every test of the workspace: formatting, lints, unit, accuracy and end-to-end tests.
# This is the README's test command; .ci/run runs exactly it.
set -euo pipefail
cd "$(dirname "$0")/.."
if ! command -v cargo >/dev/null 2>&1; then
  echo "cargo not found: install a Rust toolchain (https://rustup.rs)" >&2
  exit 1
fi
rustup component add rustfmt clippy >/dev/null 2>&1 || true
echo "== cargo fmt --check"
cargo fmt --all -- --check
echo "== cargo clippy"
cargo clippy --workspace --all-targets -- -D warnings
echo "== cargo test"
log=$(mktemp)
trap 'rm -f "$log"' EXIT
set +e
cargo test --workspace 2>&1 | tee "$log"
status=${PIPESTATUS[0]}
# The HTTP load test (ignored by default) against the real binary, with a small count.
echo "== load test (TESSEL_LOAD_REQUESTS=${TESSEL_LOAD_REQUESTS:-40})"
TESSEL_LOAD_REQUESTS=${TESSEL_LOAD_REQUESTS:-40} cargo test --workspace --test load -- --ignored --nocapture 2>&1 | tee -a "$log"
[ "${PIPESTATUS[0]}" -eq 0 ] || status=1
# The preview in headless Chromium: first render at /, screenshot, pixel statistics, no errors.
echo "== browser test"
./scripts/browser-test.sh 2>&1 | tee -a "$log"
[ "${PIPESTATUS[0]}" -eq 0 ] || status=1
set -e
# One closing line over every test binary.
awk '/^test result:/ { for (i = 1; i <= NF; i++) { if ($(i+1) ~ /^passed/) p += $i; if ($(i+1) ~ /^failed/) f += $i } }
     END { printf "tests: %d passed, %d failed\n", p, f }' "$log"
exit "$status"
