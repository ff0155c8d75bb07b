//! Instruction packets (master → servo) and status packets (servo → master, for the
//! simulated side) into a caller-supplied buffer: header, ID, LEN, stuffed body, CRC.

use super::consts::{inst, BROADCAST_ID, CLEAR_MULTI_TURN, HEADER, MAX_ID, PREFIX_LEN};
use super::crc;
use super::decode::FastReadEntry;
use super::error::StatusError;
use super::stuffing::Run;
use serde::{Deserialize, Serialize};

/// Why a packet could not be encoded.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum EncodeError {
    /// The output buffer is too small for the packet.
    #[error("output buffer holds {capacity} bytes, packet needs {needed}")]
    BufferTooSmall {
        /// Bytes the packet needs.
        needed: usize,
        /// Bytes the buffer has.
        capacity: usize,
    },
    /// An ID outside 0..=252 (or 0xFE where broadcast is allowed).
    #[error("invalid servo ID {id} (0..=252{})", if *broadcast_ok { " or 0xFE" } else { "" })]
    InvalidId {
        /// The ID given.
        id: u8,
        /// Whether the broadcast ID would have been accepted here.
        broadcast_ok: bool,
    },
    /// A Sync Write entry whose data length differs from the instruction's length.
    #[error("sync write data for ID {id} is {actual} bytes, the instruction says {expected}")]
    LengthMismatch {
        /// The entry's ID.
        id: u8,
        /// The instruction's length field.
        expected: usize,
        /// The entry's data length.
        actual: usize,
    },
    /// The body does not fit the 16-bit LEN field (or a 16-bit length parameter).
    #[error("length {len} exceeds the 16-bit maximum {max}")]
    TooLong {
        /// The length that was needed.
        len: usize,
        /// The largest representable.
        max: usize,
    },
}

/// Factory Reset option byte.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[non_exhaustive]
pub enum ResetMode {
    /// 0xFF: reset everything, including ID and baud rate.
    All,
    /// 0x01: reset everything except the ID.
    KeepId,
    /// 0x02: reset everything except ID and baud rate.
    KeepIdAndBaud,
}

impl ResetMode {
    /// The option byte on the wire.
    #[must_use]
    pub fn code(self) -> u8 {
        match self {
            ResetMode::All => 0xFF,
            ResetMode::KeepId => 0x01,
            ResetMode::KeepIdAndBaud => 0x02,
        }
    }

    /// The mode for an option byte, `None` if undefined.
    #[must_use]
    pub fn from_code(code: u8) -> Option<ResetMode> {
        match code {
            0xFF => Some(ResetMode::All),
            0x01 => Some(ResetMode::KeepId),
            0x02 => Some(ResetMode::KeepIdAndBaud),
            _ => None,
        }
    }
}

/// One servo's data in a Sync Write (length fixed by the instruction).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SyncWriteEntry<'a> {
    /// Servo ID.
    pub id: u8,
    /// Exactly `length` bytes.
    pub data: &'a [u8],
}

/// One servo's item in a Bulk Read / Fast Bulk Read.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct BulkReadEntry {
    /// Servo ID.
    pub id: u8,
    /// Start address.
    pub address: u16,
    /// Bytes to read.
    pub length: u16,
}

/// One servo's item in a Bulk Write.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BulkWriteEntry<'a> {
    /// Servo ID.
    pub id: u8,
    /// Start address.
    pub address: u16,
    /// Bytes to write (the length field is `data.len()`).
    pub data: &'a [u8],
}

/// An instruction packet to encode. Group instructions (sync/bulk) always go to the
/// broadcast ID; the others take an ID (0..=252, or 0xFE for broadcast).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Instruction<'a> {
    /// 0x01: ask for model number and firmware version.
    Ping {
        /// Target ID.
        id: u8,
    },
    /// 0x02: read `length` bytes at `address`.
    Read {
        /// Target ID.
        id: u8,
        /// Start address.
        address: u16,
        /// Bytes to read.
        length: u16,
    },
    /// 0x03: write `data` at `address`.
    Write {
        /// Target ID.
        id: u8,
        /// Start address.
        address: u16,
        /// Bytes to write.
        data: &'a [u8],
    },
    /// 0x04: register a write, executed by [`Instruction::Action`].
    RegWrite {
        /// Target ID.
        id: u8,
        /// Start address.
        address: u16,
        /// Bytes to write.
        data: &'a [u8],
    },
    /// 0x05: execute the registered write.
    Action {
        /// Target ID.
        id: u8,
    },
    /// 0x06: restore factory settings.
    FactoryReset {
        /// Target ID.
        id: u8,
        /// What to keep.
        mode: ResetMode,
    },
    /// 0x08: restart the servo (it answers first).
    Reboot {
        /// Target ID.
        id: u8,
    },
    /// 0x10: reset the multi-turn revolution count.
    Clear {
        /// Target ID.
        id: u8,
    },
    /// 0x82: read the same item from several servos, one status each.
    SyncRead {
        /// Start address.
        address: u16,
        /// Bytes per servo.
        length: u16,
        /// Servos, answering in this order.
        ids: &'a [u8],
    },
    /// 0x8A: as Sync Read, answered by one chained status packet.
    FastSyncRead {
        /// Start address.
        address: u16,
        /// Bytes per servo.
        length: u16,
        /// Servos, in this order.
        ids: &'a [u8],
    },
    /// 0x83: write the same item on several servos, no status.
    SyncWrite {
        /// Start address.
        address: u16,
        /// Bytes per servo.
        length: u16,
        /// Per-servo data, each exactly `length` bytes.
        entries: &'a [SyncWriteEntry<'a>],
    },
    /// 0x92: per-servo items, one status each.
    BulkRead {
        /// Items to read.
        entries: &'a [BulkReadEntry],
    },
    /// 0x9A: as Bulk Read, answered by one chained status packet.
    FastBulkRead {
        /// Items to read.
        entries: &'a [BulkReadEntry],
    },
    /// 0x93: per-servo items to write, no status.
    BulkWrite {
        /// Items to write.
        entries: &'a [BulkWriteEntry<'a>],
    },
}

