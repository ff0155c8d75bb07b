//! Synthetic assembly demonstrations: a scripted take of a person assembling the gear unit,
//! a pure function of a seed, rendered frame by frame with its ground truth (the class of
//! the moment, every part's pose and visibility, the working hand's 21 joints).
//!
//! The script, as in a real take (durations and placements drawn from the seed):
//!
//! | phase | class | what happens |
//! |---|---|---|
//! | [`Phase::Rest`] | other | the right hand rests at the operator's (−y) edge; all parts lie in view |
//! | [`Phase::ReachShaft`] | other | the hand reaches the standing shaft and closes on it |
//! | [`Phase::CarryShaft`] | other | lifted and carried over the base plate's screw hole; the left hand comes to rest over the gear |
//! | [`Phase::Screw`] | screw | the shaft stands in the hole and turns in while descending; the fingertips twist back and forth about the hole's vertical axis |
//! | [`Phase::Rest`] | other | the hand lets go and returns; the left hand withdraws |
//! | [`Phase::ReachGear`] | other | over the gear, then a straight vertical descent onto it (a hand motion like inserting) |
//! | [`Phase::CarryGear`] | other | the gear carried above the shaft; the left hand steadies the plate |
//! | [`Phase::Insert`] | insert | the gear goes straight down the shaft's axis onto its collar |
//! | [`Phase::Rest`] | other | both hands withdrawn: the assembled unit in view |
//!
//! While screwing the right hand and arm cover the shaft and much of the plate and the left
//! hand covers the gear, so the parts' state alone reads like Insert (the paper's case).
//!
//! Truth conventions: a part's pose is its part-to-table transform (upright parts: x, y,
//! yaw and the height `z_mm` of its origin over the table). `present` means the part rests on
//! the table or on another part (the shaft standing in the hole counts, while it is turned
//! in); a part lifted by the hand is not present, but its pose is still where it is and its
//! visible fraction is counted as for any part. `visible` is `present` and at least
//! [`VISIBLE_FRACTION`] seen. Joints are in the table
//! frame, millimetres, z up, in MediaPipe's order.

use alloc::vec::Vec;
use core::f32::consts::TAU;
use glam::{Mat3, Vec2, Vec3};
use serde::{Deserialize, Serialize};

use super::Action;
use crate::parts::builtin::{PartKind, BASE_SCREW_HOLE};
use crate::parts::camera::{CameraCalibration, Pose};
use crate::parts::mesh::{Mesh, MeshBuilder};
use crate::parts::scene::{
    render_scene, Backdrop, Extra, PartMeshes, PartTruth, TruthCanvas, PLACEMENT_X_MM,
    PLACEMENT_Y_MM, VISIBLE_FRACTION,
};
use crate::synth::rng::SplitMix64;

/// Size and frame rate of a demonstration video.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct DemoSpec {
    /// Frame width, pixels.
    pub width: u32,
    /// Frame height, pixels.
    pub height: u32,
    /// Frames per second.
    pub fps: u32,
}

impl Default for DemoSpec {
    /// 640 × 480 at 30 frames per second.
    fn default() -> DemoSpec {
        DemoSpec {
            width: 640,
            height: 480,
            fps: 30,
        }
    }
}

/// One stretch of the script.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Phase {
    /// The hand at rest at the operator's edge of the table (or on its way back there).
    Rest,
    /// Reaching for the shaft and closing on it.
    ReachShaft,
    /// Carrying the shaft over the plate's screw hole.
    CarryShaft,
    /// Turning the shaft into the hole.
    Screw,
    /// Reaching for the gear: over it, then straight down.
    ReachGear,
    /// Carrying the gear above the shaft.
    CarryGear,
    /// Pushing the gear down the shaft.
    Insert,
}

impl Phase {
    /// The class its frames are labelled with.
    #[must_use]
    pub fn class(self) -> Action {
        match self {
            Phase::Screw => Action::Screw,
            Phase::Insert => Action::Insert,
            _ => Action::Other,
        }
    }
}

/// A phase and the frames it spans.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct PhaseSpan {
    /// Which phase.
    pub phase: Phase,
    /// Its first frame.
    pub first_frame: usize,
    /// How many frames (at least 1).
    pub frames: usize,
}

/// A part's truth in a demonstration frame: the table-scene truth plus the height of its
/// origin over the table.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PosedTruth {
    /// Visibility, presence, x, y, yaw and box, as for table scenes.
    #[serde(flatten)]
    pub truth: PartTruth,
    /// Height of the part's origin over the table, millimetres.
    pub z_mm: f32,
}

/// Ground truth of one demonstration frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DemoTruth {
    /// Frame index.
    pub frame: usize,
    /// What the person is doing.
    pub class: Action,
    /// One entry per built-in part, in [`PartKind::ALL`] order.
    pub parts: Vec<PosedTruth>,
    /// The working (right) hand's 21 landmarks in MediaPipe order, table frame, millimetres.
    pub joints: [[f32; 3]; 21],
}

/// A rendered demonstration frame.
#[derive(Debug, Clone, PartialEq)]
pub struct DemoFrame {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// RGB8, row-major.
    pub rgb: Vec<u8>,
    /// Depth along the optical axis, millimetres; 0 where nothing is seen.
    pub depth_mm: Vec<u16>,
    /// What the frame shows.
    pub truth: DemoTruth,
}

