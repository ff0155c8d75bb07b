// Browser test of the training page (run by scripts/browser-test.sh):
//  1. Chromium with a fake camera playing a y4m of a rank then a material pose: start the
//     camera, start the station drill, and require the drill result to be the expected one.
//     The recogniser's overlay must be on the canvas (and gone when switched off). Then
//     practice on the core's training session: scores with time-to-correct, kept over a
//     reload, the weakest pose chosen next, reset; and skin calibration kept over a reload.
//  2. Chromium with no camera at all: the page must fall back to the synthetic frames, read
//     poses from them, and show no error.
//  3. Camera permission refused: the page says so and falls back to the synthetic frames.
//  4. Camera busy (getUserMedia rejects with NotReadableError): the page says the camera is
//     busy and falls back to the synthetic frames.
// Usage: node drill.mjs --url URL --y4m FILE --expect RB-3 --out DIR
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
  const b = await launch(['--use-fake-device-for-media-stream', `--use-file-for-fake-video-capture=${y4m}`]);
  try {
    await ready(b.page);
    await b.page.click('#start-camera');
    await b.page.waitForFunction(() => document.querySelector('[data-testid=source]').textContent.startsWith('Camera'), null, { timeout: 15000 });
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
  const b = await launch(['--use-fake-device-for-media-stream', `--use-file-for-fake-video-capture=${y4m}`], true);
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
  const b = await launch(['--use-fake-device-for-media-stream', `--use-file-for-fake-video-capture=${y4m}`]);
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
} catch (e) {
  fail(e.stack || String(e));
}
if (failures.length) {
  console.error(`browser test: ${failures.length} failure(s)`);
  process.exit(1);
}
console.log('browser test: drill, overlay, practice, scores, calibration, no-camera, denied- and busy-camera fallbacks passed');
