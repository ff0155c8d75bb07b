//! `hrc-station sim`: the whole station with no hardware. The planner drives the simulated
//! servo bus through the real driver on simulated time, and a scripted synthetic operator
//! ([`operator`]) answers on a synthetic camera ([`source`]) whose frames go through the
//! real recogniser; [`faults`] are injected on request.

pub mod faults;
pub mod operator;
pub mod source;

use crate::bus::serial::SerialPort;
use crate::config::StationConfig;
use crate::error::{EMPTY_SCENE_INSTRUCTION, PALM_INSTRUCTION};
use crate::setup::palm::{calibrate_on_palm, report_calibration, PalmCalibration, PalmOptions};
use crate::setup::reference::{capture_reference, report_capture, Capture, CaptureOptions};
use crate::startup::{
    connect_arm, load_for_run, make_recognizer, open_log, use_background, use_skin_calibration,
    LoadedReference,
};
use crate::station::{
    run_loop, Clock, DriverArm, LoopSetup, PlannerDriver, SimClock, StationError, Summary,
    WallClock,
};
pub use faults::{parse_fault, FaultKind, FaultSwitches, FaultWhen, SimFault, SimTimePort};
use hrc_core::arm::ArmIds;
use hrc_core::planner::Planner;
use hrc_core::recognizer::Recognizer;
use hrc_core::servo::control_table::xm430;
use hrc_core::servo::sim::{SimBus, SimConfig};
use hrc_core::time::Millis;
pub use operator::{plan, Operator, OperatorTiming};
pub use source::{CameraSim, SynthSource};
use std::path::PathBuf;

/// Everything `hrc-station sim` takes.
#[derive(Debug, Clone)]
pub struct SimOptions {
    /// Cycles to run.
    pub cycles: u32,
    /// Seed of the operator's script and the scenes.
    pub seed: u64,
    /// The inspection log to append to.
    pub log: PathBuf,
    /// The station configuration (layout, protocol, recogniser, bus IDs).
    pub config: StationConfig,
    /// The synthetic camera.
    pub camera: CameraSim,
    /// A fault to inject.
    pub fault: Option<SimFault>,
    /// Print every event and reading change.
    pub verbose: bool,
    /// Drive the servos on this serial port (the real arm, or `sim-bus --pty`) on the wall
    /// clock instead of the in-process bus on simulated time.
    pub bus: Option<PathBuf>,
    /// Skin calibration file (overrides `[skin] calibration` of the config).
    pub skin_calibration: Option<PathBuf>,
    /// Before the first cycle, calibrate the skin model on the synthetic operator's open
    /// palm, as `hrc-station calibrate` does on the camera (instead of loading a file).
    pub calibrate: bool,
    /// The reference frame of the empty scene.
    pub background: SimBackground,
    /// At this simulated time, ms, the room's light level drops to [`LIGHT_CHANGE_FACTOR`]
    /// of what it was (to see a reference go stale).
    pub light_change_ms: Option<u64>,
}

/// What the simulated station's light level is multiplied by at
/// [`SimOptions::light_change_ms`]: a lamp switched off.
pub const LIGHT_CHANGE_FACTOR: f32 = 0.6;

/// Where `sim` gets its reference frame of the empty scene.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
#[non_exhaustive]
pub enum SimBackground {
    /// None: frames are read on colour alone.
    #[default]
    None,
    /// This PNG (from `hrc-station background`, or saved from a simulated room).
    File(PathBuf),
    /// Taken before the first cycle from the simulated room, empty, with the routine of
    /// `hrc-station background`.
    Capture,
}

/// What a simulation run did, beyond the loop's summary.
#[derive(Debug, Clone)]
pub struct SimReport {
    /// The loop's summary.
    pub summary: Summary,
    /// Simulated time the run took, ms.
    pub sim_ms: u64,
    /// Present Position of servos 11–15 at the end, ticks.
    pub final_ticks: Vec<i32>,
    /// Whether every servo still had torque at the end (a held object is not dropped).
    pub torque_on: bool,
    /// The calibration taken with [`SimOptions::calibrate`].
    pub calibration: Option<PalmCalibration>,
    /// The reference taken with [`SimBackground::Capture`].
    pub background: Option<Capture>,
}

