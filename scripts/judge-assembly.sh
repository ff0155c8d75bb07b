#!/usr/bin/env bash
# Judges the shipped assembly parameters on data they were not fitted on, and prints the
# figures: the odd rows of the real hand tracks, and synthetic demonstrations of seeds
# JUDGE_SEEDS (101–110) with hand alone, parts alone and both fused (frame accuracy and
# segment F1 per take, and their means, from one pass per take), plus ms per frame of
# observation (parts and hand together).
#
#   JUDGE_SEEDS ("101 … 110")   PARAMS (core/assets/assembly-params.json)
#   HRC_STATION: a prebuilt hrc-station binary.
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/cache-env.sh
source scripts/demos.sh

station="${HRC_STATION:-}"
if [[ -z "$station" ]]; then
    cargo build --release -q -p hrc-station
    station="$CARGO_TARGET_DIR/release/hrc-station"
fi
params="${PARAMS:-core/assets/assembly-params.json}"
tracks=../shared/data/hand-tracks/tracks.csv
if [[ -f "$tracks" ]]; then
    echo "== real tracks, odd rows (held out)"
    "$station" assembly motion --params "$params" --rows odd "$tracks" 2>&1 >/dev/null | tail -1
fi
seeds="${JUDGE_SEEDS:-101 102 103 104 105 106 107 108 109 110}"
echo "== synthetic demonstrations, seeds $seeds (joints from truth with the net's noise)"
printf '%-6s %-6s %9s %7s %9s\n' seed features frame_acc seg_F1 ms/frame
declare -A acc_sum f1_sum
n=0
for s in $seeds; do
    dir="$(demo_dir "$s")"
    n=$((n + 1))
    # One pass per take: the fused run scores each half beside itself (--compare).
    log="$("$station" assembly understand --joints truth --compare --params "$params" \
        --json "$dir" 2>&1 >/dev/null)"
    ms="$(grep -E 'ms per frame' <<<"$log" | sed -E 's/.*, ([0-9.]+) ms per frame.*/\1/')"
    for f in hand parts both; do
        line="$(grep -E "^compare: features $f:" <<<"$log")"
        acc="$(sed -E 's/.*frame accuracy ([0-9.]+) %.*/\1/' <<<"$line")"
        f1="$(sed -E 's/.*segment F1 ([0-9.]+).*/\1/' <<<"$line")"
        printf '%-6s %-6s %8s%% %7s %9s\n' "$s" "$f" "$acc" "$f1" "$ms"
        acc_sum[$f]="$(python3 -c "print(${acc_sum[$f]:-0} + $acc)")"
        f1_sum[$f]="$(python3 -c "print(${f1_sum[$f]:-0} + $f1)")"
    done
done
echo "== means over $n takes"
for f in hand parts both; do
    python3 -c "print(f'{\"$f\":<6} frame accuracy {${acc_sum[$f]}/$n:.1f} %, segment F1 {${f1_sum[$f]}/$n:.3f}')"
done
