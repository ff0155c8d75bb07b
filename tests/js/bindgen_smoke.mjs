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
console.log("bindgen smoke: ok");
