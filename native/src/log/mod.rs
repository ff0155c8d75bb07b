//! The durable inspection log: one JSON object per line, one line per filed result.
//!
//! Durability contract: [`InspectionLog::append`] returns only after the whole line, newline
//! included, has been written and `fsync`ed (`File::sync_data`), so a result the station has
//! reported is on disk. A record counts once its newline is on disk; a crash in the middle of
//! a write leaves at most one *torn* last line, never acknowledged. The reader skips such a
//! tail and reports it; opening the log for appending cuts it off first, so new records never
//! follow a fragment. Anything unreadable *before* the last line is corruption the station
//! must not paper over: reading fails with the line number.

use hrc_core::arm::ToolPose;
use hrc_core::pose::{Pose, PoseKind};
use serde::{Deserialize, Serialize};
use std::fs::{File, OpenOptions};
use std::io;
use std::io::{Read, Write};
use std::os::unix::io::AsRawFd;
use std::path::{Path, PathBuf};

/// How long each phase of the cycle took, in milliseconds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct PhaseTimes {
    /// Picking the object up from the uninspected area.
    pub pick: u64,
    /// Carrying it to the presentation pose.
    pub present: u64,
    /// From the prompt until the rank was accepted.
    pub rank: u64,
    /// From the rank until the material was accepted.
    pub material: u64,
}

/// The recogniser's confidence in each accepted pose, 0..=1.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Confidence {
    /// Confidence of the rank pose.
    pub rank: f32,
    /// Confidence of the material pose.
    pub material: f32,
}

/// One filed inspection result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct InspectionRecord {
    /// Wall-clock time the result was confirmed, milliseconds since the Unix epoch (in a
    /// simulation: simulated time since its start).
    pub time_ms: u64,
    /// Cycle number, counting from 1 per station run.
    pub cycle: u64,
    /// The quality rank, RA … RE.
    pub rank: Pose,
    /// The material, 1 … 9.
    pub material: Pose,
    /// Where the object is placed (tool pose in the base frame). The record is written
    /// before the arm moves there: the planner places only what is on disk.
    pub place: ToolPose,
    /// Phase durations.
    pub phase_ms: PhaseTimes,
    /// Recognition confidence.
    pub confidence: Confidence,
}

/// Why the log could not be opened, written or read.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LogError {
    /// A system call on the log file failed.
    #[error("inspection log {}: {op}: {reason}", path.display())]
    Io {
        /// The log file.
        path: PathBuf,
        /// What was being done.
        op: &'static str,
        /// The OS error.
        reason: io::Error,
    },
    /// Another process has the log open for appending.
    #[error("inspection log {} is in use by another station process; stop it first", path.display())]
    Locked {
        /// The log file.
        path: PathBuf,
    },
    /// A line before the last one is not a valid record.
    #[error("inspection log {}: line {line} is not a valid record ({reason}); the log is corrupt, move it aside and inspect it by hand", path.display())]
    Corrupt {
        /// The log file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What is wrong with it.
        reason: String,
    },
    /// A record that may not be written (it could not be read back).
    #[error("refusing to log cycle {cycle}: {reason}")]
    InvalidRecord {
        /// The record's cycle.
        cycle: u64,
        /// What is wrong with it.
        reason: String,
    },
}

/// A torn last line that was skipped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TornTail {
    /// Its 1-based line number.
    pub line: usize,
    /// Its length in bytes.
    pub bytes: usize,
}

/// What a log file holds.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct LogContents {
    /// The complete records, in file order.
    pub records: Vec<InspectionRecord>,
    /// The torn last line skipped, if any (0 or 1 per file by construction).
    pub torn_tail: Option<TornTail>,
}

impl LogContents {
    /// Number of torn lines skipped (0 or 1).
    #[must_use]
    pub fn torn_lines(&self) -> usize {
        usize::from(self.torn_tail.is_some())
    }

    /// Warnings to show the operator.
    #[must_use]
    pub fn warnings(&self, path: &Path) -> Vec<String> {
        self.torn_tail
            .iter()
            .map(|t| {
                format!(
                    "inspection log {}: skipped a torn last line ({} bytes at line {}): a write was interrupted; it was never acknowledged",
                    path.display(),
                    t.bytes,
                    t.line
                )
            })
            .collect()
    }
}

fn check_record(rec: &InspectionRecord) -> Result<(), String> {
    if rec.rank.kind() != PoseKind::Rank {
        return Err(format!("rank is {}, not RA … RE", rec.rank.label()));
    }
    if rec.material.kind() != PoseKind::Material {
        return Err(format!("material is {}, not 1 … 9", rec.material.label()));
    }
    for (name, c) in [
        ("rank", rec.confidence.rank),
        ("material", rec.confidence.material),
    ] {
        if !c.is_finite() {
            return Err(format!("{name} confidence is {c}"));
        }
    }
    Ok(())
}

