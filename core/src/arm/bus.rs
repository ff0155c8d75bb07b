//! The arm on the servo bus: which control-table writes each planner [`ArmCommand`] makes
//! ([`command_writes`], [`hold_position_write`]) and which the station makes at start-up
//! ([`wanted_modes`], [`setup_writes`], [`gripper_current_write`]), as values. The shell does
//! the reads and the exchanges and sends these writes in order; the bytes of each are one
//! [`BusWrite::encode`] away, so the core's tests and the native-vs-wasm parity suite check
//! exactly what goes on the wire.
//!
//! Every goal leaving here has passed the joint-limit check: the planner validates its goals,
//! and [`command_writes`] checks them again where they become bytes, so nothing can move the
//! arm outside its limits.

use alloc::vec::Vec;
use serde::{Deserialize, Serialize};

use super::{joint_number, ArmLimits, DriveProfile};
use crate::planner::ArmCommand;
use crate::servo::control_table::{xm430, Item};
use crate::servo::{encode, EncodeError, Instruction, SyncWriteEntry};

/// Servo IDs of the arm.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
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
    /// The OpenMANIPULATOR-X's IDs (robot.md §3.4): joints 11–14, gripper 15.
    fn default() -> Self {
        ArmIds {
            joints: [11, 12, 13, 14],
            gripper: 15,
        }
    }
}

/// Why [`command_writes`] sends nothing for a command.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, thiserror::Error)]
#[non_exhaustive]
pub enum CommandRefused {
    /// A MoveJoints goal that is NaN, infinite or outside the joint's limits.
    #[error(
        "joint {joint} goal {goal_rad} rad is outside {min_rad} … {max_rad} rad; nothing was \
         sent: every goal must lie inside the joint limits ([planner.limits] of the station \
         configuration)"
    )]
    JointOutOfLimits {
        /// The joint, 1-based.
        joint: u8,
        /// The goal asked for, rad.
        goal_rad: f32,
        /// The joint's lower limit, rad.
        min_rad: f32,
        /// The joint's upper limit, rad.
        max_rad: f32,
    },
}

/// How a [`BusWrite`] travels.
// Not `#[non_exhaustive]`: the shell must send every kind, so a new one should stop its
// build rather than fall into a catch-all.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum WriteKind {
    /// Sync Write (0x83) to the broadcast ID: no servo answers.
    Sync,
    /// Write (0x03) to one servo, which answers with a status packet. Every such write here
    /// sets an absolute value, so asking again after a missed reply is safe.
    Single,
}

/// One write instruction: a control-table item and, per servo, its value as the item's
/// little-endian bytes (two's complement for signed items).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BusWrite {
    kind: WriteKind,
    item: Item,
    ids: Vec<u8>,
    /// `item.size` bytes per entry of `ids`, in the same order.
    data: Vec<u8>,
}

impl BusWrite {
    /// A Sync Write of `item` with one `(id, value)` per servo, in the order given.
    #[must_use]
    pub fn sync(item: Item, values: impl IntoIterator<Item = (u8, i32)>) -> BusWrite {
        let mut w = BusWrite {
            kind: WriteKind::Sync,
            item,
            ids: Vec::new(),
            data: Vec::new(),
        };
        for (id, value) in values {
            w.push(id, value);
        }
        w
    }

    /// A Write of `item` = `value` to servo `id`.
    #[must_use]
    pub fn single(id: u8, item: Item, value: i32) -> BusWrite {
        let mut w = BusWrite {
            kind: WriteKind::Single,
            item,
            ids: Vec::new(),
            data: Vec::new(),
        };
        w.push(id, value);
        w
    }

    fn push(&mut self, id: u8, value: i32) {
        let (bytes, n) = self.item.encode(value);
        self.ids.push(id);
        self.data
            .extend_from_slice(bytes.get(..n).unwrap_or_default());
    }

    /// Sync or single.
    #[must_use]
    pub fn kind(&self) -> WriteKind {
        self.kind
    }

    /// The item written.
    #[must_use]
    pub fn item(&self) -> Item {
        self.item
    }

    /// The item's address.
    #[must_use]
    pub fn address(&self) -> u16 {
        self.item.address
    }

    /// Each servo's ID and bytes, in sending order (one entry for a single write).
    pub fn entries(&self) -> impl Iterator<Item = SyncWriteEntry<'_>> + '_ {
        let size = usize::from(self.item.size).max(1);
        self.ids
            .iter()
            .zip(self.data.chunks_exact(size))
            .map(|(&id, data)| SyncWriteEntry { id, data })
    }

