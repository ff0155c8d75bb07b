//! `hrc-station sim` end to end: the planner drives the simulated servo bus through the real
//! driver, the synthetic operator's frames go through the real recogniser, and every result
//! the station files is what the operator meant and is in the durable log.

use std::path::{Path, PathBuf};

use hrc_core::pose::{Pose, PoseKind};
use hrc_station::config::StationConfig;
use hrc_station::log::read_log;
use hrc_station::sim::{run_sim, CameraSim, SimBackground, SimOptions, SimReport};

fn temp_log(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hrc-sim-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir.join("log.jsonl")
}

fn options(cycles: u32, seed: u64, log: &Path) -> SimOptions {
    SimOptions {
        cycles,
        seed,
        log: log.to_path_buf(),
        config: StationConfig::from_toml(Path::new("(defaults)"), "").unwrap(),
        camera: CameraSim::default(),
        fault: None,
        verbose: false,
        bus: None,
        skin_calibration: None,
        calibrate: false,
        background: SimBackground::None,
        light_change_ms: None,
    }
}

fn run_with(opts: &SimOptions) -> (SimReport, String) {
    let mut out = Vec::new();
    let report = run_sim(opts, &mut out).unwrap();
    (report, String::from_utf8(out).unwrap())
}

fn run(cycles: u32, seed: u64, log: &Path) -> (SimReport, String) {
    run_with(&options(cycles, seed, log))
}

/// Checks shared by every run: no fault, every cycle reported, nothing filed that was not
/// meant, and the log holds exactly the filed results.
fn check_integrity(report: &SimReport, cycles: u32, log: &Path) {
    let s = &report.summary;
    assert_eq!(s.fault, None, "{s}");
    assert_eq!(s.cycles.len(), cycles as usize, "{s}");
    for c in &s.cycles {
        let meant = c.intended.expect("the simulation knows what was meant");
        assert_eq!(meant.0.kind(), PoseKind::Rank);
        assert_eq!(meant.1.kind(), PoseKind::Material);
        if let Some(filed) = c.filed {
            assert_eq!(
                filed, meant,
                "cycle {} filed {filed:?}, meant {meant:?}",
                c.cycle
            );
        }
    }
    let logged = read_log(log).unwrap();
    assert_eq!(logged.torn_lines(), 0);
    let filed: Vec<(u64, Pose, Pose)> = s
        .cycles
        .iter()
        .filter_map(|c| c.filed.map(|(r, m)| (u64::from(c.cycle), r, m)))
        .collect();
    let on_disk: Vec<(u64, Pose, Pose)> = logged
        .records
        .iter()
        .map(|r| (r.cycle, r.rank, r.material))
        .collect();
    assert_eq!(on_disk, filed, "the log holds exactly the filed results");
    assert_eq!(s.logged as usize, filed.len());
    for r in &logged.records {
        // The place is where that result belongs, and the phases were timed.
        assert!(r.place.z_mm > 0.0);
        assert!(r.phase_ms.rank > 0 && r.phase_ms.material > 0, "{r:?}");
        assert!(
            r.confidence.rank > 0.0 && r.confidence.material > 0.0,
            "{r:?}"
        );
    }
    // The run ends with the arm parked at home (and torque off: it is at rest).
    let home = StationConfig::from_toml(Path::new("(defaults)"), "")
        .unwrap()
        .layout
        .home
        .to_ticks();
    for (j, (t, h)) in report.final_ticks.iter().zip(home).enumerate() {
        assert!((t - h).abs() <= 30, "joint {j} ends at {t}, home is {h}");
    }
    assert!(
        !report.torque_on,
        "parked at rest, so Stop turned torque off"
    );
}