/// Parses log bytes. `path` only names the file in errors.
///
/// # Errors
/// [`LogError::Corrupt`] for an invalid line that is followed by a newline.
pub fn parse_log(path: &Path, bytes: &[u8]) -> Result<LogContents, LogError> {
    let mut contents = LogContents::default();
    let mut rest = bytes;
    let mut line = 0usize;
    while !rest.is_empty() {
        line += 1;
        let Some(nl) = rest.iter().position(|&b| b == b'\n') else {
            // No newline: the write of this line never completed.
            contents.torn_tail = Some(TornTail {
                line,
                bytes: rest.len(),
            });
            break;
        };
        let (text, tail) = rest.split_at(nl);
        rest = tail.get(1..).unwrap_or(&[]);
        let corrupt = |reason: String| LogError::Corrupt {
            path: path.to_path_buf(),
            line,
            reason,
        };
        let rec: InspectionRecord =
            serde_json::from_slice(text).map_err(|e| corrupt(e.to_string()))?;
        check_record(&rec).map_err(corrupt)?;
        contents.records.push(rec);
    }
    Ok(contents)
}

/// Reads a log file (which must exist).
///
/// # Errors
/// I/O errors and [`LogError::Corrupt`].
pub fn read_log(path: &Path) -> Result<LogContents, LogError> {
    let bytes = std::fs::read(path).map_err(|reason| LogError::Io {
        path: path.to_path_buf(),
        op: "read",
        reason,
    })?;
    parse_log(path, &bytes)
}

/// The log, open for appending.
#[derive(Debug)]
pub struct InspectionLog {
    file: File,
    path: PathBuf,
    /// Length of the file after the last acknowledged record.
    len: u64,
    scratch: Vec<u8>,
}

