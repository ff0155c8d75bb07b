#!/usr/bin/env bash
# The landmark net's measured error on the real photos of ../shared/data (the figures behind
# hrc_core::assembly::hand::NET_NOISE_PALM): the spread of its landmarks, in palm lengths,
# across crops perturbed as tracking perturbs them. See native/examples/net_noise.rs.
# Arguments go to the example: --data DIR --model PATH --draws N (8) --seed S (1) --every K (1).
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/cache-env.sh
if [ ! -f models/hand_landmark_full.hrcnn ] && [ -z "${HRC_MODEL:-}" ] && [[ " $* " != *" --model "* ]]; then
    echo "measure-net-noise: NOTICE: models/hand_landmark_full.hrcnn is absent; run scripts/fetch-model.sh"
    exit 0
fi
exec cargo run --quiet --release -p hrc-station --example net_noise -- "$@"
