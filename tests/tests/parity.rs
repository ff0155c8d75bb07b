//! Native vs wasm parity: the browser's module, run under wasmtime through its C ABI, must
//! return byte-identical JSON to the native core's `serde_json` output for the same frames
//! and the same protocol trace. With the learned second stage installed (the lite landmark
//! model, loaded into both through `hrc_load_model`), the observations — landmarks and
//! presence scores included — must be byte-identical too. So must they when frames are
//! read against a reference of the empty scene (`hrc_set_background`): used, out of date
//! (the light changed), of another size, refused, cleared. The servo packets of the
//! planner's arm commands (`hrc_arm_packets`) must be byte-identical too, refusals included.
//! So must the assembly-parts path: the library of the built-in parts (`hrc_parts_load`),
//! the parts found in synthetic table scenes (`hrc_parts_detect`, every float exact) and the
//! scenes themselves (`hrc_parts_scene`).

use hrc_core::arm::{JointAngles, ServoProfile};
use hrc_core::image::ImageView;
use hrc_core::planner::ArmCommand;
use hrc_core::pose::Pose;
use hrc_core::protocol::{ProtocolConfig, Reading, TwoPose};
use hrc_core::recognizer::{LandmarkNet, Recognizer};
use hrc_core::synth::{render, render_background, Difficulty, SceneSpec};
use hrc_core::time::Millis;
use hrc_tests::{locate_or_build_module, WasmSession};
use hrc_wasm::{
    arm_packets, format_from_code, protocol_step, training_step, ArmInput, CallError, Practice,
    ProtocolInput, TrainingInput, FORMAT_BGRA8, FORMAT_RGB8, FORMAT_RGBA8, FORMAT_YUYV,
};
use std::path::{Path, PathBuf};

/// One frame as the host hands it over.
struct Frame {
    name: String,
    data: Vec<u8>,
    width: u32,
    height: u32,
    format: u32,
}

fn rgb_to_4(rgb: &[u8], bgra: bool) -> Vec<u8> {
    rgb.chunks_exact(3)
        .flat_map(|p| {
            if bgra {
                [p[2], p[1], p[0], 255]
            } else {
                [p[0], p[1], p[2], 255]
            }
        })
        .collect()
}

/// RGB → YUYV 4:2:2 with BT.601 integer maths (the test only needs plausible bytes).
fn rgb_to_yuyv(rgb: &[u8], width: u32) -> Vec<u8> {
    let y = |p: &[u8]| ((66 * p[0] as i32 + 129 * p[1] as i32 + 25 * p[2] as i32 + 128) >> 8) + 16;
    let u =
        |p: &[u8]| ((-38 * p[0] as i32 - 74 * p[1] as i32 + 112 * p[2] as i32 + 128) >> 8) + 128;
    let v = |p: &[u8]| ((112 * p[0] as i32 - 94 * p[1] as i32 - 18 * p[2] as i32 + 128) >> 8) + 128;
    let mut out = Vec::with_capacity(rgb.len() / 3 * 2);
    for row in rgb.chunks_exact(width as usize * 3) {
        for pair in row.chunks_exact(6) {
            let (a, b) = (&pair[..3], &pair[3..]);
            for val in [y(a), u(a), y(b), v(a)] {
                out.push(val.clamp(0, 255) as u8);
            }
        }
    }
    out
}

/// 15 subjects (the 14 poses and a fist) × Typical and Hard × 10 seeds = 300 frames, in
/// two sizes and all four pixel formats.
fn synthetic_frames() -> Vec<Frame> {
    let mut frames = Vec::new();
    let subjects: Vec<Option<Pose>> = Pose::ALL.iter().copied().map(Some).chain([None]).collect();
    let mut rgb = Vec::new();
    for (di, difficulty) in [Difficulty::Typical, Difficulty::Hard]
        .into_iter()
        .enumerate()
    {
        for (pi, pose) in subjects.iter().enumerate() {
            for seed in 0..10u64 {
                let (w, h) = if seed % 3 == 2 {
                    (640, 480)
                } else {
                    (320, 240)
                };
                let spec = SceneSpec::sample(
                    seed * 1000 + pi as u64 * 10 + di as u64,
                    *pose,
                    w,
                    h,
                    difficulty,
                );
                render(&spec, &mut rgb);
                let (w, h) = spec.effective_size();
                let format = [
                    FORMAT_RGB8,
                    FORMAT_RGBA8,
                    FORMAT_RGBA8,
                    FORMAT_BGRA8,
                    FORMAT_YUYV,
                ][seed as usize % 5];
                let data = match format {
                    FORMAT_RGBA8 => rgb_to_4(&rgb, false),
                    FORMAT_BGRA8 => rgb_to_4(&rgb, true),
                    FORMAT_YUYV => rgb_to_yuyv(&rgb, w),
                    _ => rgb.clone(),
                };
                let label = pose.map_or("fist", Pose::label);
                frames.push(Frame {
                    name: format!("synth {difficulty:?} {label} seed {seed} fmt {format}"),
                    data,
                    width: w,
                    height: h,
                    format,
                });
            }
        }
    }
    frames
}

fn data_dir() -> PathBuf {
    match std::env::var_os("HRC_DATA") {
        Some(d) => PathBuf::from(d),
        None => hrc_tests::workspace_root().join("../shared/data"),
    }
}

/// Every image under `../shared/data/*/images`, as RGB (even ones) or RGBA (odd ones).
fn data_frames() -> Vec<Frame> {
    data_frames_every(1)
}

/// Every `step`-th image (in name order) of each set under `../shared/data/*/images`.
fn data_frames_every(step: usize) -> Vec<Frame> {
    let dir = data_dir();
    let mut paths: Vec<PathBuf> = Vec::new();
    for set in ["asl-digits", "webcam-scenes"] {
        let Ok(rd) = std::fs::read_dir(dir.join(set).join("images")) else {
            continue;
        };
        let mut set_paths: Vec<PathBuf> = rd
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| {
                p.extension()
                    .and_then(|e| e.to_str())
                    .is_some_and(|e| e.eq_ignore_ascii_case("jpg") || e.eq_ignore_ascii_case("png"))
            })
            .collect();
        set_paths.sort();
        paths.extend(set_paths.into_iter().step_by(step.max(1)));
    }
    paths.sort();
    if paths.is_empty() {
        println!(
            "NOTICE: no images under {} (set HRC_DATA); parity runs on synthetic frames only",
            dir.display()
        );
    }
    paths
        .iter()
        .enumerate()
        .filter_map(|(i, p)| decode(p, i % 2 == 1))
        .collect()
}

fn decode(path: &Path, rgba: bool) -> Option<Frame> {
    let img = match image::open(path) {
        Ok(i) => i,
        Err(e) => {
            println!("NOTICE: skipping {}: {e}", path.display());
            return None;
        }
    };
    let (width, height) = (img.width(), img.height());
    let (data, format) = if rgba {
        (img.to_rgba8().into_raw(), FORMAT_RGBA8)
    } else {
        (img.to_rgb8().into_raw(), FORMAT_RGB8)
    };
    Some(Frame {
        name: path.display().to_string(),
        data,
        width,
        height,
        format,
    })
}

/// Bad frames: each must give the same JSON error object on both sides.
fn bad_frames() -> Vec<Frame> {
    let f = |name: &str, len: usize, width, height, format| Frame {
        name: name.to_string(),
        data: vec![90; len],
        width,
        height,
        format,
    };
    vec![
        f("truncated rgba", 320 * 240 * 4 - 1, 320, 240, FORMAT_RGBA8),
        f("empty", 0, 0, 0, FORMAT_RGB8),
        f("zero height", 30, 10, 0, FORMAT_RGB8),
        f("too large", 64, 100_000, 3, FORMAT_RGBA8),
        f("huge both", 64, u32::MAX, u32::MAX, FORMAT_RGBA8),
        f("odd yuyv", 3 * 2 * 2, 3, 2, FORMAT_YUYV),
        f("unknown format", 48, 4, 4, 7),
        f("tiny", 3, 1, 1, FORMAT_RGB8),
    ]
}

