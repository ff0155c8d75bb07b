//! The shell's side of part models: reading the user's CAD exports ([`mesh_file`]) into the
//! core's checked [`hrc_core::parts::mesh::Mesh`]; teaching templates from a photo
//! ([`photo`]).

pub mod detect;
pub mod library;
pub mod mesh_file;
pub mod photo;
