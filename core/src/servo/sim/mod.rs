//! A pure simulated bus of XM430-W350 servos: instruction bytes in, status bytes out.
//!
//! [`SimBus::handle`] consumes whatever bytes a master sent (any split, garbage included)
//! and appends the servos' replies; [`SimBus::advance`] integrates motion to the host's
//! clock. Behaviour follows `docs/robot.md` and the dxl-peer `sim_servo.py` choices: Status
//! Return Level, no status for broadcast reads/writes, CRC Error replies to a live ID,
//! access/range/limit errors, trapezoidal or time-based profiles, Shutdown on injected
//! hardware errors (alert bit, torque off until Reboot), Reboot silence. The pty
//! simulator and the station simulation both run this model.

mod device;

pub use device::SimServo;

use super::consts::{inst, BROADCAST_ID};
use super::decode::{DecodeError, Decoder, FastReadEntry, Request};
use super::encode::{encode_fast_status, encode_status, BulkReadEntry};
use super::error::{ErrorNumber, HardwareError, StatusError};
use crate::time::Millis;
use alloc::vec;
use alloc::vec::Vec;
use serde::{Deserialize, Serialize};

/// One servo on the simulated bus.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct ServoConfig {
    /// Bus ID.
    pub id: u8,
    /// Model number (XM430-W350 = 1020).
    pub model: u16,
    /// Firmware version reported by Ping.
    pub firmware: u8,
    /// Initial Present Position, pulses.
    pub start_position: i32,
    /// Baud Rate(8) value stored in the table (3 = 1 Mbps).
    pub baud_code: u8,
    /// Operating Mode(11) at power-on (3 = position, 5 = current-based position).
    pub operating_mode: u8,
}

impl ServoConfig {
    /// An XM430-W350, firmware 48, at the centre position, 1 Mbps, position mode.
    #[must_use]
    pub fn xm430(id: u8) -> ServoConfig {
        ServoConfig {
            id,
            model: 1020,
            firmware: 48,
            start_position: 2048,
            baud_code: 3,
            operating_mode: 3,
        }
    }
}

/// A hardware error that appears on one servo at a given time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Injection {
    /// Servo ID.
    pub id: u8,
    /// Hardware Error Status bits to set.
    pub bits: HardwareError,
    /// When (host clock); `Millis(0)` = from the start.
    pub at: Millis,
}

/// Configuration of a [`SimBus`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SimConfig {
    /// Servos in bus order (broadcast pings are answered in this order).
    pub servos: Vec<ServoConfig>,
    /// Silent time after Reboot, ms.
    pub reboot_ms: u64,
    /// Scheduled hardware errors.
    pub injections: Vec<Injection>,
    /// Present Input Voltage, 0.1 V.
    pub input_voltage: u16,
    /// Present Temperature, °C.
    pub temperature: u8,
}

impl Default for SimConfig {
    /// The OpenMANIPULATOR-X: XM430-W350 IDs 11–15, 12.0 V, 36 °C, 100 ms reboot.
    fn default() -> Self {
        SimConfig::with_ids(&[11, 12, 13, 14, 15])
    }
}

impl SimConfig {
    /// XM430-W350 servos with these IDs, other settings as [`SimConfig::default`].
    #[must_use]
    pub fn with_ids(ids: &[u8]) -> SimConfig {
        SimConfig {
            servos: ids.iter().map(|&id| ServoConfig::xm430(id)).collect(),
            reboot_ms: 100,
            injections: Vec::new(),
            input_voltage: 120,
            temperature: 36,
        }
    }
}

/// Counters of what the bus saw.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct SimStats {
    /// Instruction packets executed.
    pub instructions: u64,
    /// Status packets sent.
    pub replies: u64,
    /// Packets rejected (bad CRC, bad LEN, buffer overflow).
    pub rejected: u64,
}

/// The simulated bus.
#[derive(Debug, Clone)]
pub struct SimBus {
    servos: Vec<SimServo>,
    decoder: Decoder,
    reboot_ms: u64,
    pending: Vec<Injection>,
    now: Millis,
    stats: SimStats,
}

/// A single-target reply: error number and data.
type Reply = (Option<ErrorNumber>, Vec<u8>);

impl SimBus {
    /// A bus at time 0.
    #[must_use]
    pub fn new(config: SimConfig) -> SimBus {
        SimBus::new_at(config, Millis(0))
    }

    /// A bus whose clock starts at `now`.
    #[must_use]
    pub fn new_at(config: SimConfig, now: Millis) -> SimBus {
        let servos = config
            .servos
            .iter()
            .map(|&c| SimServo::new(c, now, config.input_voltage, config.temperature))
            .collect();
        let mut bus = SimBus {
            servos,
            decoder: Decoder::new(4096),
            reboot_ms: config.reboot_ms,
            pending: config.injections,
            now,
            stats: SimStats::default(),
        };
        bus.advance(now);
        bus
    }

