// A YUV4MPEG2 (4:2:0) reader for the no-camera fallback: the synthetic tour rendered by
// hrc_core::synth (served at synthetic/tour.y4m) is decoded here to RGBA frames.
// Colour: BT.601 limited range, the inverse of `hrc-station video`.

/** Parses a y4m file: {width, height, fps, frames: [Uint8Array I420]}. Throws on bad input. */
export function parseY4m(buf) {
  const bytes = new Uint8Array(buf);
  const nl = bytes.indexOf(10);
  if (nl < 0 || nl > 512) throw new Error('not a y4m file: no header line');
  const header = new TextDecoder().decode(bytes.subarray(0, nl));
  const tags = header.split(' ');
  if (tags[0] !== 'YUV4MPEG2') throw new Error('not a y4m file: ' + tags[0]);
  let width = 0, height = 0, fps = 15, cs = '420jpeg';
  for (const t of tags.slice(1)) {
    const v = t.slice(1);
    if (t[0] === 'W') width = parseInt(v, 10);
    else if (t[0] === 'H') height = parseInt(v, 10);
    else if (t[0] === 'F') { const [n, d] = v.split(':').map(Number); if (n > 0 && d > 0) fps = n / d; }
    else if (t[0] === 'C') cs = v;
  }
  if (!(width > 0 && height > 0) || width % 2 || height % 2) throw new Error(`bad y4m size ${width}×${height}`);
  if (!cs.startsWith('420')) throw new Error('only 4:2:0 y4m is supported, got C' + cs);
  const size = width * height * 3 / 2;
  const frames = [];
  let p = nl + 1;
  while (p < bytes.length) {
    const e = bytes.indexOf(10, p);
    if (e < 0 || bytes[p] !== 70 /* F */) throw new Error('bad y4m frame header at byte ' + p);
    p = e + 1;
    if (p + size > bytes.length) throw new Error('truncated y4m frame');
    frames.push(bytes.subarray(p, p + size));
    p += size;
  }
  if (!frames.length) throw new Error('y4m file has no frames');
  return { width, height, fps, frames };
}

const clamp = (v) => (v < 0 ? 0 : v > 255 ? 255 : v);

/** Converts one I420 frame to RGBA into `out` (Uint8ClampedArray of w*h*4). */
export function i420ToRgba(yuv, w, h, out) {
  const cw = w >> 1, ch = h >> 1;
  const uo = w * h, vo = uo + cw * ch;
  for (let y = 0; y < h; y++) {
    for (let x = 0; x < w; x++) {
      const yy = (yuv[y * w + x] - 16) * 1.164383;
      const ci = (y >> 1) * cw + (x >> 1);
      const u = yuv[uo + ci] - 128, v = yuv[vo + ci] - 128;
      const o = (y * w + x) * 4;
      out[o] = clamp(yy + 1.596027 * v + 0.5);
      out[o + 1] = clamp(yy - 0.391762 * u - 0.812968 * v + 0.5);
      out[o + 2] = clamp(yy + 2.017232 * u + 0.5);
      out[o + 3] = 255;
    }
  }
  return out;
}
