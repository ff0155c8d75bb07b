//! The XM430-W350 control table (e-Manual "XM430-W350", as tabulated in `docs/robot.md` §2):
//! address, size, access, memory area, default and range of every item, as constants.

use serde::{Deserialize, Serialize};

/// Who may write an item.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[non_exhaustive]
pub enum Access {
    /// Read only.
    Read,
    /// Read and write.
    ReadWrite,
}

/// Where an item lives: EEPROM items keep their value over power cycles and can only be
/// written with Torque Enable = 0.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[non_exhaustive]
pub enum Area {
    /// Addresses 0–63.
    Eeprom,
    /// Addresses 64 and up.
    Ram,
}

/// One control table item.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Item {
    /// The manual's name.
    pub name: &'static str,
    /// Start address.
    pub address: u16,
    /// Size in bytes (1, 2 or 4).
    pub size: u8,
    /// Access rights.
    pub access: Access,
    /// Memory area.
    pub area: Area,
    /// Two's complement value.
    pub signed: bool,
    /// Factory default (0 where the manual gives none).
    pub default: i32,
    /// Fixed range checked on write (Data Range Error); `None` = none or a limit item.
    pub range: Option<(i32, i32)>,
}

impl Item {
    /// Whether the item may be written.
    #[must_use]
    pub fn writable(&self) -> bool {
        self.access == Access::ReadWrite
    }

    /// Decode the item's value from little-endian bytes (`bytes.len()` = size, else 0).
    #[must_use]
    pub fn decode(&self, bytes: &[u8]) -> i32 {
        match *bytes {
            [b] if self.size == 1 => {
                if self.signed {
                    i32::from(i8::from_le_bytes([b]))
                } else {
                    i32::from(b)
                }
            }
            [a, b] if self.size == 2 => {
                if self.signed {
                    i32::from(i16::from_le_bytes([a, b]))
                } else {
                    i32::from(u16::from_le_bytes([a, b]))
                }
            }
            // 4-byte unsigned items never exceed i32::MAX in this table (max 1,048,575),
            // so reading them as i32 is lossless for valid contents.
            [a, b, c, d] if self.size == 4 => i32::from_le_bytes([a, b, c, d]),
            _ => 0,
        }
    }

    /// Encode `value` as the item's little-endian bytes (truncated to `size`).
    #[must_use]
    pub fn encode(&self, value: i32) -> ([u8; 4], usize) {
        (value.to_le_bytes(), usize::from(self.size).min(4))
    }
}

const fn item(
    name: &'static str,
    address: u16,
    size: u8,
    access: Access,
    signed: bool,
    default: i32,
    range: Option<(i32, i32)>,
) -> Item {
    let area = if address < 64 {
        Area::Eeprom
    } else {
        Area::Ram
    };
    Item {
        name,
        address,
        size,
        access,
        area,
        signed,
        default,
        range,
    }
}

/// The XM430-W350 table.
pub mod xm430 {
    use super::Access::{Read as R, ReadWrite as RW};
    use super::{item, Item};

    /// Model number reported by Ping and at address 0.
    pub const MODEL: u16 = 1020;
    /// Control table size in bytes (addresses 0..=661).
    pub const TABLE_SIZE: usize = 662;

