//! The planner's arm commands on a real servo [`Driver`]: the one place that knows which
//! control-table items each command writes, with the joint limits checked again where the
//! bytes leave, and a missed or garbled reply asked again before the bus counts as lost.

use crate::bus::driver::{Driver, DriverError};
use crate::bus::serial::Port;
use crate::station::StationError;
use hrc_core::arm::{ArmLimits, DriveProfile};
use hrc_core::planner::{ArmCommand, ArmStatus};
use hrc_core::servo::control_table::xm430;

/// Servo IDs of the arm.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ArmIds {
    /// Joints 1–4.
    pub joints: [u8; 4],
    /// The gripper.
    pub gripper: u8,
}

impl ArmIds {
    /// All five, joints first.
    #[must_use]
    pub fn all(&self) -> [u8; 5] {
        let [a, b, c, d] = self.joints;
        [a, b, c, d, self.gripper]
    }
}

impl Default for ArmIds {
    fn default() -> Self {
        ArmIds {
            joints: [11, 12, 13, 14],
            gripper: 15,
        }
    }
}

/// What went wrong on the bus, reduced to what the planner must know.
#[derive(Debug)]
#[non_exhaustive]
pub enum LinkError {
    /// The bus is gone or silent: [`Input::BusLost`](hrc_core::planner::Input::BusLost).
    Lost(DriverError),
    /// A command the shell refuses to send (outside the joint limits): stop.
    Refused(String),
}

/// The planner's arm commands on a real [`Driver`]: the one place that knows which control
/// table items each command writes.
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

