//! Fuzz the part model files a user hands the station: the same bytes as STL (binary or
//! ASCII, told apart by content) and as Wavefront OBJ. Any bytes give a checked mesh or a
//! typed `MeshFileError` naming the place, never a panic or an allocation the file's length
//! does not justify; a mesh read again from its own binary STL is the same surface.
#![no_main]

use hrc_station::parts::mesh_file::{parse_mesh, to_binary_stl, MeshFormat};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    for format in [MeshFormat::Stl, MeshFormat::Obj] {
        if let Ok(mesh) = parse_mesh(data, format) {
            assert!(!mesh.triangles().is_empty());
            let again = parse_mesh(&to_binary_stl(&mesh), MeshFormat::Stl)
                .expect("a mesh's own binary STL reads back");
            assert_eq!(again.triangles().len(), mesh.triangles().len());
            for i in 0..mesh.triangles().len() {
                assert_eq!(again.corners(i), mesh.corners(i));
            }
        }
    }
});
