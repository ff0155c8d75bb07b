//! Where frames come from: the [`FrameSource`] trait the loop reads, and the V4L2 camera as
//! one ([`CameraSource`]); the simulation's synthetic camera is in [`crate::sim::source`].

use crate::camera::Camera;
use crate::station::StationError;
use hrc_core::planner::PlannerEvent;
use hrc_core::pose::Pose;
use hrc_core::time::Millis;

/// One frame handed to the loop: packed RGB8.
#[derive(Debug, Clone, Copy)]
pub struct FrameRef<'a> {
    /// `width * height * 3` bytes.
    pub data: &'a [u8],
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
}

/// Where frames come from: the V4L2 camera, or the synthetic operator.
pub trait FrameSource {
    /// The next frame. With `want == false` the loop will not look at it (no answer is being
    /// asked for): a source may skip decoding or rendering and return `None`, but a camera
    /// still drains its queue so that the next wanted frame is fresh.
    ///
    /// # Errors
    /// A source that failed for good (camera unplugged).
    fn next_frame(&mut self, now: Millis, want: bool)
        -> Result<Option<FrameRef<'_>>, StationError>;

    /// How long after one frame the loop should ask for the next, ms (0 for a camera, whose
    /// `next_frame` waits for the device).
    fn frame_interval_ms(&self) -> u64;

    /// Every planner event, for sources that react to the station (the synthetic operator
    /// watches the prompts and the display).
    fn on_event(&mut self, _now: Millis, _event: &PlannerEvent) {}

    /// What the operator meant in `cycle`, when the source knows (a simulation).
    fn intended(&self, _cycle: u32) -> Option<(Pose, Pose)> {
        None
    }

    /// Times the operator had to correct a misread in `cycle`, when the source knows.
    fn corrections(&self, _cycle: u32) -> u32 {
        0
    }
}

/// The V4L2 camera as the loop's frame source.
pub struct CameraSource {
    camera: Camera,
    /// Frames that could not be converted (skipped).
    pub bad_frames: u64,
}

impl CameraSource {
    /// Wraps an open camera.
    #[must_use]
    pub fn new(camera: Camera) -> CameraSource {
        CameraSource {
            camera,
            bad_frames: 0,
        }
    }
}

impl FrameSource for CameraSource {
    fn next_frame(
        &mut self,
        _now: Millis,
        want: bool,
    ) -> Result<Option<FrameRef<'_>>, StationError> {
        if !want {
            self.camera.skip_frame()?;
            return Ok(None);
        }
        match self.camera.next_frame() {
            Ok(f) => Ok(Some(FrameRef {
                data: f.data,
                width: f.width,
                height: f.height,
            })),
            // One corrupt frame costs that frame only.
            Err(e) if e.is_transient() => {
                self.bad_frames += 1;
                Ok(None)
            }
            Err(e) => Err(e.into()),
        }
    }

    fn frame_interval_ms(&self) -> u64 {
        // `next_frame` waits for the device.
        0
    }
}
