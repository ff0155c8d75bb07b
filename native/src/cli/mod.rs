//! The subcommands of `hrc-station`: one file each, holding its arguments and the call that
//! runs it; the work is in the modules they call.

pub mod assembly;
pub mod assembly_fit;
pub mod assembly_live;
pub mod assembly_tracks;
pub mod assembly_understand;
pub mod background;
pub mod bus;
pub mod calibrate;
pub mod classify;
pub mod nn_bench;
pub mod parts;
pub mod run;
pub mod samples;
pub mod serve;
pub mod sim;
pub mod sim_bus;
pub mod video;
