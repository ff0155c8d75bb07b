//! The servo bus master: request/response transactions over any [`Port`], with timeouts
//! from packet sizes and baud rate, resynchronisation after garbage and typed errors.
//! Nothing the bus sends can make it panic: every byte goes through `hrc_core`'s decoder.

use crate::bus::serial::{Port, PortError};
use hrc_core::servo::consts::{BROADCAST_ID, STATUS_OVERHEAD};
use hrc_core::servo::control_table::{xm430, Item};
use hrc_core::servo::{
    encode, BulkReadEntry, BulkWriteEntry, DecodeError, Decoder, EncodeError, ErrorNumber,
    Instruction, StatusError, SyncWriteEntry,
};
use std::time::{Duration, Instant};

/// Why a transaction failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum DriverError {
    /// No (complete) reply before the deadline.
    #[error("no reply from ID {id} within {} ms", timeout.as_millis())]
    Timeout { id: u8, timeout: Duration },
    /// A reply arrived with a CRC that does not match.
    #[error(
        "corrupted reply from ID {id}: CRC computed 0x{expected:04X}, received 0x{actual:04X}"
    )]
    Crc { id: u8, expected: u16, actual: u16 },
    /// The servo refused the instruction.
    #[error("ID {id} answered {error}{}", if *alert { " (alert bit set)" } else { "" })]
    Status {
        id: u8,
        error: ErrorNumber,
        alert: bool,
    },
    /// The servo executed the instruction but flags a hardware problem (read Hardware
    /// Error Status(70); only a reboot clears it).
    #[error("ID {id} reports a hardware error (alert bit): read Hardware Error Status(70), reboot to clear")]
    Alert { id: u8 },
    /// A reply came from another servo than the one asked.
    #[error("expected a reply from ID {expected}, got one from ID {actual}")]
    WrongId { expected: u8, actual: u8 },
    /// A reply whose data length is not what was asked for.
    #[error("reply from ID {id} carries {actual} data bytes, expected {expected}")]
    BadReply {
        id: u8,
        expected: usize,
        actual: usize,
    },
    /// The port is gone.
    #[error("bus disconnected: {0}")]
    Disconnected(PortError),
    /// Another transport failure.
    #[error(transparent)]
    Port(PortError),
    /// The request itself could not be encoded (bad ID, inconsistent lengths).
    #[error("cannot encode request: {0}")]
    Encode(#[from] EncodeError),
}

impl From<PortError> for DriverError {
    fn from(e: PortError) -> Self {
        match e {
            PortError::Disconnected { .. } => DriverError::Disconnected(e),
            other => DriverError::Port(other),
        }
    }
}

/// A status packet as received, before its ERR byte is judged.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RawStatus {
    pub id: u8,
    pub error: StatusError,
    pub params: Vec<u8>,
}

impl RawStatus {
    /// The parameters, or the servo's error / alert as a [`DriverError`].
    pub fn check(self) -> Result<Vec<u8>, DriverError> {
        if let Some(error) = self.error.number() {
            return Err(DriverError::Status {
                id: self.id,
                error,
                alert: self.error.alert(),
            });
        }
        if self.error.alert() {
            return Err(DriverError::Alert { id: self.id });
        }
        Ok(self.params)
    }

    fn check_len(self, expected: usize) -> Result<Vec<u8>, DriverError> {
        let id = self.id;
        let data = self.check()?;
        if data.len() == expected {
            Ok(data)
        } else {
            Err(DriverError::BadReply {
                id,
                expected,
                actual: data.len(),
            })
        }
    }
}

/// What Ping returns.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PingInfo {
    pub model: u16,
    pub firmware: u8,
}

/// Timing of the bus.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DriverConfig {
    /// Line speed (10 bits per byte, 8N1).
    pub baud: u32,
    /// Added to the wire time of every exchange (adapter latency, scheduling).
    pub margin: Duration,
    /// Added per expected reply (Return Delay Time(9); factory 250 × 2 µs).
    pub return_delay: Duration,
}

