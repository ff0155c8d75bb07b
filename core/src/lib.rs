//! # hrc-core — the sans-I/O core of hrc-inspect
//!
//! Everything the inspection cell *decides* lives here; everything it *touches* (camera,
//! serial bus, files, clock, terminal, browser) lives in the shells (`native/`, `wasm/`).
//!
//! ## Contract
//! * Inputs are values: a borrowed frame ([`image::ImageView`]), received bytes, the current
//!   time as [`time::Millis`] chosen by the host, events.
//! * Outputs are values: an observation, bytes to send, commands, the next timer deadline.
//! * No function here reads a file, a device, a clock or a random source; `#![no_std]` makes
//!   that unreachable by construction. Transcendental maths goes through `libm` so native and
//!   wasm32 builds give bit-identical results.
//! * Bad input never panics: it yields a typed error, or an observation that says why there
//!   is no answer.
#![no_std]
#![warn(missing_docs)]
#![cfg_attr(
    not(test),
    deny(clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]

extern crate alloc;
#[cfg(test)]
extern crate std;

pub mod arm;
pub mod assembly;
pub mod image;
pub mod nn;
pub mod parts;
pub mod planner;
pub mod pose;
pub mod protocol;
pub mod recognizer;
pub mod servo;
pub mod synth;
pub mod time;
pub mod training;
