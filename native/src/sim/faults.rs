//! The simulation's faults (e-stop, a pulled bus cable, a servo alert) and the simulated
//! servo bus as a [`Port`] on simulated time, which the faults act on.

use crate::bus::serial::{Port, PortError};
use crate::station::{Clock, SimClock};
use hrc_core::servo::sim::SimBus;
use hrc_core::servo::HardwareError;
use hrc_core::time::Millis;
use serde::{Deserialize, Serialize};
use std::cell::Cell;
use std::rc::Rc;

/// What goes wrong in a simulated fault.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum FaultKind {
    /// The e-stop is pressed.
    EStop,
    /// The bus cable is pulled: the port fails from then on.
    Disconnect,
    /// A servo reports an overload (Hardware Error Status bit 5, Alert bit).
    ServoAlert {
        /// Servo ID.
        id: u8,
    },
}

/// When a simulated fault strikes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum FaultWhen {
    /// During the material prompt: the rank is accepted, the answer is not complete.
    MaterialPrompt,
    /// During the move to the place, after the result was confirmed and logged.
    PlaceMove,
}

/// A fault the simulation injects, to show the station ends safe: `after_ms` after the
/// first `when` in a cycle numbered `from_cycle` or later.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct SimFault {
    /// What goes wrong.
    pub kind: FaultKind,
    /// Earliest cycle (1-based).
    pub from_cycle: u32,
    /// The moment it is tied to.
    pub when: FaultWhen,
    /// Delay after that moment, ms.
    pub after_ms: u64,
}

/// Switches the simulation's faults flip: shared by the frame source (which knows when) and
/// the port and loop (which act).
#[derive(Debug, Clone, Default)]
pub struct FaultSwitches {
    /// The e-stop button (read by the loop).
    pub estop: Rc<Cell<bool>>,
    /// The bus cable is out (read by [`SimTimePort`]).
    pub disconnected: Rc<Cell<bool>>,
    /// A servo to give an overload at the next bus write (read by [`SimTimePort`]).
    pub alert: Rc<Cell<Option<u8>>>,
    /// Replies to lose on the wire, one per request that gets any (read by [`SimTimePort`]).
    pub lost_replies: Rc<Cell<u32>>,
}

/// The simulated servo bus as a [`Port`] on simulated time: writes are answered at the
/// simulation's now, and a read with nothing pending returns at once (a silent bus), so the
/// real [`crate::bus::driver::Driver`] runs unchanged without waiting on the wall clock.
pub struct SimTimePort {
    bus: SimBus,
    clock: SimClock,
    pending: Vec<u8>,
    switches: FaultSwitches,
}

impl SimTimePort {
    pub fn new(bus: SimBus, clock: SimClock, switches: FaultSwitches) -> SimTimePort {
        SimTimePort {
            bus,
            clock,
            pending: Vec::new(),
            switches,
        }
    }

    fn now(&self) -> Millis {
        self.clock.now()
    }

    fn gone(&self) -> Result<(), PortError> {
        if self.switches.disconnected.get() {
            return Err(PortError::Disconnected {
                path: self.name(),
                reason: std::io::Error::from_raw_os_error(libc::EIO),
            });
        }
        Ok(())
    }

    pub fn bus(&self) -> &SimBus {
        &self.bus
    }
}

impl Port for SimTimePort {
    fn write_all(&mut self, bytes: &[u8]) -> Result<(), PortError> {
        self.gone()?;
        if let Some(id) = self.switches.alert.take() {
            self.bus.inject(id, HardwareError(0x20));
        }
        let now = self.now();
        let before = self.pending.len();
        self.bus.handle(now, bytes, &mut self.pending);
        let lose = self.switches.lost_replies.get();
        if lose > 0 && self.pending.len() > before {
            self.switches.lost_replies.set(lose - 1);
            self.pending.truncate(before);
        }
        Ok(())
    }

    fn read(&mut self, buf: &mut [u8], _deadline: std::time::Instant) -> Result<usize, PortError> {
        self.gone()?;
        if self.pending.is_empty() {
            let now = self.now();
            self.bus.advance(now);
            return Ok(0);
        }
        let n = buf.len().min(self.pending.len());
        if let (Some(dst), Some(src)) = (buf.get_mut(..n), self.pending.get(..n)) {
            dst.copy_from_slice(src);
        }
        self.pending.drain(..n);
        Ok(n)
    }

    fn discard_input(&mut self) -> Result<(), PortError> {
        self.pending.clear();
        Ok(())
    }

    fn baud(&self) -> u32 {
        1_000_000
    }

    fn latency_margin(&self) -> std::time::Duration {
        std::time::Duration::from_millis(2)
    }

    fn name(&self) -> String {
        "simulated servo bus".to_owned()
    }
}

/// `KIND:CYCLE[:place]` with KIND `estop`, `disconnect` or `alert@ID`: the fault strikes
/// 600 ms into the first material prompt of cycle CYCLE or later, or with `:place` 600 ms
/// into the first move to a place.
///
/// # Errors
/// Text that is not of that form.
pub fn parse_fault(s: &str) -> Result<SimFault, String> {
    let bad = || {
        format!("{s:?}: expected estop:CYCLE, disconnect:CYCLE or alert@ID:CYCLE, optionally followed by :place")
    };
    let parts: Vec<&str> = s.split(':').collect();
    let kind = match parts.first().copied() {
        Some("estop") => FaultKind::EStop,
        Some("disconnect") => FaultKind::Disconnect,
        Some(k) if k.starts_with("alert@") => FaultKind::ServoAlert {
            id: k.trim_start_matches("alert@").parse().map_err(|_| bad())?,
        },
        _ => return Err(bad()),
    };
    let from_cycle = parts.get(1).and_then(|c| c.parse().ok()).ok_or_else(bad)?;
    let when = match parts.get(2).copied() {
        None => FaultWhen::MaterialPrompt,
        Some("place") => FaultWhen::PlaceMove,
        Some(_) => return Err(bad()),
    };
    if parts.len() > 3 {
        return Err(bad());
    }
    Ok(SimFault {
        kind,
        from_cycle,
        when,
        after_ms: 600,
    })
}
