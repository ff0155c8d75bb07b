//! Test doubles shared by the set-up tests: the simulated servo bus behind a shared handle
//! (faults injected on the way), the arm connected to it, and the config and poses the tests
//! move between.

use crate::bus::driver::Driver;
use crate::bus::serial::{Port, PortError};
use crate::config::StationConfig;
use crate::sim::{FaultSwitches, SimTimePort};
use crate::station::{DriverArm, FrameRef, FrameSource, SimClock, StationError};
use hrc_core::arm::{ArmIds, JointAngles};
use hrc_core::pose::Pose;
use hrc_core::servo::control_table::xm430;
use hrc_core::servo::sim::{SimBus, SimConfig};
use hrc_core::synth::{render, Difficulty, Rgb, SceneSpec};
use hrc_core::time::Millis;
use std::cell::{Cell, RefCell};
use std::path::{Path, PathBuf};
use std::rc::Rc;

/// Goal ticks of joints 1–4, and the servo to overload on the way there.
pub(crate) type AlertOnWay = ([i32; 4], u8);

/// The simulated bus, shared with the test's camera (which looks at the servos), able to
/// raise an overload on a servo once the joints are on their way to a goal.
#[derive(Clone)]
pub(crate) struct SharedBus {
    port: Rc<RefCell<SimTimePort>>,
    pub(crate) switches: FaultSwitches,
    /// (goal ticks of joints 1–4, servo): overload that servo at the first write while
    /// the joints are on their way to that goal, 50–200 ticks short of it.
    pub(crate) alert_on_way_to: Rc<Cell<Option<AlertOnWay>>>,
}

impl SharedBus {
    pub(crate) fn items(&self, item: &hrc_core::servo::control_table::Item) -> Vec<i32> {
        let port = self.port.borrow();
        port.bus().servos().iter().map(|s| s.get(item)).collect()
    }

    pub(crate) fn ticks(&self) -> Vec<i32> {
        self.items(&xm430::PRESENT_POSITION)
    }

    pub(crate) fn torque(&self) -> Vec<bool> {
        let port = self.port.borrow();
        port.bus()
            .servos()
            .iter()
            .map(|s| s.torque_enabled())
            .collect()
    }

    pub(crate) fn instructions(&self) -> u64 {
        self.port.borrow().bus().stats().instructions
    }
}

impl Port for SharedBus {
    fn write_all(&mut self, bytes: &[u8]) -> Result<(), PortError> {
        if let Some((goal, id)) = self.alert_on_way_to.get() {
            let (goals, now) = (self.items(&xm430::GOAL_POSITION), self.ticks());
            // Mid-move: well on the way (the moves here are 300 ticks and more), not there.
            let left = (0..4).map(|j| (now[j] - goal[j]).abs()).max().unwrap_or(0);
            if goals[..4] == goal && (50..=200).contains(&left) {
                self.switches.alert.set(Some(id));
                self.alert_on_way_to.set(None);
            }
        }
        self.port.borrow_mut().write_all(bytes)
    }

    fn read(&mut self, buf: &mut [u8], deadline: std::time::Instant) -> Result<usize, PortError> {
        self.port.borrow_mut().read(buf, deadline)
    }

    fn discard_input(&mut self) -> Result<(), PortError> {
        self.port.borrow_mut().discard_input()
    }

    fn baud(&self) -> u32 {
        self.port.borrow().baud()
    }

    fn latency_margin(&self) -> std::time::Duration {
        self.port.borrow().latency_margin()
    }

    fn name(&self) -> String {
        self.port.borrow().name()
    }
}

/// Where the simulated arm rests before the command: away from home and the present
/// pose.
pub(crate) const REST: JointAngles = JointAngles([0.5, -1.2, 0.6, 0.6]);

/// The arm of `cfg` connected on a simulated bus at [`REST`] (torque off), as
/// `background --move-arm` connects the real one.
pub(crate) fn sim_arm(cfg: &StationConfig) -> (DriverArm<SharedBus>, SharedBus, SimClock) {
    let clock = SimClock::new(Millis(0));
    let ids = ArmIds {
        joints: cfg.bus.joint_ids,
        gripper: cfg.bus.gripper_id,
    };
    let switches = FaultSwitches::default();
    let mut sim = SimConfig::with_ids(&ids.all());
    for (servo, t) in sim.servos.iter_mut().zip(REST.to_ticks()) {
        servo.start_position = t;
    }
    let port = SimTimePort::new(
        SimBus::new_at(sim, Millis(0)),
        clock.clone(),
        switches.clone(),
    );
    let bus = SharedBus {
        port: Rc::new(RefCell::new(port)),
        switches,
        alert_on_way_to: Rc::new(Cell::new(None)),
    };
    let (arm, _) = DriverArm::connect(
        Driver::new(bus.clone()),
        ids,
        cfg.planner.limits.clone(),
        cfg.planner.drive_profile,
    )
    .unwrap();
    (arm, bus, clock)
}

