//! Part model files as a user's CAD tool writes them: a unit cube as binary STL, ASCII STL
//! and OBJ; the files that go wrong (cut short, bad index, NaN, empty, unknown type), each
//! error naming the file and the place; any bytes read without a panic; and the fuzz seeds.

use glam::Vec3;
use hrc_core::parts::mesh::{Mesh, MeshError};
use hrc_station::parts::mesh_file::{
    load_mesh, parse_mesh, to_binary_stl, MeshFileError, MeshFormat, Place,
};
use proptest::prelude::*;
use std::path::{Path, PathBuf};

/// A fresh directory for one test.
fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hrc-mesh-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("a temp dir");
    dir
}

fn write(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, bytes).expect("a written test file");
    path
}

/// The unit cube's corners (index x + 2y + 4z) and its six faces, counter-clockwise seen
/// from outside.
const CORNERS: [[f32; 3]; 8] = [
    [0.0, 0.0, 0.0],
    [1.0, 0.0, 0.0],
    [0.0, 1.0, 0.0],
    [1.0, 1.0, 0.0],
    [0.0, 0.0, 1.0],
    [1.0, 0.0, 1.0],
    [0.0, 1.0, 1.0],
    [1.0, 1.0, 1.0],
];
const FACES: [[usize; 4]; 6] = [
    [0, 2, 3, 1],
    [4, 5, 7, 6],
    [0, 1, 5, 4],
    [2, 6, 7, 3],
    [0, 4, 6, 2],
    [1, 3, 7, 5],
];

fn cube_triangles() -> Vec<[[f32; 3]; 3]> {
    FACES
        .iter()
        .flat_map(|&[a, b, c, d]| [[a, b, c], [a, c, d]])
        .map(|t| t.map(|i| CORNERS[i]))
        .collect()
}

/// A binary STL: `header` (up to 80 bytes) padded with zeros, the count, the records.
fn binary_stl(header: &[u8], triangles: &[[[f32; 3]; 3]]) -> Vec<u8> {
    let mut b = vec![0u8; 80];
    b[..header.len()].copy_from_slice(header);
    b.extend_from_slice(&(triangles.len() as u32).to_le_bytes());
    for t in triangles {
        b.extend_from_slice(&[0; 12]);
        for v in t.iter().flatten() {
            b.extend_from_slice(&v.to_le_bytes());
        }
        b.extend_from_slice(&[0, 0]);
    }
    b
}

fn ascii_stl(triangles: &[[[f32; 3]; 3]]) -> String {
    let mut s = "solid cube\n".to_owned();
    for t in triangles {
        s += "  facet normal 0 0 0\n    outer loop\n";
        for [x, y, z] in t {
            s += &format!("      vertex {x:e} {y:e} {z:e}\n");
        }
        s += "    endloop\n  endfacet\n";
    }
    s + "endsolid cube\n"
}

/// The cube as OBJ with quads, the faces' indices written by `index` (1-based in, text out).
fn cube_obj(index: impl Fn(usize) -> String) -> String {
    let mut s = "# unit cube\nmtllib cube.mtl\no cube\n".to_owned();
    for [x, y, z] in CORNERS {
        s += &format!("v {x} {y} {z}\n");
    }
    s += "vt 0 0\nvn 0 0 1\nusemtl grey\n";
    for face in FACES {
        let refs: Vec<String> = face.iter().map(|&i| index(i + 1)).collect();
        s += &format!("f {}\n", refs.join(" "));
    }
    s
}

fn assert_unit_cube(m: &Mesh) {
    assert_eq!(m.triangles().len(), 12);
    assert_eq!(m.positions().len(), 8, "corners welded / shared");
    assert_eq!(m.bounds(), (Vec3::ZERO, Vec3::ONE));
}

