//! The synthetic camera: renders what the operator shows with `hrc_core::synth`, one
//! operator in one room for the whole run, and flips the fault switches at the planned
//! moment.

use super::faults::{FaultKind, FaultSwitches, FaultWhen, SimFault};
use super::operator::{Operator, Shown};
use crate::sim::operator::Ask;
use crate::station::{FrameRef, FrameSource, StationError};
use hrc_core::planner::{PlannerEvent, Target};
use hrc_core::pose::Pose;
use hrc_core::protocol::{Event as ProtocolEvent, Phase, PromptKind};
use hrc_core::synth;
use hrc_core::synth::rng::SplitMix64;
use hrc_core::synth::{Difficulty, SceneSpec};
use hrc_core::time::Millis;

/// How the synthetic camera renders the operator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraSim {
    /// Frame width.
    pub width: u32,
    /// Frame height.
    pub height: u32,
    /// Frames per second (simulated).
    pub fps: u32,
    /// How hard the scenes are.
    pub difficulty: Difficulty,
}

impl Default for CameraSim {
    fn default() -> Self {
        CameraSim {
            width: 320,
            height: 240,
            fps: 20,
            difficulty: Difficulty::Clean,
        }
    }
}

fn mix(seed: u64, a: u64, b: u64) -> u64 {
    let mut r = SplitMix64::new(seed ^ a.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ b.rotate_left(32));
    r.next_u64()
}

/// The synthetic operator in front of a synthetic camera: renders what the operator shows
/// with `hrc_core::synth`, and flips the fault switches at the planned moment.
pub struct SynthSource {
    pub(super) operator: Operator,
    camera: CameraSim,
    seed: u64,
    /// The run's room, drawn once: its walls, doors and furniture, its light, the camera's
    /// blur, noise level and chroma subsampling, and the operator's skin tone are the same
    /// in every scene (what a skin calibration or a reference of the empty room taken at
    /// the start relies on). The hand's place, pose and sleeve, the people and other hands
    /// in view, and each frame's sensor noise change from scene to scene.
    room: SceneSpec,
    /// Show the empty room (no hand, no people) instead of the operator.
    empty_room: bool,
    /// From this time on the room's light level is multiplied by the factor.
    light_change: Option<(Millis, f32)>,
    buf: Vec<u8>,
    cache: Option<((usize, u32, Shown), SceneSpec)>,
    frame_no: u64,
    fault: Option<SimFault>,
    fault_at: Option<Millis>,
    switches: FaultSwitches,
}

impl SynthSource {
    pub fn new(
        operator: Operator,
        camera: CameraSim,
        seed: u64,
        fault: Option<SimFault>,
        switches: FaultSwitches,
    ) -> SynthSource {
        // One operator in one room: one scene's room, light and skin drawn for the run.
        let room = SceneSpec::sample(
            mix(seed, u64::MAX, 0),
            Some(Pose::M5),
            camera.width,
            camera.height,
            camera.difficulty,
        );
        SynthSource {
            operator,
            camera,
            seed,
            room,
            empty_room: false,
            light_change: None,
            buf: Vec::new(),
            cache: None,
            frame_no: 0,
            fault,
            fault_at: None,
            switches,
        }
    }

    fn spec_for(&mut self, shown: Shown, scene: u32) -> SceneSpec {
        let cycle = self.operator.cycle_index();
        let key = (cycle, scene, shown);
        if let Some((k, spec)) = &self.cache {
            if *k == key {
                return spec.clone();
            }
        }
        let target = self.operator.current().map_or(Pose::M5, |p| p.rank);
        let scene_seed = mix(self.seed, cycle as u64, u64::from(scene));
        let (w, h, d) = (
            self.camera.width,
            self.camera.height,
            self.camera.difficulty,
        );
        let mut spec = match shown {
            Shown::Pose(p) => SceneSpec::sample(scene_seed, Some(p), w, h, d),
            Shown::Fist => SceneSpec::sample(scene_seed, None, w, h, d),
            Shown::NoHand => {
                // The same room with the hand out of view.
                let mut s = SceneSpec::sample(scene_seed, Some(target), w, h, d);
                s.centre = (-10.0 * w as f32, -10.0 * h as f32);
                s
            }
        };
        let room = &self.room;
        (spec.skin, spec.light) = (room.skin, room.light);
        (spec.blur_px, spec.noise_sigma, spec.chroma_subsample) =
            (room.blur_px, room.noise_sigma, room.chroma_subsample);
        // The walls and furniture stay; people and other hands come and go. (Walls and
        // furniture are drawn without regard to the hand, so any of them may be behind it.)
        spec.clutter.wall = room.clutter.wall;
        spec.clutter.blocks.clone_from(&room.clutter.blocks);
        self.cache = Some((key, spec.clone()));
        spec
    }

