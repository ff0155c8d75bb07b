// The empty-scene picture's arithmetic, kept apart from the page so Node can test it
// (tests/js/bindgen_smoke.mjs): the mean of a few RGBA frames (less sensor noise than one)
// and how much of the scene moved between two of them.

/**
 * |ΔR|+|ΔG|+|ΔB| that counts as a change: `background.min_difference` of the recogniser's
 * active configuration (`WasmRecognizer.config_json()`), so the page's stillness check counts
 * a change exactly as the recogniser does. Throws if the config does not hold it.
 */
export function minDifference(rec) {
  const d = JSON.parse(rec.config_json()).background?.min_difference;
  if (!Number.isInteger(d) || d < 1) throw new Error(`the recogniser's background.min_difference is ${d}`);
  return d;
}

/**
 * The fraction of pixels of two same-size RGBA frames that differ by `minDiff` or more
 * (from minDifference; required: without it every comparison would silently be false).
 */
export function movedFraction(a, b, minDiff) {
  if (!Number.isInteger(minDiff) || minDiff < 1) throw new TypeError(`movedFraction needs a change threshold, got ${minDiff}`);
  const n = Math.min(a.length, b.length) >> 2;
  if (!n) return 0;
  let moved = 0;
  for (let i = 0; i < n * 4; i += 4) {
    if (Math.abs(a[i] - b[i]) + Math.abs(a[i + 1] - b[i + 1]) + Math.abs(a[i + 2] - b[i + 2]) >= minDiff) moved += 1;
  }
  return moved / n;
}

/** The rounded per-byte mean of same-size RGBA frames (at most 257 of them), a Uint8Array. */
export function meanFrame(frames) {
  const len = frames[0].length;
  const sum = new Uint16Array(len);
  for (const f of frames) for (let i = 0; i < len; i++) sum[i] += f[i];
  const mean = new Uint8Array(len);
  const k = frames.length;
  for (let i = 0; i < len; i++) mean[i] = Math.round(sum[i] / k);
  return mean;
}
