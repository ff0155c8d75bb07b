//! The planner's arm commands on a real servo [`Driver`]: the one place that knows which
//! control-table items each command writes, with the joint limits checked again where the
//! bytes leave, and a missed or garbled reply asked again before the bus counts as lost.

use crate::bus::driver::{Driver, DriverError};
use crate::bus::serial::Port;
use crate::error::ServoSetupError;
use crate::station::StationError;
use hrc_core::arm::CommandRefused;
use hrc_core::arm::{
    command_writes, gripper_current_write, hold_position_write, setup_writes, wanted_modes, ArmIds,
    ArmLimits, BusWrite, CommandWrites, DriveProfile, ServoModes, WriteKind,
};
use hrc_core::planner::{ArmCommand, ArmStatus};
use hrc_core::servo::control_table::xm430;

/// What went wrong on the bus, reduced to what the planner must know.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LinkError {
    /// The bus is gone or silent: [`Input::BusLost`](hrc_core::planner::Input::BusLost).
    #[error(transparent)]
    Lost(DriverError),
    /// A command the core refuses to turn into writes (outside the joint limits): stop.
    #[error(transparent)]
    Refused(CommandRefused),
    /// A servo raised its Alert bit; its Hardware Error Status is in the status.
    #[error("servo alert: hardware error status {hardware_error:?}")]
    Alert {
        /// Hardware Error Status of each servo, joints first.
        hardware_error: [u8; 5],
    },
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
            return Err(ServoSetupError::NoneAnswered { port }.into());
        }
        if !missing.is_empty() {
            return Err(ServoSetupError::Missing {
                port,
                missing,
                answering: found,
            }
            .into());
        }
        if !wrong_model.is_empty() {
            return Err(ServoSetupError::WrongModel { wrong: wrong_model }.into());
        }
        let mut notes = Vec::new();
        let lost = |e: DriverError| StationError::from(ServoSetupError::Setup(e));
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
        let plan = command_writes(cmd, self.ids, &self.limits).map_err(LinkError::Refused)?;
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
            return LinkError::Alert {
                hardware_error: status.hardware_error,
            };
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::{FaultSwitches, SimTimePort};
    use crate::station::{Clock, SimClock};
    use hrc_core::arm::JointAngles;
    use hrc_core::servo::sim::{SimBus, SimConfig};
    use hrc_core::time::Millis;
    use std::rc::Rc;
    use std::time::Instant;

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
        assert!(matches!(r, Err(LinkError::Refused(ref m)) if m.to_string().contains("joint 2")));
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
            Err(LinkError::Alert { .. }) => a.last_status(),
            Err(e) => panic!("{e}"),
        };
        assert!(after.has_alert(), "{after:?}");
        assert_eq!(after.hardware_error[1], 0x20);
        switches.disconnected.set(true);
        assert!(matches!(a.status(), Err(LinkError::Lost(_))));
    }

    /// Every packet a port was asked to send.
    struct Tap<P> {
        inner: P,
        sent: Rc<std::cell::RefCell<Vec<Vec<u8>>>>,
    }

    impl<P: Port> Port for Tap<P> {
        fn write_all(&mut self, bytes: &[u8]) -> Result<(), crate::bus::serial::PortError> {
            self.sent.borrow_mut().push(bytes.to_vec());
            self.inner.write_all(bytes)
        }
        fn read(
            &mut self,
            buf: &mut [u8],
            deadline: Instant,
        ) -> Result<usize, crate::bus::serial::PortError> {
            self.inner.read(buf, deadline)
        }
        fn discard_input(&mut self) -> Result<(), crate::bus::serial::PortError> {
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
}
