#!/usr/bin/env bash
# Browser test of the training page: Debian's Chromium with a fake camera playing a synthetic
# rank + material video must complete the station drill with that result, and without a
# camera the page must fall back to the synthetic frames with no error; a picture of the
# empty scene taken while a second video shows the empty room must then be in use.
# Then the Assembly view must understand the first 150 frames of demonstration 3 played as
# the fake camera (probabilities summing to 1, a class), bounded to about 90 s.
# Writes target/browser/{drill,reference,assembly}.y4m, {drill,nocamera,reference,assembly}.png
# and serve.log. Bounded to about 5 min. ONLY=assembly runs the Assembly view's part alone.
#   RANK=RB MATERIAL=3 SEED=1 DIFFICULTY=clean scripts/browser-test.sh
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/cache-env.sh

RANK="${RANK:-RB}"
MATERIAL="${MATERIAL:-3}"
SEED="${SEED:-1}"
DIFFICULTY="${DIFFICULTY:-clean}"
out=target/browser
mkdir -p "$out"

if [ ! -x /usr/bin/chromium ]; then
    echo "browser-test: installing Debian's chromium"
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium
fi

if [ ! -f tests/browser/node_modules/playwright-core/package.json ]; then
    echo "browser-test: npm install (playwright-core, pinned)"
    (cd tests/browser && npm ci --prefer-offline --no-audit --no-fund)
fi

if [ ! -f www/pkg/hrc_wasm_bg.wasm ] || [ ! -f www/pkg/hrc_wasm.js ] || [ ! -f www/pkg/models.json ]; then
    if [ ! -x scripts/build-wasm.sh ]; then
        echo "browser-test: www/pkg is missing and scripts/build-wasm.sh is not here to build it" >&2
        exit 1
    fi
    echo "browser-test: building www/pkg"
    scripts/build-wasm.sh
fi

nice -n 19 cargo build -q -p hrc-station
bin="$CARGO_TARGET_DIR/debug/hrc-station"
ONLY="${ONLY:-}"

# The Assembly view's video: the first 150 frames of demonstration 3 (trimmed from the demo
# cache when scripts/demos.sh put it there, else only those frames rendered).
demo="$HRC_CACHE/demos/s3"
if [ ! -f "$demo/video.y4m" ]; then
    demo="$out/demo3-150"
    [ -f "$demo/video.y4m" ] ||
        "$bin" assembly render --demo --seed 3 --frames 150 --out "$demo"
fi
python3 - "$demo/video.y4m" "$out/assembly.y4m" 150 <<'PY'
import sys
src, dst, keep = sys.argv[1], sys.argv[2], int(sys.argv[3])
with open(src, "rb") as f:
    header = f.readline()
    tags = dict((t[:1], t[1:]) for t in header.split()[1:])
    w, h = int(tags[b"W"]), int(tags[b"H"])
    size = w * h * 3 // 2 if tags.get(b"C", b"420").startswith(b"420") else w * h * 3
    with open(dst, "wb") as o:
        o.write(header)
        for _ in range(keep):
            line = f.readline()
            if not line.startswith(b"FRAME"):
                break
            o.write(line + f.read(size))
PY

if [ "$ONLY" != assembly ]; then
# The drill video: no hand, the rank, no hand, the material, no hand (Chromium loops it).
# --check runs the native recogniser on each pose frame after the 4:2:0 round trip.
if ! "$bin" video --out "$out/drill.y4m" --poses "$RANK,$MATERIAL" --difficulty "$DIFFICULTY" \
        --seconds-per-pose 2.5 --gap-seconds 0.8 --fps 15 --seed "$SEED" --check; then
    echo "browser-test: the native recogniser misreads this video (see 'check:' above); the" \
        "drill could not be expected to give $RANK-$MATERIAL: pick other poses or SEED" >&2
    exit 1
fi

# The empty-scene picture's video: the room empty for 4 s, the rank for 3 s, empty for 4 s:
# looped, 8 s of empty room in a row, in which the page's 3 s countdown must take it.
if ! "$bin" video --out "$out/reference.y4m" --poses "$RANK" --difficulty "$DIFFICULTY" \
        --seconds-per-pose 3 --gap-seconds 4 --fps 15 --seed "$SEED" --check; then
    echo "browser-test: the native recogniser misreads $RANK in the reference video" >&2
    exit 1
fi
fi

# The learned check is expected exactly when build-wasm.sh put a model into www/pkg.
model=no
[ -f www/pkg/hand_landmark_full.hrcnn ] && model=yes