impl Instruction<'_> {
    /// The INST byte.
    #[must_use]
    pub fn code(&self) -> u8 {
        match self {
            Instruction::Ping { .. } => inst::PING,
            Instruction::Read { .. } => inst::READ,
            Instruction::Write { .. } => inst::WRITE,
            Instruction::RegWrite { .. } => inst::REG_WRITE,
            Instruction::Action { .. } => inst::ACTION,
            Instruction::FactoryReset { .. } => inst::FACTORY_RESET,
            Instruction::Reboot { .. } => inst::REBOOT,
            Instruction::Clear { .. } => inst::CLEAR,
            Instruction::SyncRead { .. } => inst::SYNC_READ,
            Instruction::FastSyncRead { .. } => inst::FAST_SYNC_READ,
            Instruction::SyncWrite { .. } => inst::SYNC_WRITE,
            Instruction::BulkRead { .. } => inst::BULK_READ,
            Instruction::FastBulkRead { .. } => inst::FAST_BULK_READ,
            Instruction::BulkWrite { .. } => inst::BULK_WRITE,
        }
    }

    /// The packet's ID field: the target, or broadcast for group instructions.
    #[must_use]
    pub fn id(&self) -> u8 {
        match *self {
            Instruction::Ping { id }
            | Instruction::Read { id, .. }
            | Instruction::Write { id, .. }
            | Instruction::RegWrite { id, .. }
            | Instruction::Action { id }
            | Instruction::FactoryReset { id, .. }
            | Instruction::Reboot { id }
            | Instruction::Clear { id } => id,
            _ => BROADCAST_ID,
        }
    }
}

/// Writes a packet: counts every byte even past the buffer's end, so the caller learns
/// the size needed; stuffs body bytes on the fly.
struct Writer<'o> {
    out: &'o mut [u8],
    pos: usize,
    run: Run,
}

impl<'o> Writer<'o> {
    fn new(out: &'o mut [u8], id: u8) -> Writer<'o> {
        let mut w = Writer {
            out,
            pos: 0,
            run: Run::default(),
        };
        for b in HEADER {
            w.raw(b);
        }
        w.raw(id);
        w.raw(0); // LEN, patched in finish()
        w.raw(0);
        w
    }

    fn raw(&mut self, b: u8) {
        if let Some(slot) = self.out.get_mut(self.pos) {
            *slot = b;
        }
        self.pos += 1;
    }

    fn body(&mut self, b: u8) {
        self.raw(b);
        if self.run.step(b) {
            self.raw(0xFD);
        }
    }

    fn body_all(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.body(b);
        }
    }

    fn u16(&mut self, v: u16) {
        self.body_all(&v.to_le_bytes());
    }

    /// Patch LEN, append the CRC, check the size.
    fn finish(mut self) -> Result<usize, EncodeError> {
        let len = self.pos + 2 - PREFIX_LEN;
        let len16 = u16::try_from(len).map_err(|_| EncodeError::TooLong {
            len,
            max: usize::from(u16::MAX),
        })?;
        let total = self.pos + 2;
        if total > self.out.len() {
            return Err(EncodeError::BufferTooSmall {
                needed: total,
                capacity: self.out.len(),
            });
        }
        let [lo, hi] = len16.to_le_bytes();
        self.out[5] = lo;
        self.out[6] = hi;
        let crc = crc::crc16(&self.out[..self.pos]);
        let [c0, c1] = crc.to_le_bytes();
        self.raw(c0);
        self.raw(c1);
        Ok(total)
    }
}

fn check_id(id: u8, broadcast_ok: bool) -> Result<(), EncodeError> {
    if id <= MAX_ID || (broadcast_ok && id == BROADCAST_ID) {
        Ok(())
    } else {
        Err(EncodeError::InvalidId { id, broadcast_ok })
    }
}

