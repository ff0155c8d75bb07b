//! STL, binary and ASCII. A file is binary when its length is exactly what its header's
//! triangle count says, whatever its 80-byte header begins with (many binary exporters write
//! `solid` there); otherwise it is ASCII when it begins with `solid` and its first bytes are
//! text, and binary (so cut short, or with bytes after its last triangle) when not. (An
//! ASCII file cannot pass for binary: text in bytes 80..84 declares at least 0x0909_0909
//! triangles, gigabytes.)

use super::{
    lines, mesh, number, plausible, too_many_triangles, words, MeshFileError, MeshFormat, Place,
};
use glam::Vec3;
use hrc_core::parts::mesh::{Mesh, MAX_TRIANGLES};
use std::collections::HashMap;
use std::path::Path;

/// Header plus count.
const HEADER: usize = 84;
/// One triangle record: normal, three corners, attribute.
const RECORD: usize = 50;

/// Reads an STL, binary or ASCII.
pub(super) fn parse(path: &Path, bytes: &[u8]) -> Result<Mesh, MeshFileError> {
    if is_ascii(bytes) {
        ascii(path, bytes)
    } else {
        binary(path, bytes)
    }
}

/// The triangle count in a binary header, if the file is long enough to have one.
fn declared(bytes: &[u8]) -> Option<u32> {
    let count = bytes.get(80..HEADER)?;
    Some(u32::from_le_bytes([count[0], count[1], count[2], count[3]]))
}

/// Bytes a binary STL of `count` triangles takes.
fn binary_len(count: u32) -> u64 {
    HEADER as u64 + RECORD as u64 * u64::from(count)
}

fn is_ascii(bytes: &[u8]) -> bool {
    if declared(bytes).is_some_and(|n| binary_len(n) == bytes.len() as u64) {
        return false;
    }
    let head = &bytes[..bytes.len().min(512)];
    let start = head.trim_ascii_start();
    start.len() >= 5
        && start[..5].eq_ignore_ascii_case(b"solid")
        && head
            .iter()
            .all(|&b| b >= 0x20 || matches!(b, b'\t' | b'\n' | b'\r' | 0x0c))
}

fn binary(path: &Path, bytes: &[u8]) -> Result<Mesh, MeshFileError> {
    let Some(count) = declared(bytes) else {
        return Err(MeshFileError::TooShort {
            path: path.to_owned(),
            bytes: bytes.len(),
        });
    };
    let expected = binary_len(count);
    if (bytes.len() as u64) < expected {
        return Err(MeshFileError::Truncated {
            path: path.to_owned(),
            declared: count,
            expected,
            bytes: bytes.len() as u64,
        });
    }
    if count as usize > MAX_TRIANGLES {
        return Err(too_many_triangles(path, Place::Header));
    }
    let mut welder = Welder::with_capacity(count as usize);
    // Bytes after the last record (some exporters pad) are ignored.
    let records = bytes[HEADER..].chunks_exact(RECORD).take(count as usize);
    for (i, record) in records.enumerate() {
        let at = |k: usize| {
            let f = |j: usize| {
                let o = 12 + 12 * k + 4 * j;
                f32::from_le_bytes([record[o], record[o + 1], record[o + 2], record[o + 3]])
            };
            Vec3::new(f(0), f(1), f(2))
        };
        let corners = [at(0), at(1), at(2)];
        let place = || Place::Triangle {
            triangle: i + 1,
            offset: (HEADER + RECORD * i) as u64,
        };
        if let Some(bad) = corners.iter().find(|&&p| !plausible(p)) {
            return Err(MeshFileError::BadCoordinate {
                path: path.to_owned(),
                place: place(),
                value: bad.to_array(),
            });
        }
        welder
            .triangle(corners)
            .map_err(|()| too_many_triangles(path, place()))?;
    }
    welder.finish(path)
}

/// Collects triangles, welding corners that are bit-for-bit equal (+0 and −0 as one).
#[derive(Default)]
struct Welder {
    positions: Vec<Vec3>,
    index: HashMap<[u32; 3], u32>,
    triangles: Vec<[u32; 3]>,
}

