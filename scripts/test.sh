#!/usr/bin/env bash
# The test command of the README: set-up, formatting, lints (native and wasm32), all tests.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh

echo "== cargo fmt --check"
cargo fmt --all -- --check
echo "== clippy (native)"
cargo clippy --workspace --all-targets -- -D warnings
echo "== docs (broken links are errors)"
RUSTDOCFLAGS="-D warnings" cargo doc --workspace --no-deps -q
echo "== core builds for wasm32 (no I/O, no std)"
cargo build -p hrc-core --target wasm32-unknown-unknown
cargo clippy -p hrc-core -p hrc-wasm --target wasm32-unknown-unknown -- -D warnings
echo "== the training page's wasm module (www/pkg), which the parity tests load"
bash scripts/build-wasm.sh
echo "== tests (unit, property, integration, servo interop, wasm/native parity)"
# Property tests draw the same cases on every run, so a red run can be replayed exactly and a
# green one does not turn red by luck. Explore new cases with another seed (and more of them):
#   PROPTEST_RNG_SEED=$RANDOM PROPTEST_CASES=2000 cargo test --release --workspace
# Failures found that way are saved under */proptest-regressions/ and rerun first on every run.
export PROPTEST_RNG_SEED="${PROPTEST_RNG_SEED:-20261220}"
echo "PROPTEST_RNG_SEED=$PROPTEST_RNG_SEED"
cargo test --workspace
echo "== browser test (Chromium with a fake camera runs the station drill)"
bash scripts/browser-test.sh
