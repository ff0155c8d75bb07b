// Loads the browser's www/pkg module in Node (no browser, no camera) and checks the
// wasm-bindgen API end to end: JS glue ↔ module. Run by tests/tests/bindgen_smoke.rs.
import assert from "node:assert/strict";
import { readFileSync } from "node:fs";

const pkg = process.argv[2];
const m = await import(pkg + "/hrc_wasm.js");
m.initSync({ module: readFileSync(pkg + "/hrc_wasm_bg.wasm") });

const poses = JSON.parse(m.poses_json());
assert.equal(poses.length, 14);
assert.deepEqual(poses.map((p) => p.label).slice(0, 6), ["RA", "RB", "RC", "RD", "RE", "1"]);

const rec = new m.WasmRecognizer();
const w = 64, h = 48;
const grey = new Uint8Array(w * h * 4).fill(40);
const obs = JSON.parse(rec.process_rgba(grey, w, h));
assert.equal(obs.width, w);
assert.equal(obs.height, h);
assert.equal(obs.pose, null);
assert.equal(rec.mask().length, rec.mask_width() * rec.mask_height());
assert.equal(rec.mask_width() * rec.mask_scale() <= w, true);
const rgb = JSON.parse(rec.process_rgb(new Uint8Array(w * h * 3).fill(40), w, h));
assert.equal(rgb.width, w);
assert.throws(() => rec.process_rgba(new Uint8Array(10), w, h), /truncated/);
assert.throws(() => new m.WasmRecognizer("{bad"), /line 1/);
assert.equal(rec.calibrate_rgba(grey, w, h, 0, 0, 10, 10), "null");

const p = new m.WasmProtocol('{"hold_ms":100}');
const start = JSON.parse(p.step('{"op":"start","now":0}'));
assert.deepEqual(start.events, [{ Prompt: "ShowRank" }]);
assert.equal(start.phase, "Rank");
let accepted = false;
for (let t = 20; t <= 200; t += 20) {
  const out = JSON.parse(p.step(JSON.stringify({ op: "frame", now: t, reading: { Pose: "RB" }, confidence: 1 })));
  accepted ||= out.events.some((e) => e.Accepted && e.Accepted.pose === "RB");
}
assert.ok(accepted, "RB held for 180 ms with hold_ms 100 was not accepted");
const observed = JSON.parse(p.step_observed(rec, 240));
assert.equal(observed.phase, "Material");
assert.throws(() => p.step("nope"), /expected/);

// The decision table the page explains with comes from the recogniser's configuration.
const table = JSON.parse(rec.decision_json());
assert.equal(table.thresholds.three_thumb_deg, 100);
const rbRow = table.rows.find((r) => r.above === "RB");
assert.deepEqual([rbRow.segments, rbRow.thumb, rbRow.threshold_deg, rbRow.at_or_below], [3, true, 100, "8"]);

// Calibration: export, load back, bad data refused with the calibration unchanged.
assert.equal(rec.export_calibration(), undefined);
const model = { mean_cb: 105, mean_cr: 150, var_cb: 40, var_cr: 40, cov: -5 };
assert.throws(() => rec.load_calibration(JSON.stringify({ version: 9, model })), /version 9/);
rec.load_calibration(JSON.stringify({ version: 1, model }));
assert.deepEqual(JSON.parse(rec.export_calibration()), { version: 1, model });
assert.throws(() => rec.load_calibration(JSON.stringify({ version: 1, model: { ...model, var_cb: -4 } })), /var_cb/);
assert.throws(() => rec.load_calibration("not json"), /JSON/);
assert.deepEqual(JSON.parse(rec.export_calibration()).model, model);
rec.clear_calibration();
assert.equal(rec.export_calibration(), undefined);
assert.deepEqual(Array.from(m.calibration_box(640, 480)), [250, 168, 390, 311]);

