// The operator training page: camera (or synthetic frames) → wasm recogniser → overlay,
// practice, the station drill (the station's own two-pose protocol) and scores.
// The module does the deciding and the drawing: the recogniser draws its own overlay on the
// canvas, the practice session (hold-to-confirm, next target, scores) is the core's
// TrainingSession, and explanations use the recogniser's own decision table.
import { parseY4m, i420ToRgba } from './y4m.js';
import { changeRule, meanFrame, movedFraction } from './reference.js';
import { describe, why, fingerNames, listWords, useDecisionTable, referenceWords } from './explain.js';

const $ = (id) => document.getElementById(id);
const MAX_WIDTH = 640;    // frames are scaled down to this width before recognition
// localStorage keys; the values are the module's own versioned JSON.
const TRAINING_KEY = 'hrc-inspect.training';
const CALIB_KEY = 'hrc-inspect.calibration';
const LEARNED_KEY = 'hrc-inspect.learned';   // the operator's choice for a camera: 'on' / 'off'
// The learned check's model, copied into pkg/ by scripts/build-wasm.sh (same origin) when
// models/ has it; pkg/models.json names it (or null).
const MODELS_URL = 'pkg/models.json';
// The empty-scene picture: a countdown to step out of view, then the mean of a few frames
// (less sensor noise than one); refused when too much moved between its first and last frame.
const REF_COUNTDOWN_MS = 3000;
const REF_FRAMES = 5;
const REF_MOVED_MAX = 0.02;   // fraction of pixels that may change during the capture
const SYNTH_NOTE = 'The learned check is off for the built-in synthetic frames: the landmark net reads rendered hands poorly, and these frames are there to exercise the classical stage.';

const st = {
  wasm: null, rec: null, training: null, picks: 0, poses: [], byLabel: {},
  source: null, stream: null, synth: null, running: false, timer: 0,
  obs: null, stats: { ms: 0, fps: 0, last: 0 }, frames: 0,
  model: null,   // null while loading, then { ok: true } or { ok: false, why }
  practice: null, drill: null, calib: null,
  ref: null,       // an empty-scene picture being taken: { until, frames: [], w, h }
  refState: '',    // the reference state last put into words (the status is read out: only
  refHold: 0,      // changes are written; not before refHold, which keeps "picture taken")
  work: document.createElement('canvas'),
};

function store(key, value) {
  try {
    if (value == null) localStorage.removeItem(key); else localStorage.setItem(key, value);
  } catch { /* private mode: nothing is kept */ }
}
function stored(key) { try { return localStorage.getItem(key); } catch { return null; } }

function showError(msg) {
  const e = $('error');
  e.textContent = msg;
  e.hidden = !msg;
}

function setStatus(msg) { $('source-status').textContent = msg; }

// ---------------------------------------------------------------- wasm and pose cards

async function loadWasm() {
  try {
    const m = await import('../pkg/hrc_wasm.js');
    await m.default();
    st.wasm = m;
    st.rec = new m.WasmRecognizer();
    useDecisionTable(JSON.parse(st.rec.decision_json()));
    st.poses = JSON.parse(m.poses_json());
    for (const p of st.poses) st.byLabel[p.label] = p;
    return true;
  } catch (e) {
    showError(`The recogniser module could not be loaded (${e.message || e}). Build it with scripts/build-wasm.sh, then reload.`);
    return false;
  }
}

// ---------------------------------------------------------------- the learned check

// The landmark model is optional: without it (or when it fails to load) the page runs the
// classical stage alone and says how to get the model.
async function loadModel() {
  try {
    const list = await fetch(MODELS_URL);
    if (!list.ok) throw new Error(`${MODELS_URL}: HTTP ${list.status}`);
    const name = (await list.json()).landmark;
    if (!name) throw new Error('no model in pkg/');
    const r = await fetch(`pkg/${name}`);
    if (!r.ok) throw new Error(`pkg/${name}: HTTP ${r.status}`);
    st.rec.load_landmark_model(new Uint8Array(await r.arrayBuffer()));
    st.model = { ok: true, name };
  } catch (e) {
    st.model = { ok: false, why: e.message || String(e) };
  }
  $('learned').disabled = !st.model.ok;
  setLearned(false);
}

