//! The subcommands of `hrc-station`: one file each, holding its arguments and the call that
//! runs it; the work is in the modules they call.

pub mod background;
pub mod calibrate;
pub mod sim;
