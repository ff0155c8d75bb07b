//! The inspection log on real files: append/reopen, torn-tail repair, locking.

use std::io::Write;
use std::path::PathBuf;

use hrc_core::arm::ToolPose;
use hrc_core::pose::Pose;
use hrc_station::log::{
    read_log, Confidence, InspectionLog, InspectionRecord, LogError, PhaseTimes,
};

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hrc-log-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn record(cycle: u64) -> InspectionRecord {
    let rank = [Pose::RA, Pose::RB, Pose::RC, Pose::RD, Pose::RE][(cycle % 5) as usize];
    let material = Pose::ALL[5 + (cycle % 9) as usize];
    InspectionRecord {
        time_ms: 1000 * cycle,
        cycle,
        rank,
        material,
        place: ToolPose {
            x_mm: cycle as f32,
            y_mm: -100.0,
            z_mm: 30.0,
            pitch_deg: 90.0,
        },
        phase_ms: PhaseTimes::default(),
        confidence: Confidence {
            rank: 0.9,
            material: 0.8,
        },
    }
}

#[test]
fn appends_survive_reopening() {
    let dir = temp_dir("reopen");
    let path = dir.join("log.jsonl");
    {
        let (mut log, existing) = InspectionLog::open(&path).unwrap();
        assert!(existing.records.is_empty());
        log.append(&record(1)).unwrap();
        log.append(&record(2)).unwrap();
    }
    {
        let (mut log, existing) = InspectionLog::open(&path).unwrap();
        assert_eq!(existing.records, vec![record(1), record(2)]);
        log.append(&record(3)).unwrap();
    }
    let c = read_log(&path).unwrap();
    assert_eq!(c.records, vec![record(1), record(2), record(3)]);
    assert_eq!(c.torn_lines(), 0);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn opening_cuts_a_torn_tail_so_new_records_start_clean() {
    let dir = temp_dir("torn");
    let path = dir.join("log.jsonl");
    {
        let (mut log, _) = InspectionLog::open(&path).unwrap();
        log.append(&record(1)).unwrap();
    }
    // A crash in the middle of writing record 2.
    let half = serde_json::to_string(&record(2)).unwrap();
    let mut f = std::fs::OpenOptions::new()
        .append(true)
        .open(&path)
        .unwrap();
    f.write_all(&half.as_bytes()[..half.len() / 2]).unwrap();
    drop(f);

    // The reader skips it and says so.
    let c = read_log(&path).unwrap();
    assert_eq!(c.records, vec![record(1)]);
    assert_eq!(c.torn_lines(), 1);
    assert!(c.warnings(&path)[0].contains("torn"));

    // Opening for append reports it and removes it.
    let (mut log, existing) = InspectionLog::open(&path).unwrap();
    assert_eq!(existing.torn_lines(), 1);
    log.append(&record(2)).unwrap();
    drop(log);
    let c = read_log(&path).unwrap();
    assert_eq!(c.records, vec![record(1), record(2)]);
    assert_eq!(c.torn_lines(), 0);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn corruption_in_the_middle_refuses_to_open() {
    let dir = temp_dir("corrupt");
    let path = dir.join("log.jsonl");
    let good = serde_json::to_string(&record(1)).unwrap();
    std::fs::write(&path, format!("{good}\nnot json\n{good}\n")).unwrap();
    let err = InspectionLog::open(&path).unwrap_err();
    assert!(matches!(err, LogError::Corrupt { line: 2, .. }), "{err:?}");
    assert!(err.to_string().contains("line 2"));
    // And the file was left as it was.
    assert!(std::fs::read_to_string(&path).unwrap().contains("not json"));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_second_writer_is_refused() {
    let dir = temp_dir("lock");
    let path = dir.join("log.jsonl");
    let (_first, _) = InspectionLog::open(&path).unwrap();
    let err = InspectionLog::open(&path).unwrap_err();
    assert!(matches!(err, LogError::Locked { .. }), "{err:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_missing_directory_is_an_io_error() {
    let err = InspectionLog::open(std::path::Path::new("/nonexistent-dir/log.jsonl")).unwrap_err();
    assert!(matches!(err, LogError::Io { op: "open", .. }), "{err:?}");
}
