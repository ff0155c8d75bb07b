//! The station loop: one loop for the real station and the simulation, generic over where
//! frames come from, the servo port and the clock. Each frame's reading goes to the planner;
//! each confirmed result is written and fsynced to the log before the planner may place it.

use crate::bus::serial::Port;
use crate::log::{Confidence, InspectionLog, InspectionRecord, PhaseTimes};
use crate::station::stale::StaleWatch;
use crate::station::{
    Clock, CycleReport, DriverArm, FrameSource, PlannerDriver, StationError, Summary,
};
use hrc_core::image::{ImageView, PixelFormat as CorePixelFormat};
use hrc_core::planner::{Input, Outcome, PlannerEvent, Target};
use hrc_core::pose::Pose;
use hrc_core::protocol::{prompt_text, Event as ProtocolEvent, Phase, Reading};
use hrc_core::recognizer::Recognizer;
use hrc_core::time::Millis;
use std::cell::Cell;
use std::collections::BTreeMap;
use std::io::Write;
use std::rc::Rc;
use std::sync::atomic::{AtomicBool, Ordering};

/// What a loop run needs besides its three plug-ins.
pub struct LoopSetup<'a> {
    /// The recogniser.
    pub recognizer: Recognizer,
    /// The durable log.
    pub log: InspectionLog,
    /// Stop after this many cycles (`None`: until stopped).
    pub cycles: Option<u32>,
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
    driver: PlannerDriver<P>,
    clock: C,
    asking: bool,
    track: CycleTrack,
    summary: Summary,
    finished: bool,
    stop_sent: bool,
    estop_sent: bool,
    last_reading: Option<Reading>,
    /// Says once when the reference of the empty scene stops matching the scene.
    stale: StaleWatch,
}

fn unix_ms() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| u64::try_from(d.as_millis()).unwrap_or(u64::MAX))
}

impl<F: FrameSource, P: Port, C: Clock> Runner<'_, F, P, C> {
    fn feed(&mut self, input: Input) -> Result<(), StationError> {
        self.driver.handle(input);
        self.drain()
    }

    /// Drain the planner until it asks for a timeout, acting on every event (its arm
    /// commands are sent on the way).
    fn drain(&mut self) -> Result<(), StationError> {
        while let Some(ev) = self.driver.next_event(self.clock.now(), self.setup.out) {
            self.on_event(ev)?;
        }
        Ok(())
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
                        self.driver
                            .handle(Input::ResultLogged { now, cycle: *cycle });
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
                    self.driver.handle(Input::Stop { now });
                } else {
                    self.driver.handle(Input::Start { now });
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
            if self.driver.timeout_due(now) {
                self.feed(Input::Timeout { now })?;
            }
            if let Some(input) = self.driver.status_due(now, self.setup.out) {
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
                        self.driver.handle(Input::EStop { now });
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
                                let r = obs.reading();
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
            let wake = self.driver.wake().min(next_frame);
            self.clock.sleep_until(wake);
        }
        Ok(())
    }
}

/// The station loop: one loop for the real station and the simulation, generic over where
/// frames come from, the servo port and the clock; `driver` holds the planner and the arm.
/// `at_end` sees the arm once the loop is over (the simulation inspects its bus there).
pub fn run_loop<F: FrameSource, P: Port, C: Clock>(
    setup: LoopSetup<'_>,
    source: F,
    driver: PlannerDriver<P>,
    clock: C,
    at_end: impl FnOnce(&mut DriverArm<P>),
) -> Result<Summary, StationError> {
    let mut runner = Runner {
        setup,
        source,
        driver,
        clock,
        asking: false,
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
    runner.summary.bus_retries = runner.driver.arm().retries();
    at_end(runner.driver.arm_mut());
    result.map(|()| runner.summary)
}
