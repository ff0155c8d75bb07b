//! Time as the host sees it: the core never reads a clock.

use serde::{Deserialize, Serialize};

/// Milliseconds since an epoch the host chooses (process start, Unix epoch, `performance.now()`).
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Default, Serialize, Deserialize,
)]
pub struct Millis(pub u64);

impl Millis {
    /// `self + ms`, saturating at the far future instead of wrapping.
    #[must_use]
    pub fn plus(self, ms: u64) -> Millis {
        Millis(self.0.saturating_add(ms))
    }

    /// Milliseconds from `earlier` to `self`, 0 if `earlier` is later (a host clock that
    /// stepped back must not produce a huge elapsed time).
    #[must_use]
    pub fn since(self, earlier: Millis) -> u64 {
        self.0.saturating_sub(earlier.0)
    }
}
