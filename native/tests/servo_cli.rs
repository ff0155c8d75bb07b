//! `hrc-station bus scan` and `sim-bus` as a user runs them: against the simulator's pty,
//! a port that does not exist, and a bus where nobody answers.

mod servo_util;

use servo_util::{temp_link, Peer};
use std::process::Command;

fn station() -> Command {
    Command::new(env!("CARGO_BIN_EXE_hrc-station"))
}

fn sim_bus(args: &[&str]) -> Peer {
    let link = temp_link("cli");
    let mut cmd = station();
    cmd.args(["sim-bus", "--pty", "--link"])
        .arg(&link)
        .args(args);
    Peer::start(cmd, link)
}

#[test]
fn scan_lists_simulated_servos() {
    let peer = sim_bus(&["--inject", "13:0x20", "--start-pos", "3072"]);
    // Twice in a row: the simulator keeps its slave open so clients can reopen the pty.
    for _ in 0..2 {
        let out = station()
            .args([
                "bus",
                "scan",
                "--ids",
                "8-17",
                "--timeout-ms",
                "250",
                "--bus",
            ])
            .arg(&peer.link)
            .output()
            .expect("run bus scan");
        let stdout = String::from_utf8_lossy(&out.stdout);
        print!("{stdout}");
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let rows: Vec<&str> = stdout.lines().skip(1).collect();
        assert_eq!(rows.len(), 5, "one row per servo");
        for (row, id) in rows.iter().zip(11..) {
            assert!(row.trim_start().starts_with(&format!("{id} ")), "{row}");
            assert!(
                row.contains("1020 XM430-W350") && row.contains(" 48 "),
                "{row}"
            );
            assert!(
                row.contains("3072 (+1.571 rad)")
                    && row.contains("12.0 V")
                    && row.contains("36 °C"),
                "{row}"
            );
        }
        assert!(rows[2].contains("0x20 (overload) [alert]"), "{}", rows[2]);
        assert!(rows[0].ends_with("none"), "{}", rows[0]);
    }
}

#[test]
fn scan_of_absent_port_fails_clearly() {
    let out = station()
        .args(["bus", "scan", "--bus", "/dev/hrc-no-such-port"])
        .output()
        .expect("run");
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("cannot open serial port /dev/hrc-no-such-port"),
        "{err}"
    );
}

#[test]
fn scan_of_silent_bus_fails_clearly() {
    let peer = sim_bus(&["--ids", "40"]);
    let out = station()
        .args(["bus", "scan", "--ids", "0-5", "--timeout-ms", "5", "--bus"])
        .arg(&peer.link)
        .output()
        .expect("run");
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("no servo answered") && err.contains("powered") && err.contains("--baud"),
        "{err}"
    );
}

#[test]
fn sim_bus_requires_pty_and_valid_inject() {
    let out = station().args(["sim-bus"]).output().expect("run");
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--pty"));
    let out = station()
        .args(["sim-bus", "--pty", "--inject", "13"])
        .output()
        .expect("run");
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("ID:BITS"));
}
