#!/usr/bin/env bash
# The README's main command: the whole inspection cycle with no hardware. Simulated servos
# (the same driver code as the real U2D2 bus) and a synthetic operator whose frames go through
# the real recogniser, two-pose protocol and planner; each result is written to a fresh
# inspection log. Set CYCLES and SEED to change the run.
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/cache-env.sh
bash scripts/setup.sh
cargo build --release -p hrc-station
mkdir -p target/demo
log=target/demo/inspection.jsonl
rm -f "$log"
"$CARGO_TARGET_DIR/release/hrc-station" sim --cycles "${CYCLES:-20}" --seed "${SEED:-1}" --log "$log"