/// Where the right and left shoulders are (table frame, x and y): the arms come from the
/// operator's side.
const RIGHT_SHOULDER: Vec2 = Vec2::new(200.0, -480.0);
const LEFT_SHOULDER: Vec2 = Vec2::new(-200.0, -480.0);
/// The shaft is held this far above its origin (on the shank, below its top at 60).
const SHAFT_GRIP_MM: f32 = 42.0;
/// The gear is held this far above its origin (over the hub, whose top is at 12).
const GEAR_GRIP_MM: f32 = 19.0;
/// The shaft's origin height when it first stands in the hole, and when turned fully in.
const SHAFT_Z_START: f32 = 6.5;
const SHAFT_Z_END: f32 = 0.5;
/// The gear's origin sits this far above the shaft's: on the collar.
const GEAR_ON_SHAFT_MM: f32 = 20.0;
/// The gear's origin over the shaft's when its bore meets the shaft's top.
const GEAR_OVER_SHAFT_MM: f32 = 64.0;
/// Where the left hand waits, out of view.
const LEFT_AWAY: Vec3 = Vec3::new(-240.0, -340.0, 60.0);

/// The working hand's pose: where it holds (the point between thumb and fingertips), the
/// direction its fingers point (yaw about the table normal) and tilt down (pitch), both in
/// radians, and how closed it is (0 open, 1 closed).
#[derive(Debug, Clone, Copy, PartialEq)]
struct HandKey {
    at: Vec3,
    yaw: f32,
    pitch: f32,
    close: f32,
}

impl HandKey {
    fn lerp(&self, o: &HandKey, s: f32) -> HandKey {
        HandKey {
            at: self.at + (o.at - self.at) * s,
            yaw: self.yaw + (o.yaw - self.yaw) * s,
            pitch: self.pitch + (o.pitch - self.pitch) * s,
            close: self.close + (o.close - self.close) * s,
        }
    }

    fn moved(&self, at: Vec3) -> HandKey {
        HandKey { at, ..*self }
    }
}

/// A track of keys at times (seconds), interpolated with a minimum-jerk profile, so the
/// hand starts and stops smoothly at each key.
#[derive(Debug, Clone, PartialEq, Default)]
struct Track {
    keys: Vec<(f32, HandKey)>,
}

impl Track {
    fn push(&mut self, t: f32, key: HandKey) {
        self.keys.push((t, key));
    }

    fn last(&self) -> Option<HandKey> {
        self.keys.last().map(|k| k.1)
    }

    /// Holds the last key until `t`, then moves to `key` by `t_end`.
    fn go(&mut self, t: f32, t_end: f32, key: HandKey) {
        if let Some(last) = self.last() {
            self.push(t, last);
        }
        self.push(t_end, key);
    }

    fn at(&self, t: f32) -> Option<HandKey> {
        let (first, last) = (self.keys.first()?, self.keys.last()?);
        if t <= first.0 {
            return Some(first.1);
        }
        if t >= last.0 {
            return Some(last.1);
        }
        let w = self.keys.windows(2).find(|w| t >= w[0].0 && t < w[1].0)?;
        let (a, b) = (w[0], w[1]);
        let u = if b.0 > a.0 {
            (t - a.0) / (b.0 - a.0)
        } else {
            1.0
        };
        Some(a.1.lerp(&b.1, min_jerk(u)))
    }
}

/// 10u³ − 15u⁴ + 6u⁵: zero velocity and acceleration at both ends.
fn min_jerk(u: f32) -> f32 {
    let u = u.clamp(0.0, 1.0);
    u * u * u * (10.0 + u * (-15.0 + 6.0 * u))
}

/// A part's state at one moment.
#[derive(Debug, Clone, Copy, PartialEq)]
struct PartState {
    part: PartKind,
    at: Vec3,
    yaw_deg: f32,
    present: bool,
}

impl PartState {
    fn pose(&self) -> Pose {
        Pose {
            rotation: Mat3::from_rotation_z(self.yaw_deg.to_radians()),
            translation: self.at,
        }
    }
}

/// Everything that moves, at one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Moment {
    right: HandKey,
    left: HandKey,
    parts: [PartState; 3],
}

/// A scripted demonstration of the gear unit's assembly.
#[derive(Debug, Clone, PartialEq)]
pub struct Demonstration {
    spec: DemoSpec,
    camera: CameraCalibration,
    backdrop: Backdrop,
    seed: u64,
    /// The base plate's pose on the table: x, y, yaw (degrees).
    base: (Vec2, f32),
    gear: (Vec2, f32),
    shaft: (Vec2, f32),
    phases: Vec<PhaseSpan>,
    right: Track,
    left: Track,
    /// The screw phase: start and length (seconds), twist amplitude (radians), cycles.
    twist: (f32, f32, f32, u32),
    skin: [f32; 3],
    sleeve: [f32; 3],
}

impl Demonstration {
    /// A demonstration drawn from `seed` for frames of `spec` (the default table camera,
    /// its intrinsics scaled to the width as [`TableScene`](crate::parts::scene::TableScene)
    /// does).
    #[must_use]
    pub fn sample(seed: u64, spec: &DemoSpec) -> Demonstration {
        let spec = DemoSpec {
            width: spec.width.max(1),
            height: spec.height.max(1),
            fps: spec.fps.max(1),
        };
        let mut rng = SplitMix64::new(seed ^ 0xDE30_A55E_0B1E_0000);
        let camera = CameraCalibration::table_camera_for(spec.width, spec.height);

        let (base, gear, shaft) = sample_layout(&mut rng);
        let mut footprints = alloc::vec![(base.0, 94.0), (gear.0, 31.0), (shaft.0, 12.0)];
        // The hands' paths stay clear of clutter: the rest place and the way in.
        footprints.push((Vec2::new(200.0, -200.0), 70.0));
        footprints.push((Vec2::new(-200.0, -200.0), 70.0));
        let backdrop = Backdrop::sample(&mut rng.fork(1), &mut footprints);
        let skin = [
            rng.range(0.55, 0.85),
            rng.range(0.35, 0.6),
            rng.range(0.25, 0.45),
        ];
        let sleeve = [
            rng.range(0.05, 0.7),
            rng.range(0.05, 0.7),
            rng.range(0.05, 0.7),
        ];

        let mut demo = Demonstration {
            spec,
            camera,
            backdrop,
            seed,
            base,
            gear,
            shaft,
            phases: Vec::new(),
            right: Track::default(),
            left: Track::default(),
            twist: (0.0, 0.0, 0.0, 1),
            skin,
            sleeve,
        };
        demo.script(&mut rng);
        demo
    }

