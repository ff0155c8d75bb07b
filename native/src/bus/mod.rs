//! The servo bus: the byte transport ([`serial`]: the U2D2 or any [`serial::Port`]), the
//! Protocol 2.0 [`driver`] on top of it, and the simulated servos as a port on the wall
//! clock ([`sim_port`], behind `sim-bus --pty` and the driver's fault tests).

pub mod driver;
pub mod serial;
pub mod sim_port;