    /// Model Number(0).
    pub const MODEL_NUMBER: Item = item("Model Number", 0, 2, R, false, 1020, None);
    /// Model Information(2).
    pub const MODEL_INFORMATION: Item = item("Model Information", 2, 4, R, false, 0, None);
    /// Firmware Version(6).
    pub const FIRMWARE_VERSION: Item = item("Firmware Version", 6, 1, R, false, 0, None);
    /// ID(7).
    pub const ID: Item = item("ID", 7, 1, RW, false, 1, Some((0, 252)));
    /// Baud Rate(8): 0..=7, see [`BAUD_RATES`].
    pub const BAUD_RATE: Item = item("Baud Rate", 8, 1, RW, false, 1, Some((0, 7)));
    /// Return Delay Time(9), 2 µs units.
    pub const RETURN_DELAY_TIME: Item =
        item("Return Delay Time", 9, 1, RW, false, 250, Some((0, 254)));
    /// Drive Mode(10): bit 0 reverse, bit 2 time-based profile, bit 3 torque on by goal.
    pub const DRIVE_MODE: Item = item("Drive Mode", 10, 1, RW, false, 0, Some((0, 13)));
    /// Operating Mode(11): 0, 1, 3, 4, 5, 16.
    pub const OPERATING_MODE: Item = item("Operating Mode", 11, 1, RW, false, 3, Some((0, 16)));
    /// Secondary (Shadow) ID(12).
    pub const SECONDARY_ID: Item = item("Secondary ID", 12, 1, RW, false, 255, Some((0, 255)));
    /// Protocol Type(13).
    pub const PROTOCOL_TYPE: Item = item("Protocol Type", 13, 1, RW, false, 2, Some((1, 2)));
    /// Homing Offset(20), pulses.
    pub const HOMING_OFFSET: Item = item(
        "Homing Offset",
        20,
        4,
        RW,
        true,
        0,
        Some((-1_044_479, 1_044_479)),
    );
    /// Moving Threshold(24), 0.229 rpm.
    pub const MOVING_THRESHOLD: Item =
        item("Moving Threshold", 24, 4, RW, false, 10, Some((0, 1023)));
    /// Temperature Limit(31), °C.
    pub const TEMPERATURE_LIMIT: Item =
        item("Temperature Limit", 31, 1, RW, false, 80, Some((0, 100)));
    /// Max Voltage Limit(32), 0.1 V.
    pub const MAX_VOLTAGE_LIMIT: Item =
        item("Max Voltage Limit", 32, 2, RW, false, 160, Some((95, 160)));
    /// Min Voltage Limit(34), 0.1 V.
    pub const MIN_VOLTAGE_LIMIT: Item =
        item("Min Voltage Limit", 34, 2, RW, false, 95, Some((95, 160)));
    /// PWM Limit(36), 0.113 %.
    pub const PWM_LIMIT: Item = item("PWM Limit", 36, 2, RW, false, 885, Some((0, 885)));
    /// Current Limit(38), 2.69 mA.
    pub const CURRENT_LIMIT: Item = item("Current Limit", 38, 2, RW, false, 1193, Some((0, 1193)));
    /// Velocity Limit(44), 0.229 rpm.
    pub const VELOCITY_LIMIT: Item = item("Velocity Limit", 44, 4, RW, false, 200, Some((0, 1023)));
    /// Max Position Limit(48), pulses.
    pub const MAX_POSITION_LIMIT: Item = item(
        "Max Position Limit",
        48,
        4,
        RW,
        false,
        4095,
        Some((0, 4095)),
    );
    /// Min Position Limit(52), pulses.
    pub const MIN_POSITION_LIMIT: Item =
        item("Min Position Limit", 52, 4, RW, false, 0, Some((0, 4095)));
    /// Shutdown(63): Hardware Error Status bits that drop torque.
    pub const SHUTDOWN: Item = item("Shutdown", 63, 1, RW, false, 0x34, Some((0, 255)));
    /// Torque Enable(64).
    pub const TORQUE_ENABLE: Item = item("Torque Enable", 64, 1, RW, false, 0, Some((0, 1)));
    /// LED(65).
    pub const LED: Item = item("LED", 65, 1, RW, false, 0, Some((0, 1)));
    /// Status Return Level(68): 0 ping only, 1 + read, 2 all.
    pub const STATUS_RETURN_LEVEL: Item =
        item("Status Return Level", 68, 1, RW, false, 2, Some((0, 2)));
    /// Registered Instruction(69).
    pub const REGISTERED_INSTRUCTION: Item =
        item("Registered Instruction", 69, 1, R, false, 0, None);
    /// Hardware Error Status(70).
    pub const HARDWARE_ERROR_STATUS: Item = item("Hardware Error Status", 70, 1, R, false, 0, None);
    /// Velocity I Gain(76).
    pub const VELOCITY_I_GAIN: Item =
        item("Velocity I Gain", 76, 2, RW, false, 1920, Some((0, 16383)));
    /// Velocity P Gain(78).
    pub const VELOCITY_P_GAIN: Item =
        item("Velocity P Gain", 78, 2, RW, false, 100, Some((0, 16383)));
    /// Position D Gain(80).
    pub const POSITION_D_GAIN: Item =
        item("Position D Gain", 80, 2, RW, false, 0, Some((0, 16383)));
    /// Position I Gain(82).
    pub const POSITION_I_GAIN: Item =
        item("Position I Gain", 82, 2, RW, false, 0, Some((0, 16383)));
    /// Position P Gain(84).
    pub const POSITION_P_GAIN: Item =
        item("Position P Gain", 84, 2, RW, false, 800, Some((0, 16383)));
    /// Feedforward 2nd Gain(88).
    pub const FEEDFORWARD_2ND_GAIN: Item = item(
        "Feedforward 2nd Gain",
        88,
        2,
        RW,
        false,
        0,
        Some((0, 16383)),
    );
    /// Feedforward 1st Gain(90).
    pub const FEEDFORWARD_1ST_GAIN: Item = item(
        "Feedforward 1st Gain",
        90,
        2,
        RW,
        false,
        0,
        Some((0, 16383)),
    );
    /// Bus Watchdog(98), 20 ms units, -1 = tripped.
    pub const BUS_WATCHDOG: Item = item("Bus Watchdog", 98, 1, RW, true, 0, Some((-128, 127)));
    /// Goal PWM(100), limited by PWM Limit.
    pub const GOAL_PWM: Item = item("Goal PWM", 100, 2, RW, true, 885, None);
    /// Goal Current(102), limited by Current Limit.
    pub const GOAL_CURRENT: Item = item("Goal Current", 102, 2, RW, true, 1193, None);
    /// Goal Velocity(104), limited by Velocity Limit.
    pub const GOAL_VELOCITY: Item = item("Goal Velocity", 104, 4, RW, true, 0, None);
    /// Profile Acceleration(108), 214.577 rev/min² (or ms when time-based).
    pub const PROFILE_ACCELERATION: Item = item(
        "Profile Acceleration",
        108,
        4,
        RW,
        false,
        0,
        Some((0, 32767)),
    );
    /// Profile Velocity(112), 0.229 rpm (or ms when time-based).
    pub const PROFILE_VELOCITY: Item =
        item("Profile Velocity", 112, 4, RW, false, 0, Some((0, 32767)));
    /// Goal Position(116), limited by the position limits in mode 3.
    pub const GOAL_POSITION: Item = item("Goal Position", 116, 4, RW, true, 0, None);
    /// Realtime Tick(120), ms modulo 32768.
    pub const REALTIME_TICK: Item = item("Realtime Tick", 120, 2, R, false, 0, None);
    /// Moving(122).
    pub const MOVING: Item = item("Moving", 122, 1, R, false, 0, None);
    /// Moving Status(123).
    pub const MOVING_STATUS: Item = item("Moving Status", 123, 1, R, false, 0, None);
    /// Present PWM(124).
    pub const PRESENT_PWM: Item = item("Present PWM", 124, 2, R, true, 0, None);
    /// Present Current(126).
    pub const PRESENT_CURRENT: Item = item("Present Current", 126, 2, R, true, 0, None);
    /// Present Velocity(128).
    pub const PRESENT_VELOCITY: Item = item("Present Velocity", 128, 4, R, true, 0, None);
    /// Present Position(132).
    pub const PRESENT_POSITION: Item = item("Present Position", 132, 4, R, true, 0, None);
    /// Velocity Trajectory(136).
    pub const VELOCITY_TRAJECTORY: Item = item("Velocity Trajectory", 136, 4, R, true, 0, None);
    /// Position Trajectory(140).
    pub const POSITION_TRAJECTORY: Item = item("Position Trajectory", 140, 4, R, true, 0, None);
    /// Present Input Voltage(144), 0.1 V.
    pub const PRESENT_INPUT_VOLTAGE: Item =
        item("Present Input Voltage", 144, 2, R, false, 0, None);
    /// Present Temperature(146), °C.
    pub const PRESENT_TEMPERATURE: Item = item("Present Temperature", 146, 1, R, false, 0, None);

