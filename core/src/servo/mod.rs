//! DYNAMIXEL Protocol 2.0 for the XM430-W350 servos of the arm, as a pure codec.
//!
//! This module owns everything about the servo bus that does not touch the bus: the packet
//! format ([`encode()`] for instruction packets, [`Decoder`] for the byte stream coming back,
//! including instruction packets for the simulated servo side), CRC-16 and byte stuffing, the
//! typed servo error byte ([`StatusError`], [`HardwareError`]), the XM430-W350 control table
//! ([`control_table::xm430`]), unit conversions ([`units`]) and a simulated bus of servos
//! ([`sim::SimBus`]) that answers instruction bytes with status bytes.
//!
//! Facts (addresses, worked examples, the SDK's missing instruction stuffing) come from the
//! project's robot fact sheet, `docs/robot.md`; the tests replay its example packets byte for
//! byte.

pub mod consts;
pub mod control_table;
pub mod crc;
pub mod decode;
pub mod encode;
pub mod error;
pub mod sim;
pub mod stuffing;
pub mod units;

pub use decode::{
    BulkReadEntries, BulkWriteEntries, DecodeError, Decoder, FastReadEntries, FastReadEntry,
    InstructionPacket, Request, StatusPacket, SyncWriteEntries,
};
pub use encode::{
    encode, encode_fast_status, encode_status, BulkReadEntry, BulkWriteEntry, EncodeError,
    Instruction, ResetMode, SyncWriteEntry,
};
pub use error::{ErrorNumber, HardwareError, StatusError};

#[cfg(test)]
mod tests;
