//! Wavefront OBJ: `v x y z` vertices and `f` faces. A face's vertices are `i`, `i/t`, `i//n`
//! or `i/t/n`, counted from 1, or from the end of the vertices so far when negative; a
//! polygon is fanned into triangles from its first vertex. Everything else (`vt`, `vn`, `o`,
//! `g`, `s`, `usemtl`, `mtllib`, lines, points, comments) is skipped: the station draws the
//! surface, not its materials. A face may only use vertices defined above it (as the format
//! says); lines continued with `\` are not joined.

use super::{
    lines, mesh, number, plausible, too_many_triangles, words, MeshFileError, MeshFormat, Place,
    MAX_VERTICES,
};
use glam::Vec3;
use hrc_core::parts::mesh::{Mesh, MAX_TRIANGLES};
use std::path::Path;

/// Reads an OBJ.
pub(super) fn parse(path: &Path, bytes: &[u8]) -> Result<Mesh, MeshFileError> {
    let mut positions: Vec<Vec3> = Vec::new();
    let mut triangles: Vec<[u32; 3]> = Vec::new();
    let mut face: Vec<u32> = Vec::new();
    for (line, text) in lines(bytes) {
        let content = text.split(|&b| b == b'#').next().unwrap_or_default();
        let mut w = words(content);
        let syntax = |problem: String| MeshFileError::Syntax {
            path: path.to_owned(),
            format: MeshFormat::Obj,
            place: Place::line(line, text),
            problem,
        };
        match w.next() {
            Some(b"v") => {
                let mut xyz = [0.0; 3];
                for c in &mut xyz {
                    let word = w
                        .next()
                        .ok_or_else(|| syntax("a vertex needs three coordinates".into()))?;
                    *c = number(word).ok_or_else(|| {
                        syntax(format!(
                            "`{}` is not a number",
                            String::from_utf8_lossy(word)
                                .chars()
                                .take(30)
                                .collect::<String>()
                        ))
                    })?;
                }
                // A fourth number (w) or a colour after the coordinates is ignored.
                let p = Vec3::from_array(xyz);
                if !plausible(p) {
                    return Err(MeshFileError::BadCoordinate {
                        path: path.to_owned(),
                        place: Place::line(line, text),
                        value: xyz,
                    });
                }
                if positions.len() >= MAX_VERTICES {
                    return Err(MeshFileError::TooMany {
                        path: path.to_owned(),
                        place: Place::line(line, text),
                        what: "vertices",
                        max: MAX_VERTICES,
                    });
                }
                positions.push(p);
            }
            Some(b"f") => {
                face.clear();
                for word in w {
                    face.push(vertex_index(word, positions.len()).map_err(&syntax)?);
                }
                if face.len() < 3 {
                    return Err(syntax(format!(
                        "a face needs at least 3 vertices, this one has {}",
                        face.len()
                    )));
                }
                for k in 1..face.len() - 1 {
                    if triangles.len() >= MAX_TRIANGLES {
                        return Err(too_many_triangles(path, Place::line(line, text)));
                    }
                    triangles.push([face[0], face[k], face[k + 1]]);
                }
            }
            _ => {}
        }
    }
    mesh(path, positions, triangles)
}

/// The 0-based vertex a face's `i[/t[/n]]` names, given the vertices defined so far.
fn vertex_index(word: &[u8], defined: usize) -> Result<u32, String> {
    let index = word.split(|&b| b == b'/').next().unwrap_or_default();
    let shown = String::from_utf8_lossy(word)
        .chars()
        .take(30)
        .collect::<String>();
    let i: i64 = std::str::from_utf8(index)
        .ok()
        .and_then(|s| s.parse().ok())
        .ok_or_else(|| format!("`{shown}` is not a vertex number"))?;
    let resolved = match i {
        0 => return Err("vertex numbers count from 1; 0 names no vertex".to_owned()),
        i if i > 0 => i - 1,
        i => defined as i64 + i,
    };
    if resolved < 0 || resolved >= defined as i64 {
        return Err(format!(
            "the face uses vertex {i}, but {defined} vertices are defined above this line"
        ));
    }
    // `defined` ≤ MAX_VERTICES, so the index fits.
    Ok(resolved as u32)
}

#[cfg(test)]
mod tests {
    use super::*;

    const SQUARE: &[u8] = b"# a square\nmtllib a.mtl\no sq\nv 0 0 0\nv 1 0 0\nv 1 1 0\n\
                            v 0 1 0 1.0\nvt 0 0\nvn 0 0 1\nusemtl red\ns off\n";

    #[test]
    fn quads_are_fanned_and_every_index_form_is_read() {
        for face in [
            "f 1 2 3 4",
            "f 1/1 2/1 3/1 4/1",
            "f 1//1 2//1 3//1 4//1",
            "f 1/1/1 2/1/1 3/1/1 4/1/1",
            "f -4 -3 -2 -1",
            "f -4/1/1 2 -2//1 4 # trailing comment",
        ] {
            let mut obj = SQUARE.to_vec();
            obj.extend_from_slice(face.as_bytes());
            let m = parse(Path::new("sq.obj"), &obj).unwrap_or_else(|e| panic!("{face}: {e}"));
            assert_eq!(m.triangles(), &[[0, 1, 2], [0, 2, 3]], "{face}");
        }
    }

    #[test]
    fn a_relative_index_counts_from_the_vertices_so_far() {
        let obj = b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf -3 -2 -1\nv 0 0 1\nf -4 -3 -1\r\n";
        let m = parse(Path::new("t.obj"), obj).unwrap();
        assert_eq!(m.triangles(), &[[0, 1, 2], [0, 1, 3]]);
    }

    #[test]
    fn bad_faces_name_the_line() {
        for (face, problem) in [
            ("f 1 2 5", "uses vertex 5, but 4 vertices"),
            ("f 1 2 -5", "uses vertex -5"),
            ("f 0 1 2", "count from 1"),
            ("f 1 2", "at least 3"),
            ("f 1 two 3", "`two` is not a vertex number"),
        ] {
            let mut obj = SQUARE.to_vec();
            obj.extend_from_slice(face.as_bytes());
            let msg = parse(Path::new("sq.obj"), &obj).unwrap_err().to_string();
            assert!(msg.contains(&format!("line 12 (`{face}`)")), "{msg}");
            assert!(msg.contains(problem), "{msg}");
            assert!(msg.contains("sq.obj"), "{msg}");
        }
    }

    #[test]
    fn bad_vertices_name_the_line() {
        let msg = parse(Path::new("a.obj"), b"v 1 2\n")
            .unwrap_err()
            .to_string();
        assert!(
            msg.contains("line 1") && msg.contains("three coordinates"),
            "{msg}"
        );
        let e = parse(Path::new("a.obj"), b"\n\nv 1 nan 2\n").unwrap_err();
        assert!(
            matches!(
                e,
                MeshFileError::BadCoordinate {
                    place: Place::Line { line: 3, .. },
                    ..
                }
            ),
            "{e:?}"
        );
        assert!(e.to_string().contains("check the export units"), "{e}");
    }
}
