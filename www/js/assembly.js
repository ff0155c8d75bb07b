// The Assembly view: camera frames (or the synthetic fallback) → WasmAssembly → what the
// module says: the parts' boxes, the hand's landmarks, the three probabilities, the class
// and the segments. No classification here: the page only draws what the module returns.

const $ = (id) => document.getElementById(id);
const COLOURS = { screw: '#d9822b', insert: '#2b8cd9', other: '#888' };
const CLASSES = ['screw', 'insert', 'other'];
const HISTORY = 160;      // frames on the chart
const WIDTH = 640;        // frames are scaled to this width before they are pushed

// truth: frame of the take → its true class, known only for the synthetic demonstration.
const st = { asm: null, running: false, source: null, demo: null, truth: new Map(), pendingTruth: null, takeFrame: 0, history: [], frames: 0, results: 0 };

function status(msg) { $('asm-status').textContent = msg; }

async function module() {
  const m = await import('../pkg/hrc_wasm.js');
  await m.default();
  return m;
}

async function create(m) {
  let model = null;
  try {
    const list = await fetch('pkg/models.json');
    const name = list.ok ? (await list.json()).landmark : null;
    if (name) {
      const r = await fetch(`pkg/${name}`);
      if (r.ok) model = new Uint8Array(await r.arrayBuffer());
    }
  } catch { model = null; }
  const asm = new m.WasmAssembly('', model ? 'both' : 'parts', '');
  if (model) asm.load_landmark_model(model);
  return { asm, features: model ? 'both' : 'parts' };
}

// The camera, or without one a synthetic demonstration the module renders frame by frame
// (seed 3, the one the browser test plays as its fake camera).
async function startSource(m) {
  try {
    const stream = await navigator.mediaDevices.getUserMedia({ video: { width: { ideal: 640 }, height: { ideal: 480 } }, audio: false });
    const v = $('asm-video');
    v.srcObject = stream;
    await v.play().catch(() => {});
    st.source = 'camera';
    return 'the camera';
  } catch {
    st.demo = { take: new m.WasmDemonstration(3), idx: 0 };
    st.source = 'demo';
    return 'a synthetic demonstration (no camera; rendered by the module)';
  }
}

function grab(ctx) {
  const c = ctx.canvas;
  if (st.source === 'camera') {
    const v = $('asm-video');
    if (v.readyState < 2 || !v.videoWidth) return null;
    const k = Math.min(1, WIDTH / v.videoWidth);
    const w = Math.round(v.videoWidth * k) & ~1, h = Math.round(v.videoHeight * k) & ~1;
    if (c.width !== w || c.height !== h) { c.width = w; c.height = h; }
    ctx.drawImage(v, 0, 0, w, h);
    return ctx.getImageData(0, 0, w, h);
  }
  const d = st.demo, w = d.take.width(), h = d.take.height();
  if (c.width !== w || c.height !== h) { c.width = w; c.height = h; }
  const img = new ImageData(new Uint8ClampedArray(d.take.render_rgba(d.idx)), w, h);
  st.pendingTruth = d.take.truth(d.idx);
  d.idx = (d.idx + 1) % d.take.frames();
  ctx.putImageData(img, 0, 0);
  return img;
}

function drawOverlay(ctx, out) {
  ctx.lineWidth = 2;
  ctx.font = '13px sans-serif';
  for (const p of out.parts) {
    if (!p.visible) continue;
    const [x0, y0, x1, y1] = p.box;
    ctx.strokeStyle = '#3c3';
    ctx.strokeRect(x0, y0, x1 - x0, y1 - y0);
    ctx.fillStyle = '#3c3';
    ctx.fillText(`${p.part} ${(Number(p.visibility) * 100).toFixed(0)} %`, x0 + 2, Math.max(12, y0 - 3));
  }
  if (out.landmarks) {
    ctx.fillStyle = '#f3c';
    for (const [x, y] of out.landmarks) { ctx.beginPath(); ctx.arc(Number(x), Number(y), 3, 0, 2 * Math.PI); ctx.fill(); }
  }
}

function drawChart() {
  const c = $('asm-chart'), ctx = c.getContext('2d');
  ctx.clearRect(0, 0, c.width, c.height);
  const n = st.history.length, dx = c.width / HISTORY;
  for (const k of CLASSES) {
    ctx.strokeStyle = COLOURS[k];
    ctx.lineWidth = 2;
    ctx.beginPath();
    st.history.forEach((r, i) => {
      const x = (HISTORY - n + i) * dx, y = c.height - 4 - r.p[k] * (c.height - 8);
      i ? ctx.lineTo(x, y) : ctx.moveTo(x, y);
    });
    ctx.stroke();
  }
}

function showResult(r) {
  st.results += 1;
  st.history.push(r);
  if (st.history.length > HISTORY) st.history.shift();
  const out = $('asm-class');
  out.textContent = r.class;
  out.dataset.frame = String(r.frame);
  const p = $('asm-p');
  const truth = st.truth.get(r.frame);
  st.truth.delete(r.frame);
  p.textContent = CLASSES.map((k) => `${k} ${r.p[k].toFixed(3)}`).join(' · ') + (truth ? ` (truth: ${truth})` : '');
  p.dataset.sum = String(CLASSES.reduce((a, k) => a + r.p[k], 0));
  drawChart();
}

function showSegments(list) {
  const ol = $('asm-segments');
  ol.textContent = '';
  for (const { segment: s } of list) {
    const li = document.createElement('li');
    li.textContent = `${s.class}: frames ${s.start}–${s.end}${s.parts.length ? ` (${s.parts.join(' + ')})` : ''}`;
    ol.append(li);
  }
}

function tick() {
  if (!st.running) return;
  const ctx = $('asm-view').getContext('2d', { willReadFrequently: true });
  const img = grab(ctx);
  if (img) {
    try {
      const out = JSON.parse(st.asm.push_frame(new Uint8Array(img.data.buffer), img.width, img.height));
      st.frames += 1;
      if (st.pendingTruth) st.truth.set(st.takeFrame, st.pendingTruth);
      st.pendingTruth = null;
      st.takeFrame += 1;
      drawOverlay(ctx, out);
      if (out.result) showResult(out.result);
      // The live take's segments; the finished take's stay shown until the new one has some.
      if (st.frames % 15 === 0) {
        const live = JSON.parse(st.asm.segments_json());
        if (live.length) showSegments(live);
      }
      document.body.dataset.asmFrames = String(st.frames);
      document.body.dataset.asmResults = String(st.results);
    } catch (e) {
      status(`The module refused a frame: ${e.message || e}`);
    }
  }
  setTimeout(tick, 0);
}

async function start() {
  $('asm-start').disabled = true;
  try {
    status('Loading the module and rendering the parts\u2019 templates…');
    const m = await module();
    const { asm, features } = await create(m);
    st.asm = asm;
    const from = await startSource(m);
    status(`Understanding ${from}, features ${features} (results ${JSON.parse(asm.info_json()).delay} frames behind).`);
    st.running = true;
    $('asm-finish').disabled = false;
    tick();
  } catch (e) {
    status(`The Assembly view could not start: ${e.message || e}`);
    $('asm-start').disabled = false;
  }
}

function finish() {
  if (!st.asm) return;
  const out = JSON.parse(st.asm.finish());
  for (const r of out.results) showResult(r);
  showSegments(out.segments);
  st.truth.clear();
  st.takeFrame = 0;
  status(`Take finished: ${out.segments.length} segment${out.segments.length === 1 ? '' : 's'}. A new take has begun.`);
}

$('asm-start').addEventListener('click', start);
$('asm-finish').addEventListener('click', finish);