impl Welder {
    /// With room for `triangles` (a count already checked against the file's length).
    fn with_capacity(triangles: usize) -> Welder {
        Welder {
            positions: Vec::with_capacity(triangles / 2 + 3),
            index: HashMap::with_capacity(triangles / 2 + 3),
            triangles: Vec::with_capacity(triangles),
        }
    }

    fn vertex(&mut self, p: Vec3) -> u32 {
        // Adding +0 turns −0 into +0 and changes nothing else.
        let p = p + Vec3::ZERO;
        let next = self.positions.len() as u32;
        let i = *self
            .index
            .entry(p.to_array().map(f32::to_bits))
            .or_insert(next);
        if i == next {
            self.positions.push(p);
        }
        i
    }

    /// Adds a triangle; `Err` at [`MAX_TRIANGLES`].
    fn triangle(&mut self, corners: [Vec3; 3]) -> Result<(), ()> {
        if self.triangles.len() >= MAX_TRIANGLES {
            return Err(());
        }
        let t = corners.map(|p| self.vertex(p));
        self.triangles.push(t);
        Ok(())
    }

    fn finish(self, path: &Path) -> Result<Mesh, MeshFileError> {
        mesh(path, self.positions, self.triangles)
    }
}

/// A word of the text with the line it is on.
#[derive(Clone, Copy)]
struct Word<'a> {
    text: &'a [u8],
    line: usize,
    line_text: &'a [u8],
}

impl Word<'_> {
    fn place(&self) -> Place {
        Place::line(self.line, self.line_text)
    }

    fn is(&self, keyword: &str) -> bool {
        self.text.eq_ignore_ascii_case(keyword.as_bytes())
    }
}

/// Reads an ASCII STL: `solid name`, then `facet normal nx ny nz`, `outer loop`, three
/// `vertex x y z`, `endloop`, `endfacet` per triangle, then `endsolid name`; several solids
/// are read as one mesh. Keywords in any case, words split at any white space (one-line files
/// too). A facet of more than three vertices is fanned into triangles.
fn ascii(path: &Path, bytes: &[u8]) -> Result<Mesh, MeshFileError> {
    let mut stream = lines(bytes)
        .flat_map(|(line, line_text)| {
            words(line_text).map(move |text| Word {
                text,
                line,
                line_text,
            })
        })
        .peekable();
    // Where a file that ends too soon ends: its last line with words on it.
    let end = || {
        let (line, line_text) = lines(bytes)
            .filter(|(_, l)| words(l).next().is_some())
            .last()
            .unwrap_or((0, b""));
        Word {
            text: b"",
            line,
            line_text,
        }
    };
    let syntax = |at: &Word<'_>, problem: String| MeshFileError::Syntax {
        path: path.to_owned(),
        format: MeshFormat::Stl,
        place: at.place(),
        problem,
    };
    let shown = |w: &Word<'_>| {
        String::from_utf8_lossy(w.text)
            .chars()
            .take(30)
            .collect::<String>()
    };
    let mut welder = Welder::default();
    let mut corners: Vec<Vec3> = Vec::new();
    // The solid's name runs to the end of its line (one-line files: to the first `facet`).
    macro_rules! skip_name {
        ($w:expr) => {
            while let Some(n) = stream.peek() {
                if n.line != $w.line || n.is("facet") || n.is("endsolid") || n.is("solid") {
                    break;
                }
                stream.next();
            }
        };
    }
    macro_rules! expect {
        ($keyword:literal) => {{
            match stream.next() {
                Some(w) if w.is($keyword) => {}
                Some(w) => {
                    return Err(syntax(
                        &w,
                        format!("expected `{}`, found `{}`", $keyword, shown(&w)),
                    ))
                }
                None => {
                    return Err(syntax(
                        &end(),
                        format!("the file ends where `{}` should follow", $keyword),
                    ))
                }
            }
        }};
    }
    match stream.next() {
        Some(w) if w.is("solid") => skip_name!(w),
        Some(w) => return Err(syntax(&w, "an ASCII STL begins with `solid`".to_owned())),
        None => unreachable!("is_ascii saw `solid`"),
    }
    while let Some(w) = stream.next() {
        if w.is("endsolid") || w.is("solid") {
            skip_name!(w);
            continue;
        }
        if !w.is("facet") {
            return Err(syntax(
                &w,
                format!("expected `facet` or `endsolid`, found `{}`", shown(&w)),
            ));
        }
        let facet = w;
        expect!("normal");
        // The normal is not used (exporters write zeros or NaN there); only skipped.
        for _ in 0..3 {
            match stream.next() {
                Some(n) if n.line == facet.line => {}
                _ => return Err(syntax(&facet, "`facet normal` needs three numbers".into())),
            }
        }
        expect!("outer");
        expect!("loop");
        corners.clear();
        loop {
            match stream.next() {
                Some(v) if v.is("vertex") => {
                    let mut xyz = [0.0; 3];
                    for c in &mut xyz {
                        match stream.next() {
                            Some(n) if n.line == v.line => {
                                *c = number(n.text).ok_or_else(|| {
                                    syntax(&n, format!("`{}` is not a number", shown(&n)))
                                })?;
                            }
                            _ => return Err(syntax(&v, "`vertex` needs three numbers".into())),
                        }
                    }
                    let p = Vec3::from_array(xyz);
                    if !plausible(p) {
                        return Err(MeshFileError::BadCoordinate {
                            path: path.to_owned(),
                            place: v.place(),
                            value: xyz,
                        });
                    }
                    corners.push(p);
                }
                Some(e) if e.is("endloop") => break,
                Some(other) => {
                    return Err(syntax(
                        &other,
                        format!("expected `vertex` or `endloop`, found `{}`", shown(&other)),
                    ))
                }
                None => return Err(syntax(&end(), "the file ends inside a facet".into())),
            }
        }
        if corners.len() < 3 {
            return Err(syntax(
                &facet,
                format!(
                    "this facet has {} vertices, a triangle needs 3",
                    corners.len()
                ),
            ));
        }
        for k in 1..corners.len() - 1 {
            welder
                .triangle([corners[0], corners[k], corners[k + 1]])
                .map_err(|()| too_many_triangles(path, facet.place()))?;
        }
        expect!("endfacet");
    }
    welder.finish(path)
}

