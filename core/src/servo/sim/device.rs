//! One simulated XM430-W350: control table memory with the manual's access rules and
//! error replies, and a motion model integrated in 1 ms steps of the host clock.

use super::super::control_table::xm430::{self, TABLE_SIZE};
use super::super::control_table::{Area, Item};
use super::super::error::{ErrorNumber, HardwareError};
use super::ServoConfig;
use crate::time::Millis;
use alloc::boxed::Box;
use alloc::vec::Vec;

/// Pulses per ms for one Profile Velocity / Goal Velocity unit (0.229 rpm).
const PULSES_PER_MS_PER_VEL_UNIT: f64 = 0.229 / 60.0 * 4096.0 / 1000.0;
/// Pulses per ms² for one Profile Acceleration unit (214.577 rev/min²).
const PULSES_PER_MS2_PER_ACC_UNIT: f64 = 214.577 / 3600.0 * 4096.0 / 1_000_000.0;
/// Longest stretch of time integrated step by step; a longer gap (a host that slept) is
/// integrated as this much, which already completes any profile the table allows.
const MAX_STEPS: u64 = 120_000;

/// A writable or readable byte range of the table: a named item or an indirect slot.
#[derive(Debug, Clone, Copy)]
struct Slot {
    address: u16,
    size: u8,
    writable: bool,
    eeprom: bool,
    signed: bool,
    range: Option<(i32, i32)>,
    /// `Some(k)` for Indirect Data k of a block: (indirect address base, k).
    indirect_data: Option<(u16, u16)>,
}

impl Slot {
    fn named(item: &Item) -> Slot {
        Slot {
            address: item.address,
            size: item.size,
            writable: item.writable(),
            eeprom: item.area == Area::Eeprom,
            signed: item.signed,
            range: item.range,
            indirect_data: None,
        }
    }

    fn end(&self) -> usize {
        usize::from(self.address) + usize::from(self.size)
    }
}

/// The slot containing byte `addr`, if any item covers it.
fn slot_at(addr: u16) -> Option<Slot> {
    if let Some(item) = xm430::ITEMS.iter().find(|i| {
        addr >= i.address && usize::from(addr) < usize::from(i.address) + usize::from(i.size)
    }) {
        return Some(Slot::named(item));
    }
    for (addr_base, data_base, count) in xm430::INDIRECT_BLOCKS {
        if addr >= addr_base && addr < addr_base + 2 * count {
            let address = addr_base + (addr - addr_base) / 2 * 2;
            return Some(Slot {
                address,
                size: 2,
                writable: true,
                eeprom: false,
                signed: false,
                range: Some((64, TABLE_SIZE as i32 - 1)),
                indirect_data: None,
            });
        }
        if addr >= data_base && addr < data_base + count {
            return Some(Slot {
                address: addr,
                size: 1,
                writable: true,
                eeprom: false,
                signed: false,
                range: None,
                indirect_data: Some((addr_base, addr - data_base)),
            });
        }
    }
    None
}

fn is_indirect_data(addr: usize) -> bool {
    xm430::INDIRECT_BLOCKS
        .iter()
        .any(|&(_, data, count)| addr >= usize::from(data) && addr < usize::from(data + count))
}

/// A time-based profile (Drive Mode bit 2): the whole move takes `total` ms, accelerating
/// for `accel` ms at each end.
#[derive(Debug, Clone, PartialEq)]
struct TimeProfile {
    from: f64,
    to: f64,
    start: Millis,
    total: u64,
    accel: u64,
}

impl TimeProfile {
    /// Fraction of the move done `t` ms after the start (0..=1).
    fn fraction(&self, t: u64) -> f64 {
        if t >= self.total || self.total == 0 {
            return 1.0;
        }
        let total = self.total as f64;
        let ta = (self.accel as f64).min(total / 2.0);
        let t = t as f64;
        if ta <= 0.0 {
            return t / total;
        }
        let v = 1.0 / (total - ta);
        if t < ta {
            0.5 * v / ta * t * t
        } else if t <= total - ta {
            0.5 * v * ta + v * (t - ta)
        } else {
            let r = total - t;
            1.0 - 0.5 * v / ta * r * r
        }
    }
}