#[test]
fn a_unit_cube_loads_from_every_format() {
    let dir = temp_dir("cube");
    let cube = cube_triangles();
    for (name, bytes) in [
        ("cube.stl", binary_stl(b"cube", &cube)),
        ("cube_solid_header.STL", binary_stl(b"solid cube", &cube)),
        ("cube_ascii.stl", ascii_stl(&cube).into_bytes()),
        ("cube.obj", cube_obj(|i| i.to_string()).into_bytes()),
        (
            "cube_vt_vn.obj",
            cube_obj(|i| format!("{i}/1/1")).into_bytes(),
        ),
        ("cube_vn.obj", cube_obj(|i| format!("{i}//1")).into_bytes()),
    ] {
        let path = write(&dir, name, &bytes);
        let m = load_mesh(&path).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_unit_cube(&m);
    }
}

#[test]
fn obj_quads_with_negative_indices_are_fanned() {
    let dir = temp_dir("negative");
    // Every face is written after all 8 vertices: vertex i is -(9 - i).
    let path = write(
        &dir,
        "cube.obj",
        cube_obj(|i| format!("-{}", 9 - i)).as_bytes(),
    );
    let m = load_mesh(&path).unwrap();
    assert_unit_cube(&m);
    let first: Vec<_> = (0..2).map(|i| m.corners(i).unwrap()).collect();
    let expected: Vec<_> = cube_triangles()[..2]
        .iter()
        .map(|t| t.map(Vec3::from_array))
        .collect();
    assert_eq!(first, expected);
}

#[test]
fn a_cut_binary_stl_says_so() {
    let dir = temp_dir("cut");
    let mut bytes = binary_stl(b"solid cube", &cube_triangles());
    bytes.truncate(84 + 50 * 5 + 7);
    let path = write(&dir, "cut.stl", &bytes);
    let e = load_mesh(&path).unwrap_err();
    assert!(
        matches!(
            e,
            MeshFileError::Truncated {
                declared: 12,
                bytes: 341,
                ..
            }
        ),
        "{e:?}"
    );
    let msg = e.to_string();
    assert!(msg.contains("cut.stl"), "{msg}");
    assert!(msg.contains("after 5 whole triangles"), "{msg}");
    assert!(msg.contains("export the file again"), "{msg}");
}

#[test]
fn an_obj_face_out_of_range_names_its_line() {
    let dir = temp_dir("range");
    let mut obj = cube_obj(|i| i.to_string());
    obj += "f 1 2 9\n";
    let path = write(&dir, "bad.obj", obj.as_bytes());
    let e = load_mesh(&path).unwrap_err();
    let Some(MeshFileError::Syntax {
        place: Place::Line { line, text },
        ..
    }) = Some(&e)
    else {
        panic!("{e:?}")
    };
    assert_eq!((*line, text.as_str()), (21, "f 1 2 9"));
    let msg = e.to_string();
    assert!(msg.contains("bad.obj"), "{msg}");
    assert!(msg.contains("vertex 9, but 8 vertices"), "{msg}");
}

#[test]
fn empty_files_have_no_triangles() {
    let dir = temp_dir("empty");
    let stl = load_mesh(&write(&dir, "empty.stl", b"")).unwrap_err();
    assert!(
        matches!(stl, MeshFileError::TooShort { bytes: 0, .. }),
        "{stl:?}"
    );
    let obj = load_mesh(&write(&dir, "empty.obj", b"")).unwrap_err();
    assert!(
        matches!(
            obj,
            MeshFileError::Mesh {
                source: MeshError::Empty,
                ..
            }
        ),
        "{obj:?}"
    );
    assert!(obj.to_string().contains("empty.obj"), "{obj}");
    let header_only = load_mesh(&write(&dir, "header.stl", &binary_stl(b"", &[]))).unwrap_err();
    assert!(
        matches!(
            header_only,
            MeshFileError::Mesh {
                source: MeshError::Empty,
                ..
            }
        ),
        "{header_only:?}"
    );
}

