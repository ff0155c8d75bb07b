//! Image primitives for the recogniser: frame views, colour conversion, skin models,
//! connected components, contours, convex hulls and distance transforms.
//!
//! Stages are free functions in the imageproc style; the `_into` variants write into
//! caller-owned buffers so the recogniser allocates nothing per frame once warm.

pub mod components;
pub mod contour;
pub mod distance;
pub mod hull;
pub mod plane;
pub mod skin;
pub mod view;

pub use plane::Plane;
pub use view::{ImageView, PixelFormat, ViewError};