    /// Each servo's ID and value, decoded back from the bytes.
    pub fn values(&self) -> impl Iterator<Item = (u8, i32)> + '_ {
        self.entries().map(|e| (e.id, self.item.decode(e.data)))
    }

    /// Appends the instruction packet to `out`.
    ///
    /// # Errors
    /// [`EncodeError::InvalidId`] for a servo ID outside 0..=252 (an [`ArmIds`] field set so);
    /// `out` is then unchanged.
    pub fn encode(&self, out: &mut Vec<u8>) -> Result<(), EncodeError> {
        let entries: Vec<SyncWriteEntry<'_>> = self.entries().collect();
        let instruction = match (self.kind, entries.first()) {
            (WriteKind::Single, Some(e)) => Instruction::Write {
                id: e.id,
                address: self.item.address,
                data: e.data,
            },
            _ => Instruction::SyncWrite {
                address: self.item.address,
                length: u16::from(self.item.size),
                entries: &entries,
            },
        };
        encode_appending(&instruction, out)
    }

    /// The instruction packet.
    ///
    /// # Errors
    /// As [`BusWrite::encode`].
    pub fn to_packet(&self) -> Result<Vec<u8>, EncodeError> {
        let mut out = Vec::new();
        self.encode(&mut out)?;
        Ok(out)
    }
}

/// A Sync Read (0x82) of one item from several servos, answered by one status per servo in
/// the order of `ids`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BusRead {
    /// The item read.
    pub item: Item,
    /// The servos asked, in answering order.
    pub ids: Vec<u8>,
}

impl BusRead {
    /// The item's address.
    #[must_use]
    pub fn address(&self) -> u16 {
        self.item.address
    }

    /// Bytes read per servo.
    #[must_use]
    pub fn length(&self) -> u16 {
        u16::from(self.item.size)
    }

    /// Appends the instruction packet to `out`.
    ///
    /// # Errors
    /// [`EncodeError::InvalidId`] for a servo ID outside 0..=252; `out` is then unchanged.
    pub fn encode(&self, out: &mut Vec<u8>) -> Result<(), EncodeError> {
        encode_appending(
            &Instruction::SyncRead {
                address: self.address(),
                length: self.length(),
                ids: &self.ids,
            },
            out,
        )
    }

    /// The instruction packet.
    ///
    /// # Errors
    /// As [`BusRead::encode`].
    pub fn to_packet(&self) -> Result<Vec<u8>, EncodeError> {
        let mut out = Vec::new();
        self.encode(&mut out)?;
        Ok(out)
    }
}

/// [`encode`] onto the end of a growable buffer.
fn encode_appending(instruction: &Instruction<'_>, out: &mut Vec<u8>) -> Result<(), EncodeError> {
    let start = out.len();
    // Large enough for every packet built here; a larger one is measured and encoded again.
    out.resize(start + 64, 0);
    let tail = out.get_mut(start..).unwrap_or_default();
    let n = match encode(instruction, tail) {
        Err(EncodeError::BufferTooSmall { needed, .. }) => {
            out.resize(start + needed, 0);
            encode(instruction, out.get_mut(start..).unwrap_or_default())
        }
        other => other,
    };
    match n {
        Ok(n) => {
            out.truncate(start + n);
            Ok(())
        }
        Err(e) => {
            out.truncate(start);
            Err(e)
        }
    }
}

/// What the shell does on the bus for one command.
// Not `#[non_exhaustive]`, for the reason given at [`WriteKind`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum CommandWrites {
    /// Send these writes, in order.
    Write(Vec<BusWrite>),
    /// Send this read first, then the [`hold_position_write`] of the positions it returned.
    ReadThenHold(BusRead),
}

/// The bus writes for one planner command, in sending order:
///
/// * `TorqueOn` / `TorqueOff`: Torque Enable = 1 / 0 to all five servos, one Sync Write;
/// * `MoveJoints`: after the limit check, Sync Writes of Profile Acceleration, Profile Velocity
///   and Goal Position to the four joints (the profile first, so the move runs with it);
/// * `Gripper`: Goal Position of the gripper, one Write;
/// * `HoldPosition`: a Sync Read of Present Position of all five, whose answer
///   [`hold_position_write`] turns into the goal.
///
/// # Errors
/// [`CommandRefused::JointOutOfLimits`] for the first MoveJoints goal that is not finite or
/// lies outside `limits.min_rad ..= limits.max_rad`; then nothing is to be sent.
pub fn command_writes(
    cmd: &ArmCommand,
    ids: ArmIds,
    limits: &ArmLimits,
) -> Result<CommandWrites, CommandRefused> {
    let all = ids.all();
    let writes = match cmd {
        ArmCommand::TorqueOn | ArmCommand::TorqueOff => {
            let on = i32::from(matches!(cmd, ArmCommand::TorqueOn));
            Vec::from([BusWrite::sync(
                xm430::TORQUE_ENABLE,
                all.iter().map(|&id| (id, on)),
            )])
        }
        ArmCommand::MoveJoints {
            goal,
            profile_velocity,
            profile_acceleration,
            ..
        } => {
            for (j, ((&q, &lo), &hi)) in goal
                .0
                .iter()
                .zip(&limits.min_rad)
                .zip(&limits.max_rad)
                .enumerate()
            {
                // Written so that NaN fails the test.
                if !(q.is_finite() && q >= lo && q <= hi) {
                    return Err(CommandRefused::JointOutOfLimits {
                        joint: joint_number(j),
                        goal_rad: q,
                        min_rad: lo,
                        max_rad: hi,
                    });
                }
            }
            let per_joint = |values: [i32; 4]| ids.joints.into_iter().zip(values);
            Vec::from([
                BusWrite::sync(
                    xm430::PROFILE_ACCELERATION,
                    per_joint(profile_acceleration.map(register)),
                ),
                BusWrite::sync(
                    xm430::PROFILE_VELOCITY,
                    per_joint(profile_velocity.map(register)),
                ),
                BusWrite::sync(xm430::GOAL_POSITION, per_joint(goal.to_ticks())),
            ])
        }
        ArmCommand::Gripper { ticks, .. } => {
            Vec::from([BusWrite::single(ids.gripper, xm430::GOAL_POSITION, *ticks)])
        }
        ArmCommand::HoldPosition => {
            return Ok(CommandWrites::ReadThenHold(BusRead {
                item: xm430::PRESENT_POSITION,
                ids: Vec::from(all),
            }))
        }
    };
    Ok(CommandWrites::Write(writes))
}

