#!/usr/bin/env bash
# The README's main command: no hardware needed. Builds the station, renders synthetic frames of
# all 14 poses (the embedded renderer), classifies them and prints accuracy and the confusion
# matrix.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
cargo build --release -p hrc-station
out=target/demo-samples
rm -rf "$out"
./target/release/hrc-station samples --out "$out" --per-pose "${PER_POSE:-10}" --difficulty "${DIFFICULTY:-typical}"
./target/release/hrc-station classify --labels "$out/labels.csv" "$out/images" > "$out/readings.txt"
echo "per-image readings: $out/readings.txt"
