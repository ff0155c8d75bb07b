//! Streaming decoder for the bytes on the bus: fixed capacity, resynchronises on the next
//! header after garbage, checks LEN bounds before touching the body, then the CRC, then
//! removes stuffing in place. Yields status packets (master side) or instruction packets
//! (simulated servo side) borrowing its buffer.
//!
//! Framing is by LEN, so an instruction body that a master did not stuff (dynamixel-sdk
//! 4.1.0 sends raw `FF FF FD` inside bodies, with LEN and CRC matching) decodes fine.
//! Fast Sync/Bulk Read replies (status packets with the broadcast ID) are not unstuffed:
//! the manual sends them unstuffed.

use super::consts::{inst, BROADCAST_ID, HEADER, MIN_INSTRUCTION_LEN, MIN_STATUS_LEN, PREFIX_LEN};
use super::crc;
use super::encode::BulkWriteEntry;
use super::error::StatusError;
use super::stuffing;
use alloc::boxed::Box;
use alloc::vec;
use core::ops::Range;

/// Why bytes could not be turned into a packet. After any of these the decoder has
/// already moved on and the next poll continues with the following bytes.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum DecodeError {
    /// LEN outside what a packet of this kind can have (or what the buffer can hold).
    #[error("packet from ID {id} has LEN {len}, allowed {min}..={max}")]
    BadLength {
        /// ID field of the rejected header.
        id: u8,
        /// The LEN field.
        len: u16,
        /// Smallest allowed.
        min: u16,
        /// Largest allowed.
        max: u16,
    },
    /// CRC over the received bytes does not match the transmitted one.
    #[error(
        "CRC mismatch in packet from ID {id}: computed 0x{expected:04X}, received 0x{actual:04X}"
    )]
    BadCrc {
        /// ID field of the packet (the servo side answers a CRC error to it).
        id: u8,
        /// CRC computed over the bytes received.
        expected: u16,
        /// CRC found in the packet.
        actual: u16,
    },
    /// More bytes were pushed than the buffer holds; the oldest were dropped.
    #[error("decoder buffer full ({capacity} bytes): dropped {dropped} bytes")]
    BufferFull {
        /// Bytes discarded.
        dropped: usize,
        /// The decoder's capacity.
        capacity: usize,
    },
    /// An instruction's parameters do not have the shape the instruction needs.
    #[error("instruction 0x{instruction:02X} with {len} parameter bytes: {expected}")]
    BadParams {
        /// INST byte.
        instruction: u8,
        /// Parameter bytes received.
        len: usize,
        /// What was expected.
        expected: &'static str,
    },
    /// A Fast Sync/Bulk Read reply shorter than the requested items need.
    #[error("fast read reply ends after {remaining} bytes, the next device needs {needed}")]
    FastReadTruncated {
        /// Bytes left in the reply.
        remaining: usize,
        /// Bytes the next device's part needs.
        needed: usize,
    },
}

/// A decoded status packet (servo → master), parameters already unstuffed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct StatusPacket<'a> {
    /// The answering servo (0xFE for a Fast Sync/Bulk Read reply).
    pub id: u8,
    /// The ERR byte: alert bit and error number (first device's for a fast reply).
    pub error: StatusError,
    /// Parameters after the ERR byte.
    pub params: &'a [u8],
}

impl<'a> StatusPacket<'a> {
    /// Whether this is the chained reply of a Fast Sync/Bulk Read.
    #[must_use]
    pub fn is_fast_read(&self) -> bool {
        self.id == BROADCAST_ID
    }

    /// Split a Fast Sync/Bulk Read reply into per-device parts, given the data length of
    /// each device in request order (the reply does not carry them).
    pub fn fast_read_entries<I>(&self, lengths: I) -> FastReadEntries<'a, I::IntoIter>
    where
        I: IntoIterator<Item = usize>,
    {
        FastReadEntries {
            error: self.error,
            rest: self.params,
            lengths: lengths.into_iter(),
        }
    }
}

/// One device's part of a Fast Sync/Bulk Read reply.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FastReadEntry<'a> {
    /// Device ID.
    pub id: u8,
    /// That device's ERR byte.
    pub error: StatusError,
    /// The data read.
    pub data: &'a [u8],
}