#[cfg(test)]
mod tests {
    use super::*;
    use hrc_core::parts::mesh::MeshError;

    fn record(corners: [[f32; 3]; 3]) -> Vec<u8> {
        let mut r = vec![0u8; 12];
        for c in corners.iter().flatten() {
            r.extend_from_slice(&c.to_le_bytes());
        }
        r.extend_from_slice(&[0, 0]);
        r
    }

    fn binary_stl(header: &[u8], triangles: &[[[f32; 3]; 3]]) -> Vec<u8> {
        let mut b = vec![0u8; 80];
        b[..header.len()].copy_from_slice(header);
        b.extend_from_slice(&(triangles.len() as u32).to_le_bytes());
        for t in triangles {
            b.extend(record(*t));
        }
        b
    }

    #[test]
    fn welding_merges_equal_corners_and_signed_zeros() {
        let mut w = Welder::default();
        w.triangle([Vec3::ZERO, Vec3::X, Vec3::Y]).unwrap();
        w.triangle([Vec3::new(-0.0, 0.0, -0.0), Vec3::Y, Vec3::Z])
            .unwrap();
        assert_eq!(w.positions.len(), 4);
        assert_eq!(w.triangles, vec![[0, 1, 2], [0, 2, 3]]);
    }

    const TRI: [[f32; 3]; 3] = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
    const TRI2: [[f32; 3]; 3] = [[1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]];

    #[test]
    fn a_binary_stl_beginning_with_solid_is_binary() {
        let b = binary_stl(b"solid exported by a CAD tool", &[TRI, TRI2]);
        assert!(!is_ascii(&b));
        let m = parse(Path::new("p.stl"), &b).unwrap();
        assert_eq!(m.triangles().len(), 2);
        assert_eq!(m.positions().len(), 4, "shared corners are welded");
    }

