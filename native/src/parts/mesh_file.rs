//! Part models from the user's CAD exports: STL (binary or ASCII, told apart by content) and
//! Wavefront OBJ, read into the core's checked [`Mesh`].
//!
//! Units: neither STL nor OBJ records any, so coordinates are taken as millimetres (what CAD
//! tools export by default); [`scaled`] converts a file exported in other units (× 25.4 for
//! inches). Corners an STL repeats per triangle are welded where they are bit-for-bit equal.
//!
//! Crate choice: hand-written parsers rather than `stl_io` and `tobj`. Both report a bad file
//! without its place (`stl_io` a bare `io::Error`, `tobj` a unit `LoadError` variant), and the
//! station's errors name the line or triangle; the formats are small (~250 lines here), and a
//! parser over a byte slice checks the binary header's count against the length before it
//! allocates and stops at [`MAX_TRIANGLES`].

use hrc_core::parts::mesh::{Mesh, MeshError, MAX_COORDINATE_MM, MAX_TRIANGLES};
use std::fmt;
use std::io::Read;
use std::path::{Path, PathBuf};

use glam::Vec3;

mod obj;
mod stl;

/// Largest file read (1 GiB): an ASCII STL of [`MAX_TRIANGLES`] triangles is about half that.
pub const MAX_FILE_BYTES: u64 = 1 << 30;

/// Most vertices an OBJ may define: three per triangle of the largest mesh.
pub const MAX_VERTICES: usize = 3 * MAX_TRIANGLES;

/// What to do about a file that cannot be read as a mesh.
const EXPORT_FIX: &str = "export the part again from the CAD tool as STL or OBJ";

/// The file formats read.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum MeshFormat {
    /// STL, binary or ASCII (`.stl`).
    Stl,
    /// Wavefront OBJ (`.obj`): vertices and faces; materials, textures and normals ignored.
    Obj,
}

impl MeshFormat {
    /// The format a file's extension names (any case), if it is one of those read.
    #[must_use]
    pub fn from_path(path: &Path) -> Option<MeshFormat> {
        let ext = path.extension()?.to_str()?;
        if ext.eq_ignore_ascii_case("stl") {
            Some(MeshFormat::Stl)
        } else if ext.eq_ignore_ascii_case("obj") {
            Some(MeshFormat::Obj)
        } else {
            None
        }
    }
}

impl fmt::Display for MeshFormat {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            MeshFormat::Stl => "STL",
            MeshFormat::Obj => "OBJ",
        })
    }
}

/// Where in a file a problem is.
#[derive(Debug, Clone, PartialEq, Eq)]
#[non_exhaustive]
pub enum Place {
    /// A line of a text file (OBJ, ASCII STL), 1-based, with its text (cut to 60 characters).
    Line {
        /// Line number, from 1.
        line: usize,
        /// The line as read, shortened.
        text: String,
    },
    /// The 84-byte header of a binary STL.
    Header,
    /// A triangle record of a binary STL.
    Triangle {
        /// Triangle number, from 1.
        triangle: usize,
        /// Byte offset of its 50-byte record.
        offset: u64,
    },
}

impl fmt::Display for Place {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Place::Line { line, text } => write!(f, "line {line} (`{text}`)"),
            Place::Header => f.write_str("header"),
            Place::Triangle { triangle, offset } => {
                write!(f, "triangle {triangle} (at byte {offset})")
            }
        }
    }
}

impl Place {
    /// Line `index` (0-based) of a text file, its text shortened for a message.
    pub(crate) fn line(index: usize, text: &[u8]) -> Place {
        const MAX_CHARS: usize = 60;
        let text = String::from_utf8_lossy(text);
        let text = text.trim();
        let mut short: String = text
            .chars()
            .take(MAX_CHARS)
            .map(|c| if c.is_control() { '?' } else { c })
            .collect();
        if text.chars().nth(MAX_CHARS).is_some() {
            short.push('…');
        }
        Place::Line {
            line: index + 1,
            text: short,
        }
    }
}