// The empty-scene picture: set from RGBA (and RGB), used, refused when the buffer does not
// fit (the reference kept), of another size, out of date when the light changed, cleared;
// and the page's words for each state.
const { referenceWords, describe } = await import(new URL("../../www/js/explain.js", import.meta.url));
const bg = new m.WasmRecognizer();
assert.equal(bg.has_background(), false);
const scene = new Uint8Array(w * h * 4);
for (let i = 0; i < scene.length; i += 4) scene.set([60 + (i % 97), 90, 120, 255], i);
const words = (o) => referenceWords(o).text;
assert.equal(words(JSON.parse(bg.process_rgba(scene, w, h))), "Empty scene: no picture taken.");
bg.set_background_rgba(scene, w, h);
assert.equal(bg.has_background(), true);
const same = JSON.parse(bg.process_rgba(scene, w, h));
assert.equal(same.mask.background, "used");
assert.equal(same.mask.changed_fraction, 0);
assert.deepEqual(referenceWords(same), { state: "used", changed: "0 %", text: "Empty scene: picture in use — only what changed since it can be your hand." });
assert.match(describe(same), /^Nothing skin-coloured has changed since the picture of the empty scene/);
// A hand read on the closer look at small hands: the sentence says so and what to do.
const small = { candidates: [], hand: { segments: [{}, {}], thumb: false, theta_max_deg: 20 }, threshold_deg: 30, pose: "M2", closer_look: { crop: [10, 10, 120, 160], scale: 1 } };
assert.match(describe(small), /^I see 2 fingers without the thumb.* → M2 \(the hand is small in the picture: read on a closer look; come nearer the camera\)$/);
assert.doesNotMatch(describe({ ...small, closer_look: null }), /closer look/);
assert.throws(() => bg.set_background_rgba(scene.subarray(1), w, h), /truncated|bytes/);
assert.throws(() => bg.set_background_rgb(scene, w, 2 * h), /truncated|bytes/);
assert.equal(JSON.parse(bg.process_rgba(scene, w, h)).mask.background, "used");
const dim = scene.map((v, i) => (i % 4 === 3 ? v : v >> 1));
const stale = JSON.parse(bg.process_rgba(dim, w, h));
assert.equal(stale.mask.background, "stale");
assert.ok(stale.mask.changed_fraction > 0.6, String(stale.mask.changed_fraction));
assert.match(words(stale), /out of date .* Take a new one\.$/);
assert.equal(referenceWords(stale).changed, `${Math.round(100 * stale.mask.changed_fraction)} %`);
const other = JSON.parse(bg.process_rgba(new Uint8Array(32 * 24 * 4).fill(50), 32, 24));
assert.equal(other.mask.background, "other_size");
assert.match(words(other), /another frame size .* Take a new one\.$/);
bg.set_background_rgb(new Uint8Array(w * h * 3).fill(50), w, h);
assert.equal(JSON.parse(bg.process_rgba(scene, w, h)).mask.background, "stale");
bg.clear_background();
assert.equal(bg.has_background(), false);
assert.equal(JSON.parse(bg.process_rgba(scene, w, h)).mask.background, "none");

// The page's arithmetic for the picture: the mean of the frames, and how much moved.
// It counts a change by the recogniser's own background.min_difference and .smoothed.
const { meanFrame, changeRule, movedFraction } = await import(new URL("../../www/js/reference.js", import.meta.url));
assert.deepEqual(Array.from(meanFrame([new Uint8Array([0, 10, 255, 255]), new Uint8Array([1, 20, 255, 255]), new Uint8Array([1, 30, 254, 255])])), [1, 20, 255, 255]);
const config = JSON.parse(rec.config_json());
assert.equal(config.background.min_difference, 10);
assert.equal(config.background.smoothed, true);
assert.equal(config.work_width, 240);
assert.deepEqual(changeRule(rec), { minDifference: 10, smoothed: true });
const coarse = new m.WasmRecognizer('{"background": {"min_difference": 31, "smoothed": false}}');
assert.deepEqual(changeRule(coarse), { minDifference: 31, smoothed: false });
assert.equal(JSON.parse(coarse.config_json()).background.max_changed_fraction, 0.8);
// 10 × 10 frames: a 4 × 4 patch changed by 30 levels in red; a lone pixel changed by 40.
const still = new Uint8ClampedArray(400).fill(100);
const walked = still.slice();
for (let y = 2; y < 6; y++) for (let x = 2; x < 6; x++) walked[(y * 10 + x) * 4] = 130;
walked[(8 * 10 + 8) * 4 + 1] = 140;
assert.equal(movedFraction(still, still, 10, 10, changeRule(rec)), 0);
// Smoothed at 10: the patch and the ring of pixels whose window holds enough of it (a
// window over 3 of its pixels sums 90 = 9 × 10); the lone pixel's windows sum 40 < 90.
const ring = [];
for (let y = 0; y < 10; y++) for (let x = 0; x < 10; x++) {
  let s = 0;
  for (let dy = -1; dy <= 1; dy++) for (let dx = -1; dx <= 1; dx++) {
    const [yy, xx] = [Math.min(Math.max(y + dy, 0), 9), Math.min(Math.max(x + dx, 0), 9)];
    s += (yy >= 2 && yy < 6 && xx >= 2 && xx < 6) ? 30 : 0;
  }
  if (s >= 90) ring.push([x, y]);
}
assert.equal(movedFraction(still, walked, 10, 10, changeRule(rec)), ring.length / 100);
assert.ok(ring.length >= 16 && ring.length < 36, `${ring.length}`);
// Pixel by pixel at 31: only the lone pixel (its 40 reaches 31, the patch's 30 does not).
assert.equal(movedFraction(still, walked, 10, 10, changeRule(coarse)), 1 / 100);
// And the core, comparing the same frames with its reference, counts the same.
for (const r of [rec, coarse]) {
  r.set_background_rgba(still, 10, 10);
  const seen = JSON.parse(r.process_rgba(walked, 10, 10)).mask.changed_fraction;
  assert.ok(Math.abs(seen - movedFraction(still, walked, 10, 10, changeRule(r))) < 1e-6, `${seen}`);
  r.clear_background();
}
assert.equal(movedFraction(new Uint8Array(0), new Uint8Array(0), 0, 0, changeRule(rec)), 0);
assert.throws(() => movedFraction(still, walked, 10, 10), /change rule/);
assert.throws(() => movedFraction(still, walked, undefined, 10, changeRule(rec)), /frame size/);
assert.throws(() => changeRule({ config_json: () => "{}" }), /min_difference is undefined/);
assert.throws(() => changeRule({ config_json: () => '{"background": {"min_difference": 10}}' }), /smoothed is undefined/);
// A configuration out of range is refused, naming the field and its range.
assert.throws(() => new m.WasmRecognizer('{"background": {"min_difference": 0}}'), /background\.min_difference is 0, expected 1 \.\.= 765/);
assert.throws(() => new m.WasmRecognizer('{"wb_max_gain": 0.5}'), /wb_max_gain is 0\.5, expected 1 \.\.= 255/);