impl InspectionLog {
    /// Opens (creating if needed) the log for appending, taking an exclusive lock so two
    /// stations never interleave lines. Returns what the file already held; a torn last line
    /// is cut off (and reported in the contents) so the next record starts on a line of its
    /// own.
    ///
    /// # Errors
    /// I/O errors, [`LogError::Locked`], [`LogError::Corrupt`].
    pub fn open(path: &Path) -> Result<(InspectionLog, LogContents), LogError> {
        let io_err = |op: &'static str| {
            let path = path.to_path_buf();
            move |reason| LogError::Io { path, op, reason }
        };
        let existed = path.exists();
        let mut file = OpenOptions::new()
            .read(true)
            .append(true)
            .create(true)
            .open(path)
            .map_err(io_err("open"))?;
        // SAFETY: flock on a file descriptor we own; no memory is passed.
        let rc = unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) };
        if rc != 0 {
            let err = io::Error::last_os_error();
            return Err(if err.raw_os_error() == Some(libc::EWOULDBLOCK) {
                LogError::Locked {
                    path: path.to_path_buf(),
                }
            } else {
                LogError::Io {
                    path: path.to_path_buf(),
                    op: "flock",
                    reason: err,
                }
            });
        }
        let mut bytes = Vec::new();
        file.read_to_end(&mut bytes).map_err(io_err("read"))?;
        let contents = parse_log(path, &bytes)?;
        let total = u64::try_from(bytes.len()).unwrap_or(u64::MAX);
        let mut len = total;
        if let Some(t) = contents.torn_tail {
            len = total.saturating_sub(u64::try_from(t.bytes).unwrap_or(u64::MAX));
            file.set_len(len).map_err(io_err("truncate torn tail"))?;
            file.sync_data().map_err(io_err("fsync"))?;
        }
        if !existed {
            // Make the new file's directory entry durable too.
            let dir = match path.parent() {
                Some(d) if !d.as_os_str().is_empty() => d,
                _ => Path::new("."),
            };
            File::open(dir)
                .and_then(|d| d.sync_all())
                .map_err(io_err("fsync directory"))?;
        }
        Ok((
            InspectionLog {
                file,
                path: path.to_path_buf(),
                len,
                scratch: Vec::new(),
            },
            contents,
        ))
    }

    /// The log file.
    #[must_use]
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Appends one record and returns once it is on disk.
    ///
    /// # Errors
    /// [`LogError::InvalidRecord`] (nothing is written) or an I/O error, after which the file
    /// is cut back to its last acknowledged record where the OS allows.
    pub fn append(&mut self, rec: &InspectionRecord) -> Result<(), LogError> {
        check_record(rec).map_err(|reason| LogError::InvalidRecord {
            cycle: rec.cycle,
            reason,
        })?;
        self.scratch.clear();
        serde_json::to_writer(&mut self.scratch, rec).map_err(|e| LogError::InvalidRecord {
            cycle: rec.cycle,
            reason: e.to_string(),
        })?;
        self.scratch.push(b'\n');
        let written = self
            .file
            .write_all(&self.scratch)
            .and_then(|()| self.file.sync_data());
        if let Err(reason) = written {
            // Best effort: do not leave a fragment that the next append would follow.
            let _ = self.file.set_len(self.len);
            return Err(LogError::Io {
                path: self.path.clone(),
                op: "append",
                reason,
            });
        }
        self.len += u64::try_from(self.scratch.len()).unwrap_or(u64::MAX);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(cycle: u64) -> InspectionRecord {
        InspectionRecord {
            time_ms: 1_700_000_000_000 + cycle,
            cycle,
            rank: Pose::RB,
            material: Pose::M7,
            place: ToolPose {
                x_mm: 120.5,
                y_mm: -135.0,
                z_mm: 30.0,
                pitch_deg: 90.0,
            },
            phase_ms: PhaseTimes {
                pick: 1200,
                present: 900,
                rank: 2100,
                material: 1800,
            },
            confidence: Confidence {
                rank: 0.93,
                material: 0.81,
            },
        }
    }

    fn line(cycle: u64) -> String {
        let mut s = serde_json::to_string(&record(cycle)).unwrap();
        s.push('\n');
        s
    }

    #[test]
    fn a_record_is_one_json_line_with_labels() {
        let s = line(3);
        assert_eq!(s.matches('\n').count(), 1);
        assert!(s.contains(r#""rank":"RB""#), "{s}");
        assert!(s.contains(r#""material":"7""#), "{s}");
        assert!(s.contains(r#""cycle":3"#), "{s}");
    }

    #[test]
    fn parse_reads_complete_lines() {
        let text = format!("{}{}", line(1), line(2));
        let c = parse_log(Path::new("t"), text.as_bytes()).unwrap();
        assert_eq!(c.records, vec![record(1), record(2)]);
        assert_eq!(c.torn_lines(), 0);
        assert_eq!(
            parse_log(Path::new("t"), b"").unwrap(),
            LogContents::default()
        );
    }

    #[test]
    fn parse_skips_a_torn_last_line() {
        let full = line(2);
        for cut in 1..full.len() {
            let text = format!("{}{}", line(1), &full[..cut]);
            let c = parse_log(Path::new("t"), text.as_bytes()).unwrap();
            assert_eq!(c.records, vec![record(1)], "cut {cut}");
            assert_eq!(
                c.torn_tail,
                Some(TornTail {
                    line: 2,
                    bytes: cut
                })
            );
            assert_eq!(c.warnings(Path::new("t")).len(), 1);
        }
    }

    #[test]
    fn parse_refuses_garbage_in_the_middle() {
        let text = format!("{}{{\"cycle\": 2, oops\n{}", line(1), line(3));
        match parse_log(Path::new("x.jsonl"), text.as_bytes()) {
            Err(LogError::Corrupt { line, .. }) => assert_eq!(line, 2),
            other => panic!("{other:?}"),
        }
        // A blank line is not a record either.
        let text = format!("{}\n{}", line(1), line(3));
        assert!(matches!(
            parse_log(Path::new("x"), text.as_bytes()),
            Err(LogError::Corrupt { line: 2, .. })
        ));
        // Nor is a record whose rank is a material.
        let bad = line(2).replace(r#""rank":"RB""#, r#""rank":"4""#);
        let text = format!("{}{}", line(1), bad);
        let err = parse_log(Path::new("x"), text.as_bytes()).unwrap_err();
        assert!(err.to_string().contains("line 2"), "{err}");
    }

    #[test]
    fn append_refuses_unreadable_records() {
        let dir = std::env::temp_dir().join(format!("hrc-log-unit-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("log.jsonl");
        let (mut log, _) = InspectionLog::open(&path).unwrap();
        let mut nan = record(1);
        nan.confidence.rank = f32::NAN;
        assert!(matches!(
            log.append(&nan),
            Err(LogError::InvalidRecord { cycle: 1, .. })
        ));
        let mut swapped = record(1);
        swapped.rank = Pose::M1;
        assert!(log.append(&swapped).is_err());
        assert_eq!(std::fs::read(&path).unwrap(), b"");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