#[test]
fn twenty_cycles_file_exactly_what_was_meant() {
    let log = temp_log("twenty");
    let (report, out) = run(20, 1, &log);
    println!("{out}\n{}", report.summary);
    check_integrity(&report, 20, &log);
    // The operator's script covers every rank and material, and misreads were corrected.
    let meant: Vec<(Pose, Pose)> = report
        .summary
        .cycles
        .iter()
        .filter_map(|c| c.intended)
        .collect();
    for p in Pose::ALL {
        assert!(
            meant.iter().any(|(r, m)| *r == p || *m == p),
            "{p:?} never meant"
        );
    }
    // …and every rank and every material was filed at least once (the recogniser reads
    // every pose of the synthetic operator well enough; misreads are corrected on screen).
    let s = &report.summary;
    assert_eq!(s.per_rank().len(), 5, "{s}");
    assert_eq!(s.per_material().len(), 9, "{s}");
    // All 20 answered and on disk: exactly the 20 records the issue asks for.
    assert_eq!(s.logged, 20, "{s}");
    assert_eq!(read_log(&log).unwrap().records.len(), 20);
    // Each cycle printed a line.
    assert_eq!(out.lines().filter(|l| l.starts_with("cycle ")).count(), 20);
    std::fs::remove_dir_all(log.parent().unwrap()).unwrap();
}

#[test]
fn the_same_seed_gives_the_same_run_and_log() {
    let (a_log, b_log) = (temp_log("det-a"), temp_log("det-b"));
    let (a, a_out) = run(3, 7, &a_log);
    let (b, b_out) = run(3, 7, &b_log);
    assert_eq!(a.summary, b.summary);
    assert_eq!(a.sim_ms, b.sim_ms);
    assert_eq!(a_out, b_out);
    assert_eq!(
        std::fs::read(&a_log).unwrap(),
        std::fs::read(&b_log).unwrap()
    );
    check_integrity(&a, 3, &a_log);
    for l in [a_log, b_log] {
        std::fs::remove_dir_all(l.parent().unwrap()).unwrap();
    }
}

#[test]
fn a_second_run_appends_to_the_log() {
    let log = temp_log("append");
    let (first, _) = run(2, 3, &log);
    let (second, _) = run(2, 3, &log);
    let n = first.summary.logged + second.summary.logged;
    assert_eq!(read_log(&log).unwrap().records.len(), n as usize);
    std::fs::remove_dir_all(log.parent().unwrap()).unwrap();
}

#[test]
fn a_calibrated_run_calibrates_on_the_palm_first_and_files_what_was_meant() {
    let log = temp_log("calibrate");
    let opts = SimOptions {
        calibrate: true,
        ..options(5, 4, &log)
    };
    let (report, out) = run_with(&opts);
    println!("{out}\n{}", report.summary);
    check_integrity(&report, 5, &log);
    let cal = report.calibration.expect("--calibrate took a calibration");
    assert_ne!(cal.model, cal.prior);
    assert!(out.contains("skin model calibrated on the palm"), "{out}");
    // Before the first cycle, and not a second time.
    let calibrated = out.find("skin model calibrated").unwrap();
    assert!(calibrated < out.find("cycle ").unwrap(), "{out}");
    assert!(!out.contains("skin model: population prior"), "{out}");
    assert_eq!(report.summary.logged, 5, "{}", report.summary);
    // Without it the run starts from the prior and says so.
    let (plain, plain_out) = run(1, 4, &log);
    assert!(plain.calibration.is_none());
    assert!(
        plain_out.contains("skin model: population prior"),
        "{plain_out}"
    );
    std::fs::remove_dir_all(log.parent().unwrap()).unwrap();
}

#[test]
fn a_missing_calibration_file_stops_the_sim_before_it_starts() {
    let log = temp_log("missing-calibration");
    let opts = SimOptions {
        skin_calibration: Some(log.with_file_name("none.json")),
        ..options(1, 4, &log)
    };
    let err = run_sim(&opts, &mut Vec::new()).expect_err("an error");
    let msg = err.to_string();
    assert!(
        msg.contains("none.json") && msg.contains("hrc-station calibrate"),
        "{msg}"
    );
    assert!(!log.exists(), "nothing was logged");
    std::fs::remove_dir_all(log.parent().unwrap()).unwrap();
}

fn typical(cycles: u32, seed: u64, log: &Path) -> SimOptions {
    SimOptions {
        camera: CameraSim {
            difficulty: hrc_core::synth::Difficulty::Typical,
            ..CameraSim::default()
        },
        ..options(cycles, seed, log)
    }
}