// Training: the core's session behind the page's practice.
const tr = new m.WasmTraining('{"hold_ms":100}');
assert.equal(tr.hold_ms(), 100);
assert.equal(tr.next_target(0), "RA");
assert.equal(tr.next_target(1), "RB");
assert.throws(() => tr.begin("R9", 0), /not a pose label/);
tr.begin("RB", 0);
assert.equal(tr.target(), "RB");
rec.process_rgba(grey, w, h);
assert.deepEqual(JSON.parse(tr.observe(rec, 10)), { Waiting: { target: "RB" } });
assert.equal(tr.skip(), "RB");
assert.equal(tr.skip(), undefined);
assert.deepEqual(JSON.parse(tr.observe(rec, 20)), "Idle");
const rows = JSON.parse(tr.scores_json());
assert.equal(rows.length, 14);
assert.deepEqual(rows[1], { pose: "RB", attempts: 1, correct: 0, best_ms: null, mean_ms: null });
const saved = tr.save();
assert.equal(JSON.parse(saved).version, 1);
const back = m.WasmTraining.load(saved);
assert.equal(back.scores_json(), tr.scores_json());
assert.throws(() => m.WasmTraining.load('{"version":0,"scores":[]}'), /version 0/);
assert.throws(() => m.WasmTraining.load('{"RB":{"hits":1}}'), /not valid/);
tr.reset();
assert.equal(JSON.parse(tr.scores_json())[1].attempts, 0);
// The learned second stage: bad bytes refused; the lite model (copied into pkg/ by
// build-wasm.sh when models/ has it) loads, switches on and off, and puts landmarks and
// presence scores into the observation of a hand.
const lrec = new m.WasmRecognizer();
assert.equal(lrec.has_landmark_model(), false);
assert.throws(() => lrec.load_landmark_model(new Uint8Array([1, 2, 3])), /landmark model/);
assert.equal(lrec.uses_landmarks(), false);
let lite = null;
try { lite = readFileSync(pkg + "/hand_landmark_lite.hrcnn"); } catch { lite = null; }
if (lite) {
  lrec.load_landmark_model(lite);
  assert.equal(lrec.uses_landmarks(), true);
  lrec.set_learned_stage(false);
  assert.equal(lrec.uses_landmarks(), false);
  assert.equal(lrec.has_landmark_model(), true);
  lrec.set_learned_stage(true);
  assert.equal(lrec.uses_landmarks(), true);
  lrec.reset_tracking();
  // A skin-coloured blob: the classical stage proposes it, the net scores it.
  const bw = 160, bh = 120;
  const img = new Uint8Array(bw * bh * 4);
  for (let y = 0; y < bh; y++) for (let x = 0; x < bw; x++) {
    const i = (y * bw + x) * 4;
    const skin = (x - 80) ** 2 / 900 + (y - 60) ** 2 / 1600 < 1;
    img.set(skin ? [200, 150, 120, 255] : [40, 60, 90, 255], i);
  }
  const lo = JSON.parse(lrec.process_rgba(img, bw, bh));
  assert.ok(lo.candidates.length > 0, "no candidate in the skin blob");
  assert.ok(lo.candidates.some((c) => typeof c.presence === "number"), JSON.stringify(lo.candidates));
  lrec.unload_landmark_model();
  assert.equal(lrec.uses_landmarks(), false);
  assert.equal(JSON.parse(lrec.process_rgba(img, bw, bh)).candidates.every((c) => c.presence == null), true);
  console.log("bindgen smoke: learned stage loaded, scored the candidates, unloaded");
} else {
  console.log("NOTICE: no pkg/hand_landmark_lite.hrcnn (scripts/fetch-model.sh, then scripts/build-wasm.sh)");
}
console.log("bindgen smoke: ok");