fn len16(len: usize) -> Result<u16, EncodeError> {
    u16::try_from(len).map_err(|_| EncodeError::TooLong {
        len,
        max: usize::from(u16::MAX),
    })
}

/// Encode an instruction packet into `out`; returns the packet's length.
///
/// # Errors
/// [`EncodeError`] for an invalid ID, inconsistent Sync Write data, a body over 65,535
/// bytes, or a buffer smaller than the packet (the error says how much is needed).
pub fn encode(instruction: &Instruction<'_>, out: &mut [u8]) -> Result<usize, EncodeError> {
    let id = instruction.id();
    check_id(id, true)?;
    let mut w = Writer::new(out, id);
    w.body(instruction.code());
    match *instruction {
        Instruction::Ping { .. } | Instruction::Action { .. } | Instruction::Reboot { .. } => {}
        Instruction::Read {
            address, length, ..
        } => {
            w.u16(address);
            w.u16(length);
        }
        Instruction::Write { address, data, .. } | Instruction::RegWrite { address, data, .. } => {
            w.u16(address);
            w.body_all(data);
        }
        Instruction::FactoryReset { mode, .. } => w.body(mode.code()),
        Instruction::Clear { .. } => w.body_all(&CLEAR_MULTI_TURN),
        Instruction::SyncRead {
            address,
            length,
            ids,
        }
        | Instruction::FastSyncRead {
            address,
            length,
            ids,
        } => {
            w.u16(address);
            w.u16(length);
            for &i in ids {
                check_id(i, false)?;
                w.body(i);
            }
        }
        Instruction::SyncWrite {
            address,
            length,
            entries,
        } => {
            w.u16(address);
            w.u16(length);
            for e in entries {
                check_id(e.id, false)?;
                if e.data.len() != usize::from(length) {
                    return Err(EncodeError::LengthMismatch {
                        id: e.id,
                        expected: usize::from(length),
                        actual: e.data.len(),
                    });
                }
                w.body(e.id);
                w.body_all(e.data);
            }
        }
        Instruction::BulkRead { entries } | Instruction::FastBulkRead { entries } => {
            for e in entries {
                check_id(e.id, false)?;
                w.body(e.id);
                w.u16(e.address);
                w.u16(e.length);
            }
        }
        Instruction::BulkWrite { entries } => {
            for e in entries {
                check_id(e.id, false)?;
                w.body(e.id);
                w.u16(e.address);
                w.u16(len16(e.data.len())?);
                w.body_all(e.data);
            }
        }
    }
    w.finish()
}

/// Encode a status packet (the servo's reply) into `out`, stuffed; returns its length.
///
/// # Errors
/// [`EncodeError::BufferTooSmall`] or [`EncodeError::TooLong`].
pub fn encode_status(
    id: u8,
    error: StatusError,
    params: &[u8],
    out: &mut [u8],
) -> Result<usize, EncodeError> {
    let mut w = Writer::new(out, id);
    w.body(inst::STATUS);
    w.body(error.0);
    w.body_all(params);
    w.finish()
}

/// Encode the single status packet that answers Fast Sync Read / Fast Bulk Read:
/// `FF FF FD 00 FE LEN 55` then `ERR ID data CRC` per device, where each CRC is the running
/// CRC of all bytes so far (so the last one is the packet CRC). Not stuffed, per the manual.
/// An empty list encodes nothing and returns 0: when no listed servo answers, the bus
/// stays silent.
///
/// # Errors
/// [`EncodeError::BufferTooSmall`] or [`EncodeError::TooLong`].
pub fn encode_fast_status(
    entries: &[FastReadEntry<'_>],
    out: &mut [u8],
) -> Result<usize, EncodeError> {
    if entries.is_empty() {
        return Ok(0);
    }
    let len = 1 + entries.iter().map(|e| 4 + e.data.len()).sum::<usize>();
    let [lo, hi] = len16(len)?.to_le_bytes();
    let total = PREFIX_LEN + len;
    let capacity = out.len();
    let Some(out) = out.get_mut(..total) else {
        return Err(EncodeError::BufferTooSmall {
            needed: total,
            capacity,
        });
    };
    let mut cursor = Cursor { out, pos: 0 };
    cursor.put(&HEADER);
    cursor.put(&[BROADCAST_ID, lo, hi, inst::STATUS]);
    for e in entries {
        cursor.put(&[e.error.0, e.id]);
        cursor.put(e.data);
        let crc = crc::crc16(cursor.written());
        cursor.put(&crc.to_le_bytes());
    }
    Ok(total)
}

/// Sequential writes into a slice already checked to be large enough.
struct Cursor<'o> {
    out: &'o mut [u8],
    pos: usize,
}

impl Cursor<'_> {
    fn put(&mut self, bytes: &[u8]) {
        if let Some(dst) = self.out.get_mut(self.pos..self.pos + bytes.len()) {
            dst.copy_from_slice(bytes);
        }
        self.pos += bytes.len();
    }

    fn written(&self) -> &[u8] {
        self.out.get(..self.pos).unwrap_or_default()
    }
}
