//! Assembly parts: found and posed on the table by template matching.
//!
//! * [`builtin`] — the three parts of the demonstration gear unit, made procedurally.
//! * [`camera`] — pinhole intrinsics, rigid poses, the table calibration.
//! * [`render`] — the depth-tested triangle rasteriser.
//! * [`mesh`] — triangle meshes in millimetres, checked once when built.
//! * [`linemod`] — LINEMOD (Hinterstoisser et al., PAMI 2012): quantised gradient
//!   orientations, spread, response maps, linearised memories, coarse-to-fine matching.
//! * [`photo`] — templates taught from a photo of a part and its mask, turned and scaled.
pub mod builtin;
pub mod camera;
pub mod detect;
pub mod evaluate;
pub mod linemod;
pub mod mesh;
pub mod photo;
pub mod render;
pub mod scene;
pub mod templates;

/// `a` modulo `m` in `[0, m)` (`f32::rem_euclid` is not in `core`).
pub(crate) fn rem_euclid(a: f32, m: f32) -> f32 {
    let r = libm::fmodf(a, m);
    if r < 0.0 {
        r + m
    } else {
        r
    }
}
mod verify;