/// One simulated servo.
#[derive(Debug, Clone, PartialEq)]
pub struct SimServo {
    mem: Box<[u8; TABLE_SIZE]>,
    config: ServoConfig,
    /// Shaft position in pulses, without Homing Offset, unwrapped.
    pos: f64,
    /// Pulses per ms.
    vel: f64,
    profile: Option<TimeProfile>,
    profile_ongoing: bool,
    registered: Option<(u16, Vec<u8>)>,
    deaf_until: Millis,
    boot: Millis,
    last: Millis,
    input_voltage: u16,
    temperature: u8,
}

impl SimServo {
    pub(super) fn new(
        config: ServoConfig,
        now: Millis,
        input_voltage: u16,
        temperature: u8,
    ) -> SimServo {
        let mut s = SimServo {
            mem: Box::new([0; TABLE_SIZE]),
            pos: f64::from(config.start_position),
            config,
            vel: 0.0,
            profile: None,
            profile_ongoing: false,
            registered: None,
            deaf_until: now,
            boot: now,
            last: now,
            input_voltage,
            temperature,
        };
        s.load_defaults(false, false);
        s.set(&xm430::ID, i32::from(config.id));
        s.set(&xm430::BAUD_RATE, i32::from(config.baud_code));
        s.set(&xm430::OPERATING_MODE, i32::from(config.operating_mode));
        s.refresh(now);
        s
    }

    // ---- inspection (tests, station simulation) ----

    /// Current ID (address 7).
    #[must_use]
    pub fn id(&self) -> u8 {
        self.mem[7]
    }

    /// Value of a control table item.
    #[must_use]
    pub fn get(&self, item: &Item) -> i32 {
        let start = usize::from(item.address);
        self.mem
            .get(start..start + usize::from(item.size))
            .map_or(0, |b| item.decode(b))
    }

    /// The raw control table.
    #[must_use]
    pub fn memory(&self) -> &[u8] {
        &self.mem[..]
    }

    /// Hardware Error Status(70).
    #[must_use]
    pub fn hardware_error(&self) -> HardwareError {
        HardwareError(self.mem[70])
    }

    /// Torque Enable(64) = 1.
    #[must_use]
    pub fn torque_enabled(&self) -> bool {
        self.mem[64] == 1
    }

    /// Exact simulated shaft position in pulses (Present Position before rounding).
    #[must_use]
    pub fn position(&self) -> f64 {
        self.pos + f64::from(self.get(&xm430::HOMING_OFFSET))
    }

    /// Whether the servo is still rebooting (silent) at `now`.
    #[must_use]
    pub fn rebooting(&self, now: Millis) -> bool {
        now < self.deaf_until
    }

    // ---- memory ----

    fn set(&mut self, item: &Item, value: i32) {
        let (bytes, n) = item.encode(value);
        let start = usize::from(item.address);
        if let (Some(dst), Some(src)) = (self.mem.get_mut(start..start + n), bytes.get(..n)) {
            dst.copy_from_slice(src);
        }
    }

    fn load_defaults(&mut self, keep_id: bool, keep_baud: bool) {
        let id = self.mem[7];
        let baud = self.mem[8];
        self.mem.fill(0);
        for item in &xm430::ITEMS {
            self.set(item, item.default);
        }
        for (addr_base, data_base, count) in xm430::INDIRECT_BLOCKS {
            for k in 0..count {
                let a = usize::from(addr_base + 2 * k);
                let [lo, hi] = (data_base + k).to_le_bytes();
                if let Some(dst) = self.mem.get_mut(a..a + 2) {
                    dst.copy_from_slice(&[lo, hi]);
                }
            }
        }
        self.set(&xm430::MODEL_NUMBER, i32::from(self.config.model));
        self.set(&xm430::FIRMWARE_VERSION, i32::from(self.config.firmware));
        if keep_id {
            self.mem[7] = id;
        }
        if keep_baud {
            self.mem[8] = baud;
        }
    }

