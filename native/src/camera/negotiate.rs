//! Choosing what to ask the camera for, as pure functions tested without a camera: the
//! pixel format the config allows that the device offers, and the offered size nearest to
//! the one asked for (exact sizes first, then stepwise grids).

use crate::camera::{FormatChoice, PixelFormat};
use std::fmt;

/// Frame sizes a camera offers for one format.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SizeRange {
    /// Exactly this size.
    Discrete {
        /// Width in pixels.
        width: u32,
        /// Height in pixels.
        height: u32,
    },
    /// Any size in the range on the step grid (continuous ranges have step 1).
    Stepwise {
        /// Smallest width.
        min_width: u32,
        /// Largest width.
        max_width: u32,
        /// Width step.
        step_width: u32,
        /// Smallest height.
        min_height: u32,
        /// Largest height.
        max_height: u32,
        /// Height step.
        step_height: u32,
    },
}

impl fmt::Display for SizeRange {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            SizeRange::Discrete { width, height } => write!(f, "{width}x{height}"),
            SizeRange::Stepwise {
                min_width,
                max_width,
                min_height,
                max_height,
                ..
            } => write!(f, "{min_width}x{min_height}..{max_width}x{max_height}"),
        }
    }
}

/// One format a camera offers, as enumerated.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct OfferedFormat {
    /// The fourcc code, e.g. `b"YUYV"`.
    pub fourcc: [u8; 4],
    /// The driver's description, e.g. "YUYV 4:2:2".
    pub description: String,
    /// The frame sizes offered (empty when the driver does not enumerate sizes).
    pub sizes: Vec<SizeRange>,
}

impl fmt::Display for OfferedFormat {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} ({})",
            String::from_utf8_lossy(&self.fourcc),
            self.description
        )?;
        if !self.sizes.is_empty() {
            let sizes: Vec<String> = self.sizes.iter().map(ToString::to_string).collect();
            write!(f, " [{}]", sizes.join(", "))?;
        }
        Ok(())
    }
}

pub(crate) fn list_offered(offered: &[OfferedFormat]) -> String {
    if offered.is_empty() {
        return "nothing".to_owned();
    }
    let parts: Vec<String> = offered.iter().map(ToString::to_string).collect();
    parts.join("; ")
}

/// The nearest grid point to `want` in `min..=max` stepping by `step` from `min`.
fn nearest_on_grid(min: u32, max: u32, step: u32, want: u32) -> u32 {
    if want <= min || max <= min {
        return min;
    }
    let step = step.max(1);
    let want = want.min(max);
    let below = min + (want - min) / step * step;
    let above = below.saturating_add(step);
    if above <= max && above - want < want - below {
        above
    } else {
        below
    }
}

fn size_distance(a: (u32, u32), b: (u32, u32)) -> u64 {
    u64::from(a.0.abs_diff(b.0)) + u64::from(a.1.abs_diff(b.1))
}

/// The offered size closest to `want` (exact if offered; otherwise smallest |Δw| + |Δh|, the
/// larger one on a tie so the recogniser never gets less detail than asked for).
#[must_use]
pub fn nearest_size(ranges: &[SizeRange], want: (u32, u32)) -> Option<(u32, u32)> {
    let mut best: Option<(u32, u32)> = None;
    for r in ranges {
        let cand = match *r {
            SizeRange::Discrete { width, height } => (width, height),
            SizeRange::Stepwise {
                min_width,
                max_width,
                step_width,
                min_height,
                max_height,
                step_height,
            } => (
                nearest_on_grid(min_width, max_width, step_width, want.0),
                nearest_on_grid(min_height, max_height, step_height, want.1),
            ),
        };
        best = Some(match best {
            None => cand,
            Some(b) => {
                let (db, dc) = (size_distance(b, want), size_distance(cand, want));
                let larger =
                    u64::from(cand.0) * u64::from(cand.1) > u64::from(b.0) * u64::from(b.1);
                if dc < db || (dc == db && larger) {
                    cand
                } else {
                    b
                }
            }
        });
    }
    best
}