    /// The servos, in bus order.
    #[must_use]
    pub fn servos(&self) -> &[SimServo] {
        &self.servos
    }

    /// The servo with this ID (also while it reboots).
    #[must_use]
    pub fn servo(&self, id: u8) -> Option<&SimServo> {
        self.servos.iter().find(|s| s.id() == id)
    }

    /// Counters.
    #[must_use]
    pub fn stats(&self) -> SimStats {
        self.stats
    }

    /// The bus clock (latest time seen).
    #[must_use]
    pub fn now(&self) -> Millis {
        self.now
    }

    /// Set Hardware Error Status bits on `id` now; false if there is no such servo.
    pub fn inject(&mut self, id: u8, bits: HardwareError) -> bool {
        match self.servos.iter_mut().find(|s| s.id() == id) {
            Some(s) => {
                s.raise_hardware_error(bits);
                true
            }
            None => false,
        }
    }

    /// Integrate motion and fire due injections up to `now` (a clock that steps back is
    /// treated as not moving).
    pub fn advance(&mut self, now: Millis) {
        let now = now.max(self.now);
        self.now = now;
        let mut due = Vec::new();
        self.pending.retain(|inj| {
            let fire = inj.at <= now;
            if fire {
                due.push(*inj);
            }
            !fire
        });
        for inj in due {
            self.inject(inj.id, inj.bits);
        }
        for s in &mut self.servos {
            s.advance(now);
        }
    }

    /// Consume instruction bytes received at `now` and append the status bytes to send.
    pub fn handle(&mut self, now: Millis, rx: &[u8], tx: &mut Vec<u8>) {
        self.advance(now);
        self.decoder.push(rx);
        loop {
            // Copy the packet out so the servos can be borrowed mutably.
            let (id, code, params) = match self.decoder.poll_instruction() {
                None => break,
                Some(Ok(p)) => (p.id, p.instruction, p.params.to_vec()),
                Some(Err(DecodeError::BadCrc { id, .. })) => {
                    self.stats.rejected += 1;
                    if let Some(i) = self.alive(id) {
                        self.reply(i, Some(ErrorNumber::Crc), &[], tx);
                    }
                    continue;
                }
                Some(Err(_)) => {
                    self.stats.rejected += 1;
                    continue;
                }
            };
            self.stats.instructions += 1;
            let packet = super::decode::InstructionPacket {
                id,
                instruction: code,
                params: &params,
            };
            self.execute(id, code, packet.request(), tx);
        }
    }

    fn alive(&self, id: u8) -> Option<usize> {
        let now = self.now;
        self.servos
            .iter()
            .position(|s| s.id() == id && !s.rebooting(now))
    }

    fn reply(&mut self, index: usize, number: Option<ErrorNumber>, data: &[u8], tx: &mut Vec<u8>) {
        let Some(s) = self.servos.get(index) else {
            return;
        };
        let error = StatusError::new(number, s.alert());
        let start = tx.len();
        tx.resize(start + 2 * data.len() + 16, 0);
        match encode_status(s.id(), error, data, tx.get_mut(start..).unwrap_or_default()) {
            Ok(n) => {
                tx.truncate(start + n);
                self.stats.replies += 1;
            }
            Err(_) => tx.truncate(start),
        }
    }

    fn execute(
        &mut self,
        id: u8,
        code: u8,
        request: Result<Request<'_>, DecodeError>,
        tx: &mut Vec<u8>,
    ) {
        let broadcast = id == BROADCAST_ID;
        let request = match request {
            Ok(r) => r,
            Err(_) => {
                // Malformed parameters: a single addressed servo says so.
                if let (false, Some(i)) = (broadcast, self.alive(id)) {
                    if self.may_reply(i, code, false) {
                        self.reply(i, Some(ErrorNumber::DataLength), &[], tx);
                    }
                }
                return;
            }
        };
        match request {
            Request::SyncRead {
                address,
                length,
                ids,
            }
            | Request::FastSyncRead {
                address,
                length,
                ids,
            } => {
                if broadcast {
                    let items: Vec<_> = ids
                        .iter()
                        .map(|&id| BulkReadEntry {
                            id,
                            address,
                            length,
                        })
                        .collect();
                    self.group_read(&items, code == inst::FAST_SYNC_READ, tx);
                }
            }
            Request::BulkRead { entries } | Request::FastBulkRead { entries } => {
                if broadcast {
                    let items: Vec<_> = entries.collect();
                    self.group_read(&items, code == inst::FAST_BULK_READ, tx);
                }
            }
            Request::SyncWrite {
                address, entries, ..
            } => {
                if broadcast {
                    for (id, data) in entries {
                        if let Some(i) = self.alive(id) {
                            // Sync Write has no status: errors are silently dropped.
                            let _ = self.servos.get_mut(i).map(|s| s.write(address, data));
                        }
                    }
                }
            }
            Request::BulkWrite { entries } => {
                if broadcast {
                    for e in entries {
                        if let Some(i) = self.alive(e.id) {
                            let _ = self.servos.get_mut(i).map(|s| s.write(e.address, e.data));
                        }
                    }
                }
            }
            single => {
                let targets: Vec<usize> = if broadcast {
                    let now = self.now;
                    (0..self.servos.len())
                        .filter(|&i| self.servos.get(i).is_some_and(|s| !s.rebooting(now)))
                        .collect()
                } else {
                    self.alive(id).into_iter().collect()
                };
                for i in targets {
                    self.single(i, code, &single, broadcast, tx);
                }
            }
        }
    }

