//! The station run loop and what it plugs together: a clock, a frame source and a servo
//! port. `hrc-station run` plugs in the wall clock, the V4L2 camera and the U2D2 serial
//! port; `hrc-station sim` plugs in simulated time, the synthetic operator's frames and the
//! simulated servo bus. Everything else is the same code.
//!
//! `hrc-station run` (real camera, real servos) is at the end of this module; the
//! simulation's plug-ins are in [`crate::sim`].

use std::cell::Cell;
use std::collections::BTreeMap;
use std::fmt;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::rc::Rc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

pub use hrc_core::arm::ArmIds;
use hrc_core::arm::{
    command_writes, gripper_current_write, hold_position_write, setup_writes, wanted_modes,
    ArmLimits, BusWrite, CommandWrites, DriveProfile, ServoModes, WriteKind,
};
use hrc_core::image::{ImageView, PixelFormat as CorePixelFormat};
use hrc_core::planner::{
    ArmCommand, ArmStatus, Fault, Input, LayoutError, Outcome, Output, Planner, PlannerEvent,
    Target,
};
use hrc_core::pose::Pose;
use hrc_core::protocol::{prompt_text, Event as ProtocolEvent, Phase, Reading};
use hrc_core::recognizer::{LandmarkNet, Observation, Recognizer};
use hrc_core::servo::control_table::xm430;
use hrc_core::time::Millis;
use serde::Serialize;

use crate::background::StaleWatch;
use crate::camera::{Camera, CameraError};
use crate::config::{BusPath, ConfigError, StationConfig};
use crate::driver::{Driver, DriverError};
use crate::inspection_log::{Confidence, InspectionLog, InspectionRecord, LogError, PhaseTimes};
use crate::serial::{Port, SerialPort};

/// Where time comes from. The loop never reads a clock any other way, so the simulation
/// runs on simulated time as fast as the CPU allows.
pub trait Clock {
    /// The current time.
    fn now(&self) -> Millis;
    /// Wait (or, simulated, jump) until `t`; returns at once if `t` is past.
    fn sleep_until(&mut self, t: Millis);
}

/// Real time since the clock was made.
#[derive(Debug, Clone)]
pub struct WallClock {
    start: Instant,
}

impl WallClock {
    /// A clock reading 0 now.
    #[must_use]
    pub fn new() -> WallClock {
        WallClock {
            start: Instant::now(),
        }
    }
}

impl Default for WallClock {
    fn default() -> Self {
        WallClock::new()
    }
}

impl Clock for WallClock {
    fn now(&self) -> Millis {
        Millis(u64::try_from(self.start.elapsed().as_millis()).unwrap_or(u64::MAX))
    }

    fn sleep_until(&mut self, t: Millis) {
        let now = self.now();
        if t > now {
            std::thread::sleep(std::time::Duration::from_millis(t.since(now)));
        }
    }
}

/// Simulated time: `sleep_until` jumps forward, nothing waits. Clones share one time, so
/// the simulated servo bus and the loop see the same clock.
#[derive(Debug, Clone, Default)]
pub struct SimClock {
    now: Rc<Cell<Millis>>,
}

impl SimClock {
    /// A clock at `start`.
    #[must_use]
    pub fn new(start: Millis) -> SimClock {
        SimClock {
            now: Rc::new(Cell::new(start)),
        }
    }
}

impl Clock for SimClock {
    fn now(&self) -> Millis {
        self.now.get()
    }

    fn sleep_until(&mut self, t: Millis) {
        // Time never runs backwards.
        self.now.set(self.now.get().max(t));
    }
}

/// One frame handed to the loop: packed RGB8.
#[derive(Debug, Clone, Copy)]
pub struct FrameRef<'a> {
    /// `width * height * 3` bytes.
    pub data: &'a [u8],
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
}

/// Where frames come from: the V4L2 camera, or the synthetic operator.
pub trait FrameSource {
    /// The next frame. With `want == false` the loop will not look at it (no answer is being
    /// asked for): a source may skip decoding or rendering and return `None`, but a camera
    /// still drains its queue so that the next wanted frame is fresh.
    ///
    /// # Errors
    /// A source that failed for good (camera unplugged).
    fn next_frame(&mut self, now: Millis, want: bool)
        -> Result<Option<FrameRef<'_>>, StationError>;

    /// How long after one frame the loop should ask for the next, ms (0 for a camera, whose
    /// `next_frame` waits for the device).
    fn frame_interval_ms(&self) -> u64;

    /// Every planner event, for sources that react to the station (the synthetic operator
    /// watches the prompts and the display).
    fn on_event(&mut self, _now: Millis, _event: &PlannerEvent) {}

    /// What the operator meant in `cycle`, when the source knows (a simulation).
    fn intended(&self, _cycle: u32) -> Option<(Pose, Pose)> {
        None
    }

    /// Times the operator had to correct a misread in `cycle`, when the source knows.
    fn corrections(&self, _cycle: u32) -> u32 {
        0
    }
}