/// Picks the format and size to ask for among what the camera offers. A format offered with
/// no enumerated sizes is tried at the requested size (the driver will adjust it).
#[must_use]
pub fn choose_format(
    offered: &[OfferedFormat],
    choice: FormatChoice,
    want: (u32, u32),
) -> Option<(PixelFormat, u32, u32)> {
    let allowed: &[PixelFormat] = match choice {
        FormatChoice::Auto => &[PixelFormat::Yuyv, PixelFormat::Mjpeg],
        FormatChoice::Yuyv => &[PixelFormat::Yuyv],
        FormatChoice::Mjpeg => &[PixelFormat::Mjpeg],
    };
    let mut best: Option<(PixelFormat, u32, u32, u64)> = None;
    for pf in allowed {
        let Some(f) = offered.iter().find(|f| f.fourcc == pf.fourcc()) else {
            continue;
        };
        let size = if f.sizes.is_empty() {
            want
        } else {
            match nearest_size(&f.sizes, want) {
                Some(s) => s,
                None => continue,
            }
        };
        let d = size_distance(size, want);
        // Strictly better only: on a tie the earlier (YUYV) wins.
        if best.is_none_or(|b| d < b.3) {
            best = Some((*pf, size.0, size.1, d));
        }
    }
    best.map(|(pf, w, h, _)| (pf, w, h))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::{CameraError, PathBuf};

    #[test]
    fn nearest_size_prefers_exact_then_closest() {
        let offered = [
            SizeRange::Discrete {
                width: 320,
                height: 240,
            },
            SizeRange::Discrete {
                width: 640,
                height: 480,
            },
            SizeRange::Discrete {
                width: 1280,
                height: 720,
            },
        ];
        assert_eq!(nearest_size(&offered, (640, 480)), Some((640, 480)));
        assert_eq!(nearest_size(&offered, (800, 600)), Some((640, 480)));
        assert_eq!(nearest_size(&offered, (100, 100)), Some((320, 240)));
        assert_eq!(nearest_size(&[], (640, 480)), None);
        // Tie (|Δ| 160 both ways): the larger one wins.
        let tie = [
            SizeRange::Discrete {
                width: 480,
                height: 480,
            },
            SizeRange::Discrete {
                width: 800,
                height: 480,
            },
        ];
        assert_eq!(nearest_size(&tie, (640, 480)), Some((800, 480)));
    }

    #[test]
    fn nearest_size_on_stepwise_grids() {
        let grid = [SizeRange::Stepwise {
            min_width: 160,
            max_width: 1920,
            step_width: 16,
            min_height: 120,
            max_height: 1080,
            step_height: 8,
        }];
        assert_eq!(nearest_size(&grid, (640, 480)), Some((640, 480)));
        assert_eq!(nearest_size(&grid, (650, 483)), Some((656, 480)));
        assert_eq!(nearest_size(&grid, (10, 10)), Some((160, 120)));
        assert_eq!(nearest_size(&grid, (4000, 4000)), Some((1920, 1080)));
    }

    fn offered(code: &[u8; 4], sizes: &[(u32, u32)]) -> OfferedFormat {
        OfferedFormat {
            fourcc: *code,
            description: String::from_utf8_lossy(code).into_owned(),
            sizes: sizes
                .iter()
                .map(|&(width, height)| SizeRange::Discrete { width, height })
                .collect(),
        }
    }

    #[test]
    fn choose_format_follows_the_config() {
        let cam = [
            offered(b"YUYV", &[(640, 480), (320, 240)]),
            offered(b"MJPG", &[(1280, 720), (640, 480)]),
        ];
        let want = (640, 480);
        assert_eq!(
            choose_format(&cam, FormatChoice::Auto, want),
            Some((PixelFormat::Yuyv, 640, 480))
        );
        assert_eq!(
            choose_format(&cam, FormatChoice::Mjpeg, want),
            Some((PixelFormat::Mjpeg, 640, 480))
        );
        // Auto takes MJPEG when only it offers the size asked for.
        assert_eq!(
            choose_format(&cam, FormatChoice::Auto, (1280, 720)),
            Some((PixelFormat::Mjpeg, 1280, 720))
        );
        let only_h264 = [offered(b"H264", &[(640, 480)])];
        assert_eq!(choose_format(&only_h264, FormatChoice::Auto, want), None);
        let only_yuyv = [offered(b"YUYV", &[(640, 480)])];
        assert_eq!(choose_format(&only_yuyv, FormatChoice::Mjpeg, want), None);
        // A format without enumerated sizes is tried at the size asked for.
        let no_sizes = [offered(b"YUYV", &[])];
        assert_eq!(
            choose_format(&no_sizes, FormatChoice::Auto, want),
            Some((PixelFormat::Yuyv, 640, 480))
        );
    }

    #[test]
    fn no_supported_format_lists_what_is_offered() {
        let err = CameraError::NoSupportedFormat {
            path: PathBuf::from("/dev/video0"),
            card: "Test Cam".to_owned(),
            wanted: FormatChoice::Auto,
            offered: vec![offered(b"H264", &[(1920, 1080)]), offered(b"GREY", &[])],
        };
        let msg = err.to_string();
        assert!(msg.contains("H264"), "{msg}");
        assert!(msg.contains("1920x1080"), "{msg}");
        assert!(msg.contains("GREY"), "{msg}");
    }
}