    /// With `true`, the camera shows the run's room empty, as for the reference of the empty
    /// scene: no hand and no people (fresh sensor noise in every frame); with `false`, the
    /// operator again.
    pub fn show_empty_room(&mut self, empty: bool) {
        self.empty_room = empty;
    }

    /// From `at` on, the room's light level is multiplied by `factor` (a lamp switched off,
    /// a cloud): what makes a reference of the empty scene stale.
    pub fn change_light_at(&mut self, at: Millis, factor: f32) {
        self.light_change = Some((at, factor));
    }

    /// The run's room (walls, furniture, light, camera, skin).
    #[must_use]
    pub fn room(&self) -> &SceneSpec {
        &self.room
    }

    /// Starts the fault's countdown at the first matching moment.
    fn arm_fault(&mut self, now: Millis, cycle: u32, when: FaultWhen, matches: bool) {
        if let Some(f) = self.fault {
            if matches && self.fault_at.is_none() && f.when == when && cycle >= f.from_cycle {
                self.fault_at = Some(now.plus(f.after_ms));
            }
        }
    }

    fn check_fault(&mut self, now: Millis) {
        let (Some(fault), Some(at)) = (self.fault, self.fault_at) else {
            return;
        };
        if now < at {
            return;
        }
        match fault.kind {
            FaultKind::EStop => self.switches.estop.set(true),
            FaultKind::Disconnect => self.switches.disconnected.set(true),
            FaultKind::ServoAlert { id } => self.switches.alert.set(Some(id)),
        }
        self.fault = None;
        self.fault_at = None;
    }
}