/// Why the station stopped or could not start.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum StationError {
    /// The camera failed.
    #[error(transparent)]
    Camera(#[from] CameraError),
    /// The inspection log failed.
    #[error(transparent)]
    Log(#[from] LogError),
    /// The configuration is unusable.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The recogniser's settings are out of range.
    #[error("recognizer.{0}")]
    Recognizer(#[from] hrc_core::recognizer::ConfigError),
    /// The layout does not fit the arm.
    #[error("layout: {0}")]
    Layout(#[from] LayoutError),
    /// The servo bus could not be found or opened.
    #[error("servo bus: {0}")]
    Bus(String),
    /// Servos missing or silent at start-up.
    #[error("{0}")]
    Servos(String),
    /// A frame source other than the camera failed.
    #[error("frame source: {0}")]
    Source(String),
    /// The skin calibration could not be taken or loaded.
    #[error(transparent)]
    Calibration(#[from] crate::calibrate::CalibrationError),
    /// The reference frame of the empty scene could not be taken, loaded or used.
    #[error(transparent)]
    Background(#[from] crate::background::BackgroundError),
}

/// What went wrong on the bus, reduced to what the planner must know.
#[derive(Debug)]
#[non_exhaustive]
pub enum LinkError {
    /// The bus is gone or silent: [`Input::BusLost`].
    Lost(DriverError),
    /// A command the core refuses to turn into writes (outside the joint limits), or a servo
    /// alert: stop.
    Refused(String),
}

/// The planner's arm commands on a real [`Driver`]: sends the writes the core's
/// [`command_writes`] gives for each, with the reads they need and the retry rule.
pub struct DriverArm<P: Port> {
    driver: Driver<P>,
    ids: ArmIds,
    limits: ArmLimits,
    last: ArmStatus,
    /// Exchanges asked again after a missed or garbled reply ([`BUS_ATTEMPTS`]).
    retries: u32,
}

/// Tries per bus exchange that expects a reply before the bus counts as lost. One missed or
/// corrupted reply (noise on the line, a USB frame the adapter held back, a simulator the OS
/// descheduled) is not a lost bus; three in a row are. Every exchange retried here is
/// idempotent: a read, or a write of an absolute value.
pub const BUS_ATTEMPTS: usize = 3;

/// A reply that was missed or garbled, as opposed to a port that is gone or a servo that
/// answered with an error: worth asking again.
fn transient(e: &DriverError) -> bool {
    matches!(
        e,
        DriverError::Timeout { .. }
            | DriverError::Crc { .. }
            | DriverError::BadReply { .. }
            | DriverError::WrongId { .. }
    )
}

/// Runs `exchange` up to [`BUS_ATTEMPTS`] times while it fails with a [`transient`] error,
/// counting each repeat in `retries`.
fn with_retries<P: Port, T>(
    driver: &mut Driver<P>,
    retries: &mut u32,
    mut exchange: impl FnMut(&mut Driver<P>) -> Result<T, DriverError>,
) -> Result<T, DriverError> {
    let mut attempt = 1;
    loop {
        match exchange(driver) {
            Err(e) if transient(&e) && attempt < BUS_ATTEMPTS => {
                attempt += 1;
                *retries = retries.saturating_add(1);
            }
            other => return other,
        }
    }
}

/// Positions, motion and hardware errors of the arm's servos, in one try.
fn read_status<P: Port>(driver: &mut Driver<P>, ids: ArmIds) -> Result<ArmStatus, DriverError> {
    let all = ids.all();
    let pos = driver.sync_read(xm430::PRESENT_POSITION.address, 4, &all)?;
    let moving = driver.sync_read(xm430::MOVING.address, 1, &ids.joints)?;
    let hw = driver.sync_read(xm430::HARDWARE_ERROR_STATUS.address, 1, &all)?;
    let mut s = ArmStatus::default();
    for (i, b) in pos.iter().enumerate() {
        let t = xm430::PRESENT_POSITION.decode(b);
        match s.present_ticks.get_mut(i) {
            Some(slot) => *slot = t,
            None => s.gripper_ticks = t,
        }
    }
    s.moving = moving.iter().any(|b| b.first().copied().unwrap_or(0) != 0);
    for (slot, b) in s.hardware_error.iter_mut().zip(&hw) {
        *slot = b.first().copied().unwrap_or(0);
    }
    Ok(s)
}

/// Sends one of the core's writes: a Sync Write once (no servo answers, so there is no reply
/// to miss), a single Write with [`with_retries`] (it sets an absolute value).
fn send_write<P: Port>(
    driver: &mut Driver<P>,
    retries: &mut u32,
    write: &BusWrite,
) -> Result<(), DriverError> {
    let address = write.address();
    match write.kind() {
        WriteKind::Sync => {
            let entries: Vec<(u8, &[u8])> = write.entries().map(|e| (e.id, e.data)).collect();
            driver.sync_write(address, &entries)
        }
        WriteKind::Single => with_retries(driver, retries, |d| {
            write
                .entries()
                .try_for_each(|e| d.write(e.id, address, e.data))
        }),
    }
}

impl<P: Port> DriverArm<P> {
    /// Pings every servo and sets the modes the planner assumes. A missing servo, or one that
    /// is not an XM430-W350, stops the start with a message that names it.
    pub fn connect(
        mut driver: Driver<P>,
        ids: ArmIds,
        limits: ArmLimits,
        profile: DriveProfile,
    ) -> Result<(DriverArm<P>, Vec<String>), StationError> {
        let mut retries = 0;
        let mut missing = Vec::new();
        let mut found = Vec::new();
        let mut wrong_model = Vec::new();
        for id in ids.all() {
            match with_retries(&mut driver, &mut retries, |d| d.ping(id)) {
                Ok(info) if info.model == xm430::MODEL => {
                    found.push(format!("{id} (fw {})", info.firmware));
                }
                Ok(info) => wrong_model.push(format!("ID {id} is model {}", info.model)),
                Err(e) => missing.push(format!("{id} ({e})")),
            }
        }
        let port = driver.port().name();
        if found.is_empty() && wrong_model.is_empty() {
            return Err(StationError::Servos(format!(
                "no servo answered on {port}: is the 12 V supply on (the U2D2 does not power the servos), the bus cable plugged in, and the baud rate right?"
            )));
        }
        if !missing.is_empty() {
            return Err(StationError::Servos(format!(
                "servos not answering on {port}: {}; answering: {}. Check each servo's cable and ID",
                missing.join(", "),
                if found.is_empty() { "none".to_owned() } else { found.join(", ") }
            )));
        }
        if !wrong_model.is_empty() {
            return Err(StationError::Servos(format!(
                "{}; the station drives XM430-W350 servos (model {})",
                wrong_model.join(", "),
                xm430::MODEL
            )));
        }
        let mut notes = Vec::new();
        let lost = |e: DriverError| StationError::Servos(format!("servo setup failed: {e}"));
        for (id, want) in wanted_modes(ids, profile) {
            let mut read = |item| {
                with_retries(&mut driver, &mut retries, |d| d.read_item(id, item)).map_err(lost)
            };
            let have = ServoModes {
                operating_mode: read(&xm430::OPERATING_MODE)?,
                drive_mode: read(&xm430::DRIVE_MODE)?,
                return_delay: read(&xm430::RETURN_DELAY_TIME)?,
            };
            let writes = setup_writes(id, have, want);
            for w in &writes {
                send_write(&mut driver, &mut retries, w).map_err(lost)?;
            }
            if !writes.is_empty() {
                notes.push(format!(
                    "servo {id}: set Operating Mode {}, Drive Mode {}, Return Delay {} (were {}, {}, {})",
                    want.operating_mode,
                    want.drive_mode,
                    want.return_delay,
                    have.operating_mode,
                    have.drive_mode,
                    have.return_delay
                ));
            }
        }
        send_write(&mut driver, &mut retries, &gripper_current_write(ids)).map_err(lost)?;
        Ok((
            DriverArm {
                driver,
                ids,
                limits,
                last: ArmStatus::default(),
                retries,
            },
            notes,
        ))
    }

    pub fn driver_mut(&mut self) -> &mut Driver<P> {
        &mut self.driver
    }

    /// Sends one planner command: the core's writes for it in order, after the Present
    /// Position read a hold needs.
    pub fn execute(&mut self, cmd: &ArmCommand) -> Result<(), LinkError> {
        let plan = command_writes(cmd, self.ids, &self.limits)
            .map_err(|e| LinkError::Refused(e.to_string()))?;
        let writes = match plan {
            CommandWrites::Write(writes) => writes,
            CommandWrites::ReadThenHold(read) => {
                let present = with_retries(&mut self.driver, &mut self.retries, |d| {
                    d.sync_read(read.address(), read.length(), &read.ids)
                })
                .map_err(LinkError::Lost)?;
                let mut ticks = [0; 5];
                for (slot, b) in ticks.iter_mut().zip(&present) {
                    *slot = read.item.decode(b);
                }
                vec![hold_position_write(self.ids, ticks)]
            }
        };
        for w in &writes {
            send_write(&mut self.driver, &mut self.retries, w).map_err(LinkError::Lost)?;
        }
        Ok(())
    }

    /// Reads positions, motion and hardware errors of all five servos.
    pub fn status(&mut self) -> Result<ArmStatus, LinkError> {
        let ids = self.ids;
        match with_retries(&mut self.driver, &mut self.retries, |d| read_status(d, ids)) {
            Ok(s) => {
                self.last = s;
                Ok(s)
            }
            Err(e) => Err(self.judge(e)),
        }
    }

    /// A servo that flags the Alert bit still answers: report its hardware error rather than
    /// a lost bus, so the planner faults with the right reason.
    fn judge(&mut self, e: DriverError) -> LinkError {
        if matches!(
            e,
            DriverError::Alert { .. } | DriverError::Status { alert: true, .. }
        ) {
            let mut status = self.last;
            status.alert = true;
            for (i, id) in self.ids.all().iter().enumerate() {
                if let (Ok(h), Some(slot)) = (
                    self.driver.hardware_error(*id),
                    status.hardware_error.get_mut(i),
                ) {
                    *slot = h.0;
                }
            }
            self.last = status;
            return LinkError::Refused(format!(
                "servo alert: hardware error status {:?}",
                status.hardware_error
            ));
        }
        LinkError::Lost(e)
    }

    /// The last status read.
    pub fn last_status(&self) -> ArmStatus {
        self.last
    }

    /// Bus exchanges asked again after a missed or garbled reply, since [`DriverArm::connect`].
    pub fn retries(&self) -> u32 {
        self.retries
    }
}

/// How one cycle went, as printed and summarised.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CycleReport {
    /// Cycle number.
    pub cycle: u32,
    /// What the operator meant (simulation only).
    pub intended: Option<(Pose, Pose)>,
    /// What was filed; `None` = unresolved (or cut short by a fault).
    pub filed: Option<(Pose, Pose)>,
    /// From CycleStarted to CycleDone, ms.
    pub cycle_ms: u64,
    /// Prompts repeated after a time-out or a fist cancel.
    pub reprompts: u32,
    /// Misreads the operator corrected (simulation only).
    pub corrections: u32,
}

impl fmt::Display for CycleReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let pair = |p: Option<(Pose, Pose)>| {
            p.map_or_else(
                || "—".to_owned(),
                |(r, m)| format!("{}/{}", r.label(), m.label()),
            )
        };
        write!(f, "cycle {:>3}: ", self.cycle)?;
        if self.intended.is_some() {
            write!(f, "meant {:<5} ", pair(self.intended))?;
        }
        let filed = if self.filed.is_some() {
            pair(self.filed)
        } else {
            "unresolved".to_owned()
        };
        write!(
            f,
            "filed {:<10} {:>6.1} s  re-prompts {}",
            filed,
            self.cycle_ms as f64 / 1000.0,
            self.reprompts
        )?;
        if self.intended.is_some() {
            write!(f, "  corrections {}", self.corrections)?;
            if self.filed.is_some() && self.filed != self.intended {
                write!(f, "  MISMATCH")?;
            }
        }
        Ok(())
    }
}

/// The whole run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    /// Every finished cycle.
    pub cycles: Vec<CycleReport>,
    /// The fault that ended the run, if one did, and the cycle it struck in.
    pub fault: Option<(u32, Fault)>,
    /// Records written to the log in this run.
    pub logged: u32,
    /// Bus exchanges asked again after a missed or garbled reply.
    pub bus_retries: u32,
}

impl Summary {
    /// Results filed per rank label.
    #[must_use]
    pub fn per_rank(&self) -> BTreeMap<&'static str, u32> {
        let mut m = BTreeMap::new();
        for (r, _) in self.cycles.iter().filter_map(|c| c.filed) {
            *m.entry(r.label()).or_insert(0) += 1;
        }
        m
    }

    /// Results filed per material label.
    #[must_use]
    pub fn per_material(&self) -> BTreeMap<&'static str, u32> {
        let mut m = BTreeMap::new();
        for (_, mat) in self.cycles.iter().filter_map(|c| c.filed) {
            *m.entry(mat.label()).or_insert(0) += 1;
        }
        m
    }

    /// Cycles without a result.
    #[must_use]
    pub fn unresolved(&self) -> usize {
        self.cycles.iter().filter(|c| c.filed.is_none()).count()
    }

    /// Filed results that differ from what the operator meant (simulation).
    #[must_use]
    pub fn mismatches(&self) -> usize {
        self.cycles
            .iter()
            .filter(|c| c.intended.is_some() && c.filed.is_some() && c.filed != c.intended)
            .count()
    }
}