/// Iterator over the parts of a Fast Sync/Bulk Read reply.
#[derive(Debug, Clone)]
pub struct FastReadEntries<'a, I> {
    error: StatusError,
    rest: &'a [u8],
    lengths: I,
}

impl<'a, I: Iterator<Item = usize>> Iterator for FastReadEntries<'a, I> {
    type Item = Result<FastReadEntry<'a>, DecodeError>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.rest.is_empty() {
            return None;
        }
        let len = self.lengths.next()?;
        // ID + data, then (unless last) the running CRC and the next device's ERR.
        let (&id, after_id) = self.rest.split_first()?;
        let Some((data, tail)) = after_id.split_at_checked(len) else {
            let remaining = self.rest.len();
            self.rest = &[];
            return Some(Err(DecodeError::FastReadTruncated {
                remaining,
                needed: 1 + len,
            }));
        };
        let entry = FastReadEntry {
            id,
            error: self.error,
            data,
        };
        if tail.is_empty() {
            self.rest = &[];
        } else if let [_, _, err, more @ ..] = tail {
            self.error = StatusError(*err);
            self.rest = more;
        } else {
            let remaining = tail.len();
            self.rest = &[];
            return Some(Err(DecodeError::FastReadTruncated {
                remaining,
                needed: 3,
            }));
        }
        Some(Ok(entry))
    }
}

/// A decoded instruction packet (master → servo), parameters already unstuffed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct InstructionPacket<'a> {
    /// Target ID (0xFE = broadcast).
    pub id: u8,
    /// INST byte.
    pub instruction: u8,
    /// Parameters.
    pub params: &'a [u8],
}

/// What an instruction packet asks for, with its parameters parsed.
#[derive(Debug, Clone, PartialEq, Eq)]
#[non_exhaustive]
pub enum Request<'a> {
    /// Ping.
    Ping,
    /// Read `length` bytes at `address`.
    Read {
        /// Start address.
        address: u16,
        /// Bytes to read.
        length: u16,
    },
    /// Write `data` at `address`.
    Write {
        /// Start address.
        address: u16,
        /// Bytes to write (may be empty: the servo answers an error).
        data: &'a [u8],
    },
    /// Register a write.
    RegWrite {
        /// Start address.
        address: u16,
        /// Bytes to write.
        data: &'a [u8],
    },
    /// Execute the registered write.
    Action,
    /// Factory reset with this option byte (0xFF when the packet had none).
    FactoryReset {
        /// Option byte.
        option: u8,
    },
    /// Reboot.
    Reboot,
    /// Clear, with its raw parameters.
    Clear {
        /// Parameters (the multi-turn key is `01 44 58 4C 22`).
        params: &'a [u8],
    },
    /// Sync Read.
    SyncRead {
        /// Start address.
        address: u16,
        /// Bytes per servo.
        length: u16,
        /// Servos in answer order.
        ids: &'a [u8],
    },
    /// Fast Sync Read.
    FastSyncRead {
        /// Start address.
        address: u16,
        /// Bytes per servo.
        length: u16,
        /// Servos in answer order.
        ids: &'a [u8],
    },
    /// Sync Write.
    SyncWrite {
        /// Start address.
        address: u16,
        /// Bytes per servo.
        length: u16,
        /// `(id, data)` pairs.
        entries: SyncWriteEntries<'a>,
    },
    /// Bulk Read.
    BulkRead {
        /// Items.
        entries: BulkReadEntries<'a>,
    },
    /// Fast Bulk Read.
    FastBulkRead {
        /// Items.
        entries: BulkReadEntries<'a>,
    },
    /// Bulk Write.
    BulkWrite {
        /// Items.
        entries: BulkWriteEntries<'a>,
    },
    /// An INST byte this codec does not know (a servo answers Instruction Error).
    Unknown {
        /// INST byte.
        code: u8,
    },
}

/// `(id, data)` pairs of a Sync Write.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SyncWriteEntries<'a> {
    rest: &'a [u8],
    step: usize,
}

impl<'a> Iterator for SyncWriteEntries<'a> {
    type Item = (u8, &'a [u8]);
    fn next(&mut self) -> Option<Self::Item> {
        let (chunk, rest) = self.rest.split_at_checked(self.step)?;
        self.rest = rest;
        let (&id, data) = chunk.split_first()?;
        Some((id, data))
    }
}

/// Items of a Bulk Read or Fast Bulk Read.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BulkReadEntries<'a> {
    rest: &'a [u8],
}