/// Why a part model file could not be read, naming the file and the place in it.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum MeshFileError {
    /// The extension is not one of those read.
    #[error(
        "part model {}: unknown file type `{extension}`; export the part as STL (.stl) or \
         Wavefront OBJ (.obj)",
        path.display()
    )]
    UnknownExtension {
        /// The file.
        path: PathBuf,
        /// Its extension as given (empty when it has none).
        extension: String,
    },
    /// The file could not be read.
    #[error("part model {}: {source}; check the path and that the file is readable", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The file is larger than [`MAX_FILE_BYTES`].
    #[error(
        "part model {} is larger than {max} bytes; decimate the part in the CAD tool or \
         export it as binary STL",
        path.display()
    )]
    FileTooLarge {
        /// The file.
        path: PathBuf,
        /// [`MAX_FILE_BYTES`].
        max: u64,
    },
    /// The text does not follow the format.
    #[error("part model {} ({format}), {place}: {problem}; {EXPORT_FIX}", path.display())]
    Syntax {
        /// The file.
        path: PathBuf,
        /// The format it was read as.
        format: MeshFormat,
        /// Where.
        place: Place,
        /// What is wrong there.
        problem: String,
    },
    /// A binary STL shorter than its header's triangle count says.
    #[error(
        "part model {} (binary STL) is cut short: its header says {declared} triangles, \
         {expected} bytes, but the file ends at byte {bytes}, after {} whole triangles; copy \
         or export the file again",
        path.display(),
        bytes.saturating_sub(84) / 50
    )]
    Truncated {
        /// The file.
        path: PathBuf,
        /// Triangles the header declares.
        declared: u32,
        /// Bytes that many triangles take.
        expected: u64,
        /// Bytes in the file.
        bytes: u64,
    },
    /// Too short to be a binary STL, and not ASCII STL.
    #[error(
        "part model {} is {bytes} bytes: shorter than a binary STL's 84-byte header, and not \
         ASCII STL (which begins with `solid`); {EXPORT_FIX}",
        path.display()
    )]
    TooShort {
        /// The file.
        path: PathBuf,
        /// Its length.
        bytes: usize,
    },
    /// More triangles (or OBJ vertices) than a part model may have.
    #[error(
        "part model {}, {place}: more than {max} {what}; decimate the part in the CAD tool",
        path.display()
    )]
    TooMany {
        /// The file.
        path: PathBuf,
        /// Where the limit was passed.
        place: Place,
        /// `triangles` or `vertices`.
        what: &'static str,
        /// The limit.
        max: usize,
    },
    /// A coordinate that is not a finite number of plausible millimetres.
    #[error(
        "part model {}, {place}: vertex ({}, {}, {}): coordinates must be finite millimetres \
         within ±{MAX_COORDINATE_MM}; check the export units, or {EXPORT_FIX}",
        path.display(), value[0], value[1], value[2]
    )]
    BadCoordinate {
        /// The file.
        path: PathBuf,
        /// Where.
        place: Place,
        /// The vertex as read.
        value: [f32; 3],
    },
    /// The file parsed, but the mesh is not usable (no triangles, no area…).
    #[error("part model {}: {source}", path.display())]
    Mesh {
        /// The file.
        path: PathBuf,
        /// The core's reason.
        source: MeshError,
    },
}

impl MeshFileError {
    /// The file the error is about.
    #[must_use]
    pub fn path(&self) -> &Path {
        match self {
            MeshFileError::UnknownExtension { path, .. }
            | MeshFileError::Read { path, .. }
            | MeshFileError::FileTooLarge { path, .. }
            | MeshFileError::Syntax { path, .. }
            | MeshFileError::Truncated { path, .. }
            | MeshFileError::TooShort { path, .. }
            | MeshFileError::TooMany { path, .. }
            | MeshFileError::BadCoordinate { path, .. }
            | MeshFileError::Mesh { path, .. } => path,
        }
    }
}

/// Reads the part model at `path`, STL or OBJ by its extension, in millimetres.
///
/// # Errors
/// [`MeshFileError`]: an unknown extension, an unreadable or oversized file, a place where the
/// file does not follow its format, or a mesh the core refuses.
pub fn load_mesh(path: &Path) -> Result<Mesh, MeshFileError> {
    let Some(format) = MeshFormat::from_path(path) else {
        return Err(MeshFileError::UnknownExtension {
            path: path.to_owned(),
            extension: path
                .extension()
                .map(|e| e.to_string_lossy().into_owned())
                .unwrap_or_default(),
        });
    };
    let read_error = |source| MeshFileError::Read {
        path: path.to_owned(),
        source,
    };
    let file = std::fs::File::open(path).map_err(read_error)?;
    let mut bytes = Vec::new();
    file.take(MAX_FILE_BYTES + 1)
        .read_to_end(&mut bytes)
        .map_err(read_error)?;
    if bytes.len() as u64 > MAX_FILE_BYTES {
        return Err(MeshFileError::FileTooLarge {
            path: path.to_owned(),
            max: MAX_FILE_BYTES,
        });
    }
    parse_named(path, &bytes, format)
}

/// Reads a part model from bytes (no file system: the fuzz entry); errors name the file
/// `(bytes)`.
///
/// # Errors
/// As [`load_mesh`], less the file's own.
pub fn parse_mesh(bytes: &[u8], format: MeshFormat) -> Result<Mesh, MeshFileError> {
    parse_named(Path::new("(bytes)"), bytes, format)
}

/// Reads a part model from bytes, naming `path` in errors.
fn parse_named(path: &Path, bytes: &[u8], format: MeshFormat) -> Result<Mesh, MeshFileError> {
    match format {
        MeshFormat::Stl => stl::parse(path, bytes),
        MeshFormat::Obj => obj::parse(path, bytes),
    }
}

/// The mesh with every coordinate multiplied by `factor` (25.4 for a file exported in inches;
/// a negative factor would mirror the part and turn its triangles inside out).
///
/// # Errors
/// [`MeshError`] when the scaled mesh is out of range or has no area left.
pub fn scaled(mesh: &Mesh, factor: f32) -> Result<Mesh, MeshError> {
    let positions = mesh.positions().iter().map(|&p| p * factor).collect();
    Mesh::new(positions, mesh.triangles().to_vec())
}