    #[test]
    fn a_short_binary_stl_says_where_it_ends() {
        let mut b = binary_stl(b"", &[TRI, TRI2, TRI]);
        b.truncate(84 + 50 + 20);
        let e = parse(Path::new("p.stl"), &b).unwrap_err();
        assert!(
            matches!(
                e,
                MeshFileError::Truncated {
                    declared: 3,
                    expected: 234,
                    bytes: 154,
                    ..
                }
            ),
            "{e:?}"
        );
        let msg = e.to_string();
        assert!(msg.contains("after 1 whole triangles"), "{msg}");
        assert!(msg.contains("p.stl"), "{msg}");
    }

    #[test]
    fn a_huge_declared_count_allocates_nothing() {
        let mut b = binary_stl(b"", &[TRI]);
        b[80..84].copy_from_slice(&u32::MAX.to_le_bytes());
        assert!(matches!(
            parse(Path::new("p.stl"), &b),
            Err(MeshFileError::Truncated { .. })
        ));
        assert!(matches!(
            parse(Path::new("p.stl"), &b[..40]),
            Err(MeshFileError::TooShort { bytes: 40, .. })
        ));
    }

    #[test]
    fn a_nan_corner_names_its_triangle() {
        let mut bad = TRI2;
        bad[1][2] = f32::NAN;
        let b = binary_stl(b"", &[TRI, bad]);
        let e = parse(Path::new("p.stl"), &b).unwrap_err();
        assert!(
            matches!(
                e,
                MeshFileError::BadCoordinate {
                    place: Place::Triangle {
                        triangle: 2,
                        offset: 134
                    },
                    ..
                }
            ),
            "{e:?}"
        );
    }

    #[test]
    fn ascii_stl_in_any_layout() {
        let text = b"solid part\n facet normal 0 0 1\n  outer loop\n   vertex 0 0 0\n   \
                     vertex 1 0 0\n   vertex 0 1 0\n  endloop\n endfacet\nendsolid part\n";
        let m = parse(Path::new("p.stl"), text).unwrap();
        assert_eq!(m.triangles().len(), 1);
        let one_line = b"SOLID foo FACET NORMAL nan nan nan OUTER LOOP VERTEX 1 2 3 \
                         VERTEX 4 5 6e-1 VERTEX 7 8 9.5 ENDLOOP ENDFACET ENDSOLID foo";
        assert_eq!(
            parse(Path::new("p.stl"), one_line)
                .unwrap()
                .triangles()
                .len(),
            1
        );
        let quad = b"solid\nfacet normal 0 0 0\nouter loop\nvertex 0 0 0\nvertex 1 0 0\n\
                     vertex 1 1 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid\n";
        assert_eq!(
            parse(Path::new("p.stl"), quad).unwrap().triangles().len(),
            2
        );
    }

    #[test]
    fn ascii_stl_errors_name_the_line() {
        let text = b"solid part\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 x 0\n";
        let e = parse(Path::new("p.stl"), text).unwrap_err();
        let msg = e.to_string();
        assert!(msg.contains("line 5 (`vertex 1 x 0`)"), "{msg}");
        assert!(msg.contains("`x` is not a number"), "{msg}");
        let text = b"solid part\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nendloop\n";
        let msg = parse(Path::new("p.stl"), text).unwrap_err().to_string();
        assert!(
            msg.contains("line 2") && msg.contains("1 vertices"),
            "{msg}"
        );
        let text = b"solid part\nfacet normal 0 0 1\nouter loop\nvertex 0 0 inf\n";
        assert!(matches!(
            parse(Path::new("p.stl"), text),
            Err(MeshFileError::BadCoordinate {
                place: Place::Line { line: 4, .. },
                ..
            })
        ));
        let msg = parse(Path::new("p.stl"), b"solid x\nfacet normal 0 0 1\nouter")
            .unwrap_err()
            .to_string();
        assert!(msg.contains("line 3") && msg.contains("`loop`"), "{msg}");
    }

    #[test]
    fn an_empty_solid_is_the_cores_empty_mesh() {
        assert!(matches!(
            parse(Path::new("p.stl"), b"solid empty\nendsolid empty\n"),
            Err(MeshFileError::Mesh {
                source: MeshError::Empty,
                ..
            })
        ));
        assert!(matches!(
            parse(Path::new("p.stl"), b""),
            Err(MeshFileError::TooShort { bytes: 0, .. })
        ));
    }
}