impl fmt::Display for Summary {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let n = self.cycles.len();
        let times: Vec<u64> = self.cycles.iter().map(|c| c.cycle_ms).collect();
        let mean = if n == 0 {
            0.0
        } else {
            times.iter().sum::<u64>() as f64 / n as f64 / 1000.0
        };
        let max = times.iter().max().copied().unwrap_or(0) as f64 / 1000.0;
        let list = |m: BTreeMap<&str, u32>| {
            let v: Vec<String> = m.iter().map(|(k, c)| format!("{k}:{c}")).collect();
            if v.is_empty() {
                "none".to_owned()
            } else {
                v.join(" ")
            }
        };
        writeln!(
            f,
            "{n} cycles, {} filed, {} unresolved, {} logged",
            n - self.unresolved(),
            self.unresolved(),
            self.logged
        )?;
        writeln!(f, "per rank:     {}", list(self.per_rank()))?;
        writeln!(f, "per material: {}", list(self.per_material()))?;
        writeln!(f, "cycle time:   mean {mean:.1} s, max {max:.1} s")?;
        let reprompts: u32 = self.cycles.iter().map(|c| c.reprompts).sum();
        let corrections: u32 = self.cycles.iter().map(|c| c.corrections).sum();
        write!(f, "re-prompts:   {reprompts}")?;
        if self.cycles.iter().any(|c| c.intended.is_some()) {
            write!(
                f,
                "\noperator corrections of misreads: {corrections}; filed ≠ meant: {}",
                self.mismatches()
            )?;
        }
        if self.bus_retries > 0 {
            write!(
                f,
                "\nservo bus: {} replies missed or garbled and asked again (a few a day is line noise; more point to a loose cable, the bus's 12 V supply or the adapter's latency timer)",
                self.bus_retries
            )?;
        }
        if let Some((cycle, fault)) = &self.fault {
            write!(f, "\nstopped by a fault in cycle {cycle}: {fault:?}")?;
        }
        Ok(())
    }
}

/// What a loop run needs besides its three plug-ins.
pub struct LoopSetup<'a> {
    /// The planner (layout validated).
    pub planner: Planner,
    /// The recogniser.
    pub recognizer: Recognizer,
    /// The durable log.
    pub log: InspectionLog,
    /// Stop after this many cycles (`None`: until stopped).
    pub cycles: Option<u32>,
    /// Servo status period, ms.
    pub status_period_ms: u64,
    /// Per-cycle lines and prompts go here.
    pub out: &'a mut dyn Write,
    /// Record times as Unix wall-clock ms (real station) rather than loop time (simulation).
    pub wall_time: bool,
    /// Set from outside (Ctrl-C) to stop after the current step.
    pub stop: Option<&'a AtomicBool>,
    /// The e-stop: when it reads true the planner gets [`Input::EStop`] (once).
    pub estop: Option<Rc<Cell<bool>>>,
    /// Also print every planner event and every reading that changes, with its time.
    pub verbose: bool,
}

