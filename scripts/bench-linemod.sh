#!/usr/bin/env bash
# Side-by-side benchmark: our LINEMOD parts detector (`hrc-station parts detect`) against
# OpenCV's cv2.linemod on the same templates and frames, in one run: mean detection time per
# frame (one thread each, loading excluded), the ratio OpenCV / ours, how often both sides
# put the best match of a part at the same place, and each side's hit rate against the
# rendered truth. A benchmark, not a test: it exits 0 whether or not the ratio target is met.
#
#   BENCH_FRAMES (20)  BENCH_SEED (9001)  BENCH_THRESHOLD (80, percent, both sides)
#   BENCH_OPENCV_TS (4,8: OpenCV's T per pyramid level; ours uses 4,8)
#   BENCH_OPENCV_GRADIENT (10,63,55: ColorGradient weak,features,strong, OpenCV's defaults)
#   HRC_STATION: a prebuilt hrc-station binary to use instead of building one.
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/cache-env.sh

frames="${BENCH_FRAMES:-20}"
seed="${BENCH_SEED:-9001}"
threshold="${BENCH_THRESHOLD:-80}"
opencv_ts="${BENCH_OPENCV_TS:-4,8}"
opencv_gradient="${BENCH_OPENCV_GRADIENT:-10,63,55}"

# OpenCV's linemod lives in the contrib build; installed quietly when missing.
if ! python3 -c 'import cv2; cv2.linemod.getDefaultLINE' 2>/dev/null; then
    echo "bench-linemod: installing opencv-contrib-python-headless (Python)"
    python3 -m pip install -q opencv-contrib-python-headless 2>&1 | grep -v -i 'warning' || true
    if ! python3 -c 'import cv2; cv2.linemod.getDefaultLINE' 2>/dev/null; then
        echo "bench-linemod: NOTICE: could not install opencv-contrib-python-headless" \
            "(cv2.linemod is not importable); the comparison was not run"
        exit 0
    fi
fi

if [ -n "${HRC_STATION:-}" ]; then
    station="$HRC_STATION"
else
    cargo build --release -q -p hrc-station
    station="$CARGO_TARGET_DIR/release/hrc-station"
fi

work="$HRC_CACHE/bench-linemod"
rm -rf "$work"
mkdir -p "$work/templates"
echo "bench-linemod: rendering templates and $frames frames (seed $seed) into $work"
log="$work/render.log"
quietly() { "$@" >>"$log" 2>&1 || { cat "$log" >&2; exit 1; }; }
template_args=()
for part in gear shaft base; do
    quietly "$station" parts templates --part "$part" --out "$work/templates/$part"
    template_args+=(--templates "$work/templates/$part")
done
quietly "$station" assembly render --seed "$seed" --frames "$frames" --out "$work/frames"

echo "bench-linemod: running hrc-station parts detect"
# No --camera-calibration: the table pose is not part of what OpenCV does. Any frame size
# is accepted on our side, so the frames go in unpadded.
"$station" parts detect --json "${template_args[@]}" "$work/frames" >"$work/ours.jsonl"

echo "bench-linemod: running cv2.linemod (in a subprocess)"
python3 scripts/bench_linemod.py compare --work "$work" --ours "$work/ours.jsonl" \
    --seed "$seed" --threshold "$threshold" --ts "$opencv_ts" --gradient "$opencv_gradient"
