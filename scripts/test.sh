#!/usr/bin/env bash
# The test command of the README: set-up, formatting, lints (native and wasm32), docs, the
# wasm module, all tests (scripts/run-tests.py: the test binaries side by side), the fuzz
# targets for a bounded time (side by side too), the browser test. Compiled code
# and fetched tools are kept in a per-user cache (scripts/cache-env.sh), so a second run, or a
# fresh clone on a machine that has built before, compiles only the workspace's own crates.
# Prints a table of each stage's duration at the end, also when a stage fails.
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/cache-env.sh

stage_names=()
stage_secs=()
current=""
started=$SECONDS
print_stages() {
    local status=$?
    [ -n "$current" ] && { stage_names+=("$current (FAILED)"); stage_secs+=($((SECONDS - stage_t0))); }
    echo
    echo "== stages (CARGO_TARGET_DIR=$CARGO_TARGET_DIR)"
    local i
    for i in "${!stage_names[@]}"; do
        printf '  %-44s %5d s\n' "${stage_names[$i]}" "${stage_secs[$i]}"
    done
    printf '  %-44s %5d s\n' "total" $((SECONDS - started))
    exit "$status"
}
trap print_stages EXIT
# stage NAME COMMAND...: runs the command, timed; a failure stops the run (set -e).
stage() {
    current="$1"
    shift
    echo "== $current"
    stage_t0=$SECONDS
    "$@"
    stage_names+=("$current")
    stage_secs+=($((SECONDS - stage_t0)))
    current=""
}

# The wasm32 lints use the module's own flags (simd128), so they cover its SIMD paths and
# share the flags of scripts/build-wasm.sh.
wasm_flags='target.wasm32-unknown-unknown.rustflags=["-C", "target-feature=+simd128"]'

# Property tests draw the same cases on every run, so a red run can be replayed exactly and a
# green one does not turn red by luck. Explore new cases with another seed (and more of them):
#   PROPTEST_RNG_SEED=$RANDOM PROPTEST_CASES=2000 cargo test --workspace
# Failures found that way are saved under */proptest-regressions/ and rerun first on every run.
export PROPTEST_RNG_SEED="${PROPTEST_RNG_SEED:-20261220}"
echo "PROPTEST_RNG_SEED=$PROPTEST_RNG_SEED"

stage "set-up (packages, tools, model)" bash scripts/setup.sh
stage "cargo fmt --check" cargo fmt --all -- --check
stage "clippy (native, all targets)" cargo clippy --workspace --all-targets -- -D warnings
stage "clippy (wasm32: core, wasm)" cargo clippy -p hrc-core -p hrc-wasm \
    --target wasm32-unknown-unknown --config "$wasm_flags" -- -D warnings
stage "docs (broken links are errors)" env RUSTDOCFLAGS="-D warnings" \
    cargo doc --workspace --no-deps -q
stage "wasm module (www/pkg)" bash scripts/build-wasm.sh
stage "tests: build" cargo test --workspace --no-run
# The test binaries two at a time (one per core), longest first; prints each one's time.
stage "tests: run" python3 scripts/run-tests.py
stage "fuzz targets (bounded time each)" bash scripts/fuzz.sh
stage "browser test" bash scripts/browser-test.sh
