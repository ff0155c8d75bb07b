#!/usr/bin/env bash
# Refits the shipped assembly parameters (core/assets/assembly-params.json) from the fitting
# data only, so the rest stays for judging (scripts/judge-assembly.sh):
#   * `tracks`: the even rows of ../shared/data/hand-tracks/tracks.csv;
#   * `joints`, `parts`, `temporal`: synthetic demonstrations of seeds FIT_SEEDS (1–8).
#
#   FIT_SEEDS ("1 2 3 4 5 6 7 8")   HRC_STATION: a prebuilt hrc-station binary.
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/cache-env.sh
source scripts/demos.sh

tracks=../shared/data/hand-tracks/tracks.csv
if [[ ! -f "$tracks" ]]; then
    echo "fit-assembly: $tracks is not here (../shared/data); nothing to fit on" >&2
    exit 1
fi
station="${HRC_STATION:-}"
if [[ -z "$station" ]]; then
    cargo build --release -q -p hrc-station
    station="$CARGO_TARGET_DIR/release/hrc-station"
fi
seeds="${FIT_SEEDS:-1 2 3 4 5 6 7 8}"
dirs=()
for s in $seeds; do dirs+=("$(demo_dir "$s")"); done
out=core/assets/assembly-params.json
"$station" assembly fit --rows even --out "$out.new" \
    --note "tracks: even rows of hand-tracks/tracks.csv; joints, parts, temporal: demonstrations of seeds $seeds, joints from truth with the net's noise (scripts/fit-assembly.sh)" \
    "$tracks" "${dirs[@]}"
mv "$out.new" "$out"
echo "fit-assembly: wrote $out"
