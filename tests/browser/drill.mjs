// Browser test of the training page (run by scripts/browser-test.sh):
//  1. Chromium with a fake camera playing a y4m of a rank then a material pose: start the
//     camera; the learned check (landmark model) must have loaded and be on for the camera,
//     process frames without error and show a frame time; then it is switched off (the
//     frames are synthetic, which the net reads poorly) and the station drill must give the
//     expected result.
//     The recogniser's overlay must be on the canvas (and gone when switched off). Then
//     practice on the core's training session: scores with time-to-correct, kept over a
//     reload, the weakest pose chosen next, reset; and skin calibration kept over a reload.
//  2. Chromium with no camera at all: the page must fall back to the synthetic frames, turn
//     the learned check off for them, read poses from them, and show no error.
//  3. Camera permission refused: the page says so and falls back to the synthetic frames.
//  4. Camera busy (getUserMedia rejects with NotReadableError): the page says the camera is
//     busy and falls back to the synthetic frames.
//  5. (with --ref-y4m) the picture of the empty scene: a fake camera playing a long empty
//     room, then the pose --ref-expect in the same room. Taken while the room is empty, the
//     page must report it in use for the following frames: nothing changed in the empty
//     room (and the explanation says so), the hand changed and is still read as
//     --ref-expect. Forgetting it must work, and so must a source change during the countdown.
//  6. (with --photo-y4m) a real hand photo as the fake camera: with the learned check on,
//     the page must read --photo-expect.
// Usage: node drill.mjs --url URL --y4m FILE --expect RB-3 --model yes|no
//        [--ref-y4m FILE --ref-expect RB] [--photo-y4m FILE --photo-expect 5] --out DIR
import { chromium } from 'playwright-core';
import { mkdtempSync, rmSync, mkdirSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';

const arg = (name, dflt) => {
  const i = process.argv.indexOf(`--${name}`);
  return i > 0 ? process.argv[i + 1] : dflt;
};
const url = arg('url');
const y4m = arg('y4m');
const expect = arg('expect');
const out = arg('out', 'target/browser');
const drillTimeout = Number(arg('drill-timeout-ms', '60000'));
const model = arg('model', 'yes') === 'yes';
const photoY4m = arg('photo-y4m');
const photoExpect = arg('photo-expect', '5');
const refY4m = arg('ref-y4m');
const refExpect = arg('ref-expect', 'RB');
if (!url || !y4m || !expect) {
  console.error('usage: node drill.mjs --url URL --y4m FILE --expect RB-3 [--out DIR]');
  process.exit(2);
}
mkdirSync(out, { recursive: true });

const BASE_ARGS = [
  '--no-sandbox', '--headless', '--disable-gpu', '--use-fake-ui-for-media-stream',
  '--disable-background-networking', '--disable-component-update', '--disable-sync', '--no-first-run',
];

const failures = [];
const fail = (msg) => { failures.push(msg); console.error(`FAIL: ${msg}`); };

// Chromium's flags for a fake camera that plays the y4m video `file`.
function fakeCamera(file) {
  return ['--use-fake-device-for-media-stream', `--use-file-for-fake-video-capture=${file}`];
}

// Starts the page's camera and waits until the page says it reads from it.
async function startCamera(page) {
  await page.click('#start-camera');
  await page.waitForFunction(() => document.querySelector('[data-testid=source]').textContent.startsWith('Camera'), null, { timeout: 15000 });
}

async function launch(extraArgs, deny = false) {
  const dir = mkdtempSync(join(tmpdir(), 'hrc-browser-'));
  // Denying: without the fake UI, headless Chromium refuses the camera permission prompt.
  const base = deny ? BASE_ARGS.filter((a) => a !== '--use-fake-ui-for-media-stream') : BASE_ARGS;
  const ctx = await chromium.launchPersistentContext(dir, {
    executablePath: '/usr/bin/chromium',
    headless: true,
    args: [...base, ...extraArgs],
    viewport: { width: 1280, height: 1000 },
  });
  const page = ctx.pages()[0] || (await ctx.newPage());
  const errors = [];
  page.on('pageerror', (e) => errors.push(`page error: ${e.message}`));
  page.on('console', (m) => { if (m.type() === 'error') errors.push(`console error: ${m.text()}`); });
  page.on('requestfailed', (r) => errors.push(`request failed: ${r.url()} ${r.failure()?.errorText}`));
  page.on('response', (r) => { if (r.status() >= 400) errors.push(`HTTP ${r.status()}: ${r.url()}`); });
  return { ctx, page, errors, close: async () => { await ctx.close(); rmSync(dir, { recursive: true, force: true }); } };
}

const text = (page, sel) => page.locator(sel).first().textContent().then((t) => (t || '').trim());

async function ready(page) {
  await page.goto(url, { waitUntil: 'load' });
  await page.waitForSelector('body[data-ready="1"], #error:not([hidden])', { timeout: 30000 });
  const err = await page.locator('#error').first();
  if (await err.isVisible()) throw new Error(`page shows an error: ${await err.textContent()}`);
}

async function drillRun() {
  const b = await launch(fakeCamera(y4m));
  try {
    await ready(b.page);
    await startCamera(b.page);
    await learnedOnThenOff(b.page);
    await b.page.click('#drill-start');
    const seen = new Map();
    const t0 = Date.now();
    let result = '';
    while (Date.now() - t0 < drillTimeout) {
      const pose = await text(b.page, '[data-testid=pose]');
      seen.set(pose || '(none)', (seen.get(pose || '(none)') || 0) + 1);
      result = await text(b.page, '[data-testid=drill-result]');
      if (result) break;
      await b.page.waitForTimeout(100);
    }
    const log = await b.page.locator('#drill-log li').allTextContents();
    console.log(`drill: readings sampled ${JSON.stringify(Object.fromEntries(seen))}`);
    console.log(`drill: messages ${JSON.stringify(log)}`);
    await b.page.screenshot({ path: join(out, 'drill.png'), fullPage: true });
    if (!result) fail(`the drill gave no result within ${drillTimeout / 1000} s (expected ${expect})`);
    else if (result !== expect) fail(`the drill result is ${result}, expected ${expect}`);
    else console.log(`drill: result ${result} as expected (${((Date.now() - t0) / 1000).toFixed(1)} s)`);
    await overlayRun(b.page);
    await practiceRun(b.page);
    await calibrationRun(b.page);
    b.errors.forEach((e) => fail(`camera run: ${e}`));
  } finally {
    await b.close();
  }
}

const frames = (page) => page.evaluate(() => Number(document.body.dataset.frames || 0));

// The learned check on the fake camera: loaded and on by default, a few frames processed
// with it (no page error, a frame time shown); then switched off with its toggle, since
// the drill video is synthetic.
async function learnedOnThenOff(page) {
  const status = () => text(page, '[data-testid=learned-status]');
  if (!model) {
    const s = await status();
    if (!/not available/.test(s)) fail(`no model in www/pkg, yet the learned check says "${s}"`);
    else console.log(`learned check: "${s}" (no model built)`);
    return;
  }
  const on = await page.waitForFunction(() => /^learned check: on/.test(document.querySelector('[data-testid=learned-status]').textContent), null, { timeout: 20000 })
    .then(() => true).catch(() => false);
  if (!on) return fail(`the learned check is not on for the camera: "${await status()}"`);
  if (!(await page.isChecked('#learned'))) fail('the learned check says on but its toggle is not checked');
  const n0 = await frames(page);
  const t0 = Date.now();
  const ran = await page.waitForFunction((n) => Number(document.body.dataset.frames || 0) >= n + 5, n0, { timeout: 30000 })
    .then(() => true).catch(() => false);
  const n1 = await frames(page);
  const ms = await text(page, '[data-testid=frame-ms]');
  if (!ran) fail(`with the learned check on only ${n1 - n0} frames were processed in 30 s`);
  if (!/^\d+\.\d ms \(learned check: /.test(ms)) fail(`with the learned check on the frame time reads "${ms}"`);
  else console.log(`learned check: "${await status()}", ${n1 - n0} frames in ${((Date.now() - t0) / 1000).toFixed(1)} s, frame time "${ms}"`);
  if (await page.locator('#error').first().isVisible()) fail(`learned check on: the page shows an error: ${await text(page, '#error')}`);
  // Keyboard: focus the toggle and press space, as an operator without a mouse would.
  await page.focus('#learned');
  await page.keyboard.press('Space');
  const off = await status();
  if (!/^learned check: off/.test(off) || (await page.isChecked('#learned'))) fail(`the toggle did not switch the learned check off: "${off}"`);
  else console.log(`learned check: switched off with the keyboard for the synthetic drill video: "${off}"`);
}

// Waits up to `ms` for `pred(state)` over the page's state after each new frame; the last
// state, and whether the predicate held.
async function untilFrame(page, ms, pred) {
  const t0 = Date.now();
  let last = null;
  let n0 = -1;
  while (Date.now() - t0 < ms) {
    const s = await pageState(page);
    if (s.frames !== n0) {
      n0 = s.frames;
      last = s;
      if (pred(s)) return { ok: true, s };
    }
    await page.waitForTimeout(50);
  }
  return { ok: false, s: last };
}

// What the page shows of the last frame and of the empty-scene picture.
const pageState = (page) => page.evaluate(() => ({
  frames: Number(document.body.dataset.frames || 0),
  state: document.body.dataset.reference || '',
  pose: document.querySelector('[data-testid=pose]').textContent.trim(),
  reading: document.getElementById('reading-text').textContent.trim(),
  status: document.querySelector('[data-testid=reference-status]').textContent.trim(),
  changed: document.querySelector('[data-testid=reference-changed]').textContent.trim(),
  clearDisabled: document.getElementById('clear-reference').disabled,
}));

// The empty-scene picture on a fake camera: a 8 s stretch of the empty room (the video's
// last and first gaps, back to back as Chromium loops it) and 3 s of the pose.
async function referenceRun() {
  const b = await launch(fakeCamera(refY4m));
  try {
    const page = b.page;
    await ready(page);
    await startCamera(page);
    // The learned check reads rendered hands poorly (see drillRun); the classical stage alone.
    if (await page.isChecked('#learned')) await page.uncheck('#learned');
    let r = await untilFrame(page, 10000, (s) => s.frames > 0);
    if (!r.ok || r.s.state !== 'none' || r.s.status !== 'Empty scene: no picture taken.' || !r.s.clearDisabled) {
      return fail(`before any picture: ${JSON.stringify(r.s)}`);
    }
    // The hand is shown, then leaves: the empty room is on screen for 8 s from then.
    r = await untilFrame(page, 20000, (s) => s.pose === refExpect);
    if (!r.ok) return fail(`the reference video never showed ${refExpect}: ${JSON.stringify(r.s)}`);
    r = await untilFrame(page, 10000, (s) => s.pose === '');
    if (!r.ok) return fail(`the hand never left the reference video: ${JSON.stringify(r.s)}`);
    await page.click('#take-reference');
    const counting = await text(page, '[data-testid=reference-status]');
    if (!/^Step out of view/.test(counting)) fail(`no countdown after "Take empty-scene picture": "${counting}"`);
    r = await untilFrame(page, 8000, (s) => /picture taken/.test(s.status) || /moved/.test(s.status));
    if (!r.ok || !/picture taken \(5 frames, \d+ × \d+\)/.test(r.s.status)) return fail(`the picture was not taken: ${JSON.stringify(r.s)}`);
    console.log(`reference: countdown "${counting}", then "${r.s.status}"`);
    // Every following frame uses it: the empty room changed nowhere (and the explanation
    // says nothing changed), the hand did and is still read.
    const empty = [], hand = [], other = [];
    const t0 = Date.now();
    let n0 = r.s.frames;
    while (Date.now() - t0 < 16000 && (empty.length < 5 || hand.length < 5)) {
      const s = await pageState(page);
      if (s.frames !== n0) {
        n0 = s.frames;
        const pct = Number(s.changed.replace(' %', ''));
        if (s.state !== 'used' || !(pct >= 0)) other.push(s);
        else if (s.pose === refExpect) hand.push(pct);
        else if (!s.pose) {
          empty.push(pct);
          if (!/^Nothing skin-coloured has changed since the picture/.test(s.reading)) other.push(s);
        } else other.push(s);
      }
      await page.waitForTimeout(60);
    }
    await page.locator('.live').screenshot({ path: join(out, 'reference.png') });
    const status = await text(page, '[data-testid=reference-status]');
    const span = (a) => (a.length ? `${Math.min(...a)}–${Math.max(...a)} %` : 'none');
    console.log(`reference: in use; empty room ${empty.length} frames, changed ${span(empty)}; ${refExpect} read in ${hand.length} frames, changed ${span(hand)}; status "${status}"; other frames ${other.length}`);
    if (other.length) fail(`with the picture: ${other.length} frames not in use, or misread: ${JSON.stringify(other.slice(0, 3))}`);
    if (empty.length < 5 || empty.some((p) => p > 1)) fail(`the empty room changed since its own picture: ${JSON.stringify(empty)} %`);
    if (hand.length < 5 || hand.some((p) => p < 1)) fail(`${refExpect} not read with the picture in use, or its hand did not change the scene: ${JSON.stringify(hand)} %`);
    if (status !== 'Empty scene: picture in use — only what changed since it can be your hand.') fail(`status with the picture in use: "${status}"`);
    if (await page.isDisabled('#clear-reference')) fail('"Forget the picture" is disabled while a picture is in use');
    // Forgetting it: the following frames are read without it.
    await page.click('#clear-reference');
    r = await untilFrame(page, 5000, (s) => s.state === 'none');
    if (!r.ok || r.s.status !== 'Empty scene: no picture taken.' || r.s.changed !== '–' || !r.s.clearDisabled) fail(`after "Forget the picture": ${JSON.stringify(r.s)}`);
    r = await untilFrame(page, 2000, (s) => s.state !== 'none');
    if (r.ok) fail(`a forgotten picture came back: ${JSON.stringify(r.s)}`);
    else console.log(`reference: forgotten, status "${(await pageState(page)).status}"`);
    // A source change during the countdown forgets the picture being taken.
    await page.click('#take-reference');
    await page.click('#stop-source');
    await startCamera(page);
    r = await untilFrame(page, 6000, (s) => /picture taken/.test(s.status) || s.state !== 'none');
    const after = await pageState(page);
    if (r.ok || !/^Empty scene: picture forgotten \(the video source stopped or changed\)/.test(after.status)) fail(`a picture begun before the source changed was kept: ${JSON.stringify(after)}`);
    else console.log(`reference: source changed during the countdown: "${after.status}"`);
    b.errors.forEach((e) => fail(`reference run: ${e}`));
  } finally {
    await b.close();
  }
}

// A real photo of a hand (ASL digit 5) as the fake camera, the learned check on: the page
// must read the photo's pose most of the time.
async function photoRun() {
  const b = await launch(fakeCamera(photoY4m));
  try {
    await ready(b.page);
    await startCamera(b.page);
    const s = await text(b.page, '[data-testid=learned-status]');
    if (!/^learned check: on/.test(s)) return fail(`real photo: the learned check is not on: "${s}"`);
    const seen = new Map();
    const whys = new Set();
    const t0 = Date.now();
    let n0 = await frames(b.page);
    while (Date.now() - t0 < 20000) {
      const n = await frames(b.page);
      if (n > n0) {
        n0 = n;
        const pose = (await text(b.page, '[data-testid=pose]')) || '(none)';
        seen.set(pose, (seen.get(pose) || 0) + 1);
        whys.add(await text(b.page, '#reading-text'));
        if ((seen.get(photoExpect) || 0) >= 8) break;
      }
      await b.page.waitForTimeout(100);
    }
    await b.page.screenshot({ path: join(out, 'photo.png'), fullPage: false });
    const total = [...seen.values()].reduce((a, c) => a + c, 0);
    const hits = seen.get(photoExpect) || 0;
    console.log(`real photo: readings ${JSON.stringify(Object.fromEntries(seen))}; explanations ${JSON.stringify([...whys].slice(0, 3))}; frame time "${await text(b.page, '[data-testid=frame-ms]')}"`);
    if (hits < 3 || hits * 2 <= total) fail(`real photo: read ${photoExpect} in ${hits} of ${total} sampled frames`);
    if (![...whys].some((w) => /^landmarks \(presence \d\.\d\d/.test(w))) fail(`real photo: the explanation never says the reading came from the landmarks: ${JSON.stringify([...whys])}`);
    b.errors.forEach((e) => fail(`real-photo run: ${e}`));
  } finally {
    await b.close();
  }
}

// Pixels of the #view canvas in the overlay's own colours (contour, fingers, thumb, palm).
const overlayPixels = (page) => page.evaluate(() => {
  const c = document.getElementById('view');
  const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
  const colours = { contour: [255, 212, 0], finger: [118, 255, 3], thumb: [255, 23, 68], palm: [0, 229, 255] };
  const n = Object.fromEntries(Object.keys(colours).map((k) => [k, 0]));
  for (let i = 0; i < d.length; i += 4) {
    for (const [k, [r, g, b]] of Object.entries(colours)) {
      if (d[i] === r && d[i + 1] === g && d[i + 2] === b) n[k] += 1;
    }
  }
  return n;
});
const sum = (n) => Object.values(n).reduce((a, b) => a + b, 0);

// The overlay is drawn by the module on the canvas: while a pose is read, the canvas holds
// the contour, finger and palm colours; with the overlay switched off, it does not.
async function overlayRun(page) {
  let on = null;
  const t0 = Date.now();
  while (Date.now() - t0 < 15000) {
    if (await text(page, '[data-testid=pose]')) {
      const n = await overlayPixels(page);
      if (sum(n) > sum(on || {})) on = n;
      if (on.contour > 50 && on.finger + on.thumb > 50 && on.palm > 20) break;
    }
    await page.waitForTimeout(150);
  }
  if (!on || !(on.contour > 50 && on.finger + on.thumb > 50 && on.palm > 20)) {
    return fail(`the overlay is not on the canvas while poses are read: ${JSON.stringify(on)}`);
  }
  await page.uncheck('#ov-all');
  await page.waitForTimeout(400);
  const off = await overlayPixels(page);
  await page.check('#ov-all');
  if (sum(off) * 10 > sum(on)) fail(`overlay switched off, yet its colours remain: on ${JSON.stringify(on)}, off ${JSON.stringify(off)}`);
  else console.log(`overlay: drawn by the module (overlay pixels ${JSON.stringify(on)}; switched off: ${sum(off)})`);
}

// Practice on the material of the looping video: the hold ring confirms it, the score is
// stored, survives a reload and is cleared by the reset button. While the other pose or no
// hand is on show, the page explains the difference in words.
async function practiceRun(page) {
  const target = expect.split('-')[1];
  await page.uncheck('#practice-weakest');
  await page.selectOption('#target', target);
  await page.click('#practice-start');
  const whys = new Set();
  const t0 = Date.now();
  let confirmed = '';
  while (Date.now() - t0 < 30000) {
    const w = await text(page, '[data-testid=why]');
    if (w.startsWith('I see')) whys.add(w);
    // Confirmed after an explanation: the pose was shown again after something else.
    if (w.startsWith(`${target} confirmed`) && whys.size) { confirmed = w; break; }
    await page.waitForTimeout(100);
  }
  if (!confirmed) return fail(`practice never confirmed ${target} within 30 s`);
  console.log(`practice: "${confirmed}"; explanations seen: ${JSON.stringify([...whys])}`);
  if (![...whys].some((w) => w.includes(`for ${target}`))) fail(`practice showed no explanation naming ${target}`);
  const row = (t) => page.evaluate((t) => {
    const tr = [...document.querySelectorAll('#score-rows tr')].find((r) => r.querySelector('th').textContent === t);
    return tr ? [...tr.querySelectorAll('td')].map((td) => td.textContent) : [];
  }, t);
  const before = await row(target);
  // [confirmed, tries, rate, best, mean]
  if (!(Number(before[0]) >= 1 && before[0] === before[1])) fail(`score row for ${target} is ${JSON.stringify(before)} after confirmations only`);
  if (!/^\d+\.\d s$/.test(before[3] || '') || !/^\d+\.\d s$/.test(before[4] || '')) fail(`no time-to-correct in the score row of ${target}: ${JSON.stringify(before)}`);
  // The stored scores are the core's versioned TrainingState.
  const saved = await page.evaluate(() => JSON.parse(localStorage.getItem('hrc-inspect.training')));
  const rec = saved && saved.scores && saved.scores.find((r) => r.pose === target);
  if (!saved || saved.version !== 1 || !rec || String(rec.correct) !== before[0]) fail(`localStorage does not hold the session's scores: ${JSON.stringify(saved)}`);
  await page.reload();
  await page.waitForSelector('body[data-ready="1"]', { timeout: 30000 });
  const after = await row(target);
  if (JSON.stringify(after) !== JSON.stringify(before)) fail(`the score of ${target} did not survive a reload: ${JSON.stringify(before)} → ${JSON.stringify(after)}`);
  const restored = await text(page, '[data-testid=scores-status]');
  if (!/restored/.test(restored)) fail(`after a reload the scores status says "${restored}"`);
  // Skip scores a miss, and with "weakest pose next" the session picks a pose not practised yet.
  await page.selectOption('#target', target);
  await page.click('#practice-start');
  await page.check('#practice-weakest');
  await page.click('#practice-next');
  const skipped = await row(target);
  if (skipped[0] !== before[0] || Number(skipped[1]) !== Number(before[1]) + 1) fail(`a skip did not count as a miss: ${JSON.stringify(before)} → ${JSON.stringify(skipped)}`);
  const next = await page.inputValue('#target');
  const nextRow = await row(next);
  if (next === target || nextRow[1] !== '0') fail(`the next target ${next} is not an unpractised pose (${JSON.stringify(nextRow)})`);
  page.once('dialog', (d) => d.accept());
  await page.click('#scores-reset');
  const reset = await row(target);
  if (reset[0] !== '0' || reset[1] !== '0') fail(`reset left ${JSON.stringify(reset)}`);
  else console.log(`practice: score ${before[0]}/${before[1]} (best ${before[3]}, mean ${before[4]}) stored, kept over a reload; skip counted; next target ${next}; reset`);
}

// Skin calibration: after the 3 s countdown the status reports a calibrated model or too
// few skin pixels in the box (the looping video may show no hand at that moment: retried).
// The model is kept over a reload, and clearing it forgets it over a reload too.
async function calibrationRun(page) {
  await page.click('#start-camera');
  await page.waitForFunction(() => document.querySelector('[data-testid=source]').textContent.startsWith('Camera'), null, { timeout: 15000 });
  let status = '';
  for (let i = 0; i < 5 && !status.includes('calibrated'); i++) {
    await page.click('#calibrate');
    const ok = await page.waitForFunction(() => /calibrated|Too few skin-like/.test(document.getElementById('calib-status').textContent), null, { timeout: 10000 })
      .then(() => true).catch(() => false);
    status = await text(page, '[data-testid=calib-status]');
    if (!ok) return fail(`calibration did not finish: "${status}"`);
    console.log(`calibration: "${status}"`);
  }
  if (!status.includes('calibrated')) return fail(`calibration found too few skin pixels 5 times: "${status}"`);
  const model = (status.match(/Cb [\d.]+, Cr [\d.]+/) || [''])[0];
  if (!model) fail(`the calibration status names no model: "${status}"`);
  await page.reload();
  await page.waitForSelector('body[data-ready="1"]', { timeout: 30000 });
  const restored = await text(page, '[data-testid=calib-status]');
  if (!restored.includes('restored') || !restored.includes(model)) fail(`calibration not restored after a reload: "${restored}" (calibrated ${model})`);
  else console.log(`calibration: after a reload "${restored}"`);
  await page.click('#clear-calib');
  await page.reload();
  await page.waitForSelector('body[data-ready="1"]', { timeout: 30000 });
  const cleared = await text(page, '[data-testid=calib-status]');
  if (cleared !== 'Skin model: built-in.') fail(`a cleared calibration came back after a reload: "${cleared}"`);
}

async function noCameraRun() {
  const b = await launch([]);
  try {
    await ready(b.page);
    await b.page.waitForFunction(() => /synthetic frames/.test(document.querySelector('[data-testid=source]').textContent), null, { timeout: 20000 });
    const status = await text(b.page, '[data-testid=source]');
    console.log(`no camera: status "${status}"`);
    if (!/No camera/.test(status)) fail(`no-camera status does not say so: "${status}"`);
    if (model) {
      const ls = await text(b.page, '[data-testid=learned-status]');
      const note = await text(b.page, '[data-testid=learned-note]');
      if (!/^learned check: off/.test(ls) || !/synthetic/.test(note)) fail(`synthetic frames: the learned check is "${ls}" (note "${note}"), expected off with a note why`);
      else console.log(`no camera: "${ls}"; note "${note}"`);
    }
    // The fallback frames go through the recogniser: some pose must be read from them.
    const got = await b.page.waitForFunction(() => document.querySelector('[data-testid=pose]').textContent.trim(), null, { timeout: 20000 })
      .then((h) => h.jsonValue()).catch(() => '');
    if (!got) fail('no pose was read from the synthetic frames within 20 s');
    else console.log(`no camera: read ${got} from the synthetic frames`);
    await b.page.screenshot({ path: join(out, 'nocamera.png'), fullPage: false });
    if (await b.page.locator('#error').first().isVisible()) fail(`no-camera page shows an error: ${await text(b.page, '#error')}`);
    b.errors.forEach((e) => fail(`no-camera run: ${e}`));
  } finally {
    await b.close();
  }
}

// A camera whose permission is refused: the page says so and falls back to synthetic frames.
async function deniedRun() {
  const b = await launch(fakeCamera(y4m), true);
  try {
    await ready(b.page);
    await b.page.click('#start-camera');
    const ok = await b.page.waitForFunction(() => /permission was denied.*synthetic frames/.test(document.querySelector('[data-testid=source]').textContent), null, { timeout: 15000 })
      .then(() => true).catch(() => false);
    const status = await text(b.page, '[data-testid=source]');
    if (!ok) fail(`denied camera: status "${status}"`);
    else console.log(`denied camera: status "${status}"`);
    if (await b.page.locator('#error').first().isVisible()) fail(`denied camera: page shows an error: ${await text(b.page, '#error')}`);
    b.errors.forEach((e) => fail(`denied-camera run: ${e}`));
  } finally {
    await b.close();
  }
}

// A camera another program holds: getUserMedia rejects with NotReadableError (what Chromium
// reports for a busy device); the page says so and falls back to synthetic frames.
async function busyRun() {
  const b = await launch(fakeCamera(y4m));
  try {
    await b.page.addInitScript(() => {
      navigator.mediaDevices.getUserMedia = () => Promise.reject(new DOMException('Could not start video source', 'NotReadableError'));
    });
    await ready(b.page);
    await b.page.click('#start-camera');
    const ok = await b.page.waitForFunction(() => /busy.*synthetic frames/.test(document.querySelector('[data-testid=source]').textContent), null, { timeout: 15000 })
      .then(() => true).catch(() => false);
    const status = await text(b.page, '[data-testid=source]');
    if (!ok) fail(`busy camera: status "${status}"`);
    else console.log(`busy camera: status "${status}"`);
    if (await b.page.locator('#error').first().isVisible()) fail(`busy camera: page shows an error: ${await text(b.page, '#error')}`);
    b.errors.forEach((e) => fail(`busy-camera run: ${e}`));
  } finally {
    await b.close();
  }
}

try {
  await drillRun();
  await noCameraRun();
  await deniedRun();
  await busyRun();
  if (refY4m) await referenceRun();
  else console.log('NOTICE: no --ref-y4m; the empty-scene picture part is skipped');
  if (photoY4m) await photoRun();
  else console.log('NOTICE: no --photo-y4m; the real-photo part is skipped');
} catch (e) {
  fail(e.stack || String(e));
}
if (failures.length) {
  console.error(`browser test: ${failures.length} failure(s)`);
  process.exit(1);
}
console.log(`browser test: ${model ? 'learned check on then off, ' : ''}drill, overlay, practice, scores, calibration, no-camera, denied- and busy-camera fallbacks${refY4m ? ', empty-scene picture taken, in use, forgotten' : ''}${photoY4m ? `, real photo read ${photoExpect}` : ''} passed`);