/// `sim --calibrate`: the synthetic operator is asked for an open palm and the station's
/// calibration routine reads it from the operator's frames, on the loop's clock.
fn calibrate_in_sim<C: Clock>(
    source: &mut SynthSource,
    clock: &mut C,
    recognizer: &mut Recognizer,
    out: &mut dyn std::io::Write,
) -> Result<PalmCalibration, StationError> {
    let opts = PalmOptions::default();
    let _ = writeln!(
        out,
        "skin calibration: the operator is asked to {PALM_INSTRUCTION}"
    );
    let now = clock.now();
    source
        .operator
        .show_open_palm(now, now.plus(opts.timeout_ms));
    let cal = calibrate_on_palm(source, clock, recognizer, &opts)?;
    source.operator.lower_hand(clock.now());
    report_calibration(out, &cal);
    Ok(cal)
}

/// `sim --background`: the camera shows the run's room with nobody in it, and the routine
/// of `hrc-station background` takes the reference from it, on the loop's clock.
fn background_in_sim<C: Clock>(
    source: &mut SynthSource,
    clock: &mut C,
    opts: &CaptureOptions,
    out: &mut dyn std::io::Write,
) -> Result<Capture, StationError> {
    let _ = writeln!(
        out,
        "reference of the empty scene: the room is cleared ({EMPTY_SCENE_INSTRUCTION})"
    );
    source.show_empty_room(true);
    let cap = capture_reference(source, clock, opts);
    source.show_empty_room(false);
    let cap = cap?;
    report_capture(out, &cap);
    Ok(cap)
}