/// A `u32` profile value as the 4-byte register holds it: the same bits, read as two's
/// complement. Values are sent as the planner computed them; the servo range-checks them.
fn register(v: u32) -> i32 {
    i32::from_le_bytes(v.to_le_bytes())
}

/// The second step of `HoldPosition`: Goal Position = `present_ticks` (Present Position of
/// [`ArmIds::all`], in that order) on all five servos, one Sync Write, torque kept — so an
/// arm holding an object stops where it is instead of dropping it.
#[must_use]
pub fn hold_position_write(ids: ArmIds, present_ticks: [i32; 5]) -> BusWrite {
    BusWrite::sync(
        xm430::GOAL_POSITION,
        ids.all().into_iter().zip(present_ticks),
    )
}

/// Operating Mode(11), Drive Mode(10) and Return Delay Time(9) of one servo: the EEPROM
/// settings the planner's motion model assumes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct ServoModes {
    /// Operating Mode(11).
    pub operating_mode: i32,
    /// Drive Mode(10).
    pub drive_mode: i32,
    /// Return Delay Time(9), 2 µs units.
    pub return_delay: i32,
}

/// Goal Current(102) of the gripper, 2.69 mA units: it squeezes with ≈ 0.54 A (ROBOTIS
/// `main`, robot.md §3.4) rather than with the 3.2 A current limit.
pub const GRIPPER_GOAL_CURRENT: i32 = 200;

/// The modes each servo must have, joints first (robot.md §3.4–3.5): joints in position
/// mode (3) with the Drive Mode of `profile` (time-based profile bit or none); the gripper in
/// current-based position mode (5), reversed and time-based (Drive Mode 5), as the arm
/// model's gripper calibration assumes; Return Delay Time 0 on all, so replies come at once.
#[must_use]
pub fn wanted_modes(ids: ArmIds, profile: DriveProfile) -> [(u8, ServoModes); 5] {
    let joint_drive = match profile {
        DriveProfile::TimeBased => i32::from(xm430::DRIVE_MODE_TIME_BASED),
        DriveProfile::VelocityBased => 0,
    };
    let joint = ServoModes {
        operating_mode: 3,
        drive_mode: joint_drive,
        return_delay: 0,
    };
    let gripper = ServoModes {
        operating_mode: 5,
        drive_mode: 5,
        return_delay: 0,
    };
    let [a, b, c, d] = ids.joints;
    [
        (a, joint),
        (b, joint),
        (c, joint),
        (d, joint),
        (ids.gripper, gripper),
    ]
}

/// The writes that take servo `id` from the modes it `have`s to those it should have: none
/// when they match; otherwise Torque Enable = 0 (EEPROM items are writable only with torque
/// off), then Operating Mode, Drive Mode and Return Delay Time, each a single Write.
#[must_use]
pub fn setup_writes(id: u8, have: ServoModes, want: ServoModes) -> Vec<BusWrite> {
    if have == want {
        return Vec::new();
    }
    Vec::from([
        BusWrite::single(id, xm430::TORQUE_ENABLE, 0),
        BusWrite::single(id, xm430::OPERATING_MODE, want.operating_mode),
        BusWrite::single(id, xm430::DRIVE_MODE, want.drive_mode),
        BusWrite::single(id, xm430::RETURN_DELAY_TIME, want.return_delay),
    ])
}

/// The last start-up write: the gripper's Goal Current = [`GRIPPER_GOAL_CURRENT`].
#[must_use]
pub fn gripper_current_write(ids: ArmIds) -> BusWrite {
    BusWrite::single(ids.gripper, xm430::GOAL_CURRENT, GRIPPER_GOAL_CURRENT)
}

#[cfg(test)]
mod tests;