    /// Read `length` bytes at `address` (Access Error outside the table).
    pub(super) fn read(&mut self, address: u16, length: u16) -> Result<Vec<u8>, ErrorNumber> {
        let start = usize::from(address);
        let end = start + usize::from(length);
        if length == 0 || end > TABLE_SIZE {
            return Err(ErrorNumber::Access);
        }
        self.resolve_indirect_reads(start, end);
        Ok(self
            .mem
            .get(start..end)
            .map(<[u8]>::to_vec)
            .unwrap_or_default())
    }

    fn indirect_target(&self, addr_base: u16, k: u16) -> usize {
        let a = usize::from(addr_base + 2 * k);
        self.mem
            .get(a..a + 2)
            .map_or(0, |b| usize::from(u16::from_le_bytes([b[0], b[1]])))
    }

    fn resolve_indirect_reads(&mut self, start: usize, end: usize) {
        for (addr_base, data_base, count) in xm430::INDIRECT_BLOCKS {
            for k in 0..count {
                let data = usize::from(data_base + k);
                if (start..end).contains(&data) {
                    let target = self.indirect_target(addr_base, k);
                    if target < TABLE_SIZE && !is_indirect_data(target) {
                        self.mem[data] = self.mem[target];
                    }
                }
            }
        }
    }

    /// Validated, all-or-nothing write with the manual's error numbers.
    pub(super) fn write(&mut self, address: u16, data: &[u8]) -> Result<(), ErrorNumber> {
        let start = usize::from(address);
        let end = start + data.len();
        if data.is_empty() || end > TABLE_SIZE {
            return Err(ErrorNumber::Access);
        }
        let mut touched: Vec<(Slot, i32)> = Vec::new();
        let mut a = start;
        while a < end {
            // `a < TABLE_SIZE` fits u16.
            let Some(slot) = slot_at(a as u16) else {
                a += 1;
                continue;
            };
            if usize::from(slot.address) < start || slot.end() > end {
                return Err(ErrorNumber::DataLength);
            }
            if !slot.writable || (slot.eeprom && self.torque_enabled()) {
                return Err(ErrorNumber::Access);
            }
            let off = usize::from(slot.address) - start;
            let raw = data
                .get(off..off + usize::from(slot.size))
                .unwrap_or_default();
            let value = decode_slot(&slot, raw);
            if let Some((lo, hi)) = slot.range {
                if value < lo || value > hi {
                    return Err(ErrorNumber::DataRange);
                }
            }
            touched.push((slot, value));
            a = slot.end();
        }
        if touched.is_empty() {
            return Err(ErrorNumber::Access);
        }
        for (slot, value) in &touched {
            self.check_limit(slot.address, *value)?;
        }
        for (slot, value) in touched {
            let off = usize::from(slot.address) - start;
            let raw = data
                .get(off..off + usize::from(slot.size))
                .unwrap_or_default();
            self.apply(slot, raw, value);
        }
        Ok(())
    }

