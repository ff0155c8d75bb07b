//! The same loop with a different plug-in: the synthetic operator drives servos over a real
//! serial port (the simulator on a pty, `hrc-station sim-bus`) on the wall clock — what
//! `hrc-station run` does with the camera swapped for the synthetic operator.

mod servo_util;

use servo_util::{temp_link, Peer};
use std::process::Command;

#[test]
fn one_cycle_over_a_serial_port_on_the_wall_clock() {
    let link = temp_link("simserial");
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_hrc-station"));
    cmd.args(["sim-bus", "--pty", "--link"]).arg(&link);
    let peer = Peer::start(cmd, link);
    let log = std::env::temp_dir().join(format!("hrc-simserial-{}.jsonl", std::process::id()));
    let _ = std::fs::remove_file(&log);
    let out = Command::new(env!("CARGO_BIN_EXE_hrc-station"))
        .args(["sim", "--cycles", "1", "--seed", "3", "--log"])
        .arg(&log)
        .arg("--bus")
        .arg(&peer.link)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    println!("{text}{}", String::from_utf8_lossy(&out.stderr));
    assert!(out.status.success(), "exit {:?}", out.status);
    let line = text
        .lines()
        .find(|l| l.starts_with("cycle   1:"))
        .expect("cycle line");
    assert!(line.contains("meant RC/5"), "{line}");
    assert!(text.contains("filed ≠ meant: 0"), "{text}");
    let records = hrc_station::log::read_log(&log).unwrap().records;
    if line.contains("filed RC/5") {
        assert_eq!(records.len(), 1);
        assert_eq!(records[0].cycle, 1);
    } else {
        assert!(line.contains("unresolved") && records.is_empty(), "{line}");
    }
    let _ = std::fs::remove_file(&log);
}
