//! kill -9 test of the inspection log: a child process appends in a loop and prints each
//! cycle number after `append` returns; the parent SIGKILLs it at random moments. After
//! every kill each acknowledged record must be on disk, in order, and the reader must never
//! fail.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use hrc_core::arm::ToolPose;
use hrc_core::pose::Pose;
use hrc_station::log::{read_log, Confidence, InspectionLog, InspectionRecord, PhaseTimes};

const CHILD_ENV: &str = "HRC_LOG_KILL_CHILD";
const KILLS: usize = 20;

fn record(cycle: u64) -> InspectionRecord {
    InspectionRecord {
        time_ms: cycle,
        cycle,
        rank: Pose::RC,
        material: Pose::M5,
        place: ToolPose {
            x_mm: (cycle % 300) as f32,
            y_mm: -(cycle as f32),
            z_mm: 30.0,
            pitch_deg: 90.0,
        },
        phase_ms: PhaseTimes {
            pick: cycle,
            present: cycle * 2,
            rank: cycle * 3,
            material: cycle * 4,
        },
        confidence: Confidence {
            rank: 0.5,
            material: 0.75,
        },
    }
}

/// The child: continues the log from its last record and appends forever.
#[test]
#[ignore = "helper: run as a child process by kill_9_never_loses_an_acknowledged_record"]
fn child_appender() {
    let Some(path) = std::env::var_os(CHILD_ENV) else {
        return;
    };
    let path = PathBuf::from(path);
    let (mut log, existing) = InspectionLog::open(&path).unwrap();
    let mut cycle = existing.records.last().map_or(0, |r| r.cycle);
    loop {
        cycle += 1;
        log.append(&record(cycle)).unwrap();
        // Rust's stdout is line-buffered: the ack leaves the process with this newline.
        println!("ack {cycle}");
    }
}

fn xorshift(state: &mut u64) -> u64 {
    *state ^= *state << 13;
    *state ^= *state >> 7;
    *state ^= *state << 17;
    *state
}

fn run_child_and_kill(path: &Path, delay: Duration) -> Vec<u64> {
    let exe = std::env::current_exe().unwrap();
    let mut child = Command::new(exe)
        .args([
            "--exact",
            "child_appender",
            "--ignored",
            "--nocapture",
            "--test-threads=1",
        ])
        .env(CHILD_ENV, path)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let stdout = child.stdout.take().unwrap();
    let reader = std::thread::spawn(move || {
        BufReader::new(stdout)
            .lines()
            .map_while(Result::ok)
            .filter_map(|l| l.strip_prefix("ack ").and_then(|n| n.parse::<u64>().ok()))
            .collect::<Vec<u64>>()
    });
    std::thread::sleep(delay);
    child.kill().unwrap(); // SIGKILL on Unix
    child.wait().unwrap();
    reader.join().unwrap()
}

#[test]
fn kill_9_never_loses_an_acknowledged_record() {
    let dir = std::env::temp_dir().join(format!("hrc-log-kill-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("log.jsonl");

    let mut seed = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0x9E37_79B9_7F4A_7C15, |d| d.as_nanos() as u64)
        | 1;
    eprintln!("kill moments seed: {seed}");
    let mut all_acked = Vec::new();
    let mut torn_seen = 0;
    for round in 0..KILLS {
        // 20–150 ms: some kills land during start-up, most in the append loop.
        let delay = Duration::from_millis(20 + xorshift(&mut seed) % 130);
        let acked = run_child_and_kill(&path, delay);
        all_acked.extend(acked);

        let contents = read_log(&path)
            .unwrap_or_else(|e| panic!("round {round}: reader failed after kill: {e}"));
        torn_seen += contents.torn_lines();
        let on_disk: Vec<u64> = contents.records.iter().map(|r| r.cycle).collect();
        // Cycles on disk are exactly 1..=n: nothing lost, nothing duplicated.
        let expected: Vec<u64> = (1..=on_disk.len() as u64).collect();
        assert_eq!(on_disk, expected, "round {round}");
        for r in &contents.records {
            assert_eq!(
                r,
                &record(r.cycle),
                "round {round}: record {} altered",
                r.cycle
            );
        }
        // Every acknowledged record is there.
        if let Some(&last_ack) = all_acked.last() {
            assert!(
                on_disk.len() as u64 >= last_ack,
                "round {round}: acknowledged {last_ack} but only {} on disk",
                on_disk.len()
            );
        }
    }
    assert!(
        !all_acked.is_empty(),
        "no child ever acknowledged a record: the test exercised nothing"
    );
    // Acks are strictly increasing across children: each continued where the log ended.
    assert!(all_acked.windows(2).all(|w| w[0] < w[1]));
    eprintln!(
        "{KILLS} kills, {} acknowledged records, {} torn tails seen",
        all_acked.len(),
        torn_seen
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