// Switches the learned check (the checkbox follows); `reason` is a note shown under it.
function setLearned(on, reason = '') {
  const ok = !!(st.model && st.model.ok);
  const box = $('learned');
  box.checked = ok && on;
  st.rec.set_learned_stage(ok && on);
  st.rec.reset_tracking();
  let text;
  if (!st.model) text = 'learned check: loading…';
  else if (!ok) text = `learned check: not available — run scripts/fetch-model.sh, then scripts/build-wasm.sh (${st.model.why})`;
  else text = `learned check: ${st.rec.uses_landmarks() ? 'on' : 'off'} (${st.model.name})`;
  $('learned-status').textContent = text;
  const note = $('learned-note');
  note.textContent = reason;
  note.hidden = !reason;
}

// Per source: on for a real camera (unless the operator turned it off there), off for the
// synthetic frames.
function learnedForSource() {
  if (st.source === 'synthetic') setLearned(false, SYNTH_NOTE);
  else setLearned(stored(LEARNED_KEY) !== 'off');
}

function fingerChips(mask) {
  return ['T', 'I', 'M', 'R', 'L'].map((f, i) =>
    `<span class="chip ${mask & (1 << i) ? 'on' : 'off'}" title="${['thumb', 'index', 'middle', 'ring', 'little'][i]} ${mask & (1 << i) ? 'extended' : 'folded'}">${f}</span>`).join('');
}

function buildCards() {
  const cards = $('cards');
  cards.innerHTML = '';
  const target = $('target');
  target.innerHTML = '';
  for (const p of st.poses) {
    const names = listWords(fingerNames(p.fingers));
    const el = document.createElement('article');
    el.className = `card ${p.kind === 'Rank' ? 'rank' : 'material'}`;
    el.dataset.pose = p.label;
    el.innerHTML = `
      <h3><span class="label">${p.label}</span> <small>${p.kind === 'Rank' ? 'rank ' + p.label.slice(1) : 'material ' + p.label}</small></h3>
      <div class="chips" aria-label="extended: ${names}">${fingerChips(p.fingers)}</div>
      <p class="how">${p.how}</p>
      <p class="twin"><strong>vs ${p.twin}:</strong> ${p.distinguish}</p>
      <p class="score" data-score="${p.label}"></p>
      <button type="button" class="practise" data-pose="${p.label}">Practise ${p.label}</button>`;
    cards.appendChild(el);
    const o = document.createElement('option');
    o.value = p.label; o.textContent = `${p.label} — ${p.how}`;
    target.appendChild(o);
  }
  cards.addEventListener('click', (ev) => {
    const b = ev.target.closest('button.practise');
    if (!b) return;
    $('target').value = b.dataset.pose;
    startPractice();
    $('practice').scrollIntoView({ behavior: 'smooth' });
  });
}

// ---------------------------------------------------------------- scores

// The practice scores are the core's TrainingSession; its saved JSON carries a version,
// and data it cannot read is reported and replaced by empty scores.
function loadTraining() {
  const saved = stored(TRAINING_KEY);
  if (saved) {
    try {
      st.training = st.wasm.WasmTraining.load(saved);
      $('scores-status').textContent = 'Scores restored from this browser.';
      return;
    } catch (e) {
      $('scores-status').textContent = `The saved scores could not be read (${e.message || e}); starting with empty scores.`;
    }
  }
  st.training = new st.wasm.WasmTraining();
}
function saveTraining() { store(TRAINING_KEY, st.training.save()); }
const secs = (ms) => (ms == null ? '–' : `${(ms / 1000).toFixed(1)} s`);
function renderScores() {
  const rows = JSON.parse(st.training.scores_json()).map((e) => {
    const rate = e.attempts ? `${Math.round(100 * e.correct / e.attempts)} %` : '–';
    const cell = document.querySelector(`[data-score="${e.pose}"]`);
    if (cell) {
      cell.textContent = e.attempts
        ? `Practice: ${e.correct}/${e.attempts} confirmed${e.best_ms != null ? `, best ${secs(e.best_ms)}` : ''}`
        : 'Not practised yet';
    }
    return `<tr><th scope="row">${e.pose}</th><td>${e.correct}</td><td>${e.attempts}</td><td>${rate}</td><td>${secs(e.best_ms)}</td><td>${secs(e.mean_ms)}</td></tr>`;
  });
  $('score-rows').innerHTML = rows.join('');
}