/// The native side: the core's recogniser and `serde_json`, nothing from the wasm crate
/// but its error type.
struct Native {
    recognizer: Recognizer,
    protocol: TwoPose,
    practice: Practice,
    processed: bool,
}

impl Native {
    fn new() -> Native {
        Native {
            recognizer: Recognizer::default(),
            protocol: TwoPose::new(ProtocolConfig::default()),
            practice: Practice::default(),
            processed: false,
        }
    }

    fn train(&mut self, input: &[u8]) -> Vec<u8> {
        let result = serde_json::from_slice::<TrainingInput>(input)
            .map_err(|e| CallError::BadJson(e.to_string()))
            .and_then(|i| {
                let last = self.processed.then(|| self.recognizer.observation());
                training_step(&mut self.practice, i, last)
            });
        match result {
            Ok(out) => serde_json::to_vec(&out).unwrap(),
            Err(e) => serde_json::to_vec(&e.report()).unwrap(),
        }
    }

    fn process(&mut self, f: &Frame) -> Vec<u8> {
        let Some(format) = format_from_code(f.format) else {
            let e = CallError::UnknownFormat { code: f.format };
            return serde_json::to_vec(&e.report()).unwrap();
        };
        match ImageView::packed(&f.data, f.width, f.height, format) {
            Ok(view) => {
                self.processed = true;
                serde_json::to_vec(self.recognizer.process(&view)).unwrap()
            }
            Err(e) => serde_json::to_vec(&CallError::View(e).report()).unwrap(),
        }
    }

    /// The native twin of `hrc_set_background`: `None` when set, else the error report.
    fn set_background(&mut self, f: &Frame) -> Option<Vec<u8>> {
        let Some(format) = format_from_code(f.format) else {
            let e = CallError::UnknownFormat { code: f.format };
            return Some(serde_json::to_vec(&e.report()).unwrap());
        };
        match ImageView::packed(&f.data, f.width, f.height, format) {
            Ok(view) => {
                self.recognizer.set_background(&view);
                None
            }
            Err(e) => Some(serde_json::to_vec(&CallError::View(e).report()).unwrap()),
        }
    }

    fn step(&mut self, input: &[u8]) -> Vec<u8> {
        match serde_json::from_slice::<ProtocolInput>(input) {
            Ok(i) => {
                let last = self.processed.then(|| self.recognizer.observation());
                serde_json::to_vec(&protocol_step(&mut self.protocol, i, last)).unwrap()
            }
            Err(e) => serde_json::to_vec(&CallError::BadJson(e.to_string()).report()).unwrap(),
        }
    }
}

/// The converted lite landmark model (`scripts/fetch-model.sh`), or a printed notice.
fn lite_model() -> Option<Vec<u8>> {
    let p = hrc_tests::workspace_root().join("models/hand_landmark_lite.hrcnn");
    match std::fs::read(&p) {
        Ok(b) => Some(b),
        Err(e) => {
            println!(
                "SKIP: {} unreadable ({e}); run scripts/fetch-model.sh. \
                 The learned stage's parity is not checked",
                p.display()
            );
            None
        }
    }
}

/// A video-like run: one clean synthetic open palm drifting right and turning a little,
/// frame by frame, so the learned stage tracks the hand from frame to frame.
fn drifting_sequence(frames: usize) -> Vec<Frame> {
    let mut rgb = Vec::new();
    (0..frames)
        .map(|i| {
            let mut spec = SceneSpec::sample(41, Some(Pose::M5), 320, 240, Difficulty::Clean);
            spec.centre.0 += 3.0 * i as f32;
            spec.tilt_deg += 1.5 * i as f32;
            render(&spec, &mut rgb);
            let (w, h) = spec.effective_size();
            Frame {
                name: format!("drifting palm frame {i}"),
                data: rgb.clone(),
                width: w,
                height: h,
                format: FORMAT_RGB8,
            }
        })
        .collect()
}

/// Still synthetic frames for the learned stage: a spread of poses and difficulties.
fn synthetic_stills(n: usize) -> Vec<Frame> {
    synthetic_frames()
        .into_iter()
        .step_by(300 / n.max(1))
        .take(n)
        .collect()
}

#[derive(Default)]
struct Tally {
    identical: usize,
    different: Vec<String>,
}

impl Tally {
    /// Fails with every difference listed, if there is one.
    fn assert_identical(&self) {
        assert!(
            self.different.is_empty(),
            "{} outputs differ:\n{}",
            self.different.len(),
            self.different.join("\n")
        );
    }

    fn compare(&mut self, what: &str, native: &[u8], wasm: &[u8]) {
        if native == wasm {
            self.identical += 1;
            return;
        }
        let at = native
            .iter()
            .zip(wasm)
            .position(|(a, b)| a != b)
            .unwrap_or(native.len().min(wasm.len()));
        let ctx = |b: &[u8]| {
            String::from_utf8_lossy(&b[at.saturating_sub(40)..(at + 40).min(b.len())]).into_owned()
        };
        self.different.push(format!(
            "{what}: first difference at byte {at} (native {} bytes, wasm {} bytes)\n  native …{}…\n  wasm   …{}…",
            native.len(),
            wasm.len(),
            ctx(native),
            ctx(wasm)
        ));
    }
}

fn load() -> Option<WasmSession> {
    let Some(choice) = locate_or_build_module().expect("building or finding the wasm module")
    else {
        println!(
            "SKIP: the wasm32-unknown-unknown target is not installed \
             (rustup target add wasm32-unknown-unknown); no parity checked"
        );
        return None;
    };
    println!("{}", choice.note);
    Some(WasmSession::load(&choice.path).expect("loading the wasm module under wasmtime"))
}

