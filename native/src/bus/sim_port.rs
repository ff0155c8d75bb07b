//! The simulated servo bus (`hrc_core::servo::sim::SimBus`) as a [`Port`] in this process,
//! for the driver's tests and for `hrc-station sim-bus --pty` (in [`crate::cli::sim_bus`]).

use crate::bus::serial::{Port, PortError, DEFAULT_BAUD};
use hrc_core::servo::sim::{SimBus, SimConfig};
use hrc_core::time::Millis;
use std::time::{Duration, Instant};

/// The simulated bus behind the [`Port`] trait: writes are handled at once, replies wait
/// in a buffer; a read with nothing buffered waits out its deadline, as a silent bus would.
pub struct SimPort {
    bus: SimBus,
    epoch: Instant,
    pending: Vec<u8>,
    margin: Duration,
}

impl SimPort {
    /// A simulated bus whose clock starts now.
    pub fn new(config: SimConfig) -> SimPort {
        SimPort {
            bus: SimBus::new(config),
            epoch: Instant::now(),
            pending: Vec::new(),
            margin: Duration::from_millis(5),
        }
    }

    /// Latency margin the driver should use (default 5 ms; nothing here is slow).
    pub fn with_margin(mut self, margin: Duration) -> SimPort {
        self.margin = margin;
        self
    }

    /// The bus clock now.
    pub fn now(&self) -> Millis {
        Millis(u64::try_from(self.epoch.elapsed().as_millis()).unwrap_or(u64::MAX))
    }

    pub fn bus(&self) -> &SimBus {
        &self.bus
    }

    pub fn bus_mut(&mut self) -> &mut SimBus {
        &mut self.bus
    }
}

impl Port for SimPort {
    fn write_all(&mut self, bytes: &[u8]) -> Result<(), PortError> {
        let now = self.now();
        self.bus.handle(now, bytes, &mut self.pending);
        Ok(())
    }

    fn read(&mut self, buf: &mut [u8], deadline: Instant) -> Result<usize, PortError> {
        if self.pending.is_empty() {
            // Replies only follow writes: nothing more can arrive before the deadline.
            std::thread::sleep(deadline.saturating_duration_since(Instant::now()));
            let now = self.now();
            self.bus.advance(now);
            return Ok(0);
        }
        let n = buf.len().min(self.pending.len());
        buf[..n].copy_from_slice(&self.pending[..n]);
        self.pending.drain(..n);
        Ok(n)
    }

    fn discard_input(&mut self) -> Result<(), PortError> {
        self.pending.clear();
        Ok(())
    }

    fn baud(&self) -> u32 {
        DEFAULT_BAUD
    }

    fn latency_margin(&self) -> Duration {
        self.margin
    }

    fn name(&self) -> String {
        "in-process simulated bus".to_owned()
    }
}