    /// Number of frames.
    #[must_use]
    pub fn frames(&self) -> usize {
        self.phases.last().map_or(0, |p| p.first_frame + p.frames)
    }

    /// Frames per second.
    #[must_use]
    pub fn fps(&self) -> u32 {
        self.spec.fps
    }

    /// The camera the frames are seen through.
    #[must_use]
    pub fn camera(&self) -> &CameraCalibration {
        &self.camera
    }

    /// The script's phases in order.
    #[must_use]
    pub fn phases(&self) -> &[PhaseSpan] {
        &self.phases
    }

    /// The phase of frame `i` (frames past the end are the last phase).
    #[must_use]
    pub fn phase(&self, i: usize) -> Phase {
        self.phases
            .iter()
            .find(|p| i < p.first_frame + p.frames)
            .or(self.phases.last())
            .map_or(Phase::Rest, |p| p.phase)
    }

    /// The class of frame `i`.
    #[must_use]
    pub fn class(&self, i: usize) -> Action {
        self.phase(i).class()
    }

    /// The centre of the base plate's screw hole, table frame (z = 0).
    #[must_use]
    pub fn screw_hole(&self) -> Vec3 {
        self.base_pose()
            .apply(Vec3::new(BASE_SCREW_HOLE[0], BASE_SCREW_HOLE[1], 0.0))
    }

    /// The working hand's 21 joints at frame `i` (table frame, millimetres).
    #[must_use]
    pub fn joints(&self, i: usize) -> [[f32; 3]; 21] {
        hand_joints(&self.moment(i).right, false).map(Into::into)
    }

    /// Renders frame `i` (frames past the end repeat the last) with its truth.
    #[must_use]
    pub fn render_frame(&self, i: usize, meshes: &PartMeshes) -> DemoFrame {
        let m = self.moment(i);
        let right = hand_joints(&m.right, false);
        let left = hand_joints(&m.left, true);
        let (skin_mesh, sleeve_mesh) =
            arm_meshes(&[(right, RIGHT_SHOULDER), (left, LEFT_SHOULDER)]);
        let mut extras = Vec::new();
        if let Some(mesh) = &skin_mesh {
            extras.push(Extra {
                mesh,
                colour: self.skin,
            });
        }
        if let Some(mesh) = &sleeve_mesh {
            extras.push(Extra {
                mesh,
                colour: self.sleeve,
            });
        }
        let posed: Vec<(PartKind, Pose)> = m.parts.iter().map(|p| (p.part, p.pose())).collect();
        let noise_seed = self.seed ^ 0x0DE3_0000_0000_0000 ^ (i as u64).wrapping_mul(0x9E37_79B9);
        let (frame, coverage) = render_scene(
            &self.camera,
            &self.backdrop,
            &posed,
            &extras,
            meshes,
            noise_seed,
            TruthCanvas::Cropped,
        );
        let parts = m
            .parts
            .iter()
            .zip(&coverage)
            .map(|(p, c)| PosedTruth {
                truth: PartTruth {
                    part: p.part,
                    visible: p.present && c.fraction >= VISIBLE_FRACTION,
                    present: p.present,
                    visible_fraction: c.fraction,
                    x_mm: p.at.x,
                    y_mm: p.at.y,
                    yaw_deg: wrap_deg(p.yaw_deg),
                    box_px: c.box_px,
                },
                z_mm: p.at.z,
            })
            .collect();
        DemoFrame {
            width: frame.width,
            height: frame.height,
            rgb: frame.rgb,
            depth_mm: frame.depth_mm,
            truth: DemoTruth {
                frame: i,
                class: self.class(i),
                parts,
                joints: right.map(Into::into),
            },
        }
    }

    fn base_pose(&self) -> Pose {
        Pose::on_table(self.base.0.x, self.base.0.y, self.base.1)
    }

    /// The phase span starting times (seconds) of the `n`-th occurrence of `phase`.
    fn span(&self, phase: Phase, n: usize) -> (f32, f32) {
        let fps = self.spec.fps as f32;
        self.phases
            .iter()
            .filter(|p| p.phase == phase)
            .nth(n)
            .map_or((0.0, 0.0), |p| {
                (
                    p.first_frame as f32 / fps,
                    (p.first_frame + p.frames) as f32 / fps,
                )
            })
    }