    fn check_limit(&self, address: u16, value: i32) -> Result<(), ErrorNumber> {
        let mode = self.get(&xm430::OPERATING_MODE);
        match address {
            116 if mode == 3 => {
                let (lo, hi) = (
                    self.get(&xm430::MIN_POSITION_LIMIT),
                    self.get(&xm430::MAX_POSITION_LIMIT),
                );
                if value < lo || value > hi {
                    return Err(ErrorNumber::DataLimit);
                }
            }
            116 if !(-1_048_575..=1_048_575).contains(&value) => {
                return Err(ErrorNumber::DataRange)
            }
            104 if value.unsigned_abs() > self.get(&xm430::VELOCITY_LIMIT).unsigned_abs() => {
                return Err(ErrorNumber::DataLimit)
            }
            102 if value.unsigned_abs() > self.get(&xm430::CURRENT_LIMIT).unsigned_abs() => {
                return Err(ErrorNumber::DataLimit)
            }
            100 if value.unsigned_abs() > self.get(&xm430::PWM_LIMIT).unsigned_abs() => {
                return Err(ErrorNumber::DataLimit)
            }
            11 if !xm430::OPERATING_MODES
                .iter()
                .any(|&m| i32::from(m) == value) =>
            {
                return Err(ErrorNumber::DataRange)
            }
            // After a shutdown only a reboot re-enables torque.
            64 if value == 1 && self.hardware_error().intersects(self.shutdown_mask()) => {
                return Err(ErrorNumber::ResultFail)
            }
            _ => {}
        }
        Ok(())
    }

    fn shutdown_mask(&self) -> HardwareError {
        HardwareError(self.mem[63])
    }

    fn apply(&mut self, slot: Slot, raw: &[u8], value: i32) {
        let was_torque = self.torque_enabled();
        let start = usize::from(slot.address);
        if let Some(dst) = self.mem.get_mut(start..start + raw.len()) {
            dst.copy_from_slice(raw);
        }
        if let Some((addr_base, k)) = slot.indirect_data {
            let target = self.indirect_target(addr_base, k);
            if (64..TABLE_SIZE).contains(&target) && !is_indirect_data(target) {
                if let (Some(dst), Some(&b)) = (self.mem.get_mut(target), raw.first()) {
                    *dst = b;
                }
            }
        }
        match slot.address {
            64 if value == 1 && !was_torque => {
                // Enabling torque re-seeds the goal so the horn does not jump to a stale goal.
                let here = libm::round(self.position()) as i32;
                self.set(&xm430::GOAL_POSITION, here);
                self.profile = None;
            }
            116 => self.start_time_profile(value),
            11 => {
                self.set(&xm430::PROFILE_VELOCITY, 0);
                self.set(&xm430::PROFILE_ACCELERATION, 0);
                self.set(&xm430::GOAL_PWM, self.get(&xm430::PWM_LIMIT));
                self.set(&xm430::GOAL_CURRENT, self.get(&xm430::CURRENT_LIMIT));
                if value == 3 {
                    self.pos = wrap_rev(self.pos);
                }
            }
            _ => {}
        }
    }

    fn start_time_profile(&mut self, goal: i32) {
        let drive = self.get(&xm430::DRIVE_MODE) as u8;
        let pv = self.get(&xm430::PROFILE_VELOCITY);
        self.profile = (drive & xm430::DRIVE_MODE_TIME_BASED != 0 && pv > 0).then(|| TimeProfile {
            from: self.pos,
            to: f64::from(goal) - f64::from(self.get(&xm430::HOMING_OFFSET)),
            start: self.last,
            total: u64::from(pv.unsigned_abs()),
            accel: u64::from(self.get(&xm430::PROFILE_ACCELERATION).unsigned_abs()),
        });
    }

    // ---- instructions with side effects ----

    pub(super) fn reg_write(&mut self, address: u16, data: &[u8]) {
        self.registered = Some((address, data.to_vec()));
        self.mem[69] = 1;
    }

    pub(super) fn action(&mut self) -> Result<(), ErrorNumber> {
        let (address, data) = self.registered.take().ok_or(ErrorNumber::Instruction)?;
        self.mem[69] = 0;
        self.write(address, &data)
    }

    pub(super) fn factory_reset(&mut self, option: u8) -> Result<(), ErrorNumber> {
        if self.torque_enabled() {
            return Err(ErrorNumber::Access);
        }
        match option {
            0xFF => self.load_defaults(false, false),
            0x01 => self.load_defaults(true, false),
            0x02 => self.load_defaults(true, true),
            _ => return Err(ErrorNumber::DataRange),
        }
        Ok(())
    }

