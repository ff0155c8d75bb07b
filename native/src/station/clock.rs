//! Where time comes from: the loop never reads a clock any other way, so the simulation runs
//! on simulated time as fast as the CPU allows.

use hrc_core::time::Millis;
use std::cell::Cell;
use std::rc::Rc;
use std::time::Instant;

/// Where time comes from. The loop never reads a clock any other way, so the simulation
/// runs on simulated time as fast as the CPU allows.
pub trait Clock {
    /// The current time.
    fn now(&self) -> Millis;
    /// Wait (or, simulated, jump) until `t`; returns at once if `t` is past.
    fn sleep_until(&mut self, t: Millis);
}

/// Real time since the clock was made.
#[derive(Debug, Clone)]
pub struct WallClock {
    start: Instant,
}

impl WallClock {
    /// A clock reading 0 now.
    #[must_use]
    pub fn new() -> WallClock {
        WallClock {
            start: Instant::now(),
        }
    }
}

impl Default for WallClock {
    fn default() -> Self {
        WallClock::new()
    }
}

impl Clock for WallClock {
    fn now(&self) -> Millis {
        Millis(u64::try_from(self.start.elapsed().as_millis()).unwrap_or(u64::MAX))
    }

    fn sleep_until(&mut self, t: Millis) {
        let now = self.now();
        if t > now {
            std::thread::sleep(std::time::Duration::from_millis(t.since(now)));
        }
    }
}

/// Simulated time: `sleep_until` jumps forward, nothing waits. Clones share one time, so
/// the simulated servo bus and the loop see the same clock.
#[derive(Debug, Clone, Default)]
pub struct SimClock {
    now: Rc<Cell<Millis>>,
}

impl SimClock {
    /// A clock at `start`.
    #[must_use]
    pub fn new(start: Millis) -> SimClock {
        SimClock {
            now: Rc::new(Cell::new(start)),
        }
    }
}

impl Clock for SimClock {
    fn now(&self) -> Millis {
        self.now.get()
    }

    fn sleep_until(&mut self, t: Millis) {
        // Time never runs backwards.
        self.now.set(self.now.get().max(t));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sim_clock_jumps_and_never_goes_back() {
        let mut c = SimClock::new(Millis(100));
        c.sleep_until(Millis(250));
        assert_eq!(c.now(), Millis(250));
        c.sleep_until(Millis(200));
        assert_eq!(c.now(), Millis(250));
        // Clones share the time (the simulated bus reads the loop's clock).
        let other = c.clone();
        c.sleep_until(Millis(400));
        assert_eq!(other.now(), Millis(400));
    }
}