impl Iterator for BulkReadEntries<'_> {
    type Item = super::encode::BulkReadEntry;
    fn next(&mut self) -> Option<Self::Item> {
        let [id, a0, a1, l0, l1, ref rest @ ..] = *self.rest else {
            return None;
        };
        self.rest = rest;
        Some(super::encode::BulkReadEntry {
            id,
            address: u16::from_le_bytes([a0, a1]),
            length: u16::from_le_bytes([l0, l1]),
        })
    }
}

/// Items of a Bulk Write (validated when the request was parsed).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BulkWriteEntries<'a> {
    rest: &'a [u8],
}

impl<'a> Iterator for BulkWriteEntries<'a> {
    type Item = BulkWriteEntry<'a>;
    fn next(&mut self) -> Option<Self::Item> {
        let (entry, rest) = split_bulk_write(self.rest)?;
        self.rest = rest;
        Some(entry)
    }
}

fn split_bulk_write(bytes: &[u8]) -> Option<(BulkWriteEntry<'_>, &[u8])> {
    let [id, a0, a1, l0, l1, rest @ ..] = bytes else {
        return None;
    };
    let len = usize::from(u16::from_le_bytes([*l0, *l1]));
    let (data, rest) = rest.split_at_checked(len)?;
    Some((
        BulkWriteEntry {
            id: *id,
            address: u16::from_le_bytes([*a0, *a1]),
            data,
        },
        rest,
    ))
}

fn addr_len(p: &[u8]) -> Option<(u16, u16, &[u8])> {
    let [a0, a1, l0, l1, rest @ ..] = p else {
        return None;
    };
    Some((
        u16::from_le_bytes([*a0, *a1]),
        u16::from_le_bytes([*l0, *l1]),
        rest,
    ))
}

impl<'a> InstructionPacket<'a> {
    /// Parse the parameters according to the instruction.
    ///
    /// # Errors
    /// [`DecodeError::BadParams`] when the parameters do not fit the instruction.
    pub fn request(&self) -> Result<Request<'a>, DecodeError> {
        let p = self.params;
        let bad = |expected| DecodeError::BadParams {
            instruction: self.instruction,
            len: p.len(),
            expected,
        };
        Ok(match self.instruction {
            inst::PING => Request::Ping,
            inst::ACTION => Request::Action,
            inst::REBOOT => Request::Reboot,
            inst::READ => match *p {
                [a0, a1, l0, l1] => Request::Read {
                    address: u16::from_le_bytes([a0, a1]),
                    length: u16::from_le_bytes([l0, l1]),
                },
                _ => return Err(bad("address(2) length(2)")),
            },
            inst::WRITE | inst::REG_WRITE => {
                let [a0, a1, data @ ..] = p else {
                    return Err(bad("address(2) data"));
                };
                let address = u16::from_le_bytes([*a0, *a1]);
                if self.instruction == inst::WRITE {
                    Request::Write { address, data }
                } else {
                    Request::RegWrite { address, data }
                }
            }
            inst::FACTORY_RESET => Request::FactoryReset {
                option: p.first().copied().unwrap_or(0xFF),
            },
            inst::CLEAR => Request::Clear { params: p },
            inst::SYNC_READ | inst::FAST_SYNC_READ => {
                let (address, length, ids) =
                    addr_len(p).ok_or_else(|| bad("address(2) length(2) ids"))?;
                if self.instruction == inst::SYNC_READ {
                    Request::SyncRead {
                        address,
                        length,
                        ids,
                    }
                } else {
                    Request::FastSyncRead {
                        address,
                        length,
                        ids,
                    }
                }
            }
            inst::SYNC_WRITE => {
                let (address, length, rest) =
                    addr_len(p).ok_or_else(|| bad("address(2) length(2) [id data]"))?;
                let step = 1 + usize::from(length);
                if !rest.chunks_exact(step).remainder().is_empty() {
                    return Err(bad("[id data(length)] repeated"));
                }
                Request::SyncWrite {
                    address,
                    length,
                    entries: SyncWriteEntries { rest, step },
                }
            }
            inst::BULK_READ | inst::FAST_BULK_READ => {
                if !p.chunks_exact(5).remainder().is_empty() {
                    return Err(bad("[id address(2) length(2)] repeated"));
                }
                let entries = BulkReadEntries { rest: p };
                if self.instruction == inst::BULK_READ {
                    Request::BulkRead { entries }
                } else {
                    Request::FastBulkRead { entries }
                }
            }
            inst::BULK_WRITE => {
                let mut rest = p;
                while !rest.is_empty() {
                    let Some((_, next)) = split_bulk_write(rest) else {
                        return Err(bad("[id address(2) length(2) data(length)] repeated"));
                    };
                    rest = next;
                }
                Request::BulkWrite {
                    entries: BulkWriteEntries { rest: p },
                }
            }
            code => Request::Unknown { code },
        })
    }
}

