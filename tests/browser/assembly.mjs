// Browser test of the Assembly view (run by scripts/browser-test.sh): Chromium with a fake
// camera playing a synthetic assembly demonstration; the view must start, push frames to
// the module, and within --timeout-ms show a result whose three probabilities sum to 1
// and a class; then Chromium with no camera, where the view must play the module's own
// synthetic demonstration and show its truth. Screenshots: DIR/assembly{,-nocamera}.png.
// Usage: node assembly.mjs --url URL --y4m FILE --out DIR [--timeout-ms 75000]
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
const out = arg('out', 'target/browser');
const timeout = Number(arg('timeout-ms', '75000'));
if (!url || !y4m) {
  console.error('usage: node assembly.mjs --url URL --y4m FILE [--out DIR]');
  process.exit(2);
}
mkdirSync(out, { recursive: true });

const failures = [];
const started = Date.now();

// One run of the view: with the fake camera playing `video`, or with no camera at all
// (`video` null), when the module's own synthetic demonstration must take its place.
async function run(video, name) {
  const dir = mkdtempSync(join(tmpdir(), 'hrc-browser-'));
  const camera = video
    ? ['--use-fake-device-for-media-stream', `--use-file-for-fake-video-capture=${video}`]
    : [];
  const ctx = await chromium.launchPersistentContext(dir, {
    executablePath: '/usr/bin/chromium',
    headless: true,
    args: [
      '--no-sandbox', '--headless', '--disable-gpu', '--use-fake-ui-for-media-stream',
      '--disable-background-networking', '--disable-component-update', '--disable-sync', '--no-first-run',
      ...camera,
    ],
    viewport: { width: 1280, height: 1000 },
  });
  const t0 = Date.now();
  const fail = (msg) => failures.push(`${name}: ${msg}`);
  try {
    const page = ctx.pages()[0] || (await ctx.newPage());
    const errors = [];
    page.on('pageerror', (e) => errors.push(`page error: ${e.message}`));
    await page.goto(`${url}#assembly`);
    await page.waitForFunction(() => document.body.dataset.ready === '1', null, { timeout: 30000 });
    await page.click('#asm-start');
    try {
      await page.waitForFunction(() => Number(document.body.dataset.asmResults || 0) >= 1, null, { timeout });
    } catch {
      fail(`no result within ${timeout} ms: ${await page.textContent('[data-testid=asm-status]')}`);
    }
    const seen = await page.evaluate(() => ({
      status: document.querySelector('[data-testid=asm-status]').textContent,
      cls: document.querySelector('[data-testid=asm-class]').textContent,
      sum: Number(document.querySelector('[data-testid=asm-p]').dataset.sum),
      p: document.querySelector('[data-testid=asm-p]').textContent,
      frames: Number(document.body.dataset.asmFrames || 0),
      results: Number(document.body.dataset.asmResults || 0),
    }));
    console.log(`assembly view (${name}): ${JSON.stringify(seen)} after ${((Date.now() - t0) / 1000).toFixed(1)} s`);
    const source = video ? 'Understanding the camera' : 'Understanding a synthetic demonstration';
    if (!seen.status.startsWith(source)) fail(`status: ${seen.status}`);
    if (!['screw', 'insert', 'other'].includes(seen.cls)) fail(`class: ${seen.cls}`);
    if (!(Math.abs(seen.sum - 1) < 0.01)) fail(`probabilities sum to ${seen.sum}`);
    // The demonstration's truth is known and shown beside the probabilities.
    if (!video && !/\(truth: (screw|insert|other)\)/.test(seen.p)) fail(`no truth shown: ${seen.p}`);
    await page.click('#asm-finish');
    await page.waitForFunction(() => document.querySelector('[data-testid=asm-status]').textContent.startsWith('Take finished'), null, { timeout: 10000 })
      .catch(() => fail('finishing the take gave no message'));
    if ((await page.locator('[data-testid=asm-segments] li').count()) < 1) fail('no segment listed after the take');
    await page.screenshot({ path: join(out, `${name}.png`), fullPage: true });
    errors.forEach(fail);
  } finally {
    await ctx.close();
    rmSync(dir, { recursive: true, force: true });
  }
}

await run(y4m, 'assembly');
await run(null, 'assembly-nocamera');
if (failures.length) {
  for (const f of failures) console.error(`FAIL: ${f}`);
  process.exit(1);
}
console.log(`assembly: passed in ${((Date.now() - started) / 1000).toFixed(1)} s; screenshots ${join(out, 'assembly.png')}, ${join(out, 'assembly-nocamera.png')}`);
