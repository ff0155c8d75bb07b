//! Faults in the middle of a simulated cycle: an e-stop, a pulled bus cable and a servo
//! alert. Each must stop the arm where it is and file nothing the operator did not confirm;
//! a result confirmed before the fault is in the log.

use std::path::{Path, PathBuf};

use hrc_core::arm::{ticks_to_rad, ArmLimits};
use hrc_core::planner::Fault;
use hrc_station::config::StationConfig;
use hrc_station::log::read_log;
use hrc_station::sim::{
    parse_fault, run_sim, CameraSim, FaultKind, FaultWhen, SimBackground, SimFault, SimOptions,
    SimReport,
};

fn temp_log(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hrc-simfault-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir.join("log.jsonl")
}

fn run(fault: SimFault, log: &Path) -> (SimReport, String) {
    let opts = SimOptions {
        cycles: 6,
        seed: 5,
        log: log.to_path_buf(),
        config: StationConfig::from_toml(Path::new("(defaults)"), "").unwrap(),
        camera: CameraSim::default(),
        fault: Some(fault),
        verbose: false,
        bus: None,
        skin_calibration: None,
        calibrate: false,
        background: SimBackground::None,
        light_change_ms: None,
    };
    let mut out = Vec::new();
    let report = run_sim(&opts, &mut out).unwrap();
    (report, String::from_utf8(out).unwrap())
}

/// The run stopped in a fault during cycle `c`, every finished cycle before it filed only
/// what was meant, and the log holds the finished cycles' results plus, for a fault after
/// the confirmation, that cycle's confirmed result — nothing else.
fn check_safe(report: &SimReport, log: &Path, confirmed_in_fault_cycle: bool) -> u32 {
    let s = &report.summary;
    let (cycle, _) = s.fault.clone().expect("the fault ended the run");
    assert!(cycle >= 2, "{s}");
    assert!(
        s.cycles.iter().all(|c| c.cycle < cycle),
        "no cycle finished after the fault"
    );
    for c in &s.cycles {
        if let Some(f) = c.filed {
            assert_eq!(Some(f), c.intended);
        }
    }
    let records = read_log(log).unwrap().records;
    let mut expected: Vec<u64> = s
        .cycles
        .iter()
        .filter(|c| c.filed.is_some())
        .map(|c| u64::from(c.cycle))
        .collect();
    if confirmed_in_fault_cycle {
        expected.push(u64::from(cycle));
    }
    let on_disk: Vec<u64> = records.iter().map(|r| r.cycle).collect();
    assert_eq!(on_disk, expected);
    // The arm was left inside its joint limits.
    let limits = ArmLimits::default();
    for (j, t) in report.final_ticks.iter().take(4).enumerate() {
        let q = ticks_to_rad(*t);
        assert!(
            q >= limits.min_rad[j] - 0.01 && q <= limits.max_rad[j] + 0.01,
            "joint {j}: {q}"
        );
    }
    cycle
}

#[test]
fn an_estop_during_the_answer_stops_safe_and_files_nothing() {
    let log = temp_log("estop");
    let fault = SimFault {
        kind: FaultKind::EStop,
        from_cycle: 2,
        when: FaultWhen::MaterialPrompt,
        after_ms: 600,
    };
    let (report, out) = run(fault, &log);
    assert!(
        matches!(report.summary.fault, Some((_, Fault::EStop))),
        "{out}"
    );
    assert!(out.contains("E-STOP"), "{out}");
    check_safe(&report, &log, false);
    // Torque is kept: an arm holding an object does not drop it.
    assert!(report.torque_on);
    std::fs::remove_dir_all(log.parent().unwrap()).unwrap();
}

#[test]
fn an_estop_while_placing_keeps_the_logged_result() {
    let log = temp_log("estop-place");
    let fault = SimFault {
        kind: FaultKind::EStop,
        from_cycle: 2,
        when: FaultWhen::PlaceMove,
        after_ms: 300,
    };
    let (report, out) = run(fault, &log);
    assert!(
        matches!(report.summary.fault, Some((_, Fault::EStop))),
        "{out}"
    );
    // The result was confirmed, written and fsynced before the arm moved to place it.
    check_safe(&report, &log, true);
    std::fs::remove_dir_all(log.parent().unwrap()).unwrap();
}

#[test]
fn a_pulled_bus_cable_mid_cycle_stops_safe_and_files_nothing() {
    let log = temp_log("disconnect");
    let fault = SimFault {
        kind: FaultKind::Disconnect,
        from_cycle: 2,
        when: FaultWhen::MaterialPrompt,
        after_ms: 600,
    };
    let (report, out) = run(fault, &log);
    assert!(
        matches!(report.summary.fault, Some((_, Fault::BusLost))),
        "{out}"
    );
    assert!(out.contains("disconnected"), "{out}");
    check_safe(&report, &log, false);
    std::fs::remove_dir_all(log.parent().unwrap()).unwrap();
}

#[test]
fn a_servo_alert_mid_cycle_stops_safe_and_files_nothing() {
    let log = temp_log("alert");
    let fault = SimFault {
        kind: FaultKind::ServoAlert { id: 13 },
        from_cycle: 2,
        when: FaultWhen::MaterialPrompt,
        after_ms: 600,
    };
    let (report, out) = run(fault, &log);
    assert!(
        matches!(report.summary.fault, Some((_, Fault::ServoAlert { .. }))),
        "{out}"
    );
    check_safe(&report, &log, false);
    std::fs::remove_dir_all(log.parent().unwrap()).unwrap();
}

#[test]
fn fault_specs_parse() {
    assert_eq!(
        parse_fault("estop:3").unwrap(),
        SimFault {
            kind: FaultKind::EStop,
            from_cycle: 3,
            when: FaultWhen::MaterialPrompt,
            after_ms: 600
        }
    );
    assert_eq!(
        parse_fault("disconnect:2:place").unwrap().when,
        FaultWhen::PlaceMove
    );
    assert_eq!(
        parse_fault("alert@14:1").unwrap().kind,
        FaultKind::ServoAlert { id: 14 }
    );
    for bad in [
        "",
        "estop",
        "estop:x",
        "boom:1",
        "alert@x:1",
        "estop:1:later",
        "estop:1:place:2",
    ] {
        assert!(parse_fault(bad).is_err(), "{bad:?}");
    }
}
