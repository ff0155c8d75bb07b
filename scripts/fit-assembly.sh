#!/usr/bin/env bash
# Refits the shipped assembly parameters (core/assets/assembly-params.json) from the fitting
# half of the labelled data only, so the other half stays for judging:
#   * the `tracks` hand model from the even rows of ../shared/data/hand-tracks/tracks.csv
#     (the odd rows judge it: `hrc-station assembly motion --rows odd TRACKS`).
#
#   HRC_STATION: a prebuilt hrc-station binary to use instead of building one.
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/cache-env.sh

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
out=core/assets/assembly-params.json
"$station" assembly fit --rows even --out "$out.new" \
    --note "tracks: even rows of hand-tracks/tracks.csv (scripts/fit-assembly.sh)" "$tracks"
mv "$out.new" "$out"
echo "fit-assembly: wrote $out"