    fn may_reply(&self, index: usize, code: u8, broadcast: bool) -> bool {
        if code == inst::PING {
            return true;
        }
        if broadcast {
            return false;
        }
        let level = self.servos.get(index).map_or(0, |s| s.memory()[68]);
        if code == inst::READ {
            level >= 1
        } else {
            level >= 2
        }
    }

    fn single(
        &mut self,
        index: usize,
        code: u8,
        request: &Request<'_>,
        broadcast: bool,
        tx: &mut Vec<u8>,
    ) {
        let now = self.now;
        let mut reboot = false;
        let Some(s) = self.servos.get_mut(index) else {
            return;
        };
        let (number, data): Reply = match *request {
            Request::Ping => {
                let m = s.memory();
                (None, vec![m[0], m[1], m[6]])
            }
            Request::Read { address, length } => match s.read(address, length) {
                Ok(d) => (None, d),
                Err(e) => (Some(e), Vec::new()),
            },
            Request::Write { data, .. } | Request::RegWrite { data, .. } if data.is_empty() => {
                (Some(ErrorNumber::DataLength), Vec::new())
            }
            Request::Write { address, data } => (s.write(address, data).err(), Vec::new()),
            Request::RegWrite { address, data } => {
                s.reg_write(address, data);
                (None, Vec::new())
            }
            Request::Action => (s.action().err(), Vec::new()),
            Request::FactoryReset { option } => {
                if broadcast && option == 0xFF {
                    // Firmware >= 42 ignores a broadcast full reset.
                    return;
                }
                (s.factory_reset(option).err(), Vec::new())
            }
            Request::Reboot => {
                reboot = true;
                (None, Vec::new())
            }
            Request::Clear { params } => (s.clear(params).err(), Vec::new()),
            _ => (Some(ErrorNumber::Instruction), Vec::new()),
        };
        if self.may_reply(index, code, broadcast) {
            self.reply(index, number, &data, tx);
        }
        if reboot {
            let ms = self.reboot_ms;
            if let Some(s) = self.servos.get_mut(index) {
                // The status goes out first, then the servo restarts.
                s.reboot(now, ms);
            }
        }
    }

    fn group_read(&mut self, items: &[BulkReadEntry], fast: bool, tx: &mut Vec<u8>) {
        let mut parts: Vec<(u8, StatusError, Vec<u8>)> = Vec::new();
        for item in items {
            let Some(i) = self.alive(item.id) else {
                continue; // a missing servo just does not answer
            };
            let Some(s) = self.servos.get_mut(i) else {
                continue;
            };
            if s.memory()[68] < 1 {
                continue;
            }
            let (number, data) = match s.read(item.address, item.length) {
                Ok(d) => (None, d),
                Err(e) => (Some(e), vec![0; usize::from(item.length)]),
            };
            if fast {
                parts.push((item.id, StatusError::new(number, s.alert()), data));
            } else {
                self.reply(i, number, &data, tx);
            }
        }
        if fast && !parts.is_empty() {
            let entries: Vec<FastReadEntry<'_>> = parts
                .iter()
                .map(|(id, error, data)| FastReadEntry {
                    id: *id,
                    error: *error,
                    data,
                })
                .collect();
            let need = 8 + entries.iter().map(|e| 4 + e.data.len()).sum::<usize>();
            let start = tx.len();
            tx.resize(start + need, 0);
            match encode_fast_status(&entries, tx.get_mut(start..).unwrap_or_default()) {
                Ok(n) => {
                    tx.truncate(start + n);
                    self.stats.replies += 1;
                }
                Err(_) => tx.truncate(start),
            }
        }
    }
}

#[cfg(test)]
mod tests;