    pub(super) fn clear(&mut self, params: &[u8]) -> Result<(), ErrorNumber> {
        if params.get(..5) != Some(&super::super::consts::CLEAR_MULTI_TURN[..]) {
            return Err(ErrorNumber::DataRange);
        }
        if self.mem[122] != 0 {
            return Err(ErrorNumber::ResultFail);
        }
        self.pos = wrap_rev(self.pos);
        self.refresh(self.last);
        Ok(())
    }

    /// Restart: RAM back to defaults, EEPROM kept, errors cleared, silent for `ms`.
    pub(super) fn reboot(&mut self, now: Millis, ms: u64) {
        let eeprom: [u8; 64] = core::array::from_fn(|i| self.mem[i]);
        self.load_defaults(true, true);
        self.mem[..64].copy_from_slice(&eeprom);
        self.vel = 0.0;
        self.registered = None;
        self.profile = None;
        self.profile_ongoing = false;
        self.boot = now;
        self.deaf_until = now.plus(ms);
        self.refresh(now);
    }

    /// Set Hardware Error Status bits; those in Shutdown(63) drop torque.
    pub(super) fn raise_hardware_error(&mut self, bits: HardwareError) {
        self.mem[70] |= bits.0;
        if self.hardware_error().intersects(self.shutdown_mask()) {
            self.mem[64] = 0;
            self.profile = None;
        }
    }

    /// The alert bit for this servo's status packets.
    pub(super) fn alert(&self) -> bool {
        self.mem[70] != 0
    }

    // ---- motion ----

    /// Integrate motion up to `now` in 1 ms steps and refresh the Present registers.
    pub(super) fn advance(&mut self, now: Millis) {
        let steps = now.since(self.last).min(MAX_STEPS);
        let from = self.last;
        for k in 1..=steps {
            self.step(from.plus(k));
        }
        if now > self.last {
            self.last = now;
        }
        self.refresh(now);
    }

    fn step(&mut self, t: Millis) {
        let mode = self.get(&xm430::OPERATING_MODE);
        self.profile_ongoing = false;
        if !self.torque_enabled() {
            self.vel = 0.0;
            return;
        }
        match mode {
            3..=5 => self.step_position(t),
            1 => {
                self.vel = f64::from(self.get(&xm430::GOAL_VELOCITY)) * PULSES_PER_MS_PER_VEL_UNIT;
                self.pos += self.vel;
            }
            _ => self.vel = 0.0,
        }
    }

    fn step_position(&mut self, t: Millis) {
        if let Some(p) = &self.profile {
            let frac = p.fraction(t.since(p.start));
            let next = p.from + (p.to - p.from) * frac;
            self.vel = next - self.pos;
            self.pos = next;
            self.profile_ongoing = frac < 1.0;
            if !self.profile_ongoing {
                self.profile = None;
                self.vel = 0.0;
            }
            return;
        }
        let goal =
            f64::from(self.get(&xm430::GOAL_POSITION)) - f64::from(self.get(&xm430::HOMING_OFFSET));
        let err = goal - self.pos;
        if libm::fabs(err) <= 0.5 && libm::fabs(self.vel) < 1e-9 {
            self.pos = goal;
            self.vel = 0.0;
            return;
        }
        // Profile Velocity 0 means "as fast as allowed": the Velocity Limit.
        let pv = match self.get(&xm430::PROFILE_VELOCITY) {
            0 => self.get(&xm430::VELOCITY_LIMIT).max(1),
            v => v,
        };
        let mut vmax = f64::from(pv) * PULSES_PER_MS_PER_VEL_UNIT;
        let pa = self.get(&xm430::PROFILE_ACCELERATION);
        let amax = f64::from(pa) * PULSES_PER_MS2_PER_ACC_UNIT;
        if pa > 0 {
            // Braking distance v²/2a must not exceed the remaining error.
            vmax = vmax.min(libm::sqrt(2.0 * amax * libm::fabs(err)));
        }
        let target = if err > 0.0 { vmax } else { -vmax };
        self.vel = if pa > 0 {
            target.clamp(self.vel - amax, self.vel + amax)
        } else {
            target
        };
        let step = self.vel;
        if libm::fabs(step) >= libm::fabs(err) && (step > 0.0) == (err > 0.0) {
            self.pos = goal;
            self.vel = 0.0;
        } else {
            self.pos += step;
            self.profile_ongoing = true;
        }
    }