impl FrameSource for SynthSource {
    fn next_frame(
        &mut self,
        now: Millis,
        want: bool,
    ) -> Result<Option<FrameRef<'_>>, StationError> {
        self.check_fault(now);
        self.operator.tick(now);
        self.frame_no += 1;
        if !want {
            return Ok(None);
        }
        let mut spec = if self.empty_room {
            self.room.clone()
        } else {
            let (shown, scene) = self.operator.shown_scene(now);
            self.spec_for(shown, scene)
        };
        // Fresh sensor noise in every frame.
        spec.seed = mix(self.seed, 0xF4A3, self.frame_no);
        if let Some((at, factor)) = self.light_change {
            if now >= at {
                spec.light.level *= factor;
            }
        }
        let (w, h) = spec.effective_size();
        if self.empty_room {
            synth::render_background(&spec, &mut self.buf);
        } else {
            synth::render(&spec, &mut self.buf);
        }
        Ok(Some(FrameRef {
            data: &self.buf,
            width: w,
            height: h,
        }))
    }

    fn frame_interval_ms(&self) -> u64 {
        1000 / u64::from(self.camera.fps.max(1))
    }

    fn on_event(&mut self, now: Millis, event: &PlannerEvent) {
        match event {
            PlannerEvent::Moving {
                cycle,
                target: Target::PlaceApproach { .. },
                ..
            } => self.arm_fault(now, *cycle, FaultWhen::PlaceMove, true),
            PlannerEvent::CycleStarted { cycle } => {
                self.operator
                    .begin_cycle(usize::try_from(cycle.saturating_sub(1)).unwrap_or(0));
            }
            PlannerEvent::Protocol { cycle, event } => match event {
                ProtocolEvent::Prompt(kind) => {
                    let ask = match kind {
                        PromptKind::ShowRank => Ask::Rank,
                        _ => Ask::Material,
                    };
                    self.arm_fault(now, *cycle, FaultWhen::MaterialPrompt, ask == Ask::Material);
                    self.operator.on_prompt(now, ask);
                }
                ProtocolEvent::Holding { pose, .. } => self.operator.on_reading_shown(now, *pose),
                ProtocolEvent::WrongKind { got, .. } => self.operator.on_reading_shown(now, *got),
                ProtocolEvent::Accepted { phase, pose } => {
                    let ask = match phase {
                        Phase::Rank => Ask::Rank,
                        _ => Ask::Material,
                    };
                    self.operator.on_accepted(now, ask, *pose);
                }
                ProtocolEvent::Result { .. } | ProtocolEvent::Unresolved { .. } => {
                    self.operator.on_answer_over(now);
                }
                _ => {}
            },
            _ => {}
        }
    }

    fn intended(&self, cycle: u32) -> Option<(Pose, Pose)> {
        let i = usize::try_from(cycle.checked_sub(1)?).ok()?;
        self.operator.plan_of(i).map(|p| (p.rank, p.material))
    }

    fn corrections(&self, cycle: u32) -> u32 {
        cycle
            .checked_sub(1)
            .and_then(|c| usize::try_from(c).ok())
            .map_or(0, |i| self.operator.corrections(i))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::operator::{plan, TEST_TIMING};
    use crate::sim::{OperatorTiming, LIGHT_CHANGE_FACTOR};

    const TIMING: OperatorTiming = TEST_TIMING;

    #[test]
    fn one_operator_in_one_room_for_the_whole_run() {
        let operator = Operator::new(plan(5, 4), TIMING, 5);
        let mut source = SynthSource::new(
            operator,
            CameraSim::default(),
            5,
            None,
            FaultSwitches::default(),
        );
        let a = source.spec_for(Shown::Pose(Pose::RB), 0);
        let b = source.spec_for(Shown::Pose(Pose::M3), 1);
        let c = source.spec_for(Shown::Fist, 2);
        for other in [&b, &c] {
            assert_eq!(other.skin, a.skin);
            assert_eq!(other.light, a.light);
            // The same walls, doors and furniture, seen by the same camera.
            assert_eq!(other.clutter.wall, a.clutter.wall);
            assert_eq!(other.clutter.blocks, a.clutter.blocks);
            assert_eq!(
                (other.blur_px, other.noise_sigma, other.chroma_subsample),
                (a.blur_px, a.noise_sigma, a.chroma_subsample)
            );
        }
        // The hand's place still differs.
        assert_ne!(a.centre, b.centre);
        // Another run is another operator.
        let mut other_run = SynthSource::new(
            Operator::new(plan(6, 4), TIMING, 6),
            CameraSim::default(),
            6,
            None,
            FaultSwitches::default(),
        );
        assert_ne!(other_run.spec_for(Shown::Pose(Pose::RB), 0).skin, a.skin);
    }

    #[test]
    fn the_empty_room_is_the_run_s_room_with_nobody_in_it_until_the_light_changes() {
        let camera = CameraSim {
            difficulty: Difficulty::Typical,
            ..CameraSim::default()
        };
        let operator = Operator::new(plan(5, 2), TIMING, 5);
        let mut source = SynthSource::new(operator, camera, 5, None, FaultSwitches::default());
        source.show_empty_room(true);
        let room = source.room().clone();
        let frame = |source: &mut SynthSource, t: u64| {
            let f = source.next_frame(Millis(t), true).unwrap().unwrap();
            (f.data.to_vec(), f.width, f.height)
        };
        let (a, w, h) = frame(&mut source, 0);
        let (b, _, _) = frame(&mut source, 50);
        assert_eq!((w, h), (320, 240));
        // Fresh noise, same room: close but not equal.
        assert_ne!(a, b);
        let mut expected = room.clone();
        expected.seed = mix(5, 0xF4A3, 1);
        let mut drawn = Vec::new();
        synth::render_background(&expected, &mut drawn);
        assert_eq!(a, drawn);
        // From the change on, the light is dimmer.
        source.change_light_at(Millis(1000), LIGHT_CHANGE_FACTOR);
        let (dim, _, _) = frame(&mut source, 1000);
        let mean = |v: &[u8]| v.iter().map(|&x| f64::from(x)).sum::<f64>() / v.len() as f64;
        assert!(mean(&dim) < 0.75 * mean(&b), "{} {}", mean(&dim), mean(&b));
    }
}