fn le4(v: i64) -> [u8; 4] {
    // Two's complement of the low 32 bits, as the control table stores signed items.
    (v as i32).to_le_bytes()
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
        let joint_drive = match profile {
            DriveProfile::VelocityBased => 0,
            _ => i32::from(xm430::DRIVE_MODE_TIME_BASED),
        };
        // Joints: position mode. Gripper: current-based position, reversed + time-based, as
        // the arm model's gripper calibration assumes (robot.md §3.4–3.5).
        let wanted: Vec<(u8, i32, i32)> = ids
            .joints
            .iter()
            .map(|&id| (id, 3, joint_drive))
            .chain(std::iter::once((ids.gripper, 5, 5)))
            .collect();
        let mut notes = Vec::new();
        let lost = |e: DriverError| StationError::Servos(format!("servo setup failed: {e}"));
        for (id, mode, drive) in wanted {
            let have_mode = with_retries(&mut driver, &mut retries, |d| {
                d.read_item(id, &xm430::OPERATING_MODE)
            })
            .map_err(lost)?;
            let have_drive = with_retries(&mut driver, &mut retries, |d| {
                d.read_item(id, &xm430::DRIVE_MODE)
            })
            .map_err(lost)?;
            let have_delay = with_retries(&mut driver, &mut retries, |d| {
                d.read_item(id, &xm430::RETURN_DELAY_TIME)
            })
            .map_err(lost)?;
            if (have_mode, have_drive, have_delay) != (mode, drive, 0) {
                // EEPROM items are writable only with torque off.
                with_retries(&mut driver, &mut retries, |d| {
                    d.write_item(id, &xm430::TORQUE_ENABLE, 0)
                })
                .map_err(lost)?;
                with_retries(&mut driver, &mut retries, |d| {
                    d.write_item(id, &xm430::OPERATING_MODE, mode)
                })
                .map_err(lost)?;
                with_retries(&mut driver, &mut retries, |d| {
                    d.write_item(id, &xm430::DRIVE_MODE, drive)
                })
                .map_err(lost)?;
                with_retries(&mut driver, &mut retries, |d| {
                    d.write_item(id, &xm430::RETURN_DELAY_TIME, 0)
                })
                .map_err(lost)?;
                notes.push(format!(
                    "servo {id}: set Operating Mode {mode}, Drive Mode {drive}, Return Delay 0 (were {have_mode}, {have_drive}, {have_delay})"
                ));
            }
        }
        // The gripper squeezes with ≈ 0.54 A (ROBOTIS `main`) rather than the 3.2 A limit.
        with_retries(&mut driver, &mut retries, |d| {
            d.write_item(ids.gripper, &xm430::GOAL_CURRENT, 200)
        })
        .map_err(lost)?;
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

    fn sync_write_all(
        &mut self,
        address: u16,
        ids: &[u8],
        values: &[i64],
    ) -> Result<(), DriverError> {
        let bytes: Vec<[u8; 4]> = values.iter().map(|&v| le4(v)).collect();
        let entries: Vec<(u8, &[u8])> = ids
            .iter()
            .zip(&bytes)
            .map(|(&id, b)| (id, &b[..]))
            .collect();
        self.driver.sync_write(address, &entries)
    }

    /// Sends one planner command.
    pub fn execute(&mut self, cmd: &ArmCommand) -> Result<(), LinkError> {
        let all = self.ids.all();
        let joints = self.ids.joints;
        let r = match cmd {
            ArmCommand::TorqueOn | ArmCommand::TorqueOff => {
                let v = i64::from(matches!(cmd, ArmCommand::TorqueOn));
                let entries: Vec<(u8, &[u8])> = all
                    .iter()
                    .map(|&id| (id, if v == 1 { &[1u8][..] } else { &[0u8][..] }))
                    .collect();
                self.driver
                    .sync_write(xm430::TORQUE_ENABLE.address, &entries)
            }
            ArmCommand::MoveJoints {
                goal,
                profile_velocity,
                profile_acceleration,
                ..
            } => {
                // The planner only sends validated goals; check again here, where the bytes
                // leave, so nothing can move the arm outside its limits.
                for (j, q) in goal.0.iter().enumerate() {
                    let (lo, hi) = (self.limits.min_rad[j], self.limits.max_rad[j]);
                    if !(q.is_finite() && *q >= lo && *q <= hi) {
                        return Err(LinkError::Refused(format!(
                            "joint {} goal {q} rad is outside {lo} … {hi} rad",
                            j + 1
                        )));
                    }
                }
                let acc: Vec<i64> = profile_acceleration.iter().map(|&v| i64::from(v)).collect();
                let vel: Vec<i64> = profile_velocity.iter().map(|&v| i64::from(v)).collect();
                let ticks: Vec<i64> = goal.to_ticks().iter().map(|&t| i64::from(t)).collect();
                self.sync_write_all(xm430::PROFILE_ACCELERATION.address, &joints, &acc)
                    .and_then(|()| {
                        self.sync_write_all(xm430::PROFILE_VELOCITY.address, &joints, &vel)
                    })
                    .and_then(|()| {
                        self.sync_write_all(xm430::GOAL_POSITION.address, &joints, &ticks)
                    })
            }
            ArmCommand::Gripper { ticks, .. } => {
                let gripper = self.ids.gripper;
                with_retries(&mut self.driver, &mut self.retries, |d| {
                    d.write_item(gripper, &xm430::GOAL_POSITION, *ticks)
                })
            }
            ArmCommand::HoldPosition => {
                // Goal = where each servo is now, torque kept.
                match with_retries(&mut self.driver, &mut self.retries, |d| {
                    d.sync_read(xm430::PRESENT_POSITION.address, 4, &all)
                }) {
                    Ok(present) => {
                        let ticks: Vec<i64> = present
                            .iter()
                            .map(|b| i64::from(xm430::PRESENT_POSITION.decode(b)))
                            .collect();
                        self.sync_write_all(xm430::GOAL_POSITION.address, &all, &ticks)
                    }
                    Err(e) => Err(e),
                }
            }
            // A command this shell does not know: refuse rather than guess.
            other => return Err(LinkError::Refused(format!("unsupported command {other:?}"))),
        };
        r.map_err(LinkError::Lost)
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::{FaultSwitches, SimTimePort};
    use crate::station::{Clock, SimClock};
    use hrc_core::arm::JointAngles;
    use hrc_core::servo::sim::{SimBus, SimConfig};
    use hrc_core::time::Millis;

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
