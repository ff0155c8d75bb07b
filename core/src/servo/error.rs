//! The servo's own error reporting, as typed values: the ERR byte of every status packet
//! ([`StatusError`]: alert bit + error number) and the Hardware Error Status(70) bits
//! ([`HardwareError`]). These are data inside packets, not decoding failures.

use core::fmt;
use serde::{Deserialize, Serialize};

/// The ERR byte of a status packet: bit 7 = alert, bits 6–0 = error number.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
pub struct StatusError(pub u8);

impl StatusError {
    /// Bit 7: the device has a hardware problem; read Hardware Error Status(70).
    pub const ALERT: u8 = 0x80;
    /// No alert, no error.
    pub const OK: StatusError = StatusError(0);

    /// The byte for an error number and alert flag.
    #[must_use]
    pub fn new(number: Option<ErrorNumber>, alert: bool) -> StatusError {
        let n = number.map_or(0, ErrorNumber::code);
        StatusError((n & 0x7F) | if alert { Self::ALERT } else { 0 })
    }

    /// Whether the alert bit is set.
    #[must_use]
    pub fn alert(self) -> bool {
        self.0 & Self::ALERT != 0
    }

    /// The error number, `None` when the instruction succeeded.
    #[must_use]
    pub fn number(self) -> Option<ErrorNumber> {
        ErrorNumber::from_code(self.0 & 0x7F)
    }

    /// No alert and no error number.
    #[must_use]
    pub fn is_ok(self) -> bool {
        self.0 == 0
    }
}

/// Error numbers of the ERR byte (Protocol 2.0 status packet).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[non_exhaustive]
pub enum ErrorNumber {
    /// 0x01: the instruction could not be processed.
    ResultFail,
    /// 0x02: undefined instruction, or Action without Reg Write.
    Instruction,
    /// 0x03: the CRC of the received packet did not match.
    Crc,
    /// 0x04: value outside the item's range.
    DataRange,
    /// 0x05: write shorter than the item.
    DataLength,
    /// 0x06: value outside a limit item.
    DataLimit,
    /// 0x07: read-only / undefined address, or EEPROM write with torque on.
    Access,
    /// A number the protocol does not define (kept, not dropped).
    Other(u8),
}

impl ErrorNumber {
    /// The 7-bit code.
    #[must_use]
    pub fn code(self) -> u8 {
        match self {
            ErrorNumber::ResultFail => 1,
            ErrorNumber::Instruction => 2,
            ErrorNumber::Crc => 3,
            ErrorNumber::DataRange => 4,
            ErrorNumber::DataLength => 5,
            ErrorNumber::DataLimit => 6,
            ErrorNumber::Access => 7,
            ErrorNumber::Other(n) => n & 0x7F,
        }
    }

    /// Typed value of a 7-bit code; `None` for 0 (success).
    #[must_use]
    pub fn from_code(code: u8) -> Option<ErrorNumber> {
        Some(match code & 0x7F {
            0 => return None,
            1 => ErrorNumber::ResultFail,
            2 => ErrorNumber::Instruction,
            3 => ErrorNumber::Crc,
            4 => ErrorNumber::DataRange,
            5 => ErrorNumber::DataLength,
            6 => ErrorNumber::DataLimit,
            7 => ErrorNumber::Access,
            n => ErrorNumber::Other(n),
        })
    }

    /// The manual's name of the error.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            ErrorNumber::ResultFail => "Result Fail",
            ErrorNumber::Instruction => "Instruction Error",
            ErrorNumber::Crc => "CRC Error",
            ErrorNumber::DataRange => "Data Range Error",
            ErrorNumber::DataLength => "Data Length Error",
            ErrorNumber::DataLimit => "Data Limit Error",
            ErrorNumber::Access => "Access Error",
            ErrorNumber::Other(_) => "undefined error",
        }
    }
}

impl fmt::Display for ErrorNumber {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} ({})", self.name(), self.code())
    }
}

/// Hardware Error Status(70) bits; the same layout is used by Shutdown(63).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
pub struct HardwareError(pub u8);

impl HardwareError {
    /// Bit 0: input voltage out of the voltage limits.
    pub const INPUT_VOLTAGE: HardwareError = HardwareError(0x01);
    /// Bit 2: internal temperature above the limit.
    pub const OVERHEATING: HardwareError = HardwareError(0x04);
    /// Bit 3: motor encoder malfunction.
    pub const MOTOR_ENCODER: HardwareError = HardwareError(0x08);
    /// Bit 4: electrical shock / insufficient power.
    pub const ELECTRICAL_SHOCK: HardwareError = HardwareError(0x10);
    /// Bit 5: persistent load beyond the maximum output.
    pub const OVERLOAD: HardwareError = HardwareError(0x20);
    /// No bit set.
    pub const NONE: HardwareError = HardwareError(0);
    /// The factory Shutdown(63) mask: overload, electrical shock, overheating.
    pub const DEFAULT_SHUTDOWN: HardwareError = HardwareError(0x34);

    const NAMES: [(u8, &'static str); 5] = [
        (0x01, "input voltage"),
        (0x04, "overheating"),
        (0x08, "motor encoder"),
        (0x10, "electrical shock"),
        (0x20, "overload"),
    ];

    /// Whether every bit of `other` is set.
    #[must_use]
    pub fn contains(self, other: HardwareError) -> bool {
        self.0 & other.0 == other.0
    }

    /// Whether any bit of `other` is set.
    #[must_use]
    pub fn intersects(self, other: HardwareError) -> bool {
        self.0 & other.0 != 0
    }

    /// No bit set.
    #[must_use]
    pub fn is_empty(self) -> bool {
        self.0 == 0
    }

    /// Names of the set bits that the manual defines.
    pub fn names(self) -> impl Iterator<Item = &'static str> {
        Self::NAMES
            .into_iter()
            .filter(move |(bit, _)| self.0 & bit != 0)
            .map(|(_, name)| name)
    }
}

impl core::ops::BitOr for HardwareError {
    type Output = HardwareError;
    fn bitor(self, rhs: HardwareError) -> HardwareError {
        HardwareError(self.0 | rhs.0)
    }
}

impl fmt::Display for HardwareError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.is_empty() {
            return f.write_str("none");
        }
        write!(f, "0x{:02X}", self.0)?;
        let mut sep = " (";
        for name in self.names() {
            write!(f, "{sep}{name}")?;
            sep = ", ";
        }
        if sep == ", " {
            f.write_str(")")?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use alloc::string::ToString;

    #[test]
    fn status_byte() {
        let e = StatusError(0x87);
        assert!(e.alert());
        assert_eq!(e.number(), Some(ErrorNumber::Access));
        assert_eq!(StatusError(0x80).number(), None);
        assert!(!StatusError(0x04).alert());
        assert_eq!(
            StatusError::new(Some(ErrorNumber::Crc), true),
            StatusError(0x83)
        );
        for code in 1..=0x7F {
            assert_eq!(
                ErrorNumber::from_code(code).map(ErrorNumber::code),
                Some(code)
            );
        }
    }

    #[test]
    fn hardware_bits() {
        let h = HardwareError(0x24);
        assert!(h.contains(HardwareError::OVERLOAD));
        assert!(h.intersects(HardwareError::DEFAULT_SHUTDOWN));
        assert!(!HardwareError::INPUT_VOLTAGE.intersects(HardwareError::DEFAULT_SHUTDOWN));
        assert_eq!(h.to_string(), "0x24 (overheating, overload)");
        assert_eq!(HardwareError(0x02).to_string(), "0x02");
    }
}
