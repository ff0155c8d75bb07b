//! The official ROBOTIS SDK as master (dxl-peer `sdk_client_check.py`) against this
//! project's simulated bus, `hrc-station sim-bus --pty`. Skipped with a notice when
//! `../shared` or python's `dynamixel_sdk` is absent.

mod servo_util;

use servo_util::{dxl_peer, have_sdk, temp_link, Peer};
use std::process::Command;
use std::sync::Mutex;

/// The SDK busy-polls its port (one core each); two checkers at once on the 2-core CI
/// machine starve the simulators past the SDK's timeouts, so the runs take turns.
static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

/// Run the checker with `args` against a fresh `sim-bus` started with `sim_args`; returns
/// its final "N passed, M failed" line after asserting every check passed.
fn check(sim_args: &[&str], args: &[&str]) -> Option<String> {
    let dir = dxl_peer()?;
    if !have_sdk() {
        return None;
    }
    let _turn = ONE_AT_A_TIME
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    let link = temp_link("simbus");
    let mut sim = Command::new(env!("CARGO_BIN_EXE_hrc-station"));
    sim.args(["sim-bus", "--pty", "--link"])
        .arg(&link)
        .args(sim_args);
    let peer = Peer::start(sim, link);
    let out = Command::new("python3")
        .arg(dir.join("sdk_client_check.py"))
        .arg(&peer.link)
        .args(["--latency-ms", "100"])
        .args(args)
        .output()
        .expect("run sdk_client_check.py");
    let stdout = String::from_utf8_lossy(&out.stdout);
    print!("{stdout}");
    eprint!("{}", String::from_utf8_lossy(&out.stderr));
    let last = stdout.lines().last().unwrap_or_default().to_owned();
    assert!(out.status.success(), "SDK checker failed: {last}");
    assert!(
        last.ends_with(" passed, 0 failed"),
        "unexpected summary {last:?}"
    );
    Some(last)
}

#[test]
fn sdk_checker_extended_passes() {
    if let Some(last) = check(&[], &["--extended"]) {
        // 27 checks in the extended run of sdk_client_check.py as shipped.
        assert_eq!(last, "27 passed, 0 failed");
    }
}

#[test]
fn sdk_checker_hardware_error_passes() {
    if let Some(last) = check(
        &["--inject", "13:0x20"],
        &["--ids", "11,12,14,15", "--expect-hw-error", "13"],
    ) {
        assert_eq!(last, "25 passed, 0 failed");
    }
}