    /// Draws the phases' durations and lays down both hands' tracks.
    fn script(&mut self, rng: &mut SplitMix64) {
        let plan = [
            (Phase::Rest, 1.4, 2.0),
            (Phase::ReachShaft, 1.2, 1.7),
            (Phase::CarryShaft, 1.2, 1.8),
            (Phase::Screw, 2.0, 4.0),
            (Phase::Rest, 1.5, 2.5),
            (Phase::ReachGear, 1.2, 1.8),
            (Phase::CarryGear, 1.2, 1.8),
            (Phase::Insert, 1.0, 2.0),
            (Phase::Rest, 1.5, 2.4),
        ];
        let fps = self.spec.fps as f32;
        let mut first = 0;
        for (phase, lo, hi) in plan {
            let frames = ((rng.range(lo, hi) * fps + 0.5) as usize).max(1);
            self.phases.push(PhaseSpan {
                phase,
                first_frame: first,
                frames,
            });
            first += frames;
        }

        let hole = self.screw_hole();
        let (shaft, gear) = (self.shaft.0.extend(0.0), self.gear.0.extend(0.0));
        let rest = HandKey {
            at: Vec3::new(rng.range(180.0, 205.0), rng.range(-175.0, -160.0), 14.0),
            yaw: rng.range(95.0, 110.0).to_radians(),
            pitch: 0.15,
            close: 0.35,
        };
        let reach = |p: Vec3, pitch: f32, close: f32| HandKey {
            at: p,
            yaw: yaw_towards(RIGHT_SHOULDER, p),
            pitch,
            close,
        };
        let up = |k: HandKey, dz: f32| k.moved(k.at + Vec3::Z * dz);
        let r = &mut self.right;
        let mut spans = self.phases.iter().map(|p| {
            (
                p.first_frame as f32 / fps,
                (p.first_frame + p.frames) as f32 / fps,
            )
        });
        let mut next = || spans.next().unwrap_or((0.0, 0.0));
        let lerp = |(a, b): (f32, f32), u: f32| a + (b - a) * u;

        // Rest.
        let s = next();
        r.push(s.0, rest);
        r.push(s.1, rest);
        // Reach for the shaft: over it, down, close.
        let s = next();
        let grip = reach(shaft + Vec3::Z * SHAFT_GRIP_MM, 0.95, 0.15);
        r.go(s.0, lerp(s, 0.6), up(grip, 50.0));
        r.go(lerp(s, 0.6), lerp(s, 0.85), grip);
        r.go(lerp(s, 0.85), s.1, HandKey { close: 0.9, ..grip });
        // Carry it over the hole.
        let s = next();
        let held = HandKey { close: 0.9, ..grip };
        let over = HandKey {
            yaw: yaw_towards(RIGHT_SHOULDER, hole),
            pitch: 1.15,
            ..held.moved(hole + Vec3::Z * (SHAFT_Z_START + SHAFT_GRIP_MM))
        };
        r.go(s.0, lerp(s, 0.3), up(held, 70.0));
        r.go(lerp(s, 0.3), lerp(s, 0.8), up(over, 30.0));
        r.go(lerp(s, 0.8), s.1, over);
        // Screw: the twist is added about the hole's axis (see `moment`); the hand follows
        // the shaft down.
        let s = next();
        let period = rng.range(0.7, 1.0);
        let cycles = ((s.1 - s.0) / period + 0.5) as u32;
        self.twist = (
            s.0,
            s.1 - s.0,
            rng.range(60.0, 120.0).to_radians(),
            cycles.max(3),
        );
        let down = over.moved(hole + Vec3::Z * (SHAFT_Z_END + SHAFT_GRIP_MM));
        r.go(s.0, s.1, down);
        // Let go, lift, back to rest.
        let s = next();
        let open = HandKey { close: 0.2, ..down };
        r.go(s.0, lerp(s, 0.1), open);
        r.go(lerp(s, 0.1), lerp(s, 0.3), up(open, 60.0));
        r.go(lerp(s, 0.3), lerp(s, 0.9), rest);
        r.push(s.1, rest);
        // Reach for the gear: over it, then straight down (like inserting), open wide.
        let s = next();
        let grip = reach(gear + Vec3::Z * GEAR_GRIP_MM, 0.95, 0.0);
        r.go(s.0, lerp(s, 0.5), up(grip, 100.0));
        r.go(lerp(s, 0.5), s.1, grip);
        // Close, lift straight up, carry above the shaft.
        let s = next();
        let held = HandKey {
            close: 0.45,
            ..grip
        };
        let top = hole + Vec3::Z * (SHAFT_Z_END + GEAR_OVER_SHAFT_MM + GEAR_GRIP_MM);
        let over = HandKey {
            yaw: yaw_towards(RIGHT_SHOULDER, hole),
            ..held.moved(top)
        };
        r.go(s.0, lerp(s, 0.15), held);
        r.go(lerp(s, 0.15), lerp(s, 0.4), up(held, 100.0));
        r.go(lerp(s, 0.4), lerp(s, 0.85), up(over, 30.0));
        r.go(lerp(s, 0.85), s.1, over);
        // Insert: straight down the shaft's axis onto the collar.
        let s = next();
        let seated = over.moved(hole + Vec3::Z * (SHAFT_Z_END + GEAR_ON_SHAFT_MM + GEAR_GRIP_MM));
        r.go(s.0, s.1, seated);
        // Let go, lift, back to rest.
        let s = next();
        let open = HandKey {
            close: 0.0,
            ..seated
        };
        r.go(s.0, lerp(s, 0.1), open);
        r.go(lerp(s, 0.1), lerp(s, 0.3), up(open, 70.0));
        r.go(lerp(s, 0.3), lerp(s, 0.9), rest);
        r.push(s.1, rest);

        // The left hand: over the gear while screwing, on the plate while inserting.
        let palm = |p: Vec3| HandKey {
            at: p,
            yaw: yaw_towards(LEFT_SHOULDER, p),
            pitch: 0.0,
            close: 0.05,
        };
        let away = palm(LEFT_AWAY);
        let on_gear = palm(gear + Vec3::new(0.0, -8.0, 27.0));
        let on_plate = palm(self.base_pose().apply(Vec3::new(35.0, 5.0, 22.0)));
        let (carry_shaft, rest_mid) = (self.span(Phase::CarryShaft, 0), self.span(Phase::Rest, 1));
        let (carry_gear, rest_end) = (self.span(Phase::CarryGear, 0), self.span(Phase::Rest, 2));
        let l = &mut self.left;
        l.push(0.0, away);
        l.go(lerp(carry_shaft, 0.1), lerp(carry_shaft, 0.9), on_gear);
        l.go(lerp(rest_mid, 0.1), lerp(rest_mid, 0.6), away);
        l.go(lerp(carry_gear, 0.1), lerp(carry_gear, 0.9), on_plate);
        l.go(lerp(rest_end, 0.15), lerp(rest_end, 0.65), away);
    }

