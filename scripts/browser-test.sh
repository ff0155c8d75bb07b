#!/usr/bin/env bash
# Browser test of the training page: Debian's Chromium with a fake camera playing a synthetic
# rank + material video must complete the station drill with that result, and without a
# camera the page must fall back to the synthetic frames with no error.
# Writes target/browser/{drill.y4m,drill.png,nocamera.png,serve.log}. Bounded to about 3 min.
#   RANK=RB MATERIAL=3 SEED=1 DIFFICULTY=clean scripts/browser-test.sh
set -euo pipefail
cd "$(dirname "$0")/.."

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
    (cd tests/browser && npm ci --no-audit --no-fund)
fi

if [ ! -f www/pkg/hrc_wasm_bg.wasm ] || [ ! -f www/pkg/hrc_wasm.js ]; then
    if [ ! -x scripts/build-wasm.sh ]; then
        echo "browser-test: www/pkg is missing and scripts/build-wasm.sh is not here to build it" >&2
        exit 1
    fi
    echo "browser-test: building www/pkg"
    scripts/build-wasm.sh
fi

nice -n 19 cargo build -q -p hrc-station
bin="${CARGO_TARGET_DIR:-target}/debug/hrc-station"

# The drill video: no hand, the rank, no hand, the material, no hand (Chromium loops it).
# --check runs the native recogniser on each pose frame after the 4:2:0 round trip.
if ! "$bin" video --out "$out/drill.y4m" --poses "$RANK,$MATERIAL" --difficulty "$DIFFICULTY" \
        --seconds-per-pose 2.5 --gap-seconds 0.8 --fps 15 --seed "$SEED" --check; then
    echo "browser-test: the native recogniser misreads this video (see 'check:' above); the" \
        "drill could not be expected to give $RANK-$MATERIAL: pick other poses or SEED" >&2
    exit 1
fi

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

if ! timeout 170 node tests/browser/drill.mjs --url "$url" --y4m "$PWD/$out/drill.y4m" \
        --expect "$RANK-$MATERIAL" --out "$out"; then
    echo "browser-test: FAILED (screenshots in $out/)" >&2
    exit 1
fi
echo "browser-test: passed; screenshot $out/drill.png"
