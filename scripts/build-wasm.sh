#!/usr/bin/env bash
# Builds the training page's module into www/pkg/ (hrc_wasm.js + hrc_wasm_bg.wasm):
# cargo for wasm32-unknown-unknown, then wasm-bindgen --target web with a CLI of exactly the
# version of the wasm-bindgen crate in Cargo.lock (the two must match, or the glue breaks).
# The parity tests (tests/tests/parity.rs) load www/pkg/hrc_wasm_bg.wasm when it is current.
# The module is built with wasm SIMD (simd128: the landmark net runs ~4x faster; every
# current browser and wasmtime run it), set for the wasm32 target only through --config so
# native builds keep their cache; tests/src/lib.rs builds with the very same flag.
# The converted landmark models (models/, from scripts/fetch-model.sh) are copied into
# www/pkg/ so the page fetches them from its own origin.
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/cache-env.sh

if ! rustc --print target-libdir --target wasm32-unknown-unknown >/dev/null 2>&1 \
    || [ ! -d "$(rustc --print target-libdir --target wasm32-unknown-unknown)" ]; then
    echo "build-wasm: adding the wasm32-unknown-unknown Rust target"
    rustup target add wasm32-unknown-unknown
fi

want=$(awk '$0 == "name = \"wasm-bindgen\"" { getline; gsub(/^version = "|"$/, ""); print; exit }' Cargo.lock)
if [ -z "$want" ]; then
    echo "build-wasm: no wasm-bindgen in Cargo.lock; run 'cargo generate-lockfile' first" >&2
    exit 1
fi
have=$(wasm-bindgen --version 2>/dev/null | awk '{ print $2 }' || true)
if [ "$have" != "$want" ]; then
    echo "build-wasm: installing wasm-bindgen-cli $want (found: ${have:-none}); this takes minutes"
    nice -n 19 cargo install wasm-bindgen-cli --version "$want"
fi

nice -n 19 cargo build -p hrc-wasm --release --target wasm32-unknown-unknown \
    --config 'target.wasm32-unknown-unknown.rustflags=["-C", "target-feature=+simd128"]'
wasm-bindgen --target web --out-dir www/pkg \
    "$CARGO_TARGET_DIR/wasm32-unknown-unknown/release/hrc_wasm.wasm"
ls -l www/pkg/hrc_wasm_bg.wasm www/pkg/hrc_wasm.js
# pkg/models.json tells the page which model it may fetch (so it never asks for a missing one).
copied=0
for m in hand_landmark_full hand_landmark_lite; do
    if [ -f "models/$m.hrcnn" ]; then
        cp "models/$m.hrcnn" www/pkg/
        copied=$((copied + 1))
        ls -l "www/pkg/$m.hrcnn"
    else
        rm -f "www/pkg/$m.hrcnn"
    fi
done
if [ -f www/pkg/hand_landmark_full.hrcnn ]; then
    echo '{"landmark": "hand_landmark_full.hrcnn"}' > www/pkg/models.json
else
    echo '{"landmark": null}' > www/pkg/models.json
fi
if [ "$copied" -eq 0 ]; then
    echo "build-wasm: no models/hand_landmark_*.hrcnn (run scripts/fetch-model.sh): the page" \
        "runs without its learned check"
fi