// ---------------------------------------------------------------- sources

function cameraMessage(e) {
  switch (e && e.name) {
    case 'NotAllowedError': case 'SecurityError':
      return 'Camera permission was denied. Allow the camera for this page in the browser\'s site settings, then press Start camera again.';
    case 'NotFoundError': case 'OverconstrainedError': case 'DevicesNotFoundError':
      return 'No camera found.';
    case 'NotReadableError': case 'TrackStartError': case 'AbortError':
      return 'The camera is busy or could not start (another program may be using it). Close that program and press Start camera again.';
    default:
      return `The camera could not start (${(e && (e.name || e.message)) || e}).`;
  }
}

async function listCameras() {
  if (!navigator.mediaDevices || !navigator.mediaDevices.enumerateDevices) return [];
  const devices = await navigator.mediaDevices.enumerateDevices();
  const cams = devices.filter((d) => d.kind === 'videoinput');
  const sel = $('device');
  const keep = sel.value;
  sel.innerHTML = '<option value="">default camera</option>' + cams.map((d, i) =>
    `<option value="${d.deviceId}">${d.label || 'camera ' + (i + 1)}</option>`).join('');
  if ([...sel.options].some((o) => o.value === keep)) sel.value = keep;
  return cams;
}

function stopSource() {
  // A picture of the empty scene belongs to one camera where it stood.
  if (st.rec && (st.rec.has_background() || st.ref)) clearReference('Empty scene: picture forgotten (the video source stopped or changed). Take a new one.');
  st.running = false;
  clearTimeout(st.timer);
  if (st.stream) st.stream.getTracks().forEach((t) => t.stop());
  st.stream = null; st.synth = null; st.source = null;
  $('video').srcObject = null;
  $('stop-source').disabled = true;
}

async function startCamera() {
  if (!navigator.mediaDevices || !navigator.mediaDevices.getUserMedia) {
    setStatus('This browser gives the page no camera access (serve it from localhost or https). Playing built-in synthetic frames instead.');
    return startSynthetic(true);
  }
  stopSource();
  setStatus('Starting the camera…');
  const id = $('device').value;
  const video = { width: { ideal: 640 }, height: { ideal: 480 } };
  if (id) video.deviceId = { exact: id };
  try {
    st.stream = await navigator.mediaDevices.getUserMedia({ video, audio: false });
  } catch (e) {
    const msg = cameraMessage(e);
    setStatus(`${msg} Playing built-in synthetic frames meanwhile.`);
    return startSynthetic(true);
  }
  const v = $('video');
  v.srcObject = st.stream;
  await v.play().catch(() => {});
  const track = st.stream.getVideoTracks()[0];
  st.source = 'camera';
  learnedForSource();
  setStatus(`Camera: ${track ? track.label || 'on' : 'on'}.`);
  track && track.addEventListener('ended', () => setStatus('The camera stopped (unplugged or taken by another program).'));
  listCameras().catch(() => {});
  run();
}

async function startSynthetic(fallback) {
  stopSource();
  try {
    const r = await fetch('synthetic/tour.y4m');
    if (!r.ok) throw new Error(`synthetic/tour.y4m: HTTP ${r.status}`);
    const y = parseY4m(await r.arrayBuffer());
    st.synth = { ...y, t0: performance.now(), idx: -1, rgba: new Uint8ClampedArray(y.width * y.height * 4) };
  } catch (e) {
    setStatus(`Synthetic frames unavailable (${e.message}). They are served by "hrc-station serve".`);
    return;
  }
  st.source = 'synthetic';
  learnedForSource();
  const prefix = fallback ? $('source-status').textContent.replace(/ Playing built-in synthetic frames.*$/, '') + ' ' : '';
  setStatus(`${prefix}Playing built-in synthetic frames (all 14 poses, rendered by the station's scene renderer).`.trim());
  run();
}

function run() {
  st.running = true;
  $('stop-source').disabled = false;
  clearTimeout(st.timer);
  tick();
}

// ---------------------------------------------------------------- the frame loop