#[derive(Debug, Default)]
struct CycleTrack {
    started: Millis,
    to_present: Option<Millis>,
    first_prompt: Option<Millis>,
    rank_at: Option<Millis>,
    material_at: Option<Millis>,
    /// Prompts repeated after a time-out or a cancel.
    reprompts: u32,
    /// The pose last shown as being held.
    holding: Option<Pose>,
    filed: Option<(Pose, Pose)>,
    /// Sum and count of the recogniser's confidence per pose in the current phase.
    conf: BTreeMap<Pose, (f32, u32)>,
    rank_conf: f32,
    material_conf: f32,
}

impl CycleTrack {
    fn mean_conf(&self, p: Pose) -> f32 {
        self.conf
            .get(&p)
            .map_or(0.0, |(s, n)| if *n == 0 { 0.0 } else { s / *n as f32 })
    }
}

struct Runner<'a, F, P: Port, C> {
    setup: LoopSetup<'a>,
    source: F,
    arm: DriverArm<P>,
    clock: C,
    asking: bool,
    deadline: Millis,
    track: CycleTrack,
    summary: Summary,
    finished: bool,
    stop_sent: bool,
    estop_sent: bool,
    last_reading: Option<Reading>,
    /// Says once when the reference of the empty scene stops matching the scene.
    stale: StaleWatch,
}

fn reading_of(obs: &Observation) -> Reading {
    match obs.pose {
        Some(p) => Reading::Pose(p),
        None if obs.is_fist() => Reading::Fist,
        None => Reading::NoHand,
    }
}

fn unix_ms() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| u64::try_from(d.as_millis()).unwrap_or(u64::MAX))
}

impl<F: FrameSource, P: Port, C: Clock> Runner<'_, F, P, C> {
    fn feed(&mut self, input: Input) -> Result<(), StationError> {
        self.setup.planner.handle_input(input);
        self.drain()
    }

    /// Drain the planner until it asks for a timeout, acting on every output.
    fn drain(&mut self) -> Result<(), StationError> {
        loop {
            match self.setup.planner.poll_output() {
                Output::Timeout(t) => {
                    self.deadline = t;
                    return Ok(());
                }
                Output::Command(cmd) => {
                    let now = self.clock.now();
                    send_command(
                        &mut self.setup.planner,
                        &mut self.arm,
                        &cmd,
                        now,
                        self.setup.out,
                    );
                }
                Output::Event(ev) => self.on_event(ev)?,
                // Outputs added to the core later are shown, not guessed at.
                other => {
                    let _ = writeln!(self.setup.out, "(unhandled planner output {other:?})");
                }
            }
        }
    }

    fn on_event(&mut self, ev: PlannerEvent) -> Result<(), StationError> {
        let now = self.clock.now();
        if self.setup.verbose {
            let _ = writeln!(self.setup.out, "    [{:>8} ms] {ev:?}", now.0);
        }
        self.source.on_event(now, &ev);
        match &ev {
            PlannerEvent::CycleStarted { .. } => {
                self.track = CycleTrack {
                    started: now,
                    ..CycleTrack::default()
                };
            }
            PlannerEvent::Moving {
                target: Target::Present,
                ..
            } => {
                self.track.to_present.get_or_insert(now);
            }
            PlannerEvent::Protocol { event, .. } => self.on_protocol(now, event),
            PlannerEvent::ResultConfirmed {
                cycle,
                rank,
                material,
                place,
            } => {
                let t = &self.track;
                let since = |a: Option<Millis>, b: Option<Millis>| match (a, b) {
                    (Some(a), Some(b)) => b.since(a),
                    _ => 0,
                };
                let record = InspectionRecord {
                    time_ms: if self.setup.wall_time {
                        unix_ms()
                    } else {
                        now.0
                    },
                    cycle: u64::from(*cycle),
                    rank: *rank,
                    material: *material,
                    place: *place,
                    phase_ms: PhaseTimes {
                        pick: since(Some(t.started), t.to_present),
                        present: since(t.to_present, t.first_prompt),
                        rank: since(t.first_prompt, t.rank_at),
                        material: since(t.rank_at, t.material_at),
                    },
                    confidence: Confidence {
                        rank: t.rank_conf,
                        material: t.material_conf,
                    },
                };
                // Written and fsynced before the planner hears it is logged; on failure the
                // planner's log timeout stops the arm with the result unfiled.
                match self.setup.log.append(&record) {
                    Ok(()) => {
                        self.summary.logged += 1;
                        self.track.filed = Some((*rank, *material));
                        self.setup
                            .planner
                            .handle_input(Input::ResultLogged { now, cycle: *cycle });
                    }
                    Err(e) => {
                        let _ = writeln!(self.setup.out, "inspection log: {e}");
                    }
                }
            }
            PlannerEvent::CycleDone { cycle, outcome } => {
                let filed = match outcome {
                    Outcome::Filed { rank, material } => Some((*rank, *material)),
                    _ => None,
                };
                let report = CycleReport {
                    cycle: *cycle,
                    intended: self.source.intended(*cycle),
                    filed,
                    cycle_ms: now.since(self.track.started),
                    reprompts: self.track.reprompts,
                    corrections: self.source.corrections(*cycle),
                };
                let _ = writeln!(self.setup.out, "{report}");
                self.summary.cycles.push(report);
                let done = self
                    .setup
                    .cycles
                    .is_some_and(|n| self.summary.cycles.len() >= n as usize);
                let stop = self.setup.stop.is_some_and(|s| s.load(Ordering::Relaxed));
                if done || stop {
                    self.stop_sent = true;
                    self.setup.planner.handle_input(Input::Stop { now });
                } else {
                    self.setup.planner.handle_input(Input::Start { now });
                }
            }
            PlannerEvent::Fault { cycle, fault } => {
                self.asking = false;
                let _ = writeln!(
                    self.setup.out,
                    "FAULT in cycle {cycle}: {fault:?}; the arm holds its position, nothing unconfirmed was filed"
                );
                self.summary.fault = Some((*cycle, fault.clone()));
                self.finished = true;
            }
            PlannerEvent::Stopped => self.finished = true,
            _ => {}
        }
        Ok(())
    }

    fn on_protocol(&mut self, now: Millis, event: &ProtocolEvent) {
        let t = &mut self.track;
        match event {
            ProtocolEvent::Prompt(_) => {
                self.asking = true;
                t.holding = None;
                t.first_prompt.get_or_insert(now);
                t.conf.clear();
                let _ = writeln!(self.setup.out, "  {}", prompt_text(event));
            }
            ProtocolEvent::Accepted { phase, pose } => {
                let c = t.mean_conf(*pose);
                match phase {
                    Phase::Rank => {
                        t.rank_at = Some(now);
                        t.rank_conf = c;
                    }
                    _ => {
                        t.material_at = Some(now);
                        t.material_conf = c;
                    }
                }
            }
            ProtocolEvent::Result { .. } | ProtocolEvent::Unresolved { .. } => {
                self.asking = false;
            }
            // At the real station the operator sees which pose is being held (once per pose;
            // the simulation's operator reads the event itself).
            ProtocolEvent::Holding { pose, .. } => {
                if self.setup.wall_time && t.holding != Some(*pose) {
                    let _ = writeln!(self.setup.out, "  holding {} …", pose.label());
                }
                t.holding = Some(*pose);
            }
            ProtocolEvent::TimedOut { .. } | ProtocolEvent::Cancelled { .. } => {
                t.reprompts += 1;
                let _ = writeln!(self.setup.out, "  {}", prompt_text(event));
            }
            other => {
                let _ = writeln!(self.setup.out, "  {}", prompt_text(other));
            }
        }
    }

    fn run_inner(&mut self) -> Result<(), StationError> {
        let now = self.clock.now();
        self.feed(Input::Start { now })?;
        let period = self.setup.status_period_ms.max(1);
        let mut next_status = now;
        let mut next_frame = now;
        while !self.finished {
            let now = self.clock.now();
            if !self.stop_sent
                && self.setup.stop.is_some_and(|s| s.load(Ordering::Relaxed))
                && !self.asking
            {
                self.stop_sent = true;
                self.feed(Input::Stop { now })?;
                continue;
            }
            if !self.estop_sent && self.setup.estop.as_ref().is_some_and(|e| e.get()) {
                self.estop_sent = true;
                let _ = writeln!(self.setup.out, "E-STOP pressed");
                self.feed(Input::EStop { now })?;
            }
            if now >= self.deadline {
                self.feed(Input::Timeout { now })?;
            }
            if now >= next_status {
                next_status = now.plus(period);
                let input = status_input(&mut self.arm, now, self.setup.out);
                self.feed(input)?;
            }
            if now >= next_frame && !self.finished {
                let want = self.asking;
                let frame = match self.source.next_frame(now, want) {
                    Ok(f) => f,
                    Err(e) => {
                        // Without its camera the station must not go on moving: stop the
                        // arm where it is first, then report.
                        let _ = writeln!(self.setup.out, "{e}; stopping the arm");
                        self.setup.planner.handle_input(Input::EStop { now });
                        self.drain()?;
                        return Err(e);
                    }
                };
                let t = self.clock.now();
                if let Some(f) = frame {
                    let reading =
                        match ImageView::packed(f.data, f.width, f.height, CorePixelFormat::Rgb8) {
                            Ok(view) => {
                                let obs = self.setup.recognizer.process(&view);
                                if let Some(w) = self.stale.observe(t, obs.mask.background) {
                                    let _ = writeln!(self.setup.out, "warning: {w}");
                                }
                                let r = reading_of(obs);
                                if let Reading::Pose(p) = r {
                                    let e = self.track.conf.entry(p).or_insert((0.0, 0));
                                    e.0 += obs.confidence;
                                    e.1 += 1;
                                }
                                Some((r, obs.confidence))
                            }
                            Err(e) => {
                                let _ = writeln!(self.setup.out, "bad frame: {e}");
                                None
                            }
                        };
                    if let Some((reading, confidence)) = reading {
                        if self.setup.verbose && self.last_reading != Some(reading) {
                            let _ = writeln!(
                                self.setup.out,
                                "    [{:>8} ms] reading {reading:?} ({confidence:.2})",
                                t.0
                            );
                        }
                        self.last_reading = Some(reading);
                        self.feed(Input::Reading {
                            now: t,
                            reading,
                            confidence,
                        })?;
                    }
                }
                next_frame = t.plus(self.source.frame_interval_ms());
            }
            let wake = self.deadline.min(next_status).min(next_frame);
            self.clock.sleep_until(wake);
        }
        Ok(())
    }
}