/// Runs the whole station with no hardware: the planner drives the simulated servo bus
/// through the real driver, the synthetic operator's frames go through the real recogniser,
/// all on simulated time. Deterministic for a seed.
///
/// # Errors
/// A bad layout, servos missing, or a log that cannot be opened.
pub fn run_sim(opts: &SimOptions, out: &mut dyn std::io::Write) -> Result<SimReport, StationError> {
    let cfg = &opts.config;
    let planner_cfg = cfg.planner_config();
    let ids = ArmIds {
        joints: cfg.bus.joint_ids,
        gripper: cfg.bus.gripper_id,
    };
    let timing = OperatorTiming {
        hold_ms: planner_cfg.protocol.hold_ms,
        max_gap_ms: planner_cfg.protocol.max_gap_ms,
        fist_cancel_ms: planner_cfg.protocol.fist_cancel_ms,
        phase_timeout_ms: planner_cfg.protocol.phase_timeout_ms,
    };
    let n = usize::try_from(opts.cycles).unwrap_or(0);
    let operator = Operator::new(plan(opts.seed, n), timing, opts.seed);
    let switches = FaultSwitches::default();
    let planner = Planner::new(planner_cfg, cfg.layout.clone())?;
    // A calibration file that cannot be used stops the run before anything starts.
    let mut recognizer = make_recognizer(cfg, None, out)?;
    if !opts.calibrate {
        use_skin_calibration(&mut recognizer, opts.skin_calibration.as_deref(), cfg, out)?;
    }
    let mut source = SynthSource::new(
        operator,
        opts.camera,
        opts.seed,
        opts.fault,
        switches.clone(),
    );
    if let Some(ms) = opts.light_change_ms {
        source.change_light_at(Millis(ms), LIGHT_CHANGE_FACTOR);
    }
    // A reference file is checked against the simulated camera's frames before the bus.
    // The config's `[camera] background` is a picture of the real cell, not of this room.
    if let Some(p) = &cfg.camera.background {
        let _ = writeln!(
            out,
            "(sim does not use [camera] background {}: it shows the real cell, not the \
             simulated room)",
            p.display()
        );
    }
    let frame_size = source.room().effective_size();
    match &opts.background {
        SimBackground::File(p) => {
            let loaded = load_for_run(Some(p))?;
            use_background(&mut recognizer, loaded.as_ref(), frame_size, out)?;
        }
        SimBackground::None => use_background(&mut recognizer, None, frame_size, out)?,
        _ => {}
    }
    // The servos: the in-process bus on simulated time, or a serial port on the wall clock.
    enum Arm {
        Sim(DriverArm<SimTimePort>, SimClock),
        Serial(DriverArm<SerialPort>, WallClock),
    }
    let mut arm = match &opts.bus {
        None => {
            let clock = SimClock::new(Millis(0));
            let bus = SimBus::new_at(SimConfig::with_ids(&ids.all()), Millis(0));
            let port = SimTimePort::new(bus, clock.clone(), switches.clone());
            Arm::Sim(connect_arm(cfg, port, out)?, clock)
        }
        Some(path) => {
            let port = SerialPort::open(Some(path), cfg.bus.baud)?;
            Arm::Serial(connect_arm(cfg, port, out)?, WallClock::new())
        }
    };
    let (log, _) = open_log(&opts.log, out)?;
    let background = if opts.background == SimBackground::Capture {
        let capture = CaptureOptions::default();
        let cap = match &mut arm {
            Arm::Sim(_, clock) => background_in_sim(&mut source, clock, &capture, out),
            Arm::Serial(_, clock) => background_in_sim(&mut source, clock, &capture, out),
        }?;
        let loaded = LoadedReference {
            path: None,
            reference: cap.reference.clone(),
        };
        use_background(&mut recognizer, Some(&loaded), frame_size, out)?;
        Some(cap)
    } else {
        None
    };
    let calibration = if opts.calibrate {
        Some(match &mut arm {
            Arm::Sim(_, clock) => calibrate_in_sim(&mut source, clock, &mut recognizer, out),
            Arm::Serial(_, clock) => calibrate_in_sim(&mut source, clock, &mut recognizer, out),
        }?)
    } else {
        None
    };
    let status_period_ms = cfg.timings.servo_poll_ms;
    let setup = LoopSetup {
        recognizer,
        log,
        cycles: Some(opts.cycles),
        out,
        wall_time: false,
        stop: None,
        estop: Some(switches.estop.clone()),
        verbose: opts.verbose,
    };
    let mut end = None;
    let (summary, sim_ms) = match arm {
        Arm::Sim(arm, clock) => {
            let driver = PlannerDriver::new(planner, arm, status_period_ms);
            let summary = run_loop(setup, source, driver, clock.clone(), |arm| {
                // The simulated servos themselves, not what the bus last said.
                let bus = arm.driver_mut().port().bus();
                end = Some((
                    bus.servos()
                        .iter()
                        .map(|s| s.get(&xm430::PRESENT_POSITION))
                        .collect::<Vec<_>>(),
                    bus.servos().iter().all(|s| s.torque_enabled()),
                ));
            })?;
            (summary, clock.now().0)
        }
        Arm::Serial(arm, clock) => {
            let all = ids.all();
            let driver = PlannerDriver::new(planner, arm, status_period_ms);
            let summary = run_loop(setup, source, driver, clock.clone(), |arm| {
                let s = arm.last_status();
                let mut ticks = s.present_ticks.to_vec();
                ticks.push(s.gripper_ticks);
                let torque = all.iter().all(|&id| {
                    arm.driver_mut()
                        .read_item(id, &xm430::TORQUE_ENABLE)
                        .is_ok_and(|t| t == 1)
                });
                end = Some((ticks, torque));
            })?;
            (summary, clock.now().0)
        }
    };
    let (final_ticks, torque_on) = end.unwrap_or_default();
    Ok(SimReport {
        summary,
        sim_ms,
        final_ticks,
        torque_on,
        calibration,
        background,
    })
}