/// A protocol trace exercising every input kind: a full answer, a wrong kind, a fist
/// cancel, timeouts up to unresolved, `observed` readings of real frames, bad JSON.
fn protocol_trace(frames: &[Frame]) -> Vec<TraceItem<'_>> {
    let mut t = Vec::new();
    let js = |i: &ProtocolInput| TraceItem::Step(serde_json::to_vec(i).unwrap());
    let frame = |now: u64, reading: Reading, confidence: f32| ProtocolInput::Frame {
        now: Millis(now),
        reading,
        confidence,
    };
    t.push(js(&ProtocolInput::Configure {
        config: ProtocolConfig {
            hold_ms: 400,
            phase_timeout_ms: 3000,
            ..ProtocolConfig::default()
        },
    }));
    t.push(js(&ProtocolInput::Start { now: Millis(0) }));
    let mut now = 0;
    let hold = |t: &mut Vec<TraceItem>, now: &mut u64, reading: Reading, ms: u64, conf: f32| {
        let end = *now + ms;
        while *now < end {
            *now += 33;
            t.push(js(&frame(*now, reading, conf)));
        }
    };
    hold(&mut t, &mut now, Reading::Pose(Pose::M4), 600, 0.9); // wrong kind
    hold(&mut t, &mut now, Reading::Pose(Pose::RC), 500, 0.8); // accepted rank
    hold(&mut t, &mut now, Reading::NoHand, 200, 0.0);
    hold(&mut t, &mut now, Reading::Pose(Pose::M7), 100, 0.3); // low confidence
    hold(&mut t, &mut now, Reading::Fist, 1700, 0.9); // cancel
    hold(&mut t, &mut now, Reading::Pose(Pose::RA), 500, 0.95);
    hold(&mut t, &mut now, Reading::NoHand, 100, 0.0);
    hold(&mut t, &mut now, Reading::Pose(Pose::M9), 500, 0.7); // result
    t.push(TraceItem::Step(br#"{"op":"start","now":"soon"}"#.to_vec()));
    t.push(TraceItem::Step(b"not json".to_vec()));
    t.push(js(&ProtocolInput::Start { now: Millis(now) }));
    // Real frames, read through `observed`.
    for f in frames.iter().take(60) {
        now += 33;
        t.push(TraceItem::Process(f));
        t.push(js(&ProtocolInput::Observed { now: Millis(now) }));
    }
    for k in 1..=4 {
        t.push(js(&ProtocolInput::Timeout {
            now: Millis(now + k * 3100),
        }));
    }
    t.push(js(&ProtocolInput::Reset));
    t.push(js(&frame(now + 20_000, Reading::Pose(Pose::RB), 1.0)));
    t
}

/// A practice trace: holds confirmed through dropouts, broken by other poses and low
/// confidence, skips, next-target choices, `observed` readings of real frames, saved states
/// loaded (good, of another version, malformed), reset, bad JSON.
fn training_trace(frames: &[Frame]) -> Vec<TraceItem<'_>> {
    let mut t = Vec::new();
    let js = |i: &TrainingInput| TraceItem::Train(serde_json::to_vec(i).unwrap());
    t.push(js(&TrainingInput::Configure {
        config: ProtocolConfig {
            hold_ms: 400,
            ..ProtocolConfig::default()
        },
    }));
    t.push(js(&TrainingInput::Next { counter: 0 }));
    let mut now = 0;
    let hold = |t: &mut Vec<TraceItem>, now: &mut u64, reading: Reading, ms: u64, conf: f32| {
        let end = *now + ms;
        while *now < end {
            *now += 33;
            t.push(js(&TrainingInput::Frame {
                now: Millis(*now),
                reading,
                confidence: conf,
            }));
        }
    };
    t.push(js(&TrainingInput::Begin {
        pose: Pose::RB,
        now: Millis(now),
    }));
    hold(&mut t, &mut now, Reading::Pose(Pose::RB), 200, 0.9);
    hold(&mut t, &mut now, Reading::NoHand, 60, 0.0); // a dropout within the gap
    hold(&mut t, &mut now, Reading::Pose(Pose::RB), 300, 0.9); // confirmed
    t.push(js(&TrainingInput::Begin {
        pose: Pose::M8,
        now: Millis(now),
    }));
    hold(&mut t, &mut now, Reading::Pose(Pose::M8), 200, 0.9);
    hold(&mut t, &mut now, Reading::Pose(Pose::RB), 200, 0.9); // its twin breaks the hold
    hold(&mut t, &mut now, Reading::Pose(Pose::M8), 300, 0.2); // too unsure to count
    hold(&mut t, &mut now, Reading::Fist, 300, 0.9); // a long gap
    hold(&mut t, &mut now, Reading::Pose(Pose::M8), 500, 0.8); // confirmed
    for (pose, counter) in [(Pose::M2, 1), (Pose::RE, 2)] {
        t.push(js(&TrainingInput::Begin {
            pose,
            now: Millis(now),
        }));
        t.push(js(&TrainingInput::Skip));
        t.push(js(&TrainingInput::Next { counter }));
    }
    t.push(js(&TrainingInput::Skip));
    // Real frames, read through `observed`, at whatever pose they show.
    for f in frames.iter().step_by(5).take(40) {
        now += 33;
        t.push(TraceItem::Process(f));
        t.push(js(&TrainingInput::Begin {
            pose: Pose::M5,
            now: Millis(now),
        }));
        t.push(js(&TrainingInput::Observed { now: Millis(now) }));
    }
    t.push(js(&TrainingInput::Load {
        state: String::from(r#"{"version":2,"scores":[]}"#),
    }));
    t.push(js(&TrainingInput::Load {
        state: String::from(r#"{"RB":{"hits":1,"tries":2}}"#),
    }));
    t.push(js(&TrainingInput::Load {
        state: String::from(
            r#"{"version":1,"scores":[{"pose":"RB","attempts":3,"correct":4,"best_ms":9,"total_ms":90}]}"#,
        ),
    }));
    t.push(js(&TrainingInput::Load {
        state: String::from(
            r#"{"version":1,"scores":[{"pose":"RB","attempts":3,"correct":2,"best_ms":900,"total_ms":2000}]}"#,
        ),
    }));
    t.push(js(&TrainingInput::Next { counter: 7 }));
    t.push(js(&TrainingInput::Reset));
    t.push(TraceItem::Train(
        b"{\"op\":\"begin\",\"pose\":\"R9\",\"now\":0}".to_vec(),
    ));
    t.push(TraceItem::Train(b"not json".to_vec()));
    t.push(js(&TrainingInput::Frame {
        now: Millis(now + 10),
        reading: Reading::Pose(Pose::RA),
        confidence: 1.0,
    }));
    t
}

enum TraceItem<'a> {
    Step(Vec<u8>),
    Train(Vec<u8>),
    Process(&'a Frame),
}

#[test]
fn wasm_matches_native_byte_for_byte() {
    let Some(mut wasm) = load() else {
        return;
    };
    let mut native = Native::new();
    let mut tally = Tally::default();

    let synth = synthetic_frames();
    let real = data_frames();
    let bad = bad_frames();
    for f in synth.iter().chain(&real).chain(&bad) {
        let w = wasm
            .process(&f.data, f.width, f.height, f.format)
            .unwrap_or_else(|e| panic!("{}: wasm call failed: {e:#}", f.name));
        tally.compare(&f.name, &native.process(f), &w);
    }
    let frames_checked = synth.len() + real.len() + bad.len();
    // A null pointer with a length.
    let w = wasm.process_raw(0, 12, 2, 2, FORMAT_RGB8).unwrap();
    let n = serde_json::to_vec(&CallError::NullInput { len: 12 }.report()).unwrap();
    tally.compare("null input", &n, &w);

    let mut trace = protocol_trace(&synth);
    trace.extend(training_trace(&synth));
    let (mut steps, mut train_steps) = (0, 0);
    for (i, item) in trace.iter().enumerate() {
        match item {
            TraceItem::Process(f) => {
                let w = wasm.process(&f.data, f.width, f.height, f.format).unwrap();
                tally.compare(&format!("trace {i}: {}", f.name), &native.process(f), &w);
            }
            TraceItem::Step(input) => {
                steps += 1;
                let w = wasm.protocol_step(input).unwrap();
                tally.compare(
                    &format!("trace {i}: {}", String::from_utf8_lossy(input)),
                    &native.step(input),
                    &w,
                );
            }
            TraceItem::Train(input) => {
                train_steps += 1;
                let w = wasm.training_step(input).unwrap();
                tally.compare(
                    &format!("trace {i}: {}", String::from_utf8_lossy(input)),
                    &native.train(input),
                    &w,
                );
            }
        }
    }
    println!(
        "parity: {} of {} outputs byte-identical ({} synthetic + {} data-set + {} bad frames, \
         1 null input, {} protocol steps, {} training steps and {} trace frames)",
        tally.identical,
        tally.identical + tally.different.len(),
        synth.len(),
        real.len(),
        bad.len(),
        steps,
        train_steps,
        trace.len() - steps - train_steps
    );
    assert!(
        frames_checked >= 300,
        "only {frames_checked} frames checked"
    );
    tally.assert_identical();
}

/// The learned second stage (lite model) gives byte-identical observations — landmarks and
/// presence included — natively and in the wasm module: stills searched afresh each
/// (tracking reset), then a video-like run tracked from frame to frame.
#[test]
fn learned_stage_wasm_matches_native_byte_for_byte() {
    let t0 = std::time::Instant::now();
    let Some(model) = lite_model() else {
        return;
    };
    let Some(mut wasm) = load() else {
        return;
    };
    let mut native = Native::new();
    let mut tally = Tally::default();

    // Bad model bytes: the same report, and the classical stage stays alone.
    let bad = &model[..model.len() / 3];
    let w = wasm
        .load_model(bad)
        .unwrap()
        .expect("a truncated model is refused");
    let e = LandmarkNet::from_bytes(bad).expect_err("a truncated model is refused");
    let n = serde_json::to_vec(&CallError::Model(e).report()).unwrap();
    tally.compare("truncated model", &n, &w);

    assert_eq!(wasm.load_model(&model).unwrap(), None, "hrc_load_model");
    native
        .recognizer
        .set_landmark_net(Some(LandmarkNet::from_bytes(&model).unwrap()));
    assert!(native.recognizer.uses_landmarks());

    let real = data_frames_every(20);
    if real.is_empty() {
        println!(
            "NOTICE: no data-set photos; the learned stage is checked on synthetic frames only"
        );
    }
    let stills = synthetic_stills(12);
    let (mut with_landmarks, mut with_presence) = (0, 0);
    let mut count = |json: &[u8]| {
        let s = String::from_utf8_lossy(json);
        with_landmarks += usize::from(s.contains("\"landmarks\":{"));
        with_presence += usize::from(
            s.match_indices("\"presence\":")
                .any(|(i, m)| !s[i + m.len()..].starts_with("null")),
        );
    };
    for f in real.iter().chain(&stills) {
        wasm.reset_tracking().unwrap();
        native.recognizer.reset_tracking();
        let w = wasm
            .process(&f.data, f.width, f.height, f.format)
            .unwrap_or_else(|e| panic!("{}: wasm call failed: {e:#}", f.name));
        let n = native.process(f);
        count(&n);
        tally.compare(&f.name, &n, &w);
    }
    wasm.reset_tracking().unwrap();
    native.recognizer.reset_tracking();
    let sequence = drifting_sequence(10);
    let mut tracked = 0;
    for f in &sequence {
        let w = wasm.process(&f.data, f.width, f.height, f.format).unwrap();
        let n = native.process(f);
        count(&n);
        tracked += usize::from(String::from_utf8_lossy(&n).contains("\"tracked\":true"));
        tally.compare(&f.name, &n, &w);
    }
    let frames = real.len() + stills.len() + sequence.len();
    println!(
        "learned-stage parity: {} of {} outputs byte-identical ({} data-set photos, {} synthetic \
         stills, {} tracked-sequence frames of which {tracked} tracked, 1 bad model); \
         {with_landmarks} frames with landmarks, {with_presence} with presence scores; {:.1} s",
        tally.identical,
        tally.identical + tally.different.len(),
        real.len(),
        stills.len(),
        sequence.len(),
        t0.elapsed().as_secs_f64()
    );
    assert!(frames >= 40, "only {frames} frames checked");
    // Parity of a stage that never produced anything would say little.
    assert!(
        with_landmarks > 0 && with_presence > 0,
        "the learned stage never ran"
    );
    tally.assert_identical();
}

/// Packed RGB in the pixel format `format`.
fn in_format(rgb: &[u8], width: u32, format: u32) -> Vec<u8> {
    match format {
        FORMAT_RGBA8 => rgb_to_4(rgb, false),
        FORMAT_BGRA8 => rgb_to_4(rgb, true),
        FORMAT_YUYV => rgb_to_yuyv(rgb, width),
        _ => rgb.to_vec(),
    }
}

/// A synthetic frame and the reference of its empty room (`render_background`), in the
/// same size and format.
struct WithRoom {
    frame: Frame,
    room: Frame,
}

/// 15 subjects × 4 seeds of Typical (skin-coloured walls, doors, people) and 15 × 1 of
/// Hard, each with its empty room; a quarter at 640 × 480, all four pixel formats.
fn frames_with_rooms() -> Vec<WithRoom> {
    let subjects: Vec<Option<Pose>> = Pose::ALL.iter().copied().map(Some).chain([None]).collect();
    let (mut rgb, mut room) = (Vec::new(), Vec::new());
    let mut out = Vec::new();
    for (difficulty, seeds) in [(Difficulty::Typical, 0..4u64), (Difficulty::Hard, 4..5)] {
        for (pi, pose) in subjects.iter().enumerate() {
            for seed in seeds.clone() {
                let k = pi as u64 + seed;
                let (w, h) = if k % 4 == 3 { (640, 480) } else { (320, 240) };
                let spec =
                    SceneSpec::sample(7_000 + seed * 100 + pi as u64, *pose, w, h, difficulty);
                render(&spec, &mut rgb);
                render_background(&spec, &mut room);
                let (w, h) = spec.effective_size();
                let format = [FORMAT_RGB8, FORMAT_RGBA8, FORMAT_BGRA8, FORMAT_YUYV][k as usize % 4];
                let name = format!(
                    "room {difficulty:?} {} seed {seed} fmt {format}",
                    pose.map_or("fist", Pose::label)
                );
                let frame = |name: String, rgb: &[u8]| Frame {
                    name,
                    data: in_format(rgb, w, format),
                    width: w,
                    height: h,
                    format,
                };
                out.push(WithRoom {
                    frame: frame(name.clone(), &rgb),
                    room: frame(format!("{name} (empty room)"), &room),
                });
            }
        }
    }
    out
}

/// Frames read against a reference of the empty scene give byte-identical observations
/// natively and in the wasm module (which has the simd128 paths), in every state the
/// reference can be in: used (each frame against its own room, the empty room itself),
/// out of date (the light went down), of another size, after a
/// refused reference (kept), and cleared. Without and, when the lite model is here, with
/// the learned stage (whose working size has its own reduced reference).
#[test]
fn background_wasm_matches_native_byte_for_byte() {
    let Some(mut wasm) = load() else {
        return;
    };
    let mut native = Native::new();
    let mut tally = Tally::default();
    let cases = frames_with_rooms();
    let mut seen = std::collections::BTreeMap::<&str, usize>::new();
    let mut states = |json: &[u8]| {
        let s = String::from_utf8_lossy(json);
        for state in ["none", "used", "stale", "other_size"] {
            if s.contains(&format!("\"background\":\"{state}\"")) {
                *seen.entry(state).or_default() += 1;
            }
        }
    };
    let (mut changed_reading, mut own_room_stale) = (0, 0);
    let mut compare =
        |tally: &mut Tally, wasm: &mut WasmSession, native: &mut Native, f: &Frame| {
            let w = wasm
                .process(&f.data, f.width, f.height, f.format)
                .unwrap_or_else(|e| panic!("{}: wasm call failed: {e:#}", f.name));
            let n = native.process(f);
            states(&n);
            tally.compare(&f.name, &n, &w);
            n
        };
    let set = |tally: &mut Tally, wasm: &mut WasmSession, native: &mut Native, f: &Frame| {
        let w = wasm
            .set_background(&f.data, f.width, f.height, f.format)
            .unwrap_or_else(|e| panic!("{}: wasm call failed: {e:#}", f.name));
        let n = native.set_background(f);
        let what = format!("set background {}", f.name);
        match (&n, &w) {
            (None, None) => tally.compare(&what, b"set", b"set"),
            (Some(n), Some(w)) => tally.compare(&what, n, w),
            _ => tally.compare(
                &what,
                format!("{n:?}").as_bytes(),
                format!("{w:?}").as_bytes(),
            ),
        }
        n
    };

    for (i, c) in cases.iter().enumerate() {
        // The plain reading first (no reference), then against the empty room.
        wasm.clear_background().unwrap();
        native.recognizer.clear_background();
        let plain = compare(&mut tally, &mut wasm, &mut native, &c.frame);
        assert_eq!(
            set(&mut tally, &mut wasm, &mut native, &c.room),
            None,
            "{}",
            c.room.name
        );
        let used = compare(&mut tally, &mut wasm, &mut native, &c.frame);
        changed_reading += usize::from(reading(&used) != reading(&plain));
        // Hard's sensor noise (fresh in each render) makes most of its frames differ from
        // their own room: out of date, not used. Counted, so the log shows it.
        own_room_stale += usize::from(String::from_utf8_lossy(&used).contains("\"stale\""));
        if i % 5 == 0 {
            // The empty room itself: nothing changed, nothing is skin.
            compare(&mut tally, &mut wasm, &mut native, &c.room);
        }
        if i % 6 == 1 {
            // The light went down: everything changed, the reference is out of date.
            let dark = Frame {
                name: format!("{} darkened", c.frame.name),
                data: c.frame.data.iter().map(|&v| v / 2).collect(),
                ..clone_frame(&c.frame)
            };
            compare(&mut tally, &mut wasm, &mut native, &dark);
        }
        if i % 6 == 2 {
            // A frame of the next case, of another size or room, against this room.
            compare(
                &mut tally,
                &mut wasm,
                &mut native,
                &cases[(i + 1) % cases.len()].frame,
            );
        }
        if i % 10 == 3 {
            // Refused references (too short, unknown format, null pointer) keep this one.
            let short = Frame {
                name: format!("{} truncated", c.room.name),
                data: c.room.data[..c.room.data.len() - 1].to_vec(),
                ..clone_frame(&c.room)
            };
            assert!(set(&mut tally, &mut wasm, &mut native, &short).is_some());
            let odd = Frame {
                name: format!("{} unknown format", c.room.name),
                format: 9,
                ..clone_frame(&c.room)
            };
            assert!(set(&mut tally, &mut wasm, &mut native, &odd).is_some());
            let w = wasm.set_background_raw(0, 12, 2, 2, FORMAT_RGB8).unwrap();
            let n = serde_json::to_vec(&CallError::NullInput { len: 12 }.report()).unwrap();
            tally.compare("set background null input", &n, &w.unwrap_or_default());
            let again = compare(&mut tally, &mut wasm, &mut native, &c.frame);
            assert_eq!(
                again, used,
                "{}: a refused reference changed the reading",
                c.frame.name
            );
        }
    }

    // The learned stage (its own, coarser working size) against the empty room.
    let mut learned = 0;
    if let Some(model) = lite_model() {
        assert_eq!(wasm.load_model(&model).unwrap(), None, "hrc_load_model");
        native
            .recognizer
            .set_landmark_net(Some(LandmarkNet::from_bytes(&model).unwrap()));
        for c in cases.iter().step_by(8) {
            wasm.reset_tracking().unwrap();
            native.recognizer.reset_tracking();
            assert_eq!(set(&mut tally, &mut wasm, &mut native, &c.room), None);
            compare(&mut tally, &mut wasm, &mut native, &c.frame);
            learned += 1;
        }
    }
    wasm.clear_background().unwrap();
    native.recognizer.clear_background();
    compare(&mut tally, &mut wasm, &mut native, &cases[0].frame);

    println!(
        "background parity: {} of {} outputs byte-identical ({} frames with their empty \
         rooms, {learned} of them with the learned stage); states seen {seen:?}; the \
         reference changed the reading (pose or why none) of {changed_reading} of {} frames; \
         {own_room_stale} frames found their own room out of date",
        tally.identical,
        tally.identical + tally.different.len(),
        cases.len(),
        cases.len()
    );
    for state in ["none", "used", "stale", "other_size"] {
        assert!(
            seen.get(state).copied().unwrap_or(0) > 0,
            "no frame was {state}: {seen:?}"
        );
    }
    // A reference that never changed a reading would make this parity say little.
    assert!(
        changed_reading * 4 > cases.len(),
        "the reference changed only {changed_reading} readings"
    );
    tally.assert_identical();
}

/// The pose read and why there is none, from an observation's JSON.
fn reading(json: &[u8]) -> (serde_json::Value, serde_json::Value) {
    let v: serde_json::Value = serde_json::from_slice(json).unwrap();
    (v["pose"].clone(), v["no_pose"].clone())
}

fn clone_frame(f: &Frame) -> Frame {
    Frame {
        name: f.name.clone(),
        data: f.data.clone(),
        width: f.width,
        height: f.height,
        format: f.format,
    }
}

/// The trace must actually reach the outcomes it is meant to exercise, or its parity says
/// little.
/// The arm commands of a cycle through the station's core (torque on, moves, the gripper
/// closing and opening, a hold, torque off), one move outside the joint limits: the same
/// packets, and the same refusal, from the native core and from the wasm module.
#[test]
fn arm_packets_wasm_matches_native_byte_for_byte() {
    let Some(mut wasm) = load() else {
        return;
    };
    let profile = ServoProfile {
        velocity: [1300, 1300, 900, 600],
        acceleration: [300, 300, 200, 150],
    };
    let move_to = |goal: [f32; 4]| ArmCommand::MoveJoints {
        goal: JointAngles(goal),
        profile_velocity: profile.velocity,
        profile_acceleration: profile.acceleration,
        duration_ms: 1300,
    };
    let gripper = |ticks: i32| ArmCommand::Gripper {
        opening_mm: hrc_core::arm::gripper_ticks_to_mm(ticks),
        ticks,
    };
    let input = ArmInput {
        ids: Default::default(),
        limits: Default::default(),
        present_ticks: Some([2100, 1396, 2504, 2244, 3126]),
        commands: vec![
            ArmCommand::TorqueOn,
            move_to([0.0, -1.0, 0.7, 0.3]),
            gripper(hrc_core::arm::gripper_mm_to_ticks(80.0)),
            move_to([0.31, 0.52, -0.4, 1.1]),
            // Joint 3 past its upper limit (1.3823 rad): refused on both sides.
            move_to([0.0, 0.0, 1.4, 0.0]),
            gripper(hrc_core::arm::gripper_mm_to_ticks(30.0)),
            ArmCommand::HoldPosition,
            move_to([-2.5, -1.2, -0.9, -1.6]),
            ArmCommand::TorqueOff,
        ],
    };
    let json = serde_json::to_vec(&input).unwrap();
    let native = serde_json::to_vec(&arm_packets(&input)).unwrap();
    let w = wasm.arm_packets(&json).unwrap();
    let mut tally = Tally::default();
    tally.compare("arm packets", &native, &w);
    tally.assert_identical();

    // What was compared is what the station sends: packets for every command but the
    // refused one, which names the joint.
    let out: hrc_wasm::ArmOutput = serde_json::from_slice(&w).unwrap();
    assert_eq!(out.commands.len(), input.commands.len());
    for (i, c) in out.commands.iter().enumerate() {
        if i == 4 {
            let e = c.error.as_ref().expect("the out-of-limit move is refused");
            assert_eq!(e.kind, "refused");
            assert!(
                e.message.starts_with("joint 3 goal 1.4 rad"),
                "{}",
                e.message
            );
            assert!(c.packets.is_empty());
        } else {
            assert!(c.error.is_none(), "command {i}: {:?}", c.error);
            assert!(!c.packets.is_empty(), "command {i}");
        }
    }
    assert_eq!(out.commands[1].packets.len(), 3, "profile, profile, goal");
    assert_eq!(out.commands[6].packets.len(), 2, "read, then hold");
    let bad = wasm
        .arm_packets(br#"{"commands": [{"Wave": {}}]}"#)
        .unwrap();
    assert!(String::from_utf8_lossy(&bad).contains("\"bad_json\""));
    println!(
        "arm parity: {} commands, {} packets byte-identical",
        out.commands.len(),
        out.commands.iter().map(|c| c.packets.len()).sum::<usize>()
    );
}

#[test]
fn protocol_trace_covers_its_outcomes() {
    let frames = synthetic_frames();
    let mut native = Native::new();
    let mut all = String::new();
    for item in protocol_trace(&frames[..60]) {
        match item {
            TraceItem::Process(f) => {
                native.process(f);
            }
            TraceItem::Step(input) => all.push_str(&String::from_utf8_lossy(&native.step(&input))),
            TraceItem::Train(_) => unreachable!("a protocol trace holds no training steps"),
        }
    }
    for needle in [
        "\"WrongKind\"",
        "\"Accepted\"",
        "\"Cancelled\"",
        "\"Result\"",
        "\"TimedOut\"",
        "\"Unresolved\"",
        "\"bad_json\"",
    ] {
        assert!(all.contains(needle), "trace never produced {needle}");
    }
}

/// The practice trace must reach what it is meant to exercise.
#[test]
fn training_trace_covers_its_outcomes() {
    let frames = synthetic_frames();
    let mut native = Native::new();
    let mut all = String::new();
    for item in training_trace(&frames) {
        match item {
            TraceItem::Process(f) => {
                native.process(f);
            }
            TraceItem::Train(input) => {
                all.push_str(&String::from_utf8_lossy(&native.train(&input)));
                all.push('\n');
            }
            TraceItem::Step(_) => unreachable!("a training trace holds no protocol steps"),
        }
    }
    for needle in [
        "{\"Confirmed\":{\"target\":\"RB\"",
        "{\"Confirmed\":{\"target\":\"8\"",
        "{\"Holding\":",
        "{\"Waiting\":",
        "\"Idle\"",
        "\"skipped\":\"2\"",
        "\"next\":\"RA\"",
        "\"bad_training_state\"",
        "unknown variant `R9`",
        "\"bad_json\"",
        "\\\"total_ms\\\":2000",
    ] {
        assert!(
            all.contains(needle),
            "trace never produced {needle}:\n{all}"
        );
    }
    // Some real frame was read as an open palm and others not: `observed` saw both.
    let observed: Vec<&str> = all
        .lines()
        .filter(|l| l.contains("\"target\":\"5\""))
        .collect();
    assert!(
        observed
            .iter()
            .any(|l| l.contains("Holding") || l.contains("Confirmed")),
        "{observed:?}"
    );
    assert!(
        observed.iter().any(|l| l.contains("Waiting")),
        "{observed:?}"
    );
}

/// Wasm/native time ratio on the same frames, for the classical pipeline and then the
/// learned stage (run with `cargo test --release -p hrc-tests --test parity
/// wasm_native_time_ratio -- --ignored --nocapture`: in the dev profile the native side keeps
/// overflow checks and the learned stage's native figure is about 3x too slow).
#[test]
#[ignore = "a measurement, not a check"]
fn wasm_native_time_ratio() {
    use std::time::Instant;
    let Some(mut wasm) = load() else {
        return;
    };
    let frames = synthetic_frames();
    let mut native = Native::new();
    // Warm both (buffers grown, code paged in).
    for f in frames.iter().take(20) {
        native.process(f);
        wasm.process(&f.data, f.width, f.height, f.format).unwrap();
    }
    let rounds = 3;
    let t = Instant::now();
    for _ in 0..rounds {
        for f in &frames {
            std::hint::black_box(native.process(f));
        }
    }
    let tn = t.elapsed();
    let t = Instant::now();
    for _ in 0..rounds {
        for f in &frames {
            std::hint::black_box(wasm.process(&f.data, f.width, f.height, f.format).unwrap());
        }
    }
    let tw = t.elapsed();
    let n = (frames.len() * rounds) as f64;
    println!(
        "time per frame over {n} frames (process + JSON): native {:.3} ms, wasm {:.3} ms, ratio wasm/native {:.2}",
        tn.as_secs_f64() * 1e3 / n,
        tw.as_secs_f64() * 1e3 / n,
        tw.as_secs_f64() / tn.as_secs_f64()
    );

    // The learned stage (lite model): stills searched afresh, then a tracked video-like run.
    let Some(model) = lite_model() else {
        return;
    };
    let Some(mut wasm) = load() else {
        return;
    };
    assert_eq!(wasm.load_model(&model).unwrap(), None);
    let mut native = Native::new();
    native
        .recognizer
        .set_landmark_net(Some(LandmarkNet::from_bytes(&model).unwrap()));
    let mut stills = data_frames_every(20);
    stills.extend(synthetic_stills(12));
    let sequence = drifting_sequence(30);
    for (what, frames, reset) in [
        ("stills, searched", &stills, true),
        ("video, tracked", &sequence, false),
    ] {
        let time = |f: &mut dyn FnMut(&Frame)| {
            // One warm-up pass, then the timed one.
            for round in 0..2 {
                let t = Instant::now();
                for fr in frames.iter() {
                    f(fr);
                }
                if round == 1 {
                    return t.elapsed();
                }
            }
            unreachable!()
        };
        let tn = time(&mut |fr: &Frame| {
            if reset {
                native.recognizer.reset_tracking();
            }
            std::hint::black_box(native.process(fr));
        });
        let tw = time(&mut |fr: &Frame| {
            if reset {
                wasm.reset_tracking().unwrap();
            }
            std::hint::black_box(
                wasm.process(&fr.data, fr.width, fr.height, fr.format)
                    .unwrap(),
            );
        });
        let n = frames.len() as f64;
        println!(
            "learned stage ({what}) over {n} frames: native {:.1} ms, wasm {:.1} ms, ratio wasm/native {:.2}",
            tn.as_secs_f64() * 1e3 / n,
            tw.as_secs_f64() * 1e3 / n,
            tw.as_secs_f64() / tn.as_secs_f64()
        );
    }
}

/// The template spec of the parts parity test: the three built-in parts, the default
/// viewpoints (the zenith and a ring 15° from it) but a 30° in-plane step, 6 × 12 = 72
/// templates per part, so that both sides build their libraries in seconds.
const PARTS_SPEC: &str =
    r#"{"parts":["gear","shaft","base"],"subdivisions":2,"max_tilt_deg":24,"inplane_step_deg":30}"#;

/// Seeds of the synthetic table scenes both sides detect parts in (640 × 480, the size of
/// the default table camera the templates are rendered for).
const PARTS_SEEDS: [u64; 6] = [3, 17, 101, 2024, 5003, 77_777];

/// FNV-1a, 64 bits: a short name for a frame's bytes in the test log.
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}

/// The assembly-parts path: the library of the built-in parts rendered from the same small
/// template spec (`hrc_parts_load` vs the core's `PartLibrary::built_in`, which the native
/// `parts detect` uses), then the parts found in synthetic table scenes with their camera
/// calibration (and one without), in RGB, RGBA and BGRA: the same JSON, every float exact,
/// from the native core and from the wasm module. Bad inputs give the same error objects,
/// and a refused library input keeps the loaded library.
#[test]
fn parts_wasm_matches_native_byte_for_byte() {
    use hrc_core::parts::detect::{DetectorConfig, PartDetector, PartLibrary};
    use hrc_core::parts::scene::{PartMeshes, TableScene};
    use hrc_wasm::parts::{detect_parts, library_summary, load_library, parts_output};
    use std::time::Instant;

    let Some(mut wasm) = load() else {
        return;
    };
    let started = Instant::now();
    let mut tally = Tally::default();
    let config = DetectorConfig::default();
    let report = |e: CallError| serde_json::to_vec(&e.report()).unwrap();

    // Before any library: the same refusal.
    let mut detector = PartDetector::new(config.clone());
    let mut found = Vec::new();
    let native = match detect_parts(&mut detector, None, &mut found, &[7; 48], 4, 4, 0, b"") {
        Ok(_) => panic!("detected parts without a library"),
        Err(e) => report(e),
    };
    let w = wasm.parts_detect(&[7; 48], 4, 4, FORMAT_RGB8, b"").unwrap();
    assert!(String::from_utf8_lossy(&w).contains("\"no_library\""));
    tally.compare("detect before a library", &native, &w);

    // The library: the core's builder natively, hrc_parts_load in the module.
    let t = Instant::now();
    let input: hrc_wasm::parts::PartsLoadInput = serde_json::from_str(PARTS_SPEC).unwrap();
    let kinds = input.kinds().unwrap();
    let library =
        PartLibrary::built_in(&kinds, |_, mesh| input.spec_for(mesh), &config.linemod).unwrap();
    let native_load_ms = t.elapsed().as_secs_f64() * 1e3;
    let native = serde_json::to_vec(&library_summary(&library)).unwrap();
    let t = Instant::now();
    let w = wasm.parts_load(PARTS_SPEC.as_bytes()).unwrap();
    let wasm_load_ms = t.elapsed().as_secs_f64() * 1e3;
    tally.compare("library summary", &native, &w);
    println!(
        "parts library: {} (native {native_load_ms:.0} ms, wasm {wasm_load_ms:.0} ms)",
        String::from_utf8_lossy(&w)
    );
    for i in 0..library.names().len() {
        assert!(library.templates_of(i) > 0, "{:?}", library.names());
    }

    // Frames: the scenes rendered natively, read with and without their camera.
    let meshes = PartMeshes::built_in().unwrap();
    let mut frames = Vec::new();
    for (i, &seed) in PARTS_SEEDS.iter().enumerate() {
        let scene = TableScene::sample(seed, 640, 480);
        let frame = scene.render(&meshes);
        let camera = serde_json::to_vec(&scene.camera).unwrap();
        let format = [
            FORMAT_RGB8,
            FORMAT_RGB8,
            FORMAT_RGBA8,
            FORMAT_RGB8,
            FORMAT_BGRA8,
            FORMAT_RGB8,
        ][i];
        let data = match format {
            FORMAT_RGBA8 => rgb_to_4(&frame.rgb, false),
            FORMAT_BGRA8 => rgb_to_4(&frame.rgb, true),
            _ => frame.rgb.clone(),
        };
        let camera = if i == 3 { Vec::new() } else { camera };
        frames.push((
            seed,
            format,
            data,
            frame.width,
            frame.height,
            camera,
            frame.truth,
        ));
    }
    let (mut native_ms, mut wasm_ms, mut visible, mut posed) = (0.0, 0.0, 0, 0);
    let mut native_outputs = Vec::new();
    for (seed, format, data, width, height, camera, truth) in &frames {
        let t = Instant::now();
        let view = hrc_core::image::ImageView::packed(
            data,
            *width,
            *height,
            format_from_code(*format).unwrap(),
        )
        .unwrap();
        let calibration: Option<hrc_core::parts::camera::CameraCalibration> =
            (!camera.is_empty()).then(|| serde_json::from_slice(camera).unwrap());
        detector.detect(view, &library, calibration.as_ref(), &mut found);
        let native = serde_json::to_vec(&parts_output(&library, &found)).unwrap();
        native_ms += t.elapsed().as_secs_f64() * 1e3;
        let t = Instant::now();
        let w = wasm
            .parts_detect(data, *width, *height, *format, camera)
            .unwrap();
        wasm_ms += t.elapsed().as_secs_f64() * 1e3;
        tally.compare(&format!("parts of seed {seed} fmt {format}"), &native, &w);
        visible += found.iter().filter(|d| d.visible).count();
        posed += found.iter().filter(|d| d.pose.is_some()).count();
        println!(
            "seed {seed:>5} fmt {format}: {} of {} truly visible parts found visible, rgb {:016x}",
            found.iter().filter(|d| d.visible).count(),
            truth.iter().filter(|t| t.visible).count(),
            fnv1a(data)
        );
        native_outputs.push(native);
    }
    // What was compared holds real findings: parts seen and placed on the table.
    assert!(visible >= 3, "only {visible} parts found visible");
    assert!(posed >= 3, "only {posed} parts placed");
    let sample: serde_json::Value = serde_json::from_slice(&native_outputs[0]).unwrap();
    assert_eq!(
        sample["parts"].as_array().map(Vec::len),
        Some(3),
        "{sample}"
    );

    // Bad library inputs: the same error objects, and the library is kept.
    for (what, bad) in [
        ("truncated JSON", &br#"{"parts":["gear""#[..]),
        ("unknown part", &br#"{"parts":["wheel"]}"#[..]),
        ("a part twice", &br#"{"parts":["gear","gear"]}"#[..]),
        ("too many subdivisions", &br#"{"subdivisions":9}"#[..]),
        ("a zero step", &br#"{"inplane_step_deg":0}"#[..]),
        ("an unknown field", &br#"{"colour":"red"}"#[..]),
        ("empty input", &b""[..]),
    ] {
        let native = match serde_json::from_slice(bad)
            .map_err(|e| CallError::BadJson(e.to_string()))
            .and_then(|i| load_library(&i, &config.linemod))
        {
            Ok(_) => panic!("{what}: accepted"),
            Err(e) => report(e),
        };
        let w = wasm.parts_load(bad).unwrap();
        assert!(
            String::from_utf8_lossy(&w).starts_with("{\"error\":"),
            "{what}"
        );
        tally.compare(&format!("library input: {what}"), &native, &w);
    }
    let (_, format, data, width, height, camera, _) = &frames[0];
    let w = wasm
        .parts_detect(data, *width, *height, *format, camera)
        .unwrap();
    tally.compare("parts after refused library inputs", &native_outputs[0], &w);

    // Bad frames and calibrations.
    let mut crooked: hrc_core::parts::camera::CameraCalibration =
        serde_json::from_slice(camera).unwrap();
    crooked.rotation[0][0] *= 1.5;
    let crooked = serde_json::to_vec(&crooked).unwrap();
    let good_camera = camera.clone();
    let rgb = &frames[0].2;
    for (what, data, width, height, format, camera) in [
        ("empty frame", &[][..], 0, 0, FORMAT_RGB8, &good_camera[..]),
        (
            "truncated frame",
            &rgb[..rgb.len() - 1],
            640,
            480,
            FORMAT_RGB8,
            &good_camera[..],
        ),
        ("unknown format", &rgb[..], 640, 480, 9, &good_camera[..]),
        (
            "bad camera JSON",
            &rgb[..],
            640,
            480,
            FORMAT_RGB8,
            &br#"{"intrinsics":"#[..],
        ),
        (
            "not a rotation",
            &rgb[..],
            640,
            480,
            FORMAT_RGB8,
            &crooked[..],
        ),
    ] {
        let native = match detect_parts(
            &mut detector,
            Some(&library),
            &mut found,
            data,
            width,
            height,
            format,
            camera,
        ) {
            Ok(_) => panic!("{what}: accepted"),
            Err(e) => report(e),
        };
        let w = wasm
            .parts_detect(data, width, height, format, camera)
            .unwrap();
        assert!(
            String::from_utf8_lossy(&w).starts_with("{\"error\":"),
            "{what}"
        );
        tally.compare(&format!("detect: {what}"), &native, &w);
    }
    let w = wasm.parts_detect_raw(0, 12, 2, 2, 0, 0, 0).unwrap();
    tally.compare(
        "detect: null frame",
        &report(CallError::NullInput { len: 12 }),
        &w,
    );
    let w = wasm.parts_detect_raw(0, 0, 0, 0, 0, 0, 5).unwrap();
    tally.compare(
        "detect: null camera",
        &report(CallError::NullInput { len: 5 }),
        &w,
    );
    tally.assert_identical();
    println!(
        "parts parity: {} outputs byte-identical; detection over {} frames: native {:.0} ms, \
         wasm {:.0} ms; {visible} visible, {posed} placed; test body {:.1} s",
        tally.identical,
        frames.len(),
        native_ms,
        wasm_ms,
        started.elapsed().as_secs_f64()
    );
}

/// The synthetic instrument of the parts path: `hrc_parts_scene` renders the same table
/// scenes (RGB, depth, camera, placements, ground truth) byte for byte as the native core,
/// whose frames the parts parity test detects in; sizes it refuses give the same error.
#[test]
fn parts_scenes_wasm_match_native_byte_for_byte() {
    use hrc_core::parts::scene::{PartMeshes, TableScene};
    use hrc_wasm::parts::{scene_bytes, SceneHeader};
    use std::time::Instant;

    let Some(mut wasm) = load() else {
        return;
    };
    let started = Instant::now();
    let meshes = PartMeshes::built_in().unwrap();
    let mut tally = Tally::default();
    let sizes = PARTS_SEEDS.iter().map(|&s| (s, 640, 480)).chain([
        (8, 320, 240),
        (9, 320, 240),
        (u64::MAX, 200, 150),
    ]);
    for (seed, width, height) in sizes {
        let mut native = Vec::new();
        scene_bytes(&meshes, seed, width, height, &mut native).unwrap();
        let w = wasm.parts_scene(seed, width, height).unwrap();
        tally.compare(&format!("scene {seed} {width}x{height}"), &native, &w);
        // The bytes are the core's frame: its RGB (what the parts parity test detects in)
        // and its ground truth.
        let n = u32::from_le_bytes(w[..4].try_into().unwrap()) as usize;
        let header: SceneHeader = serde_json::from_slice(&w[4..4 + n]).unwrap();
        let rgb = &w[4 + n..4 + n + header.rgb_bytes];
        assert_eq!(w.len(), 4 + n + header.rgb_bytes + header.depth_bytes);
        let scene = TableScene::sample(seed, width, height);
        let frame = scene.render(&meshes);
        assert!(rgb == frame.rgb.as_slice(), "seed {seed}: RGB differs");
        assert_eq!(header.truth, frame.truth, "seed {seed}");
        assert_eq!(header.camera, scene.camera, "seed {seed}");
        println!(
            "scene {seed} {width}x{height}: rgb {:016x} (core {:016x}), all {:016x}, {} of {} parts visible",
            fnv1a(rgb),
            fnv1a(&frame.rgb),
            fnv1a(&w),
            header.truth.iter().filter(|t| t.visible).count(),
            header.truth.len()
        );
    }
    for (width, height) in [(0, 0), (5000, 10), (2048, 2048), (15, 480)] {
        let mut native = Vec::new();
        let e = scene_bytes(&meshes, 1, width, height, &mut native).unwrap_err();
        let w = wasm.parts_scene(1, width, height).unwrap();
        assert!(String::from_utf8_lossy(&w).contains("\"bad_size\""));
        tally.compare(
            &format!("scene size {width}x{height}"),
            &serde_json::to_vec(&e.report()).unwrap(),
            &w,
        );
    }
    tally.assert_identical();
    println!(
        "scene parity: {} outputs byte-identical; test body {:.1} s",
        tally.identical,
        started.elapsed().as_secs_f64()
    );
}

/// Frames of the demonstration the assembly parity runs on.
const ASSEMBLY_FRAMES: usize = 40;

#[test]
fn assembly_wasm_matches_native_byte_for_byte() {
    use hrc_core::assembly::demo::{DemoSpec, Demonstration};
    use hrc_core::parts::scene::PartMeshes;
    use hrc_wasm::assembly::AssemblySession;
    use std::time::Instant;

    let Some(mut wasm) = load() else {
        return;
    };
    let started = Instant::now();
    let mut tally = Tally::default();
    let report = |e: CallError| serde_json::to_vec(&e.report()).unwrap();

    // Refusals: before a session, bad features, bad parameters, a bad camera.
    let w = wasm.assembly_push(&[0; 12], 2, 2, FORMAT_RGB8).unwrap();
    tally.compare("push before new", &report(CallError::NoAssembly), &w);
    for (params, features, camera) in [
        (&b""[..], &b"elbow"[..], &b""[..]),
        (&b"{"[..], &b"parts"[..], &b""[..]),
        (&b""[..], &b"parts"[..], &b"{\"x\":1}"[..]),
    ] {
        let native = match AssemblySession::new(params, &String::from_utf8_lossy(features), camera)
        {
            Ok(_) => panic!("a bad assembly input was taken"),
            Err(e) => report(e),
        };
        let w = wasm.assembly_new(params, features, camera).unwrap();
        assert!(String::from_utf8_lossy(&w).contains("\"error\""));
        tally.compare("bad assembly input", &native, &w);
    }

    let demo = Demonstration::sample(7, &DemoSpec::default());
    let meshes = PartMeshes::built_in().unwrap();
    let t = Instant::now();
    let frames: Vec<_> = (0..ASSEMBLY_FRAMES.min(demo.frames()))
        .map(|i| demo.render_frame(i, &meshes))
        .collect();
    println!(
        "assembly: {} demonstration frames rendered in {:.1} s",
        frames.len(),
        t.elapsed().as_secs_f64()
    );
    let camera = serde_json::to_vec(demo.camera()).unwrap();
    let model = std::fs::read(hrc_tests::workspace_root().join("models/hand_landmark_full.hrcnn"));
    let runs: Vec<(&str, Option<&[u8]>)> = match &model {
        Ok(m) => vec![("parts", None), ("both", Some(m.as_slice()))],
        Err(e) => {
            println!(
                "NOTICE: models/hand_landmark_full.hrcnn unreadable ({e}); run \
                 scripts/fetch-model.sh. Only the parts half of the assembly is checked"
            );
            vec![("parts", None)]
        }
    };
    // Each side renders the parts' templates once: a new session takes the last one's.
    let mut previous: Option<AssemblySession> = None;
    for (features, model) in runs {
        // Half the frames with the camera given, half with the default one (the demo's).
        for given_camera in [true, false] {
            let cam: &[u8] = if given_camera { &camera } else { b"" };
            let mut native =
                AssemblySession::new_reusing(b"", features, cam, previous.as_mut()).unwrap();
            let n = serde_json::to_vec(&native.info()).unwrap();
            let w = wasm.assembly_new(b"", features.as_bytes(), cam).unwrap();
            tally.compare(&format!("assembly {features} info"), &n, &w);
            if let Some(m) = model {
                native.load_landmark_model(m).unwrap();
                assert!(wasm.assembly_load_model(m).unwrap().is_none());
                // A push of a bad frame is refused alike.
                let n = report(native.push(&[0; 5], 2, 2, FORMAT_RGB8).unwrap_err());
                let w = wasm.assembly_push(&[0; 5], 2, 2, FORMAT_RGB8).unwrap();
                tally.compare("assembly bad frame", &n, &w);
            }
            let (mut native_ms, mut wasm_ms, mut results) = (0.0, 0.0, 0);
            let half = frames.len() / 2;
            let take = if given_camera {
                &frames[..half]
            } else {
                &frames[half..]
            };
            for (i, f) in take.iter().enumerate() {
                let t = Instant::now();
                let n = serde_json::to_vec(
                    &native.push(&f.rgb, f.width, f.height, FORMAT_RGB8).unwrap(),
                )
                .unwrap();
                native_ms += t.elapsed().as_secs_f64() * 1e3;
                let t = Instant::now();
                let w = wasm
                    .assembly_push(&f.rgb, f.width, f.height, FORMAT_RGB8)
                    .unwrap();
                wasm_ms += t.elapsed().as_secs_f64() * 1e3;
                tally.compare(&format!("assembly {features} frame {i}"), &n, &w);
                let v: serde_json::Value = serde_json::from_slice(&w).unwrap();
                if !v["result"].is_null() {
                    results += 1;
                    let p = &v["result"]["p"];
                    let sum: f64 = ["screw", "insert", "other"]
                        .iter()
                        .map(|k| p[k].as_f64().unwrap())
                        .sum();
                    assert!((sum - 1.0).abs() < 0.01, "{v}");
                }
            }
            let n = serde_json::to_vec(&native.finish()).unwrap();
            let w = wasm.assembly_finish().unwrap();
            tally.compare(&format!("assembly {features} finish"), &n, &w);
            let v: serde_json::Value = serde_json::from_slice(&w).unwrap();
            results += v["results"].as_array().unwrap().len();
            assert_eq!(results, take.len(), "one result per frame: {v}");
            println!(
                "assembly {features} (camera {}): {} frames, native {:.0} ms/frame, wasm {:.0} ms/frame, {} segments",
                if given_camera { "given" } else { "default" },
                take.len(),
                native_ms / take.len() as f64,
                wasm_ms / take.len() as f64,
                v["segments"].as_array().unwrap().len()
            );
            previous = Some(native);
        }
    }
    println!(
        "assembly parity: {} outputs identical in {:.1} s",
        tally.identical,
        started.elapsed().as_secs_f64()
    );
    tally.assert_identical();
}