#[test]
fn an_unknown_or_missing_file_says_what_to_do() {
    let dir = temp_dir("unknown");
    let step = write(&dir, "part.step", b"ISO-10303-21;");
    let msg = load_mesh(&step).unwrap_err().to_string();
    assert!(msg.contains("part.step") && msg.contains("`step`"), "{msg}");
    assert!(msg.contains(".stl") && msg.contains(".obj"), "{msg}");
    let e = load_mesh(&dir.join("missing.stl")).unwrap_err();
    assert!(matches!(e, MeshFileError::Read { .. }), "{e:?}");
    assert!(e.to_string().contains("missing.stl"), "{e}");
}

#[test]
fn a_nan_coordinate_names_its_place() {
    let dir = temp_dir("nan");
    let mut cube = cube_triangles();
    cube[3][1][0] = f32::NAN;
    let e = load_mesh(&write(&dir, "nan.stl", &binary_stl(b"", &cube))).unwrap_err();
    assert!(
        matches!(
            e,
            MeshFileError::BadCoordinate {
                place: Place::Triangle { triangle: 4, .. },
                ..
            }
        ),
        "{e:?}"
    );
    let e = load_mesh(&write(&dir, "nan_ascii.stl", ascii_stl(&cube).as_bytes())).unwrap_err();
    assert!(e.to_string().contains("line 26 (`vertex NaN"), "{e}");
    let obj = cube_obj(|i| i.to_string()).replace("v 1 1 1", "v 1 NaN 1");
    let e = load_mesh(&write(&dir, "nan.obj", obj.as_bytes())).unwrap_err();
    let msg = e.to_string();
    assert!(msg.contains("nan.obj, line 11 (`v 1 NaN 1`)"), "{msg}");
}

#[test]
fn a_loaded_mesh_writes_and_reads_back() {
    let m = parse_mesh(cube_obj(|i| i.to_string()).as_bytes(), MeshFormat::Obj).unwrap();
    let again = parse_mesh(&to_binary_stl(&m), MeshFormat::Stl).unwrap();
    assert_unit_cube(&again);
    for i in 0..12 {
        assert_eq!(m.corners(i), again.corners(i));
    }
}

/// Every seed of the fuzz target still loads, so the fuzzer starts past the first checks.
#[test]
fn the_fuzz_seeds_load() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("fuzz/seeds/mesh_file");
    let mut seen = 0;
    for entry in std::fs::read_dir(&dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display())) {
        let path = entry.unwrap().path();
        let m = load_mesh(&path).unwrap_or_else(|e| panic!("{e}"));
        assert!(!m.triangles().is_empty());
        seen += 1;
    }
    assert!(seen >= 3, "{} holds {seen} seeds", dir.display());
}

proptest! {
    #[test]
    fn any_bytes_load_or_fail_cleanly(
        bytes in prop_oneof![
            proptest::collection::vec(any::<u8>(), 0..400),
            // Text-like bytes reach further into the OBJ and ASCII STL parsers.
            "(solid x\n|facet normal 0 0 1\n|outer loop\n|vertex -?[0-9] [0-9e.]{1,4} 1\n|\
              endloop\n|endfacet\n|v [0-9] -?[0-9] [0-9]\n|f( -?[0-9](/[0-9]?)?(/[0-9])?){1,5}\n)*"
                .prop_map(String::into_bytes),
        ]
    ) {
        for format in [MeshFormat::Stl, MeshFormat::Obj] {
            if let Ok(m) = parse_mesh(&bytes, format) {
                prop_assert!(!m.triangles().is_empty());
            }
        }
    }

    #[test]
    fn binary_stl_round_trips(
        triangles in proptest::collection::vec(
            proptest::array::uniform3(proptest::array::uniform3(-1000.0f32..1000.0)),
            0..40,
        )
    ) {
        // One triangle with area, so that the core takes any set.
        let mut all = vec![[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]];
        all.extend(triangles);
        let m = parse_mesh(&binary_stl(b"solid random", &all), MeshFormat::Stl).unwrap();
        prop_assert_eq!(m.triangles().len(), all.len());
        for (i, t) in all.iter().enumerate() {
            prop_assert_eq!(m.corners(i).unwrap(), t.map(Vec3::from_array));
        }
    }
}