function grabFrame() {
  const c = st.work;
  const ctx = c.getContext('2d', { willReadFrequently: true });
  if (st.source === 'camera') {
    const v = $('video');
    if (v.readyState < 2 || !v.videoWidth) return null;
    const k = Math.min(1, MAX_WIDTH / v.videoWidth);
    const w = Math.round(v.videoWidth * k) & ~1, h = Math.round(v.videoHeight * k) & ~1;
    if (c.width !== w || c.height !== h) { c.width = w; c.height = h; }
    ctx.drawImage(v, 0, 0, w, h);
    return ctx.getImageData(0, 0, w, h);
  }
  if (st.source === 'synthetic' && st.synth) {
    const s = st.synth;
    const idx = Math.floor((performance.now() - s.t0) / 1000 * s.fps) % s.frames.length;
    if (c.width !== s.width || c.height !== s.height) { c.width = s.width; c.height = s.height; s.idx = -1; }
    if (idx !== s.idx) {
      i420ToRgba(s.frames[idx], s.width, s.height, s.rgba);
      ctx.putImageData(new ImageData(s.rgba, s.width, s.height), 0, 0);
      s.idx = idx;
    }
    return ctx.getImageData(0, 0, s.width, s.height);
  }
  return null;
}

function overlayOpts() {
  const o = {};
  for (const k of ['mask', 'contour', 'palm', 'wrist', 'fingers', 'landmarks', 'stats']) o[k] = $('ov-' + k).checked;
  return JSON.stringify(o);
}

function tick() {
  if (!st.running) return;
  const t0 = performance.now();
  try {
    const frame = grabFrame();
    if (frame) processFrame(frame, t0);
  } catch (e) {
    showError(`Frame processing failed: ${e.message || e}`);
    st.running = false;
    return;
  }
  const spent = performance.now() - t0;
  st.timer = setTimeout(tick, Math.max(5, 33 - spent));
}

function processFrame(frame, t0) {
  const { width: w, height: h, data } = frame;
  if (st.calib && t0 >= st.calib.until) finishCalibration(data, w, h);
  if (st.ref && t0 >= st.ref.until) collectReference(data, w, h);
  const json = st.rec.process_rgba(data, w, h);
  const ms = performance.now() - t0;
  const obs = JSON.parse(json);
  st.obs = obs;
  const s = st.stats;
  const dt = s.last ? t0 - s.last : 0;
  s.last = t0;
  s.ms = s.ms ? s.ms * 0.9 + ms * 0.1 : ms;
  if (dt > 0) s.fps = s.fps ? s.fps * 0.9 + (1000 / dt) * 0.1 : 1000 / dt;
  st.frames += 1;
  document.body.dataset.frames = String(st.frames);
  const lm = obs.landmarks;
  $('frame-ms').textContent = `${ms.toFixed(1)} ms` + (st.rec.uses_landmarks()
    ? ` (learned check: ${lm ? `${lm.runs} net run${lm.runs === 1 ? '' : 's'}${lm.tracked ? ', tracked' : ''}` : 'no hand'})`
    : '');

  const view = $('view');
  if (view.width !== w || view.height !== h) { view.width = w; view.height = h; }
  const ctx = view.getContext('2d');
  ctx.putImageData(frame, 0, 0);
  if ($('ov-all').checked) st.rec.draw_overlay(ctx, overlayOpts(), s.ms, s.fps);
  if (st.calib) {
    const left = Math.max(0, Math.ceil((st.calib.until - t0) / 1000));
    st.wasm.draw_calibration_box(ctx, st.calib.box, `Hold your palm in the box… ${left}`);
  }

  if (st.ref) {
    const left = Math.max(0, Math.ceil((st.ref.until - t0) / 1000));
    banner(ctx, left > 0 ? `Step out of view… ${left}` : 'Hold still: taking the picture…');
  }
  showReference(obs);

  $('pose').value = obs.pose ?? '';
  $('pose').textContent = obs.pose ?? '';
  $('reading-text').textContent = describe(obs);
  if (st.practice) practiceStep(obs, t0);
  if (st.drill) drillObserved();
}

// ---------------------------------------------------------------- calibration

const modelWords = (m) => `Cb ${m.mean_cb.toFixed(1)}, Cr ${m.mean_cr.toFixed(1)}`;