    /// Every named item in address order (the indirect blocks are in [`INDIRECT_BLOCKS`]).
    pub const ITEMS: [Item; 51] = [
        MODEL_NUMBER,
        MODEL_INFORMATION,
        FIRMWARE_VERSION,
        ID,
        BAUD_RATE,
        RETURN_DELAY_TIME,
        DRIVE_MODE,
        OPERATING_MODE,
        SECONDARY_ID,
        PROTOCOL_TYPE,
        HOMING_OFFSET,
        MOVING_THRESHOLD,
        TEMPERATURE_LIMIT,
        MAX_VOLTAGE_LIMIT,
        MIN_VOLTAGE_LIMIT,
        PWM_LIMIT,
        CURRENT_LIMIT,
        VELOCITY_LIMIT,
        MAX_POSITION_LIMIT,
        MIN_POSITION_LIMIT,
        SHUTDOWN,
        TORQUE_ENABLE,
        LED,
        STATUS_RETURN_LEVEL,
        REGISTERED_INSTRUCTION,
        HARDWARE_ERROR_STATUS,
        VELOCITY_I_GAIN,
        VELOCITY_P_GAIN,
        POSITION_D_GAIN,
        POSITION_I_GAIN,
        POSITION_P_GAIN,
        FEEDFORWARD_2ND_GAIN,
        FEEDFORWARD_1ST_GAIN,
        BUS_WATCHDOG,
        GOAL_PWM,
        GOAL_CURRENT,
        GOAL_VELOCITY,
        PROFILE_ACCELERATION,
        PROFILE_VELOCITY,
        GOAL_POSITION,
        REALTIME_TICK,
        MOVING,
        MOVING_STATUS,
        PRESENT_PWM,
        PRESENT_CURRENT,
        PRESENT_VELOCITY,
        PRESENT_POSITION,
        VELOCITY_TRAJECTORY,
        POSITION_TRAJECTORY,
        PRESENT_INPUT_VOLTAGE,
        PRESENT_TEMPERATURE,
    ];