    /// Recompute the registers the servo fills itself.
    fn refresh(&mut self, now: Millis) {
        let mode = self.get(&xm430::OPERATING_MODE);
        let offset = f64::from(self.get(&xm430::HOMING_OFFSET));
        if mode == 3 {
            let lo = f64::from(self.get(&xm430::MIN_POSITION_LIMIT)) - offset;
            let hi = f64::from(self.get(&xm430::MAX_POSITION_LIMIT)) - offset;
            self.pos = self.pos.clamp(lo, hi.max(lo));
        }
        self.set(
            &xm430::REALTIME_TICK,
            (now.since(self.boot) % 32_768) as i32,
        );
        let vel_units = libm::round(self.vel / PULSES_PER_MS_PER_VEL_UNIT) as i32;
        let present = libm::round(self.position()) as i32;
        self.set(&xm430::PRESENT_VELOCITY, vel_units);
        self.set(&xm430::PRESENT_POSITION, present);
        self.set(&xm430::VELOCITY_TRAJECTORY, vel_units);
        self.set(&xm430::POSITION_TRAJECTORY, present);
        let torque = self.torque_enabled();
        // A crude load model: current and PWM proportional to speed while torque is on.
        let current = match (torque, mode) {
            (false, _) => 0,
            (true, 0) => self.get(&xm430::GOAL_CURRENT),
            (true, _) => (3 * vel_units).clamp(-1193, 1193),
        };
        self.set(&xm430::PRESENT_CURRENT, current);
        self.set(
            &xm430::PRESENT_PWM,
            if torque {
                (2 * vel_units).clamp(-885, 885)
            } else {
                0
            },
        );
        self.set(&xm430::PRESENT_INPUT_VOLTAGE, i32::from(self.input_voltage));
        self.set(&xm430::PRESENT_TEMPERATURE, i32::from(self.temperature));
        let moving = self.profile_ongoing || vel_units.abs() > self.get(&xm430::MOVING_THRESHOLD);
        self.mem[122] = u8::from(moving);
        let mut status = 0u8;
        if torque && (3..=5).contains(&mode) {
            let (pv, pa) = (
                self.get(&xm430::PROFILE_VELOCITY),
                self.get(&xm430::PROFILE_ACCELERATION),
            );
            status |= match (pv != 0, pa != 0) {
                (true, true) => 0x30,
                (true, false) => 0x10,
                _ => 0,
            };
            if self.profile_ongoing {
                status |= 0x02;
            } else if (self.get(&xm430::GOAL_POSITION) - present).abs() <= 1 {
                status |= 0x01;
            }
        }
        self.mem[123] = status;
    }
}

fn decode_slot(slot: &Slot, raw: &[u8]) -> i32 {
    match *raw {
        [b] if slot.signed => i32::from(i8::from_le_bytes([b])),
        [b] => i32::from(b),
        [a, b] if slot.signed => i32::from(i16::from_le_bytes([a, b])),
        [a, b] => i32::from(u16::from_le_bytes([a, b])),
        [a, b, c, d] => i32::from_le_bytes([a, b, c, d]),
        _ => 0,
    }
}

/// Position within one revolution (0..4096), as the servo reports after leaving multi-turn.
fn wrap_rev(pos: f64) -> f64 {
    let r = libm::fmod(libm::round(pos), 4096.0);
    if r < 0.0 {
        r + 4096.0
    } else {
        r
    }
}
