#!/usr/bin/env bash
# Installs what building and testing hrc-inspect needs on a fresh Debian machine with Rust
# (rustup), Python 3 and Node. Idempotent: a second run installs nothing.
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/cache-env.sh

need_apt=()
for pkg in pkg-config libudev-dev libclang-dev clang; do
    dpkg -s "$pkg" >/dev/null 2>&1 || need_apt+=("$pkg")
done
if [ "${#need_apt[@]}" -gt 0 ]; then
    echo "setup: installing Debian packages: ${need_apt[*]}"
    SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO="sudo"
    $SUDO apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${need_apt[@]}" >/dev/null
fi

if ! rustup target list --installed | grep -q '^wasm32-unknown-unknown$'; then
    echo "setup: adding the wasm32-unknown-unknown Rust target"
    rustup target add wasm32-unknown-unknown
fi

# The official ROBOTIS SDK drives our simulated bus in the interoperability tests.
if ! python3 -c 'import dynamixel_sdk' 2>/dev/null; then
    echo "setup: installing dynamixel-sdk (Python)"
    python3 -m pip install -q dynamixel-sdk 2>&1 | grep -v -i 'warning' || true
fi

# The hand-landmark model (core::nn) is converted from the tflite with the reference runtime
# beside it, which also writes the golden outputs the nn tests compare against. Pillow
# crops the golden file's real hand photo and gives the browser test its real-photo camera.
if ! python3 -c 'import ai_edge_litert, tflite, PIL' 2>/dev/null; then
    echo "setup: installing ai-edge-litert, tflite and Pillow (Python)"
    python3 -m pip install -q ai-edge-litert tflite pillow 2>&1 | grep -v -i 'warning' || true
fi
# The fuzz runs of scripts/fuzz.sh need a nightly toolchain and cargo-fuzz; where the machine
# has no nightly (and cannot fetch one), fuzz.sh prints a notice and the run goes on.
if cargo +nightly --version >/dev/null 2>&1 && ! cargo fuzz --version >/dev/null 2>&1; then
    echo "setup: installing cargo-fuzz (once per machine; takes a few minutes)"
    nice -n 10 cargo install -q --locked cargo-fuzz \
        || echo "setup: NOTICE: cargo install cargo-fuzz failed; the fuzz targets will not run"
fi

# Offline machines still build and test: the nn tests then skip with a notice.
bash scripts/fetch-model.sh || echo "setup: NOTICE: fetch-model.sh failed; the nn tests will skip"