/// Sends one planner command to the arm; a lost bus or a command the shell refuses goes back
/// to the planner ([`Input::BusLost`], [`Input::EStop`]), which then stops the arm. Every
/// command of the run loop (and of `background --move-arm`) leaves through here.
pub fn send_command<P: Port>(
    planner: &mut Planner,
    arm: &mut DriverArm<P>,
    cmd: &ArmCommand,
    now: Millis,
    out: &mut dyn Write,
) {
    match arm.execute(cmd) {
        Ok(()) => {}
        Err(LinkError::Lost(e)) => {
            let _ = writeln!(out, "servo bus: {e}");
            planner.handle_input(Input::BusLost { now });
        }
        Err(LinkError::Refused(why)) => {
            let _ = writeln!(out, "refused: {why}; stopping the arm");
            planner.handle_input(Input::EStop { now });
        }
    }
}

/// Reads the servos' status as the planner's input: [`Input::ServoStatus`] (with the
/// hardware error of a servo that raised an alert), or [`Input::BusLost`].
pub fn status_input<P: Port>(arm: &mut DriverArm<P>, now: Millis, out: &mut dyn Write) -> Input {
    match arm.status() {
        Ok(status) => Input::ServoStatus { now, status },
        Err(LinkError::Lost(e)) => {
            let _ = writeln!(out, "servo bus: {e}");
            Input::BusLost { now }
        }
        // An alert: the planner sees it in the status.
        Err(LinkError::Refused(_)) => Input::ServoStatus {
            now,
            status: arm.last_status(),
        },
    }
}

/// The station loop: one loop for the real station and the simulation, generic over where
/// frames come from, the servo port and the clock. `at_end` sees the arm once the loop is
/// over (the simulation inspects its bus there).
pub fn run_loop<F: FrameSource, P: Port, C: Clock>(
    setup: LoopSetup<'_>,
    source: F,
    arm: DriverArm<P>,
    clock: C,
    at_end: impl FnOnce(&mut DriverArm<P>),
) -> Result<Summary, StationError> {
    let start = clock.now();
    let mut runner = Runner {
        setup,
        source,
        arm,
        clock,
        asking: false,
        deadline: start,
        track: CycleTrack::default(),
        summary: Summary {
            cycles: Vec::new(),
            fault: None,
            logged: 0,
            bus_retries: 0,
        },
        finished: false,
        stop_sent: false,
        estop_sent: false,
        last_reading: None,
        stale: StaleWatch::new(),
    };
    let result = runner.run_inner();
    runner.summary.bus_retries = runner.arm.retries();
    at_end(&mut runner.arm);
    result.map(|()| runner.summary)
}

/// The V4L2 camera as the loop's frame source.
pub struct CameraSource {
    camera: Camera,
    /// Frames that could not be converted (skipped).
    pub bad_frames: u64,
}

impl CameraSource {
    /// Wraps an open camera.
    #[must_use]
    pub fn new(camera: Camera) -> CameraSource {
        CameraSource {
            camera,
            bad_frames: 0,
        }
    }
}