impl DriverConfig {
    /// The port's speed and latency margin, factory Return Delay Time.
    pub fn for_port(port: &dyn Port) -> DriverConfig {
        DriverConfig {
            baud: port.baud(),
            margin: port.latency_margin(),
            return_delay: Duration::from_micros(500),
        }
    }

    /// Deadline for sending `tx` bytes and receiving `rx` bytes in `replies` packets.
    pub fn timeout(&self, tx: usize, rx: usize, replies: usize) -> Duration {
        let bits = 10 * (tx + rx) as u64;
        let wire =
            Duration::from_micros(bits.saturating_mul(1_000_000) / u64::from(self.baud.max(1)));
        wire + self.margin + self.return_delay * u32::try_from(replies).unwrap_or(u32::MAX)
    }
}

/// Which replies a request waits for.
enum Expect<'a> {
    None,
    One {
        id: u8,
        data: usize,
    },
    /// One status per ID, in order (Sync/Bulk Read), with each one's data length.
    Each(&'a [(u8, usize)]),
}

/// The bus master.
pub struct Driver<P: Port> {
    port: P,
    config: DriverConfig,
    decoder: Decoder,
    tx: Vec<u8>,
    rx: Vec<u8>,
}

impl<P: Port> Driver<P> {
    /// A driver with the port's own timing.
    pub fn new(port: P) -> Driver<P> {
        let config = DriverConfig::for_port(&port);
        Driver::with_config(port, config)
    }

    /// A driver with explicit timing.
    pub fn with_config(port: P, config: DriverConfig) -> Driver<P> {
        Driver {
            port,
            config,
            decoder: Decoder::new(4096),
            tx: vec![0; 1024],
            rx: vec![0; 1024],
        }
    }

    pub fn config(&self) -> DriverConfig {
        self.config
    }

    pub fn set_config(&mut self, config: DriverConfig) {
        self.config = config;
    }

    pub fn port(&self) -> &P {
        &self.port
    }

    pub fn port_mut(&mut self) -> &mut P {
        &mut self.port
    }

    fn send(&mut self, instruction: &Instruction<'_>) -> Result<usize, DriverError> {
        let n = match encode(instruction, &mut self.tx) {
            Err(EncodeError::BufferTooSmall { needed, .. }) => {
                self.tx.resize(needed, 0);
                encode(instruction, &mut self.tx)?
            }
            other => other?,
        };
        // A reply to an earlier, timed-out request must not be taken for this one's.
        self.port.discard_input()?;
        self.decoder.clear();
        self.port.write_all(self.tx.get(..n).unwrap_or_default())?;
        Ok(n)
    }

    /// Send `instruction` and collect the statuses `expect` says.
    fn transact(
        &mut self,
        instruction: &Instruction<'_>,
        expect: Expect<'_>,
    ) -> Result<Vec<RawStatus>, DriverError> {
        let tx = self.send(instruction)?;
        let wanted: Vec<(u8, usize)> = match expect {
            Expect::None => return Ok(Vec::new()),
            Expect::One { id, data } => vec![(id, data)],
            Expect::Each(list) => list.to_vec(),
        };
        // Stuffing can add a byte per 3; allow for it in the wire time.
        let rx: usize = wanted
            .iter()
            .map(|(_, d)| STATUS_OVERHEAD + d + d / 3)
            .sum();
        let timeout = self.config.timeout(tx, rx, wanted.len());
        let deadline = Instant::now() + timeout;
        let mut got: Vec<Option<RawStatus>> = vec![None; wanted.len()];
        let missing = |got: &[Option<RawStatus>]| got.iter().position(Option::is_none);
        while let Some(first_missing) = missing(&got) {
            let first_id = wanted.get(first_missing).map_or(0, |w| w.0);
            match self.decoder.poll_packet() {
                Some(Ok(p)) => {
                    // Servos answer in list order; one that is absent is simply skipped.
                    let Some(slot) = wanted
                        .iter()
                        .zip(&got)
                        .position(|(w, g)| w.0 == p.id && g.is_none())
                    else {
                        return Err(DriverError::WrongId {
                            expected: first_id,
                            actual: p.id,
                        });
                    };
                    if let Some(g) = got.get_mut(slot) {
                        *g = Some(RawStatus {
                            id: p.id,
                            error: p.error,
                            params: p.params.to_vec(),
                        });
                    }
                    if slot + 1 == wanted.len() && missing(&got).is_some() {
                        // The last servo has answered: the skipped ones will not.
                        return Err(DriverError::Timeout {
                            id: first_id,
                            timeout,
                        });
                    }
                }
                Some(Err(DecodeError::BadCrc {
                    id,
                    expected,
                    actual,
                })) => {
                    return Err(DriverError::Crc {
                        id,
                        expected,
                        actual,
                    });
                }
                // Garbage that looked like a header, or an overflow: keep looking.
                Some(Err(_)) => {}
                None => {
                    let n = self.port.read(&mut self.rx, deadline)?;
                    if n == 0 {
                        return Err(DriverError::Timeout {
                            id: first_id,
                            timeout,
                        });
                    }
                    self.decoder.push(self.rx.get(..n).unwrap_or_default());
                }
            }
        }
        Ok(got.into_iter().flatten().collect())
    }