    /// The twist about the hole's axis at time `t` (radians; 0 outside the screw phase), and
    /// the shaft's turn by then: radians and the fraction of its whole turn (0–1).
    fn twist_at(&self, t: f32) -> (f32, f32, f32) {
        let (start, len, amp, cycles) = self.twist;
        let phi = |t: f32| -> f32 {
            if len <= 0.0 || t <= start || t >= start + len {
                return 0.0;
            }
            let u = (t - start) / len;
            // Ramp in and out over the first and last eighth, so the hand starts and stops.
            let env = min_jerk((u * 8.0).min((1.0 - u) * 8.0));
            amp * env * libm::sinf(TAU * cycles as f32 * u)
        };
        // The shaft turns in only while the fingers turn forwards (they slip back): sum the
        // forward steps of a fine sampling.
        let steps = 240;
        let (mut done, mut total) = (0.0f32, 0.0f32);
        let mut prev = phi(start);
        for k in 1..=steps {
            let tk = start + len * k as f32 / steps as f32;
            let now = phi(tk);
            let forward = (now - prev).max(0.0);
            total += forward;
            if tk <= t {
                done += forward;
            }
            prev = now;
        }
        if t >= start + len {
            done = total;
        }
        let fraction = if total > 0.0 { done / total } else { 0.0 };
        (phi(t), done, fraction)
    }

    /// Hands and parts at frame `i`.
    fn moment(&self, i: usize) -> Moment {
        let i = i.min(self.frames().saturating_sub(1));
        let t = i as f32 / self.spec.fps as f32;
        let hole = self.screw_hole();
        let fallback = HandKey {
            at: Vec3::ZERO,
            yaw: 0.0,
            pitch: 0.0,
            close: 0.0,
        };
        let mut right = self.right.at(t).unwrap_or(fallback);
        let left = self.left.at(t).unwrap_or(fallback);
        let (twist, turned, fraction) = self.twist_at(t);
        right.yaw += twist;

        let (carry_shaft, screw) = (self.span(Phase::CarryShaft, 0), self.span(Phase::Screw, 0));
        let (carry_gear, insert) = (self.span(Phase::CarryGear, 0), self.span(Phase::Insert, 0));
        let at_start = |t0: f32| self.right.at(t0).unwrap_or(fallback);

        let shaft = if t < carry_shaft.0 {
            self.lying(PartKind::Shaft)
        } else if t < screw.0 {
            self.carried(PartKind::Shaft, &at_start(carry_shaft.0), &right)
        } else {
            let grab = self.carried(
                PartKind::Shaft,
                &at_start(carry_shaft.0),
                &at_start(screw.0),
            );
            PartState {
                at: hole.with_z(SHAFT_Z_START + (SHAFT_Z_END - SHAFT_Z_START) * fraction),
                yaw_deg: grab.yaw_deg + turned.to_degrees(),
                present: true,
                ..grab
            }
        };
        let gear = if t < carry_gear.0 {
            self.lying(PartKind::Gear)
        } else if t < insert.1 {
            self.carried(PartKind::Gear, &at_start(carry_gear.0), &right)
        } else {
            let grab = self.carried(PartKind::Gear, &at_start(carry_gear.0), &at_start(insert.1));
            PartState {
                at: hole.with_z(SHAFT_Z_END + GEAR_ON_SHAFT_MM),
                present: true,
                ..grab
            }
        };
        let base = self.lying(PartKind::Base);
        Moment {
            right,
            left,
            parts: [gear, shaft, base],
        }
    }

    /// Where `part` lay on the table at the start, and how high above its origin the hand
    /// holds it.
    fn placed(&self, part: PartKind) -> ((Vec2, f32), f32) {
        match part {
            PartKind::Gear => (self.gear, GEAR_GRIP_MM),
            PartKind::Shaft => (self.shaft, SHAFT_GRIP_MM),
            PartKind::Base => (self.base, 0.0),
        }
    }

    fn lying(&self, part: PartKind) -> PartState {
        let ((at, yaw_deg), _) = self.placed(part);
        PartState {
            part,
            at: at.extend(0.0),
            yaw_deg,
            present: true,
        }
    }

    /// `part` picked up from where it lay by the hand at `grabbed`, now held by `hand`,
    /// turned with it.
    fn carried(&self, part: PartKind, grabbed: &HandKey, hand: &HandKey) -> PartState {
        let ((_, yaw_deg), grip) = self.placed(part);
        PartState {
            part,
            at: hand.at - Vec3::Z * grip,
            yaw_deg: yaw_deg + (hand.yaw - grabbed.yaw).to_degrees(),
            present: false,
        }
    }
}