function startCalibration() {
  if (!st.running) { $('calib-status').textContent = 'Start the camera first.'; return; }
  const c = st.work;
  st.calib = { until: performance.now() + 3000, box: st.wasm.calibration_box(c.width, c.height) };
  $('calib-status').textContent = 'Hold your open palm inside the box for 3 seconds…';
}

function finishCalibration(data, w, h) {
  const [x0, y0, x1, y1] = st.calib.box;
  st.calib = null;
  try {
    const model = JSON.parse(st.rec.calibrate_rgba(data, w, h, x0, y0, x1, y1));
    if (model) {
      store(CALIB_KEY, st.rec.export_calibration());
      $('calib-status').textContent = `Skin model calibrated to your palm (${modelWords(model)}), kept in this browser.`;
    } else {
      $('calib-status').textContent = 'Too few skin-like pixels in the box: hold the palm so it fills the box, and try again. The model is unchanged.';
    }
  } catch (e) {
    $('calib-status').textContent = `Calibration failed: ${e.message || e}`;
  }
}

// A calibration saved by an earlier visit; one the module rejects is dropped and said so.
function restoreCalibration() {
  const saved = stored(CALIB_KEY);
  if (!saved) return;
  try {
    st.rec.load_calibration(saved);
    $('calib-status').textContent = `Skin model: your calibration (${modelWords(JSON.parse(saved).model)}), restored from this browser.`;
  } catch (e) {
    store(CALIB_KEY, null);
    $('calib-status').textContent = `The saved calibration could not be used (${e.message || e}); using the built-in skin model.`;
  }
}

function clearCalibration() {
  st.rec.clear_calibration();
  store(CALIB_KEY, null);
  $('calib-status').textContent = 'Skin model: built-in.';
}

// ---------------------------------------------------------------- the empty-scene picture

// A caption across the bottom of the view (the countdown; the numbers box is at the top),
// in the overlay's box style.
function banner(ctx, text) {
  const fs = Math.max(16, Math.round(ctx.canvas.width / 28));
  ctx.save();
  ctx.font = `bold ${fs}px system-ui, sans-serif`;
  const tw = ctx.measureText(text).width;
  const x = (ctx.canvas.width - tw) / 2;
  const y = ctx.canvas.height - fs - 24;
  ctx.fillStyle = 'rgba(0,0,0,0.6)';
  ctx.fillRect(x - 12, y, tw + 24, fs + 16);
  ctx.fillStyle = '#fff';
  ctx.fillText(text, x, y + fs + 4);
  ctx.restore();
}

function startReference() {
  if (!st.running) { $('reference-status').textContent = 'Start the camera first.'; return; }
  st.ref = { until: performance.now() + REF_COUNTDOWN_MS, frames: [], w: 0, h: 0 };
  $('reference-status').textContent = `Step out of view: the picture of the empty scene is taken in ${REF_COUNTDOWN_MS / 1000} seconds.`;
}

// Keeps copies of REF_FRAMES frames (the source's canvas reuses its buffer), then sets their
// mean as the reference.
function collectReference(data, w, h) {
  const r = st.ref;
  if (r.w !== w || r.h !== h) { r.frames = []; r.w = w; r.h = h; }
  r.frames.push(new Uint8ClampedArray(data));
  if (r.frames.length >= REF_FRAMES) finishReference();
}

function finishReference() {
  const { frames, w, h } = st.ref;
  st.ref = null;
  const moved = movedFraction(frames[0], frames[frames.length - 1], w, h, changeRule(st.rec));
  if (moved > REF_MOVED_MAX) {
    $('reference-status').textContent = `Something moved while the picture was taken (${Math.round(100 * moved)} % of the scene): step fully out of view and take it again. ${st.rec.has_background() ? 'The previous picture is still used.' : ''}`.trim();
    return;
  }
  const mean = meanFrame(frames);
  const k = frames.length;
  try {
    st.rec.set_background_rgba(mean, w, h);
    st.rec.reset_tracking();
    $('clear-reference').disabled = false;
    $('reference-status').textContent = `Empty scene: picture taken (${k} frames, ${w} × ${h}). Come back into view.`;
    // The frames' own state replaces this sentence after a moment.
    st.refState = '';
    st.refHold = performance.now() + 1500;
  } catch (e) {
    $('reference-status').textContent = `The picture could not be used: ${e.message || e}`;
  }
}