    fn one(
        &mut self,
        instruction: &Instruction<'_>,
        id: u8,
        data: usize,
    ) -> Result<RawStatus, DriverError> {
        let mut v = self.transact(instruction, Expect::One { id, data })?;
        v.pop().ok_or(DriverError::Timeout {
            id,
            timeout: Duration::ZERO,
        })
    }

    /// Ping, returning the raw status (alert and error not judged).
    pub fn ping_status(&mut self, id: u8) -> Result<RawStatus, DriverError> {
        self.one(&Instruction::Ping { id }, id, 3)
    }

    /// Model number and firmware version of `id`.
    pub fn ping(&mut self, id: u8) -> Result<PingInfo, DriverError> {
        let p = self.ping_status(id)?.check_len(3)?;
        match *p {
            [m0, m1, fw] => Ok(PingInfo {
                model: u16::from_le_bytes([m0, m1]),
                firmware: fw,
            }),
            _ => Err(DriverError::BadReply {
                id,
                expected: 3,
                actual: p.len(),
            }),
        }
    }

    /// Read, returning the raw status.
    pub fn read_status(
        &mut self,
        id: u8,
        address: u16,
        length: u16,
    ) -> Result<RawStatus, DriverError> {
        self.one(
            &Instruction::Read {
                id,
                address,
                length,
            },
            id,
            usize::from(length),
        )
    }

    /// `length` bytes at `address` of servo `id`.
    pub fn read(&mut self, id: u8, address: u16, length: u16) -> Result<Vec<u8>, DriverError> {
        self.read_status(id, address, length)?
            .check_len(usize::from(length))
    }

    /// One control table item as a number.
    pub fn read_item(&mut self, id: u8, item: &Item) -> Result<i32, DriverError> {
        Ok(item.decode(&self.read(id, item.address, u16::from(item.size))?))
    }

    /// Write `data` at `address`; waits for the status unless `id` is broadcast.
    pub fn write(&mut self, id: u8, address: u16, data: &[u8]) -> Result<(), DriverError> {
        let i = Instruction::Write { id, address, data };
        if id == BROADCAST_ID {
            self.transact(&i, Expect::None)?;
            return Ok(());
        }
        self.one(&i, id, 0)?.check_len(0).map(drop)
    }

    /// Write one control table item.
    pub fn write_item(&mut self, id: u8, item: &Item, value: i32) -> Result<(), DriverError> {
        let (bytes, n) = item.encode(value);
        self.write(id, item.address, bytes.get(..n).unwrap_or_default())
    }

    /// The same item from several servos (one status each, in `ids` order).
    pub fn sync_read(
        &mut self,
        address: u16,
        length: u16,
        ids: &[u8],
    ) -> Result<Vec<Vec<u8>>, DriverError> {
        let want: Vec<(u8, usize)> = ids.iter().map(|&id| (id, usize::from(length))).collect();
        let replies = self.transact(
            &Instruction::SyncRead {
                address,
                length,
                ids,
            },
            Expect::Each(&want),
        )?;
        replies
            .into_iter()
            .map(|r| r.check_len(usize::from(length)))
            .collect()
    }