/// The base plate, gear and shaft placed in the placement region without overlapping,
/// clear of the right hand's rest place; a fixed layout if the draws never fit.
fn sample_layout(rng: &mut SplitMix64) -> ((Vec2, f32), (Vec2, f32), (Vec2, f32)) {
    let clear_of_rest = |c: Vec2, r: f32| (c - Vec2::new(200.0, -200.0)).length() > r + 110.0;
    for _ in 0..50 {
        let base = Vec2::new(rng.range(-100.0, 40.0), rng.range(-50.0, 60.0));
        let base_yaw = rng.range(-180.0, 180.0);
        let mut placed: Vec<(Vec2, f32)> = alloc::vec![(base, 94.0)];
        let mut found = [None, None];
        for (k, radius) in [31.0f32, 12.0].into_iter().enumerate() {
            for _ in 0..60 {
                let c = Vec2::new(
                    rng.range(PLACEMENT_X_MM.0, PLACEMENT_X_MM.1),
                    rng.range(PLACEMENT_Y_MM.0, PLACEMENT_Y_MM.1),
                );
                if clear_of_rest(c, radius)
                    && placed
                        .iter()
                        .all(|(o, r)| (*o - c).length() > r + radius + 8.0)
                {
                    placed.push((c, radius));
                    found[k] = Some((c, rng.range(-180.0, 180.0)));
                    break;
                }
            }
        }
        if let [Some(gear), Some(shaft)] = found {
            return ((base, base_yaw), gear, shaft);
        }
    }
    (
        (Vec2::new(-30.0, 20.0), 15.0),
        (Vec2::new(100.0, 80.0), 0.0),
        (Vec2::new(-115.0, -90.0), 0.0),
    )
}

/// The direction (radians about the table normal) from a shoulder to `p`.
fn yaw_towards(shoulder: Vec2, p: Vec3) -> f32 {
    libm::atan2f(p.y - shoulder.y, p.x - shoulder.x)
}

/// Degrees into (−180, 180].
fn wrap_deg(a: f32) -> f32 {
    let r = crate::parts::rem_euclid(a + 180.0, 360.0) - 180.0;
    if r <= -180.0 {
        r + 360.0
    } else {
        r
    }
}

/// Finger bones (proximal, middle, distal lengths, mm), the knuckle (MCP) in the hand's
/// frame and the spread (degrees) of index, middle, ring and little fingers.
const FINGERS: [([f32; 3], [f32; 3], f32); 4] = [
    ([38.0, 22.0, 17.0], [82.0, 20.0, 0.0], 8.0),
    ([40.0, 24.0, 17.0], [86.0, 2.0, 0.0], 0.0),
    ([37.0, 23.0, 16.0], [80.0, -15.0, -1.0], -8.0),
    ([30.0, 18.0, 15.0], [70.0, -30.0, -3.0], -16.0),
];
/// Thumb: CMC in the hand's frame, bone lengths, directions of the bones open and closed.
const THUMB_CMC: [f32; 3] = [22.0, 18.0, -12.0];
const THUMB_BONES: [f32; 3] = [42.0, 30.0, 24.0];
const THUMB_OPEN: [[f32; 3]; 3] = [[0.75, 0.62, -0.2], [0.85, 0.45, -0.25], [0.9, 0.3, -0.3]];
const THUMB_CLOSED: [[f32; 3]; 3] = [
    [0.7, 0.35, -0.62],
    [0.55, -0.15, -0.82],
    [0.35, -0.35, -0.87],
];

/// The 21 joints of a hand in its own frame (wrist at the origin, x along the fingers, y
/// to the thumb's side of a right hand, z out of its back), `close` 0 (open) to 1.
fn hand_shape(close: f32) -> [Vec3; 21] {
    let c = close.clamp(0.0, 1.0);
    let mut j = [Vec3::ZERO; 21];
    let mut p = Vec3::from(THUMB_CMC);
    j[1] = p;
    for k in 0..3 {
        let a = Vec3::from(THUMB_OPEN[k]);
        let b = Vec3::from(THUMB_CLOSED[k]);
        let d = (a + (b - a) * c).normalize_or_zero();
        p += d * THUMB_BONES[k];
        j[2 + k] = p;
    }
    let flex = [10.0 + 40.0 * c, 10.0 + 50.0 * c, 5.0 + 30.0 * c].map(|d: f32| d.to_radians());
    for (f, (bones, mcp, spread)) in FINGERS.iter().enumerate() {
        let s = spread.to_radians();
        let along = Vec3::new(libm::cosf(s), libm::sinf(s), 0.0);
        let mut p = Vec3::from(*mcp);
        let base = 5 + 4 * f;
        j[base] = p;
        let mut angle = 0.0;
        for k in 0..3 {
            angle += flex[k];
            let d = along * libm::cosf(angle) - Vec3::Z * libm::sinf(angle);
            p += d * bones[k];
            j[base + 1 + k] = p;
        }
    }
    j
}

/// A hand's joints in the table frame: the right hand held at `key.at` (the point between
/// the thumb's and the index and middle fingers' tips); with `mirror` a left hand, placed
/// by its palm's centre instead (it rests, it does not hold).
fn hand_joints(key: &HandKey, mirror: bool) -> [Vec3; 21] {
    let mut j = hand_shape(key.close);
    if mirror {
        for p in &mut j {
            p.y = -p.y;
        }
    }
    let anchor = if mirror {
        (j[0] + j[9]) * 0.5 + Vec3::Z * -12.0
    } else {
        (j[4] + j[8] + j[12]) / 3.0
    };
    let r = Mat3::from_rotation_z(key.yaw) * Mat3::from_rotation_y(key.pitch);
    j.map(|p| r * (p - anchor) + key.at)
}