function clearReference(text = 'Empty scene: no picture taken.') {
  st.ref = null;
  st.rec.clear_background();
  $('clear-reference').disabled = true;
  $('reference-status').textContent = text;
  $('reference-changed').textContent = '–';
  st.refState = 'none';
  document.body.dataset.reference = 'none';
}

// The reference's state for this frame, where the page explains the mask: the status is
// written only when the state changes (it is read out), the changed fraction every frame.
function showReference(obs) {
  const r = referenceWords(obs);
  document.body.dataset.reference = r.state;
  $('reference-changed').textContent = r.changed;
  if (st.ref || performance.now() < st.refHold) return;
  if (r.state !== st.refState) {
    $('reference-status').textContent = r.text;
    st.refState = r.state;
  }
}

// ---------------------------------------------------------------- practice

const RING_LEN = 2 * Math.PI * 42;
function setRing(progress, label, ok) {
  const fg = $('ring-fg');
  fg.style.strokeDasharray = `${RING_LEN}`;
  fg.style.strokeDashoffset = `${RING_LEN * (1 - Math.max(0, Math.min(1, progress)))}`;
  fg.classList.toggle('ok', !!ok);
  $('ring-label').textContent = label;
  $('ring').setAttribute('aria-label', `hold progress ${Math.round(progress * 100)} %`);
}

function startPractice() {
  const info = st.byLabel[$('target').value];
  if (!info) return;
  st.training.begin(info.label, performance.now());
  st.practice = { target: info, doneAt: 0 };
  $('practice-next').disabled = false;
  $('practice-target').textContent = `Show ${info.label}: ${info.how}.`;
  $('practice-why').textContent = st.running ? '' : 'Start the camera (or the synthetic frames) to practise.';
  setRing(0, info.label);
}

// Skip scores the open attempt as a miss. The next target is the session's weakest pose
// (never practised, then lowest rate), or the same pose again.
function nextPractice(recordMiss) {
  if (!st.practice) return startPractice();
  if (recordMiss && st.training.skip() != null) { saveTraining(); renderScores(); }
  if ($('practice-weakest').checked) $('target').value = st.training.next_target(st.picks++);
  startPractice();
}

function practiceStep(obs, now) {
  const p = st.practice;
  if (p.doneAt) {
    if (now - p.doneAt > 1500) nextPractice(false);
    return;
  }
  const T = p.target.label;
  const prog = JSON.parse(st.training.observe(st.rec, now));
  const kind = typeof prog === 'string' ? prog : Object.keys(prog)[0];
  if (kind === 'Confirmed') {
    p.doneAt = now;
    saveTraining();
    renderScores();
    setRing(1, '✓', true);
    $('practice-why').textContent = `${T} confirmed in ${secs(prog.Confirmed.time_to_correct_ms)}.`;
  } else if (kind === 'Holding') {
    setRing(prog.Holding.progress, T);
    $('practice-why').textContent = `That is ${T}. Hold it…`;
  } else if (kind === 'Waiting') {
    setRing(0, T);
    $('practice-why').textContent = why(obs, p.target, st.byLabel);
  }
}

// ---------------------------------------------------------------- the station drill

function drillLog(text) {
  const li = document.createElement('li');
  li.textContent = text;
  const log = $('drill-log');
  log.appendChild(li);
  while (log.children.length > 12) log.removeChild(log.firstChild);
}

function startDrill() {
  if (!st.wasm) return;
  stopDrill();
  st.drill = { proto: new st.wasm.WasmProtocol(), timer: 0 };
  $('drill-result').value = ''; $('drill-result').textContent = '';
  $('drill-log').innerHTML = '';
  $('drill-start').disabled = true; $('drill-stop').disabled = false;
  const out = st.drill.proto.step(JSON.stringify({ op: 'start', now: Math.round(performance.now()) }));
  drillOutput(JSON.parse(out));
  if (!st.running) drillLog('Start the camera (or the synthetic frames) to answer.');
}

function stopDrill() {
  if (!st.drill) return;
  clearTimeout(st.drill.timer);
  st.drill.proto.free();
  st.drill = null;
  $('drill-start').disabled = false; $('drill-stop').disabled = true;
}