    /// The same item to several servos: `(id, data)` with equal data lengths. No reply.
    pub fn sync_write(&mut self, address: u16, entries: &[(u8, &[u8])]) -> Result<(), DriverError> {
        let length = entries.first().map_or(0, |(_, d)| d.len());
        let length = u16::try_from(length).map_err(|_| EncodeError::TooLong {
            len: length,
            max: 65_535,
        })?;
        let e: Vec<SyncWriteEntry<'_>> = entries
            .iter()
            .map(|&(id, data)| SyncWriteEntry { id, data })
            .collect();
        self.transact(
            &Instruction::SyncWrite {
                address,
                length,
                entries: &e,
            },
            Expect::None,
        )?;
        Ok(())
    }

    /// Different items from several servos (one status each, in order).
    pub fn bulk_read(&mut self, items: &[BulkReadEntry]) -> Result<Vec<Vec<u8>>, DriverError> {
        let want: Vec<(u8, usize)> = items
            .iter()
            .map(|e| (e.id, usize::from(e.length)))
            .collect();
        let replies = self.transact(
            &Instruction::BulkRead { entries: items },
            Expect::Each(&want),
        )?;
        replies
            .into_iter()
            .zip(items)
            .map(|(r, e)| r.check_len(usize::from(e.length)))
            .collect()
    }

    /// Different items to several servos. No reply.
    pub fn bulk_write(&mut self, items: &[BulkWriteEntry<'_>]) -> Result<(), DriverError> {
        self.transact(&Instruction::BulkWrite { entries: items }, Expect::None)?;
        Ok(())
    }

    /// Restart `id`. It answers first, then is silent while it boots.
    pub fn reboot(&mut self, id: u8) -> Result<(), DriverError> {
        self.one(&Instruction::Reboot { id }, id, 0)?
            .check_len(0)
            .map(drop)
    }

    /// Hardware Error Status(70) of `id`, ignoring the alert bit (which this register explains).
    pub fn hardware_error(
        &mut self,
        id: u8,
    ) -> Result<hrc_core::servo::HardwareError, DriverError> {
        let item = xm430::HARDWARE_ERROR_STATUS;
        let r = self.read_status(id, item.address, 1)?;
        if let Some(error) = r.error.number() {
            return Err(DriverError::Status {
                id,
                error,
                alert: r.error.alert(),
            });
        }
        match *r.params {
            [b] => Ok(hrc_core::servo::HardwareError(b)),
            _ => Err(DriverError::BadReply {
                id,
                expected: 1,
                actual: r.params.len(),
            }),
        }
    }

    /// Fast Sync Read: the same item from several servos in one chained reply (X430
    /// firmware >= 45). Cheaper on the wire than [`Driver::sync_read`].
    pub fn fast_sync_read(
        &mut self,
        address: u16,
        length: u16,
        ids: &[u8],
    ) -> Result<Vec<Vec<u8>>, DriverError> {
        let len = usize::from(length);
        let reply = self.one(
            &Instruction::FastSyncRead {
                address,
                length,
                ids,
            },
            BROADCAST_ID,
            ids.len() * (4 + len),
        )?;
        let packet = hrc_core::servo::StatusPacket {
            id: reply.id,
            error: reply.error,
            params: &reply.params,
        };
        // What the exchange was allowed, for the error of a servo missing from the reply.
        let timeout = self
            .config
            .timeout(10 + 4 + ids.len(), 11 + ids.len() * (4 + len), 1);
        let mut out = Vec::with_capacity(ids.len());
        let mut parts = packet.fast_read_entries(std::iter::repeat(len));
        for &id in ids {
            let part = match parts.next() {
                Some(Ok(p)) => p,
                // The reply ended early: this servo (and the rest) did not answer.
                Some(Err(_)) | None => return Err(DriverError::Timeout { id, timeout }),
            };
            if part.id != id {
                return Err(DriverError::WrongId {
                    expected: id,
                    actual: part.id,
                });
            }
            out.push(
                RawStatus {
                    id,
                    error: part.error,
                    params: part.data.to_vec(),
                }
                .check_len(len)?,
            );
        }
        Ok(out)
    }
}