/// Capsules between joints: (from, to, radius at from, radius at to).
fn hand_capsules(j: &[Vec3; 21]) -> Vec<(Vec3, Vec3, f32, f32)> {
    let mut c = Vec::new();
    for (k, r) in [(5, 12.0), (9, 12.0), (13, 12.0), (17, 11.0), (1, 12.0)] {
        c.push((j[0], j[k], 13.0, r));
    }
    c.push((j[5], j[17], 11.0, 10.0));
    c.push((j[1], j[5], 12.0, 11.0));
    for (k, r) in [(1, 11.0), (2, 9.5), (3, 8.5)] {
        c.push((j[k], j[k + 1], r, r - 0.5));
    }
    for f in 0..4 {
        let b = 5 + 4 * f;
        let shrink = if f == 3 { 1.0 } else { 0.0 };
        for (k, r) in [(0, 9.0), (1, 8.0), (2, 7.0)] {
            c.push((j[b + k], j[b + k + 1], r - shrink, r - shrink - 0.5));
        }
    }
    c
}

/// The meshes of the hands and forearms (skin) and of the sleeves, table frame, for each
/// (joints, shoulder).
fn arm_meshes(arms: &[([Vec3; 21], Vec2)]) -> (Option<Mesh>, Option<Mesh>) {
    let mut skin = MeshBuilder::default();
    let mut sleeve = MeshBuilder::default();
    for (j, shoulder) in arms {
        for (a, b, ra, rb) in hand_capsules(j) {
            capsule(&mut skin, a, b, ra, rb);
        }
        // The forearm runs from the wrist back towards the shoulder to an elbow no higher
        // than the wrist; the sleeved upper arm on from there, out of view.
        let wrist = j[0];
        let back = (*shoulder - wrist.truncate()).normalize_or_zero();
        let elbow =
            (wrist.truncate() + back * 240.0).extend((0.5 * wrist.z + 30.0).clamp(40.0, 140.0));
        capsule(&mut skin, wrist, elbow, 25.0, 32.0);
        let upper = (elbow.truncate() + back * 300.0).extend(elbow.z + 60.0);
        capsule(
            &mut sleeve,
            elbow - (elbow - wrist).normalize_or_zero() * 60.0,
            upper,
            37.0,
            45.0,
        );
    }
    (skin.build().ok(), sleeve.build().ok())
}

