//! The planner's timers: a fixed table indexed by [`Timer`] (quinn style), so the next deadline
//! is a scan of five slots and nothing is allocated.

use crate::time::Millis;
use serde::{Deserialize, Serialize};

/// What a deadline is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[non_exhaustive]
pub enum Timer {
    /// A move must have arrived by now (its duration plus a margin).
    Motion,
    /// The gripper has had time to close or open.
    Gripper,
    /// The shell must have confirmed the result is on disk by now.
    Log,
    /// The two-pose protocol's phase timeout.
    Protocol,
    /// Servo status watchdog: a status must arrive by now while a cycle runs.
    Status,
}

impl Timer {
    /// Every timer, in table order (also the order they fire when due together).
    pub const ALL: [Timer; 5] = [
        Timer::Status,
        Timer::Motion,
        Timer::Log,
        Timer::Gripper,
        Timer::Protocol,
    ];

    fn slot(self) -> usize {
        match self {
            Timer::Status => 0,
            Timer::Motion => 1,
            Timer::Log => 2,
            Timer::Gripper => 3,
            Timer::Protocol => 4,
        }
    }
}

/// One optional deadline per [`Timer`].
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct TimerTable([Option<Millis>; 5]);

impl TimerTable {
    /// Arm `timer` for `at` (replacing any earlier deadline).
    pub fn set(&mut self, timer: Timer, at: Millis) {
        self.0[timer.slot()] = Some(at);
    }

    /// Arm or disarm `timer`.
    pub fn set_opt(&mut self, timer: Timer, at: Option<Millis>) {
        self.0[timer.slot()] = at;
    }

    /// Disarm `timer`.
    pub fn clear(&mut self, timer: Timer) {
        self.0[timer.slot()] = None;
    }

    /// Disarm every timer.
    pub fn clear_all(&mut self) {
        self.0 = [None; 5];
    }

    /// The deadline of `timer`, if armed.
    #[must_use]
    pub fn get(&self, timer: Timer) -> Option<Millis> {
        self.0[timer.slot()]
    }

    /// Whether `timer` is armed and due at `now`.
    #[must_use]
    pub fn is_due(&self, timer: Timer, now: Millis) -> bool {
        self.get(timer).is_some_and(|at| at <= now)
    }

    /// The earliest armed deadline.
    #[must_use]
    pub fn next(&self) -> Option<Millis> {
        self.0.iter().flatten().min().copied()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn earliest_and_due() {
        let mut t = TimerTable::default();
        assert_eq!(t.next(), None);
        t.set(Timer::Log, Millis(50));
        t.set(Timer::Motion, Millis(20));
        assert_eq!(t.next(), Some(Millis(20)));
        assert!(t.is_due(Timer::Motion, Millis(20)));
        assert!(!t.is_due(Timer::Log, Millis(20)));
        t.clear(Timer::Motion);
        assert_eq!(t.next(), Some(Millis(50)));
        t.clear_all();
        assert_eq!(t.next(), None);
        // Every timer has its own slot.
        for (i, a) in Timer::ALL.iter().enumerate() {
            t.set(*a, Millis(i as u64));
        }
        for (i, a) in Timer::ALL.iter().enumerate() {
            assert_eq!(t.get(*a), Some(Millis(i as u64)));
        }
    }
}
