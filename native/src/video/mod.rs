//! Video files: [`y4m`], the YUV4MPEG2 writer and streaming reader of the assembly
//! demonstrations.

pub mod y4m;
