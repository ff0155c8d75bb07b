//! The servo bus: the byte transport ([`serial`]: the U2D2 or any [`serial::Port`]), the
//! Protocol 2.0 [`driver`] on top of it, five simulated servos on a pseudo-terminal
//! ([`sim_pty`]) and `bus scan` ([`scan`]).

pub mod driver;
pub mod scan;
pub mod serial;
pub mod sim_pty;