impl FrameSource for CameraSource {
    fn next_frame(
        &mut self,
        _now: Millis,
        want: bool,
    ) -> Result<Option<FrameRef<'_>>, StationError> {
        if !want {
            self.camera.skip_frame()?;
            return Ok(None);
        }
        match self.camera.next_frame() {
            Ok(f) => Ok(Some(FrameRef {
                data: f.data,
                width: f.width,
                height: f.height,
            })),
            // One corrupt frame costs that frame only.
            Err(e) if e.is_transient() => {
                self.bad_frames += 1;
                Ok(None)
            }
            Err(e) => Err(e.into()),
        }
    }

    fn frame_interval_ms(&self) -> u64 {
        // `next_frame` waits for the device.
        0
    }
}

/// Everything `hrc-station run` takes.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// The configuration.
    pub config: StationConfig,
    /// Camera device (overrides the config).
    pub camera: Option<PathBuf>,
    /// Servo bus (overrides the config; `None` and config `auto` find the U2D2).
    pub bus: Option<PathBuf>,
    /// The inspection log.
    pub log: PathBuf,
    /// Stop after this many cycles.
    pub cycles: Option<u32>,
    /// Print every event.
    pub verbose: bool,
    /// The recogniser's learned second stage (`None`: classical only).
    pub landmark_net: Option<LandmarkNet>,
    /// Skin calibration file (overrides `[skin] calibration` of the config).
    pub skin_calibration: Option<PathBuf>,
    /// Reference frame of the empty scene (overrides `[camera] background` of the config).
    pub background: Option<PathBuf>,
}

static STOP: AtomicBool = AtomicBool::new(false);

extern "C" fn on_signal(_: libc::c_int) {
    STOP.store(true, Ordering::SeqCst);
}

/// Runs the real station: the files named (skin calibration, reference of the empty scene)
/// are read first, then the servo bus is opened and every servo pinged, then the camera
/// (whose frame size the reference must have), then the log; each start-up failure says
/// what to check, and nothing moves before all of them passed.
///
/// # Errors
/// Start-up failures, or a camera that fails mid-run (after the arm was stopped).
pub fn run_station(opts: &RunOptions, out: &mut dyn Write) -> Result<Summary, StationError> {
    let cfg = &opts.config;
    // The recogniser first: a missing calibration file is a configuration error, reported
    // before any hardware is touched.
    let mut recognizer = make_recognizer(cfg, opts.landmark_net.clone(), out)?;
    crate::calibrate::use_skin_calibration(
        &mut recognizer,
        opts.skin_calibration.as_deref(),
        cfg,
        out,
    )?;
    let reference = crate::background::load_for_run(
        opts.background
            .as_deref()
            .or(cfg.camera.background.as_deref()),
    )?;
    let planner_cfg = cfg.planner_config();
    let arm = open_arm(cfg, opts.bus.as_deref(), out)?;
    let camera = open_camera(cfg, opts.camera.as_deref(), out)?;
    let size = camera.negotiated();
    crate::background::use_background(
        &mut recognizer,
        reference.as_ref(),
        (size.width, size.height),
        out,
    )?;
    let planner = Planner::new(planner_cfg, cfg.layout.clone())?;
    let (log, existing) = InspectionLog::open(&opts.log)?;
    for w in existing.warnings(&opts.log) {
        let _ = writeln!(out, "warning: {w}");
    }
    let _ = writeln!(
        out,
        "{} earlier records in {}; Ctrl-C stops the station",
        existing.records.len(),
        opts.log.display()
    );
    let stop = stop_on_ctrl_c(out);
    let setup = LoopSetup {
        planner,
        recognizer,
        log,
        cycles: opts.cycles,
        status_period_ms: cfg.timings.servo_poll_ms,
        out,
        wall_time: true,
        stop: Some(stop),
        estop: None,
        verbose: opts.verbose,
    };
    run_loop(
        setup,
        CameraSource::new(camera),
        arm,
        WallClock::new(),
        |_| {},
    )
}

/// Opens the servo bus `bus` (default: the config's `bus.path`; `auto` finds the U2D2) at
/// the config's baud rate and connects the arm of its `[bus]` IDs ([`DriverArm::connect`]:
/// every servo pinged, the modes set; nothing moves), saying on `out` what it set.
///
/// # Errors
/// The port cannot be found or opened, or servos are missing or of another model.
pub fn open_arm(
    cfg: &StationConfig,
    bus: Option<&Path>,
    out: &mut dyn Write,
) -> Result<DriverArm<SerialPort>, StationError> {
    let bus_path = match (bus, &cfg.bus.path) {
        (Some(p), _) => Some(p.to_path_buf()),
        (None, BusPath::Path(p)) => Some(p.clone()),
        (None, BusPath::Auto) => None,
    };
    let port = SerialPort::open(bus_path.as_deref(), cfg.bus.baud)
        .map_err(|e| StationError::Bus(e.to_string()))?;
    if let Some(w) = port.latency_warning() {
        let _ = writeln!(out, "{w}");
    }
    let ids = ArmIds {
        joints: cfg.bus.joint_ids,
        gripper: cfg.bus.gripper_id,
    };
    let planner_cfg = &cfg.planner;
    let (arm, notes) = DriverArm::connect(
        Driver::new(port),
        ids,
        planner_cfg.limits.clone(),
        planner_cfg.drive_profile,
    )?;
    for n in notes {
        let _ = writeln!(out, "{n}");
    }
    Ok(arm)
}

/// Makes Ctrl-C set the returned flag instead of killing the process, so the loop that
/// reads it can stop the arm first; says on `out` when the handler cannot be installed.
pub fn stop_on_ctrl_c(out: &mut dyn Write) -> &'static AtomicBool {
    let handler = nix::sys::signal::SigAction::new(
        nix::sys::signal::SigHandler::Handler(on_signal),
        nix::sys::signal::SaFlags::empty(),
        nix::sys::signal::SigSet::empty(),
    );
    // SAFETY: the handler only stores to an atomic, which is async-signal-safe.
    if let Err(e) =
        unsafe { nix::sys::signal::sigaction(nix::sys::signal::Signal::SIGINT, &handler) }
    {
        let _ = writeln!(out, "warning: Ctrl-C handler not installed ({e}); Ctrl-C will kill the station without stopping the arm");
    }
    &STOP
}

/// Opens the V4L2 camera `camera` (default: the config's `camera.device`) as the config
/// asks, and says what was negotiated on `out`.
///
/// # Errors
/// The camera cannot be opened, with what to check.
pub fn open_camera(
    cfg: &StationConfig,
    camera: Option<&Path>,
    out: &mut dyn Write,
) -> Result<Camera, StationError> {
    let path = camera.unwrap_or(&cfg.camera.device);
    let camera = Camera::open(path, &cfg.camera_request())?;
    let n = camera.negotiated();
    let _ = writeln!(
        out,
        "camera {} ({}): {:?} {}x{} (asked {}x{})",
        path.display(),
        camera.card(),
        n.format,
        n.width,
        n.height,
        n.requested.0,
        n.requested.1
    );
    Ok(camera)
}