/// Where a complete, CRC-checked, unstuffed packet sits in the buffer.
struct Frame {
    id: u8,
    inst: u8,
    /// Body after the INST byte, unstuffed.
    rest: Range<usize>,
}

/// Streaming packet decoder with a fixed-size buffer.
#[derive(Debug, Clone)]
pub struct Decoder {
    buf: Box<[u8]>,
    start: usize,
    end: usize,
    /// Bytes of the packet returned last time, removed at the next call.
    consumed: usize,
    /// Bytes dropped by `push` on overflow, reported by the next poll.
    dropped: usize,
    skipped: u64,
}

impl Default for Decoder {
    fn default() -> Self {
        Decoder::new(Decoder::DEFAULT_CAPACITY)
    }
}

impl Decoder {
    /// Default capacity: room for the longest reply of the station's reads many times over.
    pub const DEFAULT_CAPACITY: usize = 1024;
    /// Smallest capacity accepted by [`Decoder::new`] (a header plus a short status).
    pub const MIN_CAPACITY: usize = 16;

    /// A decoder holding at most `capacity` bytes (at least [`Decoder::MIN_CAPACITY`]).
    /// Packets longer than the capacity are rejected with [`DecodeError::BadLength`].
    #[must_use]
    pub fn new(capacity: usize) -> Decoder {
        let capacity = capacity.max(Self::MIN_CAPACITY);
        Decoder {
            buf: vec![0; capacity].into_boxed_slice(),
            start: 0,
            end: 0,
            consumed: 0,
            dropped: 0,
            skipped: 0,
        }
    }

    /// Capacity in bytes.
    #[must_use]
    pub fn capacity(&self) -> usize {
        self.buf.len()
    }

    /// Bytes waiting to be decoded.
    #[must_use]
    pub fn buffered(&self) -> usize {
        self.end - self.start - self.consumed.min(self.end - self.start)
    }

    /// Total bytes skipped so far while looking for a header (garbage, rejected frames).
    #[must_use]
    pub fn skipped_bytes(&self) -> u64 {
        self.skipped
    }

    /// Forget every buffered byte (e.g. before a new request/response exchange).
    pub fn clear(&mut self) {
        self.start = 0;
        self.end = 0;
        self.consumed = 0;
        self.dropped = 0;
    }

    fn release_consumed(&mut self) {
        self.start = (self.start + self.consumed).min(self.end);
        self.consumed = 0;
        if self.start == self.end {
            self.start = 0;
            self.end = 0;
        }
    }

    /// Append received bytes. If they do not fit, the oldest buffered bytes are dropped and
    /// the next poll reports [`DecodeError::BufferFull`].
    pub fn push(&mut self, data: &[u8]) {
        self.release_consumed();
        let cap = self.buf.len();
        // Only the newest `cap` bytes of an oversized push can ever be kept.
        let (lost, data) = match data.len().checked_sub(cap) {
            Some(extra) => (extra, data.get(extra..).unwrap_or_default()),
            None => (0, data),
        };
        self.dropped += lost;
        if self.end + data.len() > cap {
            self.buf.copy_within(self.start..self.end, 0);
            self.end -= self.start;
            self.start = 0;
        }
        if self.end + data.len() > cap {
            let drop = self.end + data.len() - cap;
            self.buf.copy_within(drop..self.end, 0);
            self.end -= drop;
            self.dropped += drop;
        }
        if let Some(dst) = self.buf.get_mut(self.end..self.end + data.len()) {
            dst.copy_from_slice(data);
            self.end += data.len();
        }
    }

