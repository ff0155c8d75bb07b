#!/usr/bin/env bash
# Runs every cargo-fuzz target (core/fuzz, native/fuzz) for FUZZ_SECONDS each (default 20).
# Inputs: the saved crashes first (<crate>/fuzz/regressions/<target>/, kept in the repo: each
# must now pass), then libFuzzer from the small seed corpus in the repo
# (<crate>/fuzz/seeds/<target>/) and the corpus this machine grew in earlier runs (under
# $HRC_CACHE/fuzz-corpus). A crash fails the run and its input is copied to regressions/
# to be committed with the fix. Prints the inputs executed per target.
# Needs a nightly toolchain and cargo-fuzz (scripts/setup.sh installs cargo-fuzz where the
# machine has nightly); without them it prints a notice and succeeds.
#   FUZZ_SECONDS=300 scripts/fuzz.sh            # longer
#   FUZZ_SECONDS=60 scripts/fuzz.sh frame        # one target
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/cache-env.sh

secs="${FUZZ_SECONDS:-20}"
only="${1:-}"
if ! cargo +nightly --version >/dev/null 2>&1; then
    echo "fuzz: NOTICE: no nightly Rust toolchain here; the fuzz targets were not run"
    exit 0
fi
if ! cargo fuzz --version >/dev/null 2>&1; then
    echo "fuzz: NOTICE: cargo-fuzz is not installed (scripts/setup.sh installs it); the fuzz" \
        "targets were not run"
    exit 0
fi
# Nightly and sanitizer builds keep their own target directory: they would otherwise
# invalidate the stable build's artifacts.
export CARGO_TARGET_DIR="$HRC_CACHE/fuzz-target"

# fuzz_one CRATE TARGET: the saved regressions, then libFuzzer for $secs; writes its summary
# line to $CARGO_TARGET_DIR/CRATE-TARGET.summary; fails if the target crashed.
fuzz_one() {
    local crate=$1 target=$2
    local seeds="$crate/fuzz/seeds/$target"
    local regressions="$crate/fuzz/regressions/$target"
    local corpus="$HRC_CACHE/fuzz-corpus/$crate/$target"
    local artifacts="$crate/fuzz/artifacts/$target"
    local log="$CARGO_TARGET_DIR/$crate-$target.log"
    local summary="$CARGO_TARGET_DIR/$crate-$target.summary"
    mkdir -p "$corpus" "$artifacts"
    local before
    before=$(ls "$artifacts" | wc -l)
    if [ -d "$regressions" ] && [ -n "$(ls -A "$regressions")" ]; then
        # Every saved crash once (-runs=0 executes the given corpus and stops).
        if ! (cd "$crate" && cargo +nightly fuzz run -a -O "$target" "../$regressions" -- \
            -runs=0 -timeout=30) >"$log.regressions" 2>&1; then
            tail -n 30 "$log.regressions" >&2
            echo "fuzz: $crate/$target: a saved regression input fails again (log: $log.regressions)" >&2
            printf '%-28s FAILED on a saved regression input (log: %s)\n' "$crate/$target" \
                "$log.regressions" >"$summary"
            return 1
        fi
    fi
    local rel=("$corpus")
    [ -d "$seeds" ] && rel+=("../$seeds")
    local ok=yes
    (cd "$crate" && cargo +nightly fuzz run -a -O "$target" "${rel[@]}" -- \
        -max_total_time="$secs" -timeout=30 -rss_limit_mb=4096 -print_final_stats=1) \
        >"$log" 2>&1 || ok=no
    local runs size
    runs=$(sed -n 's/^stat::number_of_executed_units: *\([0-9]*\).*/\1/p' "$log" | tail -n 1)
    size=$(ls "$corpus" | wc -l)
    if [ "$ok" = no ]; then
        tail -n 40 "$log" >&2
        mkdir -p "$regressions"
        local f
        for f in $(ls -t "$artifacts" | head -n $(( $(ls "$artifacts" | wc -l) - before ))); do
            cp "$artifacts/$f" "$regressions/$f"
            echo "fuzz: $crate/$target: saved the failing input as $regressions/$f (commit it with the fix)" >&2
        done
        printf '%-28s FAILED after %s inputs (log: %s)\n' "$crate/$target" "${runs:-?}" "$log" >"$summary"
        return 1
    fi
    printf '%-28s %10s inputs in %s s, corpus %s\n' "$crate/$target" "${runs:-?}" "$secs" "$size" >"$summary"
}

targets=()
for crate in core native; do
    # -a: debug assertions (overflow checks included) on, as in the tests; -O: optimised.
    if ! (cd "$crate" && nice -n 10 cargo +nightly fuzz build -a -O); then
        echo "fuzz: building $crate/fuzz failed" >&2
        exit 1
    fi
    for target in $(cd "$crate" && cargo +nightly fuzz list); do
        [ -n "$only" ] && [ "$only" != "$target" ] && continue
        targets+=("$crate/$target")
    done
done

# The targets run side by side, one per core (each libFuzzer process is single-threaded).
jobs_max="${FUZZ_JOBS:-$(nproc)}"
failures=0
running=0
for t in "${targets[@]}"; do
    rm -f "$CARGO_TARGET_DIR/${t/\//-}.summary"
    if [ "$running" -ge "$jobs_max" ]; then
        wait -n || failures=$((failures + 1))
        running=$((running - 1))
    fi
    fuzz_one "${t%%/*}" "${t#*/}" &
    running=$((running + 1))
done
while [ "$running" -gt 0 ]; do
    wait -n || failures=$((failures + 1))
    running=$((running - 1))
done

echo "== fuzz: inputs executed per target ($jobs_max at a time, $secs s each)"
for t in "${targets[@]}"; do
    printf '  %s' "$(cat "$CARGO_TARGET_DIR/${t/\//-}.summary" 2>/dev/null ||
        echo "$t: no summary (the run died)")"
    echo
done
if [ "$failures" -gt 0 ]; then
    echo "fuzz: FAILED: $failures target(s); see above" >&2
    exit 1
fi
