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
console.log("bindgen smoke: ok");
