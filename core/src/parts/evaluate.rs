//! Scoring detections against the ground truth of synthetic table scenes, by the targets'
//! rules: a visible part counts as found when reported visible within 5 mm and 5° (the
//! gear's yaw modulo its tooth period, the shaft's yaw ignored); a part absent or more than
//! half hidden must not be reported visible.

use super::detect::{angle_diff, Detection};
use super::scene::PartTruth;

/// Position tolerance of a found part, millimetres.
pub const POSITION_TOLERANCE_MM: f32 = 5.0;
/// Yaw tolerance of a found part, degrees.
pub const YAW_TOLERANCE_DEG: f32 = 5.0;

/// Counts over many frames.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct PartsScore {
    /// Visible parts in the truth.
    pub visible: u32,
    /// Of those, reported visible at all.
    pub reported: u32,
    /// Of those, within the position and yaw tolerances.
    pub found: u32,
    /// Of the reported ones, within the position tolerance (yaw not checked).
    pub placed: u32,
    /// Parts absent or more than half hidden.
    pub not_visible: u32,
    /// Of those, reported visible.
    pub false_visible: u32,
}

impl PartsScore {
    /// Adds one frame: `truth` in [`super::builtin::PartKind::ALL`] order, `found` one detection per part
    /// named in `names`.
    pub fn add(
        &mut self,
        truth: &[PartTruth],
        found: &[Detection],
        names: &[alloc::string::String],
    ) {
        for t in truth {
            let d = found.iter().find(|d| {
                names.get(d.part).map(alloc::string::String::as_str) == Some(t.part.name())
            });
            let reported = d.is_some_and(|d| d.visible);
            if !t.visible {
                self.not_visible += 1;
                self.false_visible += u32::from(reported);
                continue;
            }
            self.visible += 1;
            let Some(d) = d.filter(|d| d.visible) else {
                continue;
            };
            self.reported += 1;
            let Some((dist, yaw_error)) = errors(t, d) else {
                continue;
            };
            self.placed += u32::from(dist <= POSITION_TOLERANCE_MM);
            self.found +=
                u32::from(dist <= POSITION_TOLERANCE_MM && yaw_error <= YAW_TOLERANCE_DEG);
        }
    }

    /// Found / visible.
    #[must_use]
    pub fn found_rate(&self) -> f32 {
        self.found as f32 / self.visible.max(1) as f32
    }

    /// False visible / not visible.
    #[must_use]
    pub fn false_visible_rate(&self) -> f32 {
        self.false_visible as f32 / self.not_visible.max(1) as f32
    }
}

/// Errors of one matched part, for diagnostics: (position mm, yaw degrees).
#[must_use]
pub fn errors(t: &PartTruth, d: &Detection) -> Option<(f32, f32)> {
    let p = d.pose?;
    let yaw = match t.part.yaw_period_deg() {
        None => 0.0,
        Some(period) => {
            let e = super::rem_euclid(angle_diff(p.yaw_deg, t.yaw_deg), period);
            e.min(period - e)
        }
    };
    Some((libm::hypotf(p.x_mm - t.x_mm, p.y_mm - t.y_mm), yaw))
}
