// The empty-scene picture's arithmetic, kept apart from the page so Node can test it
// (tests/js/bindgen_smoke.mjs): the mean of a few RGBA frames (less sensor noise than one)
// and how much of the scene moved between two of them.

// |ΔR|+|ΔG|+|ΔB| that counts as a change: the core's BackgroundConfig::min_difference.
export const MIN_DIFFERENCE = 20;

/** The fraction of pixels of two same-size RGBA frames that differ by MIN_DIFFERENCE or more. */
export function movedFraction(a, b) {
  const n = Math.min(a.length, b.length) >> 2;
  if (!n) return 0;
  let moved = 0;
  for (let i = 0; i < n * 4; i += 4) {
    if (Math.abs(a[i] - b[i]) + Math.abs(a[i + 1] - b[i + 1]) + Math.abs(a[i + 2] - b[i + 2]) >= MIN_DIFFERENCE) moved += 1;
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