#[test]
fn a_run_with_a_reference_of_the_empty_room_takes_it_first_and_files_what_was_meant() {
    let log = temp_log("background");
    let opts = SimOptions {
        background: SimBackground::Capture,
        ..typical(4, 2, &log)
    };
    let (report, out) = run_with(&opts);
    println!("{out}\n{}", report.summary);
    check_integrity(&report, 4, &log);
    assert_eq!(report.summary.logged, 4, "{}", report.summary);
    let cap = report.background.expect("--background took a reference");
    assert_eq!((cap.reference.width, cap.reference.height), (320, 240));
    assert_eq!(cap.frames, 8);
    let taken = out
        .find("(taken in this run) (320×240); only what changed since it can be skin")
        .expect(&out);
    assert!(taken < out.find("cycle ").unwrap(), "{out}");
    // The room stays as it was: no stale warning.
    assert!(!out.contains("no longer matches"), "{out}");
    // Without it the run says there is none.
    let (plain, plain_out) = run(1, 4, &log);
    assert!(plain.background.is_none());
    assert!(
        plain_out.contains("reference of the empty scene: none"),
        "{plain_out}"
    );
    std::fs::remove_dir_all(log.parent().unwrap()).unwrap();
}

#[test]
fn a_reference_goes_stale_when_the_light_changes_and_the_station_says_so_once() {
    // The light dims 10 s into the first cycle; the cycle then takes over a minute of
    // simulated time (read on colour alone in the dim room), all of it stale.
    let log = temp_log("stale");
    let opts = SimOptions {
        background: SimBackground::Capture,
        light_change_ms: Some(10_000),
        ..typical(1, 2, &log)
    };
    let (report, out) = run_with(&opts);
    println!("{out}\n{}", report.summary);
    assert_eq!(report.summary.fault, None);
    assert_eq!(report.summary.cycles.len(), 1, "{}", report.summary);
    assert!(
        report.summary.cycles[0].cycle_ms > 30_000,
        "{}",
        report.summary
    );
    assert_eq!(
        out.matches("no longer matches the scene").count(),
        1,
        "{out}"
    );
    assert!(out.contains("Run `hrc-station background` again"), "{out}");
    std::fs::remove_dir_all(log.parent().unwrap()).unwrap();
}

#[test]
fn a_reference_file_of_the_room_is_used_and_a_bad_one_stops_the_sim_before_it_starts() {
    use hrc_station::setup::reference::Reference;
    use hrc_station::setup::reference_file::save_reference;
    let log = temp_log("background-file");
    let dir = log.parent().unwrap().to_path_buf();
    // A file of another size than the simulated camera's 320 × 240.
    let small = dir.join("small.png");
    save_reference(
        &small,
        &Reference {
            width: 64,
            height: 48,
            rgb: vec![128; 64 * 48 * 3],
        },
    )
    .unwrap();
    let corrupt = dir.join("corrupt.png");
    std::fs::write(&corrupt, b"\x89PNG\r\n\x1a\nnot really").unwrap();
    for (file, what) in [
        (small, "is 64×48, the camera's frames are 320×240"),
        (corrupt, "is not a readable PNG image"),
        (dir.join("none.png"), "none.png"),
    ] {
        let opts = SimOptions {
            background: SimBackground::File(file.clone()),
            ..options(1, 4, &log)
        };
        let mut out = Vec::new();
        let err = run_sim(&opts, &mut out).expect_err("an error");
        let msg = err.to_string();
        assert!(
            msg.contains(what) && msg.contains("hrc-station background"),
            "{msg}"
        );
        // Before the servos were set up and the log opened.
        let out = String::from_utf8(out).unwrap();
        assert!(!out.contains("servo"), "{out}");
        assert!(!log.exists(), "{}", log.display());
    }
    // A file of the right size is used.
    let good = dir.join("good.png");
    save_reference(
        &good,
        &Reference {
            width: 320,
            height: 240,
            rgb: vec![90; 320 * 240 * 3],
        },
    )
    .unwrap();
    let opts = SimOptions {
        background: SimBackground::File(good),
        ..options(1, 4, &log)
    };
    let (report, out) = run_with(&opts);
    assert_eq!(report.summary.cycles.len(), 1);
    assert!(out.contains("good.png (320×240)"), "{out}");
    std::fs::remove_dir_all(&dir).unwrap();
}
