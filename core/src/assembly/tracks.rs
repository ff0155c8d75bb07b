//! Point-track files: one track per row, in the columns of `hand-tracks/tracks.csv`
//! (`x0,y0,x1,y1,…`, each relative to the frame's width and height). With a header,
//! columns are found by name and others are ignored (`row` names the track, `class` labels
//! it); without one, every field is a coordinate.

use alloc::string::{String, ToString};
use alloc::vec::Vec;

use super::Action;

/// Most positions a track may hold.
pub const MAX_POINTS: usize = 1024;

/// One track of the file.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackRow {
    /// The `row` column, or the 0-based data row number.
    pub id: String,
    /// The `class` column when there is one and the cell is not empty.
    pub label: Option<Action>,
    /// Positions, as fractions of the frame (x of the width, y of the height).
    pub points: Vec<[f32; 2]>,
}

impl TrackRow {
    /// The positions in pixels of a `width × height` frame.
    #[must_use]
    pub fn pixels(&self, width: f32, height: f32) -> Vec<[f32; 2]> {
        self.points
            .iter()
            .map(|p| [p[0] * width, p[1] * height])
            .collect()
    }
}

/// Why a track file was refused: the line (1-based) and what is wrong there.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("line {line}: {problem}")]
pub struct TrackFileError {
    /// 1-based line number (0: the file as a whole).
    pub line: usize,
    /// What is wrong, and what to do.
    pub problem: String,
}

fn err(line: usize, problem: impl Into<String>) -> TrackFileError {
    TrackFileError {
        line,
        problem: problem.into(),
    }
}

/// Where the coordinates and labels are.
struct Layout {
    /// Column of x_i and y_i for each i.
    xy: Vec<(usize, usize)>,
    id: Option<usize>,
    class: Option<usize>,
    columns: usize,
}

/// Parses a track file.
///
/// # Errors
/// [`TrackFileError`] naming the line: no data, a header without `x0`/`y0`, a gap in the
/// numbered columns, a cell that is not a finite number, an odd number of coordinates in a
/// header-less file, a row of another width, an unknown class.
pub fn parse_tracks(text: &str) -> Result<Vec<TrackRow>, TrackFileError> {
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim_end_matches('\r')))
        .filter(|(_, l)| !l.trim().is_empty());
    let Some((first_no, first)) = lines.next() else {
        return Err(err(
            0,
            "the file has no tracks; give one track per row, x0,y0,x1,y1,…",
        ));
    };
    let cells: Vec<&str> = first.split(',').map(str::trim).collect();
    let is_header = cells.iter().any(|c| c.parse::<f32>().is_err());
    let mut rows = Vec::new();
    let layout = if is_header {
        header_layout(first_no, &cells)?
    } else {
        let layout = plain_layout(first_no, cells.len())?;
        rows.push(parse_row(first_no, &cells, &layout, 0)?);
        layout
    };
    for (no, line) in lines {
        let cells: Vec<&str> = line.split(',').map(str::trim).collect();
        rows.push(parse_row(no, &cells, &layout, rows.len())?);
    }
    if rows.is_empty() {
        return Err(err(first_no, "the file has a header but no tracks"));
    }
    Ok(rows)
}

fn header_layout(line: usize, cells: &[&str]) -> Result<Layout, TrackFileError> {
    let find = |name: &str| cells.iter().position(|c| c.eq_ignore_ascii_case(name));
    let mut xy = Vec::new();
    loop {
        let i = xy.len();
        let (x, y) = (find(&alloc::format!("x{i}")), find(&alloc::format!("y{i}")));
        match (x, y) {
            (Some(x), Some(y)) => xy.push((x, y)),
            (None, None) => break,
            _ => {
                return Err(err(
                    line,
                    alloc::format!("column x{i} or y{i} is missing: every position needs both"),
                ))
            }
        }
        if xy.len() > MAX_POINTS {
            return Err(err(
                line,
                alloc::format!("more than {MAX_POINTS} positions per track"),
            ));
        }
    }
    if xy.is_empty() {
        return Err(err(
            line,
            "the header names no x0,y0 columns; name the coordinate columns x0,y0,x1,y1,… or leave the header out",
        ));
    }
    let named = xy.len() * 2;
    let numbered = cells
        .iter()
        .filter(|c| {
            let c = c.to_ascii_lowercase();
            (c.starts_with('x') || c.starts_with('y'))
                && c.len() > 1
                && c[1..].parse::<u32>().is_ok()
        })
        .count();
    if numbered != named {
        return Err(err(
            line,
            alloc::format!(
                "the coordinate columns have a gap after x{0},y{0}",
                xy.len() - 1
            ),
        ));
    }
    Ok(Layout {
        xy,
        id: find("row"),
        class: find("class"),
        columns: cells.len(),
    })
}

