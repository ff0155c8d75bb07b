#!/usr/bin/env bash
# Fetches MediaPipe's hand landmark model (npm package @mediapipe/hands, Apache-2.0), checks its
# sha256 and converts it with scripts/convert_model.py into models/hand_landmark_lite.hrcnn plus
# models/hand_landmark_lite.golden.json (reference-runtime outputs for core/tests/nn_golden.rs).
# models/ is generated, never committed. Idempotent: a second run only checks the stamp.
set -euo pipefail
cd "$(dirname "$0")/.."

PKG="@mediapipe/hands@0.4.1675469240"
TFLITE_SHA256="d7fde8ac11f8ce03f8663775bfc323f4fc9f2a38062b4f4efa142874ef5b2a48"
# The third golden case: a real hand photo of ../shared/data (optional; see tests/tests/parity.rs).
CROP="${HRC_DATA:-../shared/data}/asl-digits/images/5_IMG_1123.JPG"

mkdir -p models
tflite=models/hand_landmark_lite.tflite
hrcnn=models/hand_landmark_lite.hrcnn
golden=models/hand_landmark_lite.golden.json
stamp=models/.stamp

sha() { sha256sum "$1" | cut -d' ' -f1; }

if [ ! -f "$tflite" ] || [ "$(sha "$tflite")" != "$TFLITE_SHA256" ]; then
    tmp="$(mktemp -d)"
    trap 'rm -rf "$tmp"' EXIT
    echo "fetch-model: npm pack $PKG"
    (cd "$tmp" && npm pack --silent "$PKG" >/dev/null && tar -xzf ./*.tgz package/hand_landmark_lite.tflite)
    got="$(sha "$tmp/package/hand_landmark_lite.tflite")"
    if [ "$got" != "$TFLITE_SHA256" ]; then
        echo "fetch-model: sha256 mismatch: got $got, expected $TFLITE_SHA256" >&2
        exit 1
    fi
    cp "$tmp/package/hand_landmark_lite.tflite" "$tflite"
fi

crop_args=()
[ -f "$CROP" ] && crop_args=(--crop "$CROP")
want="$TFLITE_SHA256 $(sha scripts/convert_model.py) ${crop_args[*]:-nocrop}"
if [ -f "$hrcnn" ] && [ -f "$golden" ] && [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$want" ]; then
    exit 0
fi
rm -f "$hrcnn.new" "$golden.new"
python3 scripts/convert_model.py "$tflite" "$hrcnn.new" "$golden.new" "${crop_args[@]}" 2>&1 \
    | grep -v 'XNNPACK delegate' || true
[ -f "$hrcnn.new" ] && [ -f "$golden.new" ] || { echo "fetch-model: conversion failed" >&2; exit 1; }
mv "$hrcnn.new" "$hrcnn"
mv "$golden.new" "$golden"
echo "$want" > "$stamp"
echo "fetch-model: wrote $hrcnn and $golden"