/// A tapered capsule from `a` (radius `ra`) to `b` (radius `rb`): a cylinder with
/// half-sphere ends.
fn capsule(m: &mut MeshBuilder, a: Vec3, b: Vec3, ra: f32, rb: f32) {
    const N: usize = 12;
    let Some(axis) = (b - a).try_normalize() else {
        return;
    };
    let helper = if axis.z.abs() < 0.9 { Vec3::Z } else { Vec3::X };
    let u = axis.cross(helper).normalize_or_zero();
    let v = axis.cross(u);
    let ring = |c: Vec3, r: f32| -> [Vec3; N] {
        core::array::from_fn(|k| {
            let t = TAU * k as f32 / N as f32;
            c + u * (r * libm::cosf(t)) + v * (r * libm::sinf(t))
        })
    };
    // Latitudes of the caps: the ring at the end, then two nearer the pole, then the pole.
    let lat = [0.0f32, 0.45, 0.9];
    let mut rings: Vec<[Vec3; N]> = Vec::new();
    for &l in lat.iter().rev() {
        rings.push(ring(a - axis * (ra * libm::sinf(l)), ra * libm::cosf(l)));
    }
    for &l in &lat {
        rings.push(ring(b + axis * (rb * libm::sinf(l)), rb * libm::cosf(l)));
    }
    for w in rings.windows(2) {
        for k in 0..N {
            let n = (k + 1) % N;
            m.quad(w[0][k], w[0][n], w[1][n], w[1][k]);
        }
    }
    let (pa, pb) = (a - axis * ra, b + axis * rb);
    if let (Some(first), Some(last)) = (rings.first(), rings.last()) {
        for k in 0..N {
            let n = (k + 1) % N;
            m.triangle(pa, first[n], first[k]);
            m.triangle(pb, last[k], last[n]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn small() -> DemoSpec {
        DemoSpec {
            width: 160,
            height: 120,
            fps: 30,
        }
    }

    #[test]
    fn the_same_seed_gives_the_same_bytes() {
        let m = PartMeshes::built_in().unwrap();
        let (a, b) = (
            Demonstration::sample(7, &small()),
            Demonstration::sample(7, &small()),
        );
        assert_eq!(a, b);
        let screw = a.phases()[3].first_frame + 5;
        for i in [0, screw] {
            assert_eq!(a.render_frame(i, &m), b.render_frame(i, &m));
        }
        let c = Demonstration::sample(8, &small());
        assert_ne!(a.render_frame(0, &m).rgb, c.render_frame(0, &m).rgb);
    }

    #[test]
    fn every_phase_comes_in_order_and_labels_its_frames() {
        use Phase::*;
        let script = [
            Rest, ReachShaft, CarryShaft, Screw, Rest, ReachGear, CarryGear, Insert, Rest,
        ];
        for seed in 0..20 {
            let d = Demonstration::sample(seed, &DemoSpec::default());
            let phases: Vec<Phase> = d.phases().iter().map(|p| p.phase).collect();
            assert_eq!(phases, script);
            let mut next = 0;
            for span in d.phases() {
                assert_eq!(span.first_frame, next);
                next += span.frames;
                for i in span.first_frame..span.first_frame + span.frames {
                    assert_eq!(d.class(i), span.phase.class());
                }
            }
            let seconds = d.frames() as f32 / 30.0;
            assert!((12.0..=20.5).contains(&seconds), "{seconds} s");
            let screw = d.phases()[3].frames as f32 / 30.0;
            let insert = d.phases()[7].frames as f32 / 30.0;
            assert!((2.0..=4.0).contains(&screw) && (1.0..=2.0).contains(&insert));
        }
    }

    #[test]
    fn the_hand_is_a_plausible_hand_and_moves_continuously() {
        for seed in 0..10 {
            let d = Demonstration::sample(seed, &DemoSpec::default());
            let mut last: Option<[[f32; 3]; 21]> = None;
            for i in 0..d.frames() {
                let j = d.joints(i).map(Vec3::from);
                let palm = (j[9] - j[0]).length();
                assert!((80.0..=90.0).contains(&palm), "palm {palm}");
                for f in 0..4 {
                    let b = 5 + 4 * f;
                    let len: f32 = (0..3).map(|k| (j[b + k + 1] - j[b + k]).length()).sum();
                    assert!((55.0..=85.0).contains(&len), "finger {f}: {len}");
                }
                let low = j.iter().fold(f32::MAX, |m, p| m.min(p.z));
                let phase = d.phase(i);
                assert!(
                    low > -2.0,
                    "seed {seed} frame {i} ({phase:?}): a joint at z {low}"
                );
                if let Some(prev) = last {
                    let jump = j
                        .iter()
                        .zip(prev.map(Vec3::from))
                        .map(|(a, b)| (*a - b).length())
                        .fold(0.0f32, f32::max);
                    assert!(
                        jump < 45.0,
                        "seed {seed} frame {i}: a joint moved {jump} mm"
                    );
                }
                last = Some(d.joints(i));
            }
        }
    }

    #[test]
    fn screwing_turns_the_fingertips_back_and_forth_about_the_hole() {
        for seed in 0..10 {
            let d = Demonstration::sample(seed, &DemoSpec::default());
            let hole = d.screw_hole().truncate();
            let span = d.phases()[3];
            for tip in [4, 8, 12] {
                let (mut angles, mut radii) = (Vec::new(), Vec::new());
                for i in span.first_frame..span.first_frame + span.frames {
                    let p = Vec3::from(d.joints(i)[tip]).truncate() - hole;
                    angles.push(libm::atan2f(p.y, p.x));
                    radii.push(p.length());
                }
                let a0 = angles[0];
                let rel: Vec<f32> = angles
                    .iter()
                    .map(|a| {
                        crate::parts::rem_euclid(a - a0 + core::f32::consts::PI, TAU)
                            - core::f32::consts::PI
                    })
                    .collect();
                let changes = rel
                    .windows(2)
                    .filter(|w| (w[0] > 0.05 && w[1] <= 0.05) || (w[0] < -0.05 && w[1] >= -0.05))
                    .count();
                assert!(changes >= 4, "seed {seed} tip {tip}: {changes} reversals");
                let peak = rel.iter().fold(0.0f32, |m, a| m.max(a.abs())).to_degrees();
                assert!((45.0..=125.0).contains(&peak), "twist {peak}°");
                let mean = radii.iter().sum::<f32>() / radii.len() as f32;
                assert!(radii.iter().all(|r| (r - mean).abs() < 0.1 * mean + 1.0));
            }
        }
    }

    #[test]
    fn inserting_moves_the_hand_straight_down() {
        for seed in 0..10 {
            let d = Demonstration::sample(seed, &DemoSpec::default());
            for phase in [Phase::Insert, Phase::ReachGear] {
                let span = d.phases().iter().find(|p| p.phase == phase).unwrap();
                // The last part of the reach is its straight descent.
                let first = if phase == Phase::ReachGear {
                    span.first_frame + span.frames * 6 / 10
                } else {
                    span.first_frame
                };
                let a = Vec3::from(d.joints(first)[0]);
                let b = Vec3::from(d.joints(span.first_frame + span.frames - 1)[0]);
                let (dz, dxy) = ((b.z - a.z).abs(), (b - a).truncate().length());
                assert!(dz > 20.0 && dxy < 0.2 * dz, "{phase:?}: dz {dz}, dxy {dxy}");
            }
        }
    }

    #[test]
    fn the_gear_is_hidden_while_screwing_and_all_lie_in_view_at_rest() {
        let m = PartMeshes::built_in().unwrap();
        let spec = DemoSpec {
            width: 320,
            height: 240,
            fps: 30,
        };
        for seed in [1, 2] {
            let d = Demonstration::sample(seed, &spec);
            let first = d.render_frame(0, &m);
            assert!(
                first.truth.parts.iter().all(|p| p.truth.visible),
                "{first:?}"
            );
            let span = d.phases()[3];
            let frames: Vec<usize> = (span.first_frame..span.first_frame + span.frames)
                .step_by(6)
                .collect();
            let hidden = frames
                .iter()
                .filter(|&&i| d.render_frame(i, &m).truth.parts[0].truth.visible_fraction < 0.3)
                .count();
            assert!(
                hidden * 10 >= frames.len() * 8,
                "{hidden} of {}",
                frames.len()
            );
            let end = d.render_frame(d.frames() - 1, &m).truth;
            let hole = d.screw_hole();
            let (gear, shaft) = (end.parts[0], end.parts[1]);
            assert!(gear.truth.present && shaft.truth.present);
            assert!((gear.z_mm - (SHAFT_Z_END + GEAR_ON_SHAFT_MM)).abs() < 1e-3);
            assert!(
                (Vec2::new(gear.truth.x_mm, gear.truth.y_mm) - hole.truncate()).length() < 1e-3
            );
            assert!(gear.truth.visible);
        }
    }
}