    /// Indirect blocks: (first Indirect Address, first Indirect Data, count). Each Indirect
    /// Address n (2 bytes, 64..=661, default = its data address) maps Indirect Data n (1 byte)
    /// onto another address.
    pub const INDIRECT_BLOCKS: [(u16, u16, u16); 2] = [(168, 224, 28), (578, 634, 28)];

    /// bps for each Baud Rate(8) value.
    pub const BAUD_RATES: [u32; 8] = [
        9_600, 57_600, 115_200, 1_000_000, 2_000_000, 3_000_000, 4_000_000, 4_500_000,
    ];

    /// Operating modes the servo accepts.
    pub const OPERATING_MODES: [u8; 6] = [0, 1, 3, 4, 5, 16];

    /// Drive Mode bit: time-based profile.
    pub const DRIVE_MODE_TIME_BASED: u8 = 0x04;

    /// The named item starting at `address`, if any.
    #[must_use]
    pub fn item_at(address: u16) -> Option<&'static Item> {
        ITEMS.iter().find(|i| i.address == address)
    }
}

#[cfg(test)]
mod tests {
    use super::xm430::*;
    use super::*;

    #[test]
    fn table_is_ordered_and_disjoint() {
        let named = &ITEMS[..];
        for pair in named.windows(2) {
            assert!(
                pair[0].address + u16::from(pair[0].size) <= pair[1].address,
                "{:?}",
                pair
            );
        }
        assert!(named
            .iter()
            .all(|i| (i.address < 64) == (i.area == Area::Eeprom)));
        assert_eq!(item_at(116), Some(&GOAL_POSITION));
        assert_eq!(item_at(117), None);
    }

    #[test]
    fn value_codec() {
        assert_eq!(HOMING_OFFSET.decode(&[0xFF, 0xFF, 0xFD, 0xFF]), -131_073);
        assert_eq!(BUS_WATCHDOG.decode(&[0xFF]), -1);
        assert_eq!(MODEL_NUMBER.decode(&[0xFC, 0x03]), 1020);
        assert_eq!(GOAL_POSITION.encode(2048), ([0, 8, 0, 0], 4));
        assert_eq!(MODEL_NUMBER.decode(&[1]), 0);
    }
}