function drillObserved() {
  const out = JSON.parse(st.drill.proto.step_observed(st.rec, performance.now()));
  drillOutput(out);
}

function drillOutput(out) {
  const d = st.drill;
  if (!d) return;
  out.events.forEach((ev, i) => {
    const text = out.texts[i];
    const kind = typeof ev === 'string' ? ev : Object.keys(ev)[0];
    $('drill-prompt').textContent = text;
    if (kind !== 'Holding') drillLog(text);
    if (kind === 'Result') {
      const r = `${ev.Result.rank}-${ev.Result.material}`;
      $('drill-result').value = r; $('drill-result').textContent = r;
    } else if (kind === 'Unresolved') {
      $('drill-result').value = 'unresolved'; $('drill-result').textContent = 'unresolved';
    }
  });
  $('drill-phase').textContent = out.phase ?? (out.done ? 'done' : '–');
  if (out.done) { stopDrill(); return; }
  // Frames call the protocol's timeout themselves; this covers a stalled source.
  clearTimeout(d.timer);
  if (out.next_timeout != null) {
    const wait = Math.max(0, out.next_timeout - performance.now()) + 5;
    d.timer = setTimeout(() => {
      if (!st.drill) return;
      drillOutput(JSON.parse(st.drill.proto.step(JSON.stringify({ op: 'timeout', now: Math.round(performance.now()) }))));
    }, wait);
  }
}

// ---------------------------------------------------------------- wiring

function wire() {
  $('start-camera').addEventListener('click', () => startCamera());
  $('start-synthetic').addEventListener('click', () => startSynthetic(false));
  $('stop-source').addEventListener('click', () => { stopSource(); setStatus('Stopped.'); });
  $('device').addEventListener('change', () => { if (st.source === 'camera') startCamera(); });
  $('calibrate').addEventListener('click', startCalibration);
  $('clear-calib').addEventListener('click', clearCalibration);
  $('take-reference').addEventListener('click', startReference);
  $('clear-reference').addEventListener('click', () => clearReference());
  $('practice-start').addEventListener('click', startPractice);
  $('practice-next').addEventListener('click', () => nextPractice(true));
  $('target').addEventListener('change', () => { if (st.practice) startPractice(); });
  $('drill-start').addEventListener('click', startDrill);
  $('drill-stop').addEventListener('click', () => { stopDrill(); $('drill-prompt').textContent = 'Drill stopped.'; });
  $('scores-reset').addEventListener('click', () => {
    if (confirm('Reset all practice scores?')) {
      st.training.reset();
      saveTraining();
      renderScores();
      if (st.practice) startPractice();
      $('scores-status').textContent = 'Scores reset.';
    }
  });
  $('learned').addEventListener('change', () => {
    const on = $('learned').checked;
    if (st.source === 'camera') store(LEARNED_KEY, on ? 'on' : 'off');
    setLearned(on, st.source === 'synthetic' && on ? 'Switched on for the synthetic frames: expect worse readings than the classical stage alone.' : '');
  });
  $('ov-all').addEventListener('change', () => {
    document.querySelectorAll('.overlay-opts input:not(#ov-all)').forEach((i) => { i.disabled = !$('ov-all').checked; });
  });
  document.addEventListener('keydown', (e) => {
    if (e.target.closest('input, select, textarea') || e.ctrlKey || e.metaKey || e.altKey) return;
    if (e.key === 'o' || e.key === 'O') { $('ov-all').click(); }
    if ((e.key === 'l' || e.key === 'L') && !$('learned').disabled) { $('learned').click(); }
  });
  if (navigator.mediaDevices && navigator.mediaDevices.addEventListener) {
    navigator.mediaDevices.addEventListener('devicechange', () => listCameras().catch(() => {}));
  }
}

async function main() {
  wire();
  if (!(await loadWasm())) return;
  await loadModel();
  buildCards();
  loadTraining();
  renderScores();
  restoreCalibration();
  setRing(0, '–');
  let cams = [];
  try { cams = await listCameras(); } catch { cams = []; }
  if (!cams.length) {
    setStatus('No camera found.');
    await startSynthetic(true);
  } else {
    setStatus(`${cams.length} camera${cams.length > 1 ? 's' : ''} available: press Start camera.`);
  }
  document.body.dataset.ready = '1';
}

main();
