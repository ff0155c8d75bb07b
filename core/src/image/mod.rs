//! Image primitives for the recogniser: frame views, colour conversion, skin models,
//! connected components, contours, convex hulls, distance transforms and Y′CbCr decoding.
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
pub mod ycbcr;

pub use plane::Plane;
pub use view::{ImageView, PixelFormat, ViewError};
