//! Assembly parts: found and posed on the table by template matching.
//!
//! * [`mesh`] — triangle meshes in millimetres, checked once when built.
//! * [`linemod`] — LINEMOD (Hinterstoisser et al., PAMI 2012): quantised gradient
//!   orientations, spread, response maps, linearised memories, coarse-to-fine matching.
pub mod linemod;
pub mod mesh;
