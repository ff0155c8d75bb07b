//! Says once, during a run, when the reference of the empty scene no longer matches the
//! scene (the light changed or the camera moved).

use hrc_core::recognizer::BackgroundUse;
use hrc_core::time::Millis;

/// Frames in a row that read as stale before [`StaleWatch`] warns, and how long they must
/// span, ms: a hand close to the lens can cover most of a frame for a moment.
pub const STALE_WARN_MS: u64 = 3000;

/// Frames in a row that must read as stale before [`StaleWatch`] warns.
pub const STALE_WARN_FRAMES: u32 = 10;

/// Watches each frame's [`BackgroundUse`] during a run and says, once, when the reference
/// has stopped matching the scene: frames read as [`BackgroundUse::Stale`] for
/// [`STALE_WARN_MS`] and [`STALE_WARN_FRAMES`] in a row. It warns again only after the
/// reference has matched for as long again (the reference retaken, the light back), so a
/// flickering light does not fill the screen.
#[derive(Debug, Clone, Default)]
pub struct StaleWatch {
    stale: Option<(Millis, u32)>,
    used: Option<Millis>,
    warned_stale: bool,
    warned_size: bool,
}

impl StaleWatch {
    /// A watch that has seen nothing.
    #[must_use]
    pub fn new() -> StaleWatch {
        StaleWatch::default()
    }

    /// One frame read at `now` with `use_`: the warning to print, if it is due.
    pub fn observe(&mut self, now: Millis, use_: BackgroundUse) -> Option<String> {
        match use_ {
            BackgroundUse::Stale => {
                self.used = None;
                let (since, n) = self.stale.get_or_insert((now, 0));
                *n += 1;
                if !self.warned_stale
                    && now.since(*since) >= STALE_WARN_MS
                    && *n >= STALE_WARN_FRAMES
                {
                    self.warned_stale = true;
                    return Some(format!(
                        "the reference of the empty scene no longer matches the scene (most of \
                         the picture has changed for {:.0} s: the light changed or the camera \
                         moved); frames are read without it. Run `hrc-station background` \
                         again",
                        now.since(*since) as f64 / 1000.0
                    ));
                }
            }
            BackgroundUse::Used => {
                self.stale = None;
                let since = *self.used.get_or_insert(now);
                if now.since(since) >= STALE_WARN_MS {
                    self.warned_stale = false;
                }
            }
            BackgroundUse::OtherSize if !self.warned_size => {
                self.warned_size = true;
                return Some(
                    "the camera's frames are no longer the size of the reference of the empty \
                     scene; frames are read without it. Run `hrc-station background` again"
                        .to_owned(),
                );
            }
            _ => {}
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hrc_core::time::Millis;

    #[test]
    fn the_stale_warning_comes_once_after_seconds_of_stale_frames() {
        let mut w = (StaleWatch::new(), 0u64);
        let mut warnings: Vec<(u64, String)> = Vec::new();
        // 20 fps for `ms`.
        fn feed(
            (w, t): &mut (StaleWatch, u64),
            ms: u64,
            use_: BackgroundUse,
            warnings: &mut Vec<(u64, String)>,
        ) {
            let end = *t + ms;
            while *t < end {
                if let Some(m) = w.observe(Millis(*t), use_) {
                    warnings.push((*t, m));
                }
                *t += 50;
            }
        }
        feed(&mut w, 5000, BackgroundUse::Used, &mut warnings);
        // A hand close to the lens for two seconds: no warning.
        feed(&mut w, 2000, BackgroundUse::Stale, &mut warnings);
        feed(&mut w, 500, BackgroundUse::Used, &mut warnings);
        assert!(warnings.is_empty());
        // The light changes for good: one warning, 3 s in.
        feed(&mut w, 60_000, BackgroundUse::Stale, &mut warnings);
        assert_eq!(warnings.len(), 1, "{warnings:?}");
        assert_eq!(warnings[0].0, 7500 + STALE_WARN_MS);
        assert!(warnings[0].1.contains("hrc-station background"));
        assert!(warnings[0].1.contains("light changed or the camera moved"));
        // Flickering back for a moment does not warn again; matching for a while does.
        feed(&mut w, 1000, BackgroundUse::Used, &mut warnings);
        feed(&mut w, 10_000, BackgroundUse::Stale, &mut warnings);
        assert_eq!(warnings.len(), 1, "{warnings:?}");
        feed(
            &mut w,
            STALE_WARN_MS + 100,
            BackgroundUse::Used,
            &mut warnings,
        );
        feed(&mut w, 10_000, BackgroundUse::Stale, &mut warnings);
        assert_eq!(warnings.len(), 2, "{warnings:?}");
        // No reference, no warnings; another size once.
        feed(&mut w, 10_000, BackgroundUse::None, &mut warnings);
        feed(&mut w, 10_000, BackgroundUse::OtherSize, &mut warnings);
        assert_eq!(warnings.len(), 3, "{warnings:?}");
        assert!(warnings[2].1.contains("size"));
    }

    // --move-arm on the simulated bus and a synthetic empty room, on simulated time.
}