    /// Next status packet, skipping instruction packets (other masters, echoes).
    /// `None` when more bytes are needed.
    pub fn poll_packet(&mut self) -> Option<Result<StatusPacket<'_>, DecodeError>> {
        let frame = loop {
            match self.next_frame()? {
                Err(e) => return Some(Err(e)),
                // A status body always starts with the ERR byte (LEN >= 4 was checked).
                Ok(f) if f.inst == inst::STATUS && !f.rest.is_empty() => break f,
                Ok(_) => {}
            }
        };
        let body = self.buf.get(frame.rest).unwrap_or_default();
        let (&err, params) = body.split_first()?;
        Some(Ok(StatusPacket {
            id: frame.id,
            error: StatusError(err),
            params,
        }))
    }

    /// Next instruction packet, skipping status packets (other servos' replies).
    /// `None` when more bytes are needed.
    pub fn poll_instruction(&mut self) -> Option<Result<InstructionPacket<'_>, DecodeError>> {
        let frame = loop {
            match self.next_frame()? {
                Err(e) => return Some(Err(e)),
                Ok(f) if f.inst != inst::STATUS => break f,
                Ok(_) => {}
            }
        };
        let params = self.buf.get(frame.rest).unwrap_or_default();
        Some(Ok(InstructionPacket {
            id: frame.id,
            instruction: frame.inst,
            params,
        }))
    }

    fn next_frame(&mut self) -> Option<Result<Frame, DecodeError>> {
        self.release_consumed();
        if self.dropped > 0 {
            let dropped = core::mem::take(&mut self.dropped);
            return Some(Err(DecodeError::BufferFull {
                dropped,
                capacity: self.buf.len(),
            }));
        }
        let cap = self.buf.len();
        let data = self.buf.get(self.start..self.end).unwrap_or_default();
        let Some(at) = data.windows(HEADER.len()).position(|w| w == HEADER) else {
            // Keep a tail that may be the start of a header split across pushes.
            let keep = (1..HEADER.len())
                .rev()
                .find(|&k| data.len() >= k && data.ends_with(&HEADER[..k]))
                .unwrap_or(0);
            let skip = data.len() - keep;
            self.skipped += skip as u64;
            self.start += skip;
            return None;
        };
        self.skipped += at as u64;
        self.start += at;
        let data = self.buf.get(self.start..self.end).unwrap_or_default();
        let [_, _, _, _, id, l0, l1, ..] = *data else {
            return None;
        };
        let len = u16::from_le_bytes([l0, l1]);
        let max = u16::try_from(cap - PREFIX_LEN).unwrap_or(u16::MAX);
        // The INST byte is not known yet; the status minimum is checked below.
        if len < MIN_INSTRUCTION_LEN || len > max {
            self.start += 1;
            self.skipped += 1;
            return Some(Err(DecodeError::BadLength {
                id,
                len,
                min: MIN_INSTRUCTION_LEN,
                max,
            }));
        }
        let total = PREFIX_LEN + usize::from(len);
        let frame = data.get(..total)?;
        let (covered, tail) = frame.split_at(total - 2);
        let [c0, c1] = *tail else {
            return None;
        };
        let actual = u16::from_le_bytes([c0, c1]);
        let expected = crc::crc16(covered);
        let inst_byte = covered.get(PREFIX_LEN).copied().unwrap_or(0);
        if expected != actual {
            self.start += 1;
            self.skipped += 1;
            return Some(Err(DecodeError::BadCrc {
                id,
                expected,
                actual,
            }));
        }
        if inst_byte == inst::STATUS && len < MIN_STATUS_LEN {
            self.start += total;
            self.skipped += total as u64;
            return Some(Err(DecodeError::BadLength {
                id,
                len,
                min: MIN_STATUS_LEN,
                max,
            }));
        }
        let body = self.start + PREFIX_LEN..self.start + total - 2;
        self.consumed = total;
        let fast_reply = inst_byte == inst::STATUS && id == BROADCAST_ID;
        let body_len = if fast_reply {
            body.len()
        } else {
            self.buf
                .get_mut(body.clone())
                .map_or(0, stuffing::unstuff_in_place)
        };
        Some(Ok(Frame {
            id,
            inst: inst_byte,
            rest: body.start + 1..body.start + body_len,
        }))
    }
}