/// The recogniser of the config's `[recognizer]` settings with the landmark net `net`
/// installed, as `run`, `sim` and `calibrate` use it; says which stages run on `out`.
///
/// # Errors
/// [`StationError::Recognizer`] for settings out of range (a config read by
/// [`StationConfig::load`] has had them checked already).
pub fn make_recognizer(
    cfg: &StationConfig,
    net: Option<LandmarkNet>,
    out: &mut dyn Write,
) -> Result<Recognizer, StationError> {
    let mut recognizer = Recognizer::new(cfg.recognizer)?;
    recognizer.set_landmark_net(net);
    let _ = writeln!(
        out,
        "recogniser: {}",
        if recognizer.uses_landmarks() {
            "classical candidates checked by the hand landmark model"
        } else {
            "classical stage only (no landmark model)"
        }
    );
    Ok(recognizer)
}

/// `hrc-station run`: the real station.
#[derive(Debug, clap::Args)]
pub struct RunArgs {
    /// V4L2 camera (default: camera.device of the config).
    #[arg(long)]
    camera: Option<PathBuf>,
    /// Servo bus serial port (default: bus.path of the config; "auto" finds the U2D2).
    #[arg(long)]
    bus: Option<PathBuf>,
    /// Station configuration.
    #[arg(long, default_value = "station.toml")]
    config: PathBuf,
    /// Inspection log to append to.
    #[arg(long, default_value = "inspection.jsonl")]
    log: PathBuf,
    /// Stop after this many cycles (default: until Ctrl-C).
    #[arg(long)]
    cycles: Option<u32>,
    /// Print every planner event and every change of reading.
    #[arg(long, short)]
    verbose: bool,
    /// Skin calibration from `hrc-station calibrate` (default: [skin] calibration of the
    /// config, else the population skin prior).
    #[arg(long, value_name = "FILE")]
    skin_calibration: Option<PathBuf>,
    /// Reference frame of the empty scene from `hrc-station background` (default:
    /// [camera] background of the config, else none).
    #[arg(long, value_name = "FILE")]
    background: Option<PathBuf>,
    #[command(flatten)]
    model: crate::model::ModelArgs,
}