fn plain_layout(line: usize, columns: usize) -> Result<Layout, TrackFileError> {
    if !columns.is_multiple_of(2) {
        return Err(err(
            line,
            alloc::format!(
                "{columns} numbers: a header-less row holds x,y pairs, so an even count"
            ),
        ));
    }
    if columns / 2 > MAX_POINTS {
        return Err(err(
            line,
            alloc::format!("more than {MAX_POINTS} positions per track"),
        ));
    }
    Ok(Layout {
        xy: (0..columns / 2).map(|i| (2 * i, 2 * i + 1)).collect(),
        id: None,
        class: None,
        columns,
    })
}

fn parse_row(
    line: usize,
    cells: &[&str],
    layout: &Layout,
    index: usize,
) -> Result<TrackRow, TrackFileError> {
    if cells.len() != layout.columns {
        return Err(err(
            line,
            alloc::format!(
                "{} fields where the first row has {}",
                cells.len(),
                layout.columns
            ),
        ));
    }
    let number = |col: usize| -> Result<f32, TrackFileError> {
        let cell = cells[col];
        match cell.parse::<f32>() {
            Ok(v) if v.is_finite() => Ok(v),
            _ => Err(err(
                line,
                alloc::format!("field {} ({cell:?}) is not a finite number", col + 1),
            )),
        }
    };
    let mut points = Vec::with_capacity(layout.xy.len());
    for &(x, y) in &layout.xy {
        points.push([number(x)?, number(y)?]);
    }
    let label = match layout.class.map(|c| cells[c]) {
        None | Some("") => None,
        Some(name) => Some(Action::from_name(name).ok_or_else(|| {
            err(
                line,
                alloc::format!("class {name:?} is not one of screw, insert, other"),
            )
        })?),
    };
    let id = layout
        .id
        .map_or_else(|| index.to_string(), |c| String::from(cells[c]));
    Ok(TrackRow { id, label, points })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_headed_file_finds_its_columns_by_name() {
        let text = "row,source_label,class,x0,y0,x1,y1\n3,stop,other,0,0,0.5,-0.25\n9,move,insert,0,0,1,1\n";
        let rows = parse_tracks(text).unwrap();
        assert_eq!(rows.len(), 2);
        assert_eq!(rows[0].id, "3");
        assert_eq!(rows[0].label, Some(Action::Other));
        assert_eq!(rows[0].points, [[0.0, 0.0], [0.5, -0.25]]);
        assert_eq!(rows[1].pixels(960.0, 540.0)[1], [960.0, 540.0]);
    }

    #[test]
    fn a_file_without_class_or_header_works() {
        let rows = parse_tracks("x0,y0,x1,y1\n0,0,1,2\n").unwrap();
        assert_eq!(rows[0].label, None);
        assert_eq!(rows[0].id, "0");
        let rows = parse_tracks("0,0,1,2\r\n\n3,4,5,6\n").unwrap();
        assert_eq!(rows.len(), 2);
        assert_eq!(rows[1].points[1], [5.0, 6.0]);
        assert_eq!(rows[1].id, "1");
    }

    #[test]
    fn bad_files_name_the_line_and_the_fix() {
        let e = |t: &str| parse_tracks(t).unwrap_err();
        assert_eq!(e("").line, 0);
        assert_eq!(e("row,class\n1,other\n").line, 1);
        assert!(e("x0,y0,x1\n1,2,3\n").problem.contains("y1"));
        assert!(e("x0,y0,x2,y2\n1,2,3,4\n").problem.contains("gap"));
        assert_eq!(e("x0,y0\n1,2\n1,nan\n").line, 3);
        assert_eq!(e("x0,y0\n1,2\n1,2,3\n").line, 3);
        assert!(e("class,x0,y0\nwobble,1,2\n").problem.contains("wobble"));
        assert!(e("1,2,3\n").problem.contains("even"));
        assert!(e("x0,y0\n").problem.contains("no tracks"));
    }
}
