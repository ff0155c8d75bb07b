#!/usr/bin/env bash
# Fetches MediaPipe's hand landmark models (npm package @mediapipe/hands, Apache-2.0), checks
# their sha256 and converts each with scripts/convert_model.py into models/hand_landmark_<v>.hrcnn
# plus models/hand_landmark_<v>.golden.json (reference-runtime outputs for core/tests/nn_golden.rs),
# for v = lite and full. The recogniser uses `full` by default (more accurate: docs in
# ARCHITECTURE.md); `lite` is the faster one. models/ is generated, never committed.
# Idempotent: a second run only checks the stamps. The files are made in the per-user cache
# (scripts/cache-env.sh) and copied into models/, so a fresh clone on this machine fetches
# and converts nothing.
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/cache-env.sh

PKG="@mediapipe/hands@0.4.1675469240"
declare -A SHA256=(
    [lite]="d7fde8ac11f8ce03f8663775bfc323f4fc9f2a38062b4f4efa142874ef5b2a48"
    [full]="8c026882c9ec059ce0f8e75266bee5a9a23c341a40e0000df755374d3d1b9b68"
)
# The third golden case: a real hand photo of ../shared/data (optional; see core/tests/nn_golden.rs).
CROP="${HRC_DATA:-../shared/data}/asl-digits/images/5_IMG_1123.JPG"

cache="$HRC_CACHE/models"
mkdir -p models "$cache"
sha() { sha256sum "$1" | cut -d' ' -f1; }
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT

for v in lite full; do
    tflite=$cache/hand_landmark_$v.tflite
    hrcnn=$cache/hand_landmark_$v.hrcnn
    golden=$cache/hand_landmark_$v.golden.json
    stamp=$cache/.stamp-$v
    if [ ! -f "$tflite" ] || [ "$(sha "$tflite")" != "${SHA256[$v]}" ]; then
        if [ ! -f "$tmp/package/hands.js" ]; then
            echo "fetch-model: npm pack $PKG"
            (cd "$tmp" && npm pack --silent "$PKG" >/dev/null && tar -xzf ./*.tgz)
        fi
        got="$(sha "$tmp/package/hand_landmark_$v.tflite")"
        if [ "$got" != "${SHA256[$v]}" ]; then
            echo "fetch-model: $v: sha256 mismatch: got $got, expected ${SHA256[$v]}" >&2
            exit 1
        fi
        cp "$tmp/package/hand_landmark_$v.tflite" "$tflite"
    fi
    crop_args=()
    [ -f "$CROP" ] && crop_args=(--crop "$CROP")
    want="${SHA256[$v]} $(sha scripts/convert_model.py) ${crop_args[*]:-nocrop}"
    if [ ! -f "$hrcnn" ] || [ ! -f "$golden" ] || [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$want" ]; then
        rm -f "$hrcnn.new" "$golden.new"
        python3 scripts/convert_model.py "$tflite" "$hrcnn.new" "$golden.new" "${crop_args[@]}" 2>&1 \
            | grep -v 'XNNPACK delegate' || true
        [ -f "$hrcnn.new" ] && [ -f "$golden.new" ] || { echo "fetch-model: $v: conversion failed" >&2; exit 1; }
        mv "$hrcnn.new" "$hrcnn"
        mv "$golden.new" "$golden"
        echo "$want" > "$stamp"
        echo "fetch-model: wrote $hrcnn and $golden"
    fi
    for f in "$tflite" "$hrcnn" "$golden"; do
        cmp -s "$f" "models/$(basename "$f")" || cp "$f" "models/$(basename "$f")"
    done
done
