#!/usr/bin/env bash
# Side by side in one run: one forward pass of the hand-landmark nets (lite and full) with
# hrc-core's engine (`hrc-station nn-bench`, release build) and with the reference runtime
# (ai-edge-litert with XNNPACK on one thread, scripts/nn_bench.py) on the same fixed input.
# The two alternate in ROUNDS rounds of RUNS runs each, so a busy machine slows both alike;
# the table gives, per runtime, the fastest run of all rounds and the median over rounds of
# each round's fastest run, and the ratios of both (a shared machine's slow spells hit the
# medians; the fastest runs are the least disturbed).
# Usage: scripts/nn-bench.sh [ROUNDS] [RUNS]   (defaults 5, 20)
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/cache-env.sh
rounds="${1:-5}"
runs="${2:-20}"
bash scripts/fetch-model.sh >/dev/null
python3 -c 'import ai_edge_litert' 2>/dev/null || {
    echo "nn-bench: the reference runtime is missing: run scripts/setup.sh (pip install ai-edge-litert)" >&2
    exit 1
}
cargo build --release -q -p hrc-station
bin="$CARGO_TARGET_DIR/release/hrc-station"
out="$(mktemp)"
trap 'rm -f "$out"' EXIT
for _ in $(seq "$rounds"); do
    for m in lite full; do
        "$bin" nn-bench --json --runs "$runs" --model "models/hand_landmark_$m.hrcnn" \
            | sed "s/^/$m hrc /" >>"$out"
        python3 scripts/nn_bench.py --runs "$runs" "models/hand_landmark_$m.tflite" 2>/dev/null \
            | sed "s/^/$m litert /" >>"$out"
    done
done
python3 - "$out" <<'PY'
import json, statistics, sys
rows = {}
for line in open(sys.argv[1]):
    model, runtime, obj = line.split(" ", 2)
    rows.setdefault((model, runtime), []).append(json.loads(obj))
print(f"{'model':<6} {'':>13}{'fastest run':^26}{'':>4}{'median of rounds':^26}")
print(f"{'':<6} {'hrc-core ms':>13} {'litert ms':>10} {'ratio':>6}  "
      f"{'hrc-core ms':>12} {'litert ms':>10} {'ratio':>6}   kernels")
for model in ("lite", "full"):
    ours = [r["ms_min"] for r in rows[(model, "hrc")]]
    ref = [r["ms_min"] for r in rows[(model, "litert")]]
    ratios = [a / b for a, b in zip(ours, ref)]
    print(f"{model:<6} {min(ours):>13.2f} {min(ref):>10.2f} {min(ours) / min(ref):>6.2f}  "
          f"{statistics.median(ours):>12.2f} {statistics.median(ref):>10.2f} "
          f"{statistics.median(ratios):>6.2f}   {rows[(model, 'hrc')][0]['kernels']}")
PY