/// `mesh` as a binary STL (header, count, one 50-byte record per triangle): for tests, seeds
/// and exports of built-in parts.
#[must_use]
pub fn to_binary_stl(mesh: &Mesh) -> Vec<u8> {
    let count = mesh.triangles().len();
    let mut out = Vec::with_capacity(84 + 50 * count);
    let mut header = [b' '; 80];
    let title = b"binary STL from hrc-station, millimetres";
    header[..title.len()].copy_from_slice(title);
    out.extend_from_slice(&header);
    out.extend_from_slice(&u32::try_from(count).unwrap_or(u32::MAX).to_le_bytes());
    for i in 0..count {
        let Some([a, b, c]) = mesh.corners(i) else {
            continue;
        };
        let normal = (b - a).cross(c - a).normalize_or_zero();
        for p in [normal, a, b, c] {
            for v in p.to_array() {
                out.extend_from_slice(&v.to_le_bytes());
            }
        }
        out.extend_from_slice(&[0, 0]);
    }
    out
}

/// Whether a point is finite and within [`MAX_COORDINATE_MM`], as [`Mesh::new`] requires.
fn plausible(p: Vec3) -> bool {
    p.is_finite() && p.abs().max_element() <= MAX_COORDINATE_MM
}

/// The core's mesh, its refusal wrapped with the file's name.
fn mesh(
    path: &Path,
    positions: Vec<Vec3>,
    triangles: Vec<[u32; 3]>,
) -> Result<Mesh, MeshFileError> {
    Mesh::new(positions, triangles).map_err(|source| MeshFileError::Mesh {
        path: path.to_owned(),
        source,
    })
}

/// The error for passing [`MAX_TRIANGLES`] at `place`.
fn too_many_triangles(path: &Path, place: Place) -> MeshFileError {
    MeshFileError::TooMany {
        path: path.to_owned(),
        place,
        what: "triangles",
        max: MAX_TRIANGLES,
    }
}

/// A file's lines split on `\n` (a `\r` before it dropped), each with its 0-based index.
fn lines(bytes: &[u8]) -> impl Iterator<Item = (usize, &[u8])> {
    bytes
        .split(|&b| b == b'\n')
        .map(|l| l.strip_suffix(b"\r").unwrap_or(l))
        .enumerate()
}

/// The whitespace-separated words of a line.
fn words(line: &[u8]) -> impl Iterator<Item = &[u8]> {
    line.split(u8::is_ascii_whitespace)
        .filter(|w| !w.is_empty())
}

/// A word as a number, if it is one.
fn number(word: &[u8]) -> Option<f32> {
    std::str::from_utf8(word).ok()?.parse().ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit_triangle() -> Mesh {
        Mesh::new(vec![Vec3::ZERO, Vec3::X, Vec3::Y], vec![[0, 1, 2]]).unwrap()
    }

    #[test]
    fn the_extension_picks_the_format() {
        assert_eq!(
            MeshFormat::from_path(Path::new("a/b.STL")),
            Some(MeshFormat::Stl)
        );
        assert_eq!(
            MeshFormat::from_path(Path::new("b.obj")),
            Some(MeshFormat::Obj)
        );
        assert_eq!(MeshFormat::from_path(Path::new("b.step")), None);
        assert_eq!(MeshFormat::from_path(Path::new("stl")), None);
    }

    #[test]
    fn long_lines_are_shortened_in_messages() {
        let long = [b'v'; 200];
        let Place::Line { line, text } = Place::line(4, &long) else {
            panic!()
        };
        assert_eq!(line, 5);
        assert_eq!(text.chars().count(), 61);
        assert!(text.ends_with('…'));
        let Place::Line { text, .. } = Place::line(0, b"f 1\x002 \xff") else {
            panic!()
        };
        assert_eq!(text, "f 1?2 \u{fffd}");
    }

    #[test]
    fn scaling_multiplies_and_rechecks() {
        let m = scaled(&unit_triangle(), 25.4).unwrap();
        assert_eq!(m.bounds().1, Vec3::new(25.4, 25.4, 0.0));
        assert!(matches!(
            scaled(&unit_triangle(), 1e6),
            Err(MeshError::BadCoordinate { .. })
        ));
        assert_eq!(scaled(&unit_triangle(), 0.0), Err(MeshError::NoArea));
    }

    #[test]
    fn a_written_stl_reads_back() {
        let bytes = to_binary_stl(&unit_triangle());
        assert_eq!(bytes.len(), 84 + 50);
        assert_eq!(
            parse_mesh(&bytes, MeshFormat::Stl).unwrap(),
            unit_triangle()
        );
    }

    #[test]
    fn errors_name_the_file() {
        let e = parse_mesh(b"", MeshFormat::Obj).unwrap_err();
        assert_eq!(e.path(), Path::new("(bytes)"));
        assert!(e.to_string().contains("no triangles"), "{e}");
    }
}