/// Runs `hrc-station run` and prints each cycle and the summary.
///
/// # Errors
/// Start-up and camera failures, with what to check.
pub fn cli_run(args: RunArgs) -> anyhow::Result<std::process::ExitCode> {
    let config = StationConfig::load(&args.config)?;
    let opts = RunOptions {
        config,
        camera: args.camera,
        bus: args.bus,
        log: args.log,
        cycles: args.cycles,
        verbose: args.verbose,
        landmark_net: args.model.load()?,
        skin_calibration: args.skin_calibration,
        background: args.background,
    };
    let mut stdout = std::io::stdout();
    let summary = run_station(&opts, &mut stdout)?;
    println!("{summary}");
    Ok(if summary.fault.is_none() {
        std::process::ExitCode::SUCCESS
    } else {
        std::process::ExitCode::FAILURE
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sim_clock_jumps_and_never_goes_back() {
        let mut c = SimClock::new(Millis(100));
        c.sleep_until(Millis(250));
        assert_eq!(c.now(), Millis(250));
        c.sleep_until(Millis(200));
        assert_eq!(c.now(), Millis(250));
        // Clones share the time (the simulated bus reads the loop's clock).
        let other = c.clone();
        c.sleep_until(Millis(400));
        assert_eq!(other.now(), Millis(400));
    }

    use crate::sim::{FaultSwitches, SimTimePort};
    use hrc_core::arm::JointAngles;
    use hrc_core::servo::sim::{SimBus, SimConfig};

    fn arm(ids: &[u8]) -> Result<(DriverArm<SimTimePort>, SimClock, FaultSwitches), StationError> {
        let clock = SimClock::new(Millis(0));
        let switches = FaultSwitches::default();
        let port = SimTimePort::new(
            SimBus::new_at(SimConfig::with_ids(ids), Millis(0)),
            clock.clone(),
            switches.clone(),
        );
        let (arm, _) = DriverArm::connect(
            Driver::new(port),
            ArmIds::default(),
            ArmLimits::default(),
            DriveProfile::TimeBased,
        )?;
        Ok((arm, clock, switches))
    }

    fn bus(a: &mut DriverArm<SimTimePort>) -> &SimBus {
        a.driver_mut().port().bus()
    }

    #[test]
    fn connect_sets_the_modes_the_planner_assumes() {
        let (mut a, _, _) = arm(&[11, 12, 13, 14, 15]).unwrap();
        for id in 11..=14 {
            let s = bus(&mut a).servo(id).unwrap();
            assert_eq!(s.get(&xm430::OPERATING_MODE), 3);
            assert_eq!(s.get(&xm430::DRIVE_MODE), 4);
            assert_eq!(s.get(&xm430::RETURN_DELAY_TIME), 0);
        }
        let g = bus(&mut a).servo(15).unwrap();
        assert_eq!(g.get(&xm430::OPERATING_MODE), 5);
        assert_eq!(g.get(&xm430::GOAL_CURRENT), 200);
    }

    #[test]
    fn connect_names_missing_servos() {
        let err = arm(&[11, 12, 14]).err().unwrap().to_string();
        assert!(err.contains("13 (") && err.contains("15 ("), "{err}");
        let err = arm(&[]).err().unwrap().to_string();
        assert!(err.contains("no servo answered"), "{err}");
    }

    #[test]
    fn commands_write_the_right_items() {
        let (mut a, mut clock, _) = arm(&[11, 12, 13, 14, 15]).unwrap();
        a.execute(&ArmCommand::TorqueOn).ok().unwrap();
        assert!(bus(&mut a).servos().iter().all(|s| s.torque_enabled()));
        let goal = JointAngles([0.2, -0.5, 0.4, 0.1]);
        a.execute(&ArmCommand::MoveJoints {
            goal,
            profile_velocity: [1000, 1100, 1200, 1300],
            profile_acceleration: [200, 210, 220, 230],
            duration_ms: 1300,
        })
        .ok()
        .unwrap();
        for (i, id) in (11..=14).enumerate() {
            let s = bus(&mut a).servo(id).unwrap();
            assert_eq!(s.get(&xm430::GOAL_POSITION), goal.to_ticks()[i]);
            assert_eq!(s.get(&xm430::PROFILE_VELOCITY), 1000 + 100 * i as i32);
            assert_eq!(s.get(&xm430::PROFILE_ACCELERATION), 200 + 10 * i as i32);
        }
        a.execute(&ArmCommand::Gripper {
            opening_mm: 60.0,
            ticks: 2559,
        })
        .ok()
        .unwrap();
        assert_eq!(
            bus(&mut a).servo(15).unwrap().get(&xm430::GOAL_POSITION),
            2559
        );
        // Half way through the move, hold: every goal becomes the present position.
        clock.sleep_until(Millis(650));
        let mid = a.status().ok().unwrap();
        assert!(mid.moving);
        a.execute(&ArmCommand::HoldPosition).ok().unwrap();
        for (i, id) in (11..=14).enumerate() {
            let s = bus(&mut a).servo(id).unwrap();
            assert_eq!(
                s.get(&xm430::GOAL_POSITION),
                s.get(&xm430::PRESENT_POSITION)
            );
            assert_ne!(
                s.get(&xm430::GOAL_POSITION),
                goal.to_ticks()[i],
                "stopped short"
            );
            assert!(s.torque_enabled(), "torque kept");
        }
    }

    /// Every packet a port was asked to send.
    struct Tap<P> {
        inner: P,
        sent: Rc<std::cell::RefCell<Vec<Vec<u8>>>>,
    }

    impl<P: Port> Port for Tap<P> {
        fn write_all(&mut self, bytes: &[u8]) -> Result<(), crate::serial::PortError> {
            self.sent.borrow_mut().push(bytes.to_vec());
            self.inner.write_all(bytes)
        }
        fn read(
            &mut self,
            buf: &mut [u8],
            deadline: Instant,
        ) -> Result<usize, crate::serial::PortError> {
            self.inner.read(buf, deadline)
        }
        fn discard_input(&mut self) -> Result<(), crate::serial::PortError> {
            self.inner.discard_input()
        }
        fn baud(&self) -> u32 {
            self.inner.baud()
        }
        fn latency_margin(&self) -> std::time::Duration {
            self.inner.latency_margin()
        }
        fn name(&self) -> String {
            self.inner.name()
        }
    }

    #[test]
    fn the_bus_carries_exactly_the_cores_packets_in_order() {
        let ids = ArmIds::default();
        let sent = Rc::new(std::cell::RefCell::new(Vec::new()));
        let mut clock = SimClock::new(Millis(0));
        let port = Tap {
            inner: SimTimePort::new(
                SimBus::new_at(SimConfig::with_ids(&ids.all()), Millis(0)),
                clock.clone(),
                FaultSwitches::default(),
            ),
            sent: Rc::clone(&sent),
        };
        let (mut a, _) = DriverArm::connect(
            Driver::new(port),
            ids,
            ArmLimits::default(),
            DriveProfile::TimeBased,
        )
        .unwrap();
        let packet = |w: &BusWrite| w.to_packet().unwrap();
        // Start-up: the writes (instruction 0x03) are the core's, in order, ending with the
        // gripper's Goal Current; pings and reads (0x01, 0x02) sit between them.
        let writes: Vec<Vec<u8>> = sent.take().into_iter().filter(|p| p[7] == 0x03).collect();
        assert_eq!(writes.last(), Some(&packet(&gripper_current_write(ids))));
        assert_eq!(
            writes[..4],
            [
                xm430::TORQUE_ENABLE,
                xm430::OPERATING_MODE,
                xm430::DRIVE_MODE,
                xm430::RETURN_DELAY_TIME
            ]
            .iter()
            .zip([0, 3, 4, 0])
            .map(|(item, v)| packet(&BusWrite::single(11, *item, v)))
            .collect::<Vec<_>>()[..]
        );
        let commands = [
            ArmCommand::TorqueOn,
            ArmCommand::MoveJoints {
                goal: JointAngles([0.2, -0.5, 0.4, 0.1]),
                profile_velocity: [1000, 1100, 1200, 1300],
                profile_acceleration: [200, 210, 220, 230],
                duration_ms: 1300,
            },
            ArmCommand::Gripper {
                opening_mm: 60.0,
                ticks: 2559,
            },
            ArmCommand::HoldPosition,
            ArmCommand::TorqueOff,
        ];
        for cmd in &commands {
            clock.sleep_until(Millis(clock.now().0 + 400));
            a.execute(cmd).ok().unwrap();
            let expected: Vec<Vec<u8>> =
                match command_writes(cmd, ids, &ArmLimits::default()).unwrap() {
                    CommandWrites::Write(w) => w.iter().map(packet).collect(),
                    CommandWrites::ReadThenHold(read) => {
                        // The goals the hold wrote are the positions it read.
                        let mut ticks = [0; 5];
                        for (t, id) in ticks.iter_mut().zip(ids.all()) {
                            *t = a
                                .driver_mut()
                                .port()
                                .inner
                                .bus()
                                .servo(id)
                                .unwrap()
                                .get(&xm430::GOAL_POSITION);
                        }
                        vec![
                            read.to_packet().unwrap(),
                            packet(&hold_position_write(ids, ticks)),
                        ]
                    }
                };
            assert_eq!(sent.take(), expected, "{cmd:?}");
        }
    }

    #[test]
    fn a_goal_outside_the_limits_is_refused_before_it_reaches_the_bus() {
        let (mut a, _, _) = arm(&[11, 12, 13, 14, 15]).unwrap();
        let before = bus(&mut a).stats().instructions;
        let r = a.execute(&ArmCommand::MoveJoints {
            goal: JointAngles([0.0, 2.5, 0.0, 0.0]),
            profile_velocity: [1000; 4],
            profile_acceleration: [200; 4],
            duration_ms: 1000,
        });
        assert!(matches!(r, Err(LinkError::Refused(ref m)) if m.contains("joint 2")));
        assert_eq!(bus(&mut a).stats().instructions, before);
        let r = a.execute(&ArmCommand::MoveJoints {
            goal: JointAngles([f32::NAN, 0.0, 0.0, 0.0]),
            profile_velocity: [1000; 4],
            profile_acceleration: [200; 4],
            duration_ms: 1000,
        });
        assert!(matches!(r, Err(LinkError::Refused(_))));
    }

    #[test]
    fn a_missed_reply_is_asked_again_and_three_in_a_row_lose_the_bus() {
        let (mut a, _, switches) = arm(&[11, 12, 13, 14, 15]).unwrap();
        assert_eq!(a.retries(), 0);
        switches.lost_replies.set(1);
        assert!(a.status().is_ok(), "one lost reply is not a lost bus");
        assert_eq!(a.retries(), 1);
        switches.lost_replies.set(2);
        let r = a.execute(&ArmCommand::Gripper {
            opening_mm: 20.0,
            ticks: 2100,
        });
        assert!(r.is_ok(), "{r:?}");
        assert_eq!(a.retries(), 3);
        switches.lost_replies.set(BUS_ATTEMPTS as u32);
        match a.status() {
            Err(LinkError::Lost(DriverError::Timeout { id: 11, .. })) => {}
            other => panic!("expected the bus lost, got {other:?}"),
        }
        assert_eq!(a.retries(), 3 + BUS_ATTEMPTS as u32 - 1);
        assert!(a.status().is_ok(), "answers again once the line is clean");
    }

    #[test]
    fn status_reads_positions_motion_and_alerts() {
        let (mut a, _, switches) = arm(&[11, 12, 13, 14, 15]).unwrap();
        let s = a.status().ok().unwrap();
        assert_eq!(s.present_ticks, [2048; 4]);
        assert_eq!(s.gripper_ticks, 2048);
        assert!(!s.moving && !s.has_alert());
        switches.alert.set(Some(12));
        // The alert is injected at the next write; the status after it reports it.
        let _ = a.status();
        let after = match a.status() {
            Ok(s) => s,
            Err(LinkError::Refused(_)) => a.last_status(),
            Err(LinkError::Lost(e)) => panic!("{e}"),
        };
        assert!(after.has_alert(), "{after:?}");
        assert_eq!(after.hardware_error[1], 0x20);
        switches.disconnected.set(true);
        assert!(matches!(a.status(), Err(LinkError::Lost(_))));
    }
}
