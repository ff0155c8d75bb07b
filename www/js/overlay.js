// Draws the recogniser's view over the frame: skin mask, hand contour, palm and separation
// circles, wrist line, finger segments (thumb highlighted), and the numbers.

export const COLORS = {
  mask: [255, 0, 200], contour: '#ffd400', palm: '#00e5ff', circle: 'rgba(0,229,255,0.55)',
  wrist: '#ff6d00', finger: '#76ff03', thumb: '#ff1744', box: 'rgba(255,255,255,0.5)',
};

let maskCanvas = null;

function drawMask(ctx, mask, mw, mh, scale) {
  if (!mask || !mw || !mh || mask.length < mw * mh) return;
  if (!maskCanvas || maskCanvas.width !== mw || maskCanvas.height !== mh) {
    maskCanvas = document.createElement('canvas');
    maskCanvas.width = mw; maskCanvas.height = mh;
  }
  const mctx = maskCanvas.getContext('2d');
  const img = mctx.createImageData(mw, mh);
  const [r, g, b] = COLORS.mask;
  for (let i = 0; i < mw * mh; i++) {
    if (mask[i]) { const o = i * 4; img.data[o] = r; img.data[o + 1] = g; img.data[o + 2] = b; img.data[o + 3] = 110; }
  }
  mctx.putImageData(img, 0, 0);
  ctx.save();
  ctx.imageSmoothingEnabled = false;
  ctx.drawImage(maskCanvas, 0, 0, mw * scale, mh * scale);
  ctx.restore();
}

/** Draws `obs` on `ctx` (frame pixel coordinates) according to `opts`. */
export function drawOverlay(ctx, obs, opts, maskInfo, stats) {
  if (!opts.all || !obs) return;
  if (opts.mask && maskInfo) drawMask(ctx, maskInfo.mask, maskInfo.width, maskInfo.height, maskInfo.scale);
  const h = obs.hand;
  const lw = Math.max(2, obs.width / 320);
  ctx.lineWidth = lw;
  if (h) {
    if (opts.contour && h.contour.length > 2) {
      ctx.strokeStyle = COLORS.contour;
      ctx.beginPath();
      h.contour.forEach(([x, y], i) => (i ? ctx.lineTo(x, y) : ctx.moveTo(x, y)));
      ctx.closePath();
      ctx.stroke();
    }
    if (opts.palm) {
      const [cx, cy] = h.palm_centre;
      ctx.strokeStyle = COLORS.palm;
      ctx.beginPath(); ctx.arc(cx, cy, h.palm_radius, 0, 2 * Math.PI); ctx.stroke();
      ctx.setLineDash([6, 4]); ctx.strokeStyle = COLORS.circle;
      ctx.beginPath(); ctx.arc(cx, cy, h.circle_radius, 0, 2 * Math.PI); ctx.stroke();
      ctx.setLineDash([]);
      ctx.fillStyle = COLORS.palm;
      ctx.beginPath(); ctx.arc(cx, cy, lw * 1.5, 0, 2 * Math.PI); ctx.fill();
    }
    if (opts.wrist) {
      const [[x0, y0], [x1, y1]] = h.wrist;
      ctx.strokeStyle = COLORS.wrist; ctx.lineWidth = lw * 1.5;
      ctx.beginPath(); ctx.moveTo(x0, y0); ctx.lineTo(x1, y1); ctx.stroke();
      ctx.lineWidth = lw;
    }
    if (opts.fingers) {
      ctx.font = `bold ${Math.round(12 * lw / 2 + 6)}px system-ui, sans-serif`;
      h.segments.forEach((s) => {
        ctx.strokeStyle = s.thumb ? COLORS.thumb : COLORS.finger;
        ctx.lineWidth = s.thumb ? lw * 2.5 : lw * 1.5;
        ctx.beginPath(); ctx.moveTo(s.base[0], s.base[1]); ctx.lineTo(s.tip[0], s.tip[1]); ctx.stroke();
        ctx.fillStyle = ctx.strokeStyle;
        ctx.beginPath(); ctx.arc(s.tip[0], s.tip[1], lw * 2, 0, 2 * Math.PI); ctx.fill();
        if (s.thumb) ctx.fillText('T', s.tip[0] + 6, s.tip[1] - 6);
      });
      ctx.lineWidth = lw;
    }
  }
  if (opts.stats) {
    const lines = [];
    lines.push(`pose ${obs.pose ?? '–'}  conf ${obs.confidence.toFixed(2)}`);
    if (h) {
      const th = obs.threshold_deg != null ? ` vs ${Math.round(obs.threshold_deg)}°` : '';
      lines.push(`${h.segments.length} seg${h.thumb ? ' +thumb' : ''}  θmax ${Math.round(h.theta_max_deg)}°${th}`);
    } else if (obs.no_pose) {
      lines.push(obs.no_pose);
    }
    if (stats) lines.push(`${stats.ms.toFixed(1)} ms/frame  ${stats.fps.toFixed(1)} fps`);
    const fs = Math.max(12, Math.round(obs.width / 40));
    ctx.font = `${fs}px ui-monospace, monospace`;
    const w = Math.max(...lines.map((l) => ctx.measureText(l).width)) + 12;
    ctx.fillStyle = 'rgba(0,0,0,0.6)';
    ctx.fillRect(4, 4, w, lines.length * (fs + 4) + 8);
    ctx.fillStyle = '#fff';
    lines.forEach((l, i) => ctx.fillText(l, 10, 4 + (i + 1) * (fs + 4)));
  }
}

/** The calibration box: the middle of the frame. */
export function calibrationBox(w, h) {
  const bw = Math.round(w * 0.22), bh = Math.round(h * 0.3);
  const x0 = Math.round((w - bw) / 2), y0 = Math.round((h - bh) / 2);
  return [x0, y0, x0 + bw - 1, y0 + bh - 1];
}

export function drawBox(ctx, [x0, y0, x1, y1], text) {
  ctx.save();
  ctx.strokeStyle = '#fff'; ctx.lineWidth = 3; ctx.setLineDash([8, 6]);
  ctx.strokeRect(x0, y0, x1 - x0 + 1, y1 - y0 + 1);
  ctx.setLineDash([]);
  ctx.fillStyle = 'rgba(0,0,0,0.6)'; ctx.font = '16px system-ui, sans-serif';
  const tw = ctx.measureText(text).width;
  ctx.fillRect(x0, y1 + 6, tw + 12, 24);
  ctx.fillStyle = '#fff'; ctx.fillText(text, x0 + 6, y1 + 24);
  ctx.restore();
}