# A real photo of 5 (the first ASL digit-5 image by name) as a y4m still for the fake
# camera; optional: skipped with a notice when the data set, or PIL, is not here.
photo_args=()
photo=$(ls ../shared/data/asl-digits/images/5_* 2>/dev/null | sort | head -n 1 || true)
if [ "$model" = no ]; then
    echo "browser-test: NOTICE: no landmark model in www/pkg (scripts/fetch-model.sh, then" \
        "scripts/build-wasm.sh); the learned check is expected to be unavailable"
elif [ -z "$photo" ]; then
    echo "browser-test: NOTICE: no ../shared/data/asl-digits/images/5_*; real-photo part skipped"
elif python3 - "$photo" "$out/photo.y4m" <<'PY'
import sys
from PIL import Image
# y4m 4:2:0 with BT.601 limited range (as hrc-station video writes), 15 fps, 2 s of one still.
img = Image.open(sys.argv[1]).convert("RGB")
w, h = img.size[0] & ~1, img.size[1] & ~1
img = img.crop((0, 0, w, h))
px = img.load()
Y = bytearray(w * h)
U = bytearray((w // 2) * (h // 2))
V = bytearray((w // 2) * (h // 2))
clamp = lambda v: max(0, min(255, v))
for y in range(h):
    for x in range(w):
        r, g, b = px[x, y]
        Y[y * w + x] = clamp(((66 * r + 129 * g + 25 * b + 128) >> 8) + 16)
for y in range(0, h, 2):
    for x in range(0, w, 2):
        q = [px[x + i, y + j] for j in (0, 1) for i in (0, 1)]
        r, g, b = (sum(c[k] for c in q) / 4 for k in range(3))
        U[(y // 2) * (w // 2) + x // 2] = clamp(int(((-38 * r - 74 * g + 112 * b + 128) / 256) + 128))
        V[(y // 2) * (w // 2) + x // 2] = clamp(int(((112 * r - 94 * g - 18 * b + 128) / 256) + 128))
with open(sys.argv[2], "wb") as f:
    f.write(b"YUV4MPEG2 W%d H%d F15:1 Ip A1:1 C420jpeg\n" % (w, h))
    for _ in range(30):
        f.write(b"FRAME\n" + Y + U + V)
PY
then
    echo "browser-test: real photo $photo as $out/photo.y4m, expecting 5 with the learned check"
    photo_args=(--photo-y4m "$PWD/$out/photo.y4m" --photo-expect 5)
else
    echo "browser-test: NOTICE: could not convert $photo to y4m (python3 with PIL); real-photo part skipped"
fi

# Created first: the background job opens it only when it gets to run.
: > "$out/serve.log"
"$bin" serve --port 0 --root www > "$out/serve.log" 2>&1 &
serve_pid=$!
trap 'kill "$serve_pid" 2>/dev/null || true' EXIT
url=""
for _ in $(seq 1 50); do
    url=$(sed -n 's/^serving .* at \(http:[^ ]*\)$/\1/p' "$out/serve.log")
    [ -n "$url" ] && break
    kill -0 "$serve_pid" 2>/dev/null || { cat "$out/serve.log" >&2; echo "browser-test: serve exited" >&2; exit 1; }
    sleep 0.1
done
if [ -z "$url" ]; then
    echo "browser-test: serve did not report its address" >&2
    exit 1
fi
echo "browser-test: page at $url, expecting drill result $RANK-$MATERIAL"

if [ "$ONLY" != assembly ] && ! timeout 300 node tests/browser/drill.mjs --url "$url" --y4m "$PWD/$out/drill.y4m" \
        --expect "$RANK-$MATERIAL" --model "$model" \
        --ref-y4m "$PWD/$out/reference.y4m" --ref-expect "$RANK" \
        "${photo_args[@]}" --out "$out"; then
    echo "browser-test: FAILED (screenshots in $out/)" >&2
    exit 1
fi
[ "$ONLY" = assembly ] || echo "browser-test: drill passed; screenshot $out/drill.png"
if ! timeout 120 node tests/browser/assembly.mjs --url "$url" --y4m "$PWD/$out/assembly.y4m" \
        --timeout-ms 75000 --out "$out"; then
    echo "browser-test: the Assembly view FAILED (screenshot $out/assembly.png)" >&2
    exit 1
fi
echo "browser-test: passed; screenshots $out/drill.png, $out/assembly.png"
