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

failed=()
summary=()
for crate in core native; do
    # -a: debug assertions (overflow checks included) on, as in the tests; -O: optimised.
    if ! (cd "$crate" && nice -n 10 cargo +nightly fuzz build -a -O); then
        echo "fuzz: building $crate/fuzz failed" >&2
        exit 1
    fi
    for target in $(cd "$crate" && cargo +nightly fuzz list); do
        [ -n "$only" ] && [ "$only" != "$target" ] && continue
        seeds="$crate/fuzz/seeds/$target"
        regressions="$crate/fuzz/regressions/$target"
        corpus="$HRC_CACHE/fuzz-corpus/$crate/$target"
        artifacts="$crate/fuzz/artifacts/$target"
        mkdir -p "$corpus" "$artifacts"
        log="$CARGO_TARGET_DIR/$crate-$target.log"
        before=$(ls "$artifacts" | wc -l)
        dirs=("$corpus")
        [ -d "$seeds" ] && dirs+=("$seeds")
        ok=yes
        if [ -d "$regressions" ] && [ -n "$(ls -A "$regressions")" ]; then
            # Every saved crash once (-runs=0 executes the given corpus and stops).
            (cd "$crate" && cargo +nightly fuzz run -a -O "$target" "../$regressions" -- \
                -runs=0 -timeout=30) >"$log.regressions" 2>&1 || ok=no
            if [ "$ok" = no ]; then
                tail -n 30 "$log.regressions" >&2
                echo "fuzz: $crate/$target: a saved regression input fails again (log: $log.regressions)" >&2
                failed+=("$crate/$target (regression)")
                continue
            fi
        fi
        rel=()
        for d in "${dirs[@]}"; do
            case "$d" in /*) rel+=("$d") ;; *) rel+=("../$d") ;; esac
        done
        (cd "$crate" && cargo +nightly fuzz run -a -O "$target" "${rel[@]}" -- \
            -max_total_time="$secs" -timeout=30 -rss_limit_mb=4096 -print_final_stats=1) \
            >"$log" 2>&1 || ok=no
        runs=$(sed -n 's/^stat::number_of_executed_units: *\([0-9]*\).*/\1/p' "$log" | tail -n 1)
        size=$(ls "$corpus" | wc -l)
        if [ "$ok" = no ]; then
            tail -n 40 "$log" >&2
            mkdir -p "$regressions"
            for f in $(ls -t "$artifacts" | head -n $(( $(ls "$artifacts" | wc -l) - before ))); do
                cp "$artifacts/$f" "$regressions/$f"
                echo "fuzz: $crate/$target: saved the failing input as $regressions/$f (commit it with the fix)" >&2
            done
            failed+=("$crate/$target")
            summary+=("$(printf '%-28s FAILED after %s inputs (log: %s)' "$crate/$target" "${runs:-?}" "$log")")
        else
            summary+=("$(printf '%-28s %10s inputs in %s s, corpus %s' "$crate/$target" "${runs:-?}" "$secs" "$size")")
        fi
    done
done
echo "== fuzz: inputs executed per target"
printf '  %s\n' "${summary[@]}"
if [ "${#failed[@]}" -gt 0 ]; then
    echo "fuzz: FAILED: ${failed[*]}" >&2
    exit 1
fi