pub(crate) fn near(ticks: &[i32], goal: JointAngles, within: i32) -> bool {
    ticks
        .iter()
        .zip(goal.to_ticks())
        .all(|(t, g)| (t - g).abs() <= within)
}

pub(crate) fn defaults() -> StationConfig {
    StationConfig::from_toml(Path::new("(defaults)"), "").unwrap()
}

/// The layout's home and present joints.
pub(crate) fn poses(cfg: &StationConfig) -> (JointAngles, JointAngles) {
    let r = cfg.layout.resolve(&cfg.planner.limits).unwrap();
    (r.home, r.present)
}

/// The arrive tolerance in ticks (0.03 rad ≈ 19.6).
pub(crate) fn tolerance(cfg: &StationConfig) -> i32 {
    (cfg.planner.arrive_tolerance_rad / (std::f32::consts::TAU / 4096.0)).ceil() as i32
}

/// After the overload of joint 2 (servo 12) on the way to the present pose: the fault's
/// `hardware_error` names it, the arm stopped between where it was and the pose, the
/// joints without the alert keep their torque, and `msg` says what to do.
pub(crate) fn stopped_by_the_overload(
    cfg: &StationConfig,
    bus: &SharedBus,
    hardware_error: &[u8; 5],
    msg: &str,
) {
    assert_eq!(hardware_error[1], 0x20, "{hardware_error:?}");
    assert!(bus.alert_on_way_to.get().is_none(), "the alert was raised");
    let (home, present) = poses(cfg);
    let end = bus.ticks();
    assert!(!near(&end[..4], present, tolerance(cfg)), "{end:?}");
    assert!(!near(&end[..4], home, tolerance(cfg)), "{end:?}");
    let torque = bus.torque();
    assert!(torque[0] && torque[2] && torque[3], "{torque:?}");
    assert!(
        msg.contains("joint 2: hardware error 0x20 (overload)"),
        "{msg}"
    );
    assert!(msg.contains("12 V supply off and on"), "{msg}");
}

/// A synthetic camera at 20 fps: `scenes[i % len]` on frame `i`, each with fresh noise;
/// `None` is the same room with the hand out of view.
pub(crate) struct Scenes {
    scenes: Vec<Option<SceneSpec>>,
    room: SceneSpec,
    frame: u64,
    buf: Vec<u8>,
}

impl Scenes {
    pub(crate) fn new(room: SceneSpec, scenes: Vec<Option<SceneSpec>>) -> Scenes {
        Scenes {
            scenes,
            room,
            frame: 0,
            buf: Vec::new(),
        }
    }
}

impl FrameSource for Scenes {
    fn next_frame(
        &mut self,
        _now: Millis,
        _want: bool,
    ) -> Result<Option<FrameRef<'_>>, StationError> {
        let i = (self.frame % self.scenes.len() as u64) as usize;
        let mut spec = self.scenes[i].clone().unwrap_or_else(|| {
            let mut s = self.room.clone();
            s.centre = (-10.0 * s.width as f32, -10.0 * s.height as f32);
            s
        });
        spec.seed = 7_000 + self.frame;
        self.frame += 1;
        render(&spec, &mut self.buf);
        let (width, height) = spec.effective_size();
        Ok(Some(FrameRef {
            data: &self.buf,
            width,
            height,
        }))
    }

    fn frame_interval_ms(&self) -> u64 {
        50
    }
}

pub(crate) fn palm(seed: u64, skin: Option<Rgb>) -> SceneSpec {
    let mut s = SceneSpec::sample(seed, Some(Pose::M5), 320, 240, Difficulty::Clean);
    if let Some(c) = skin {
        s.skin = c;
    }
    s
}

/// A fresh directory for one test's files.
pub(crate) fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hrc-setup-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}
