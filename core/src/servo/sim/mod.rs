//! Simulated servo bus (under construction).
