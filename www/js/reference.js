// The empty-scene picture's arithmetic, kept apart from the page so Node can test it
// (tests/js/bindgen_smoke.mjs): the mean of a few RGBA frames (less sensor noise than one)
// and how much of the scene moved between two of them.

/**
 * How the recogniser counts a change against its reference: `background.min_difference` and
 * `background.smoothed` of its active configuration (`WasmRecognizer.config_json()`), so the
 * page's stillness check counts a change as the recogniser does. Throws if the config does
 * not hold them.
 */
export function changeRule(rec) {
  const b = JSON.parse(rec.config_json()).background;
  const d = b?.min_difference;
  if (!Number.isInteger(d) || d < 1) throw new Error(`the recogniser's background.min_difference is ${d}`);
  if (typeof b.smoothed !== 'boolean') throw new Error(`the recogniser's background.smoothed is ${b.smoothed}`);
  return { minDifference: d, smoothed: b.smoothed };
}

/**
 * The fraction of pixels of two w × h RGBA frames that changed by `rule` (from changeRule;
 * required: without it every comparison would silently be false): |ΔR|+|ΔG|+|ΔB| of the pixel
 * at least `minDifference`, or with `smoothed` the signed differences summed over its 3×3
 * window (the frame's edge pixels repeated) at least 9 × `minDifference`, as the core does.
 */
export function movedFraction(a, b, w, h, rule) {
  const minDiff = rule?.minDifference;
  if (!Number.isInteger(minDiff) || minDiff < 1) throw new TypeError(`movedFraction needs a change rule, got ${JSON.stringify(rule)}`);
  if (!Number.isInteger(w) || !Number.isInteger(h) || w < 0 || h < 0) throw new TypeError(`movedFraction needs the frame size, got ${w} × ${h}`);
  const n = Math.min(w * h, a.length >> 2, b.length >> 2);
  if (!n || n < w * h) return n ? movedPlain(a, b, n, minDiff) : 0;
  if (!rule.smoothed) return movedPlain(a, b, n, minDiff);
  // Each channel's difference summed along its row's 3-pixel window, then down 3 rows.
  const rows = new Int16Array(n * 3);
  const diff = (i, k) => b[i * 4 + k] - a[i * 4 + k];
  for (let y = 0; y < h; y++) {
    for (let x = 0; x < w; x++) {
      const [l, r] = [y * w + Math.max(x - 1, 0), y * w + Math.min(x + 1, w - 1)];
      for (let k = 0; k < 3; k++) rows[(y * w + x) * 3 + k] = diff(l, k) + diff(y * w + x, k) + diff(r, k);
    }
  }
  let moved = 0;
  for (let y = 0; y < h; y++) {
    const [up, down] = [Math.max(y - 1, 0) * w, Math.min(y + 1, h - 1) * w];
    for (let x = 0; x < w; x++) {
      let sum = 0;
      for (let k = 0; k < 3; k++) sum += Math.abs(rows[(up + x) * 3 + k] + rows[(y * w + x) * 3 + k] + rows[(down + x) * 3 + k]);
      if (sum >= 9 * minDiff) moved += 1;
    }
  }
  return moved / n;
}

function movedPlain(a, b, n, minDiff) {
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
