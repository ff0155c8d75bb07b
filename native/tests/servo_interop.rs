//! The driver against an independent Protocol 2.0 peer: dxl-peer's `sim_servo.py` on a pty
//! (`../shared/tools/dxl-peer`). Skipped with a notice when shared/ or python3 is absent.

use hrc_station::bus::driver;
use hrc_station::bus::serial;
mod servo_util;

use driver::{Driver, DriverConfig, DriverError};
use hrc_core::servo::control_table::xm430;
use hrc_core::servo::{BulkReadEntry, BulkWriteEntry, ErrorNumber, HardwareError};
use serial::SerialPort;
use servo_util::{dxl_peer, temp_link, Peer};
use std::process::Command;
use std::time::{Duration, Instant};

fn python_sim(extra: &[&str]) -> Option<(Peer, Driver<SerialPort>)> {
    let dir = dxl_peer()?;
    if Command::new("python3").arg("--version").output().is_err() {
        println!("SKIP: python3 not found");
        return None;
    }
    let link = temp_link("pysim");
    let mut cmd = Command::new("python3");
    cmd.arg(dir.join("sim_servo.py"))
        .arg("--link")
        .arg(&link)
        .args(extra);
    let peer = Peer::start(cmd, link);
    let port = SerialPort::open(Some(&peer.link), 1_000_000).expect("open the simulator's pty");
    // The Python simulator shares two loaded cores with everything else: give it time
    // (the SDK checker's --latency-ms 100 does the same).
    let config = DriverConfig {
        margin: Duration::from_millis(300),
        ..DriverConfig::for_port(&port)
    };
    Some((peer, Driver::with_config(port, config)))
}

fn wait_positions(d: &mut Driver<SerialPort>, ids: &[u8], goals: &[i32]) -> Vec<i32> {
    let deadline = Instant::now() + Duration::from_secs(10);
    loop {
        let got: Vec<i32> = d
            .sync_read(132, 4, ids)
            .expect("sync read")
            .iter()
            .map(|b| xm430::PRESENT_POSITION.decode(b))
            .collect();
        // Exactly there: a servo a tick short is still moving (the simulator runs on the
        // wall clock, and a loaded machine may read it mid-step).
        if got == goals || Instant::now() > deadline {
            return got;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn ping_read_write_sync_bulk_reboot_missing() {
    let Some((_peer, mut d)) = python_sim(&[]) else {
        return;
    };
    for id in 11..=15 {
        let p = d.ping(id).expect("ping");
        assert_eq!((p.model, p.firmware), (1020, 48), "ID {id}");
    }
    assert_eq!(d.read_item(11, &xm430::MODEL_NUMBER).expect("read"), 1020);

    // Stuffed in both directions: Homing Offset bytes FF FF FD FF.
    d.write_item(15, &xm430::HOMING_OFFSET, -131_073)
        .expect("write stuffed value");
    assert_eq!(
        d.read_item(15, &xm430::HOMING_OFFSET)
            .expect("read stuffed value"),
        -131_073
    );
    d.write_item(15, &xm430::HOMING_OFFSET, 0).expect("restore");

    // Servo errors come back typed.
    d.write_item(11, &xm430::TORQUE_ENABLE, 1)
        .expect("torque on");
    match d.write_item(11, &xm430::OPERATING_MODE, 3) {
        Err(DriverError::Status {
            id: 11,
            error: ErrorNumber::Access,
            ..
        }) => {}
        other => panic!("expected Access Error, got {other:?}"),
    }

    // Sync write goals (torque on via bulk write), then sync read until reached.
    let ids = [11u8, 12, 13, 14, 15];
    let on = [1u8];
    let speed = 300u32.to_le_bytes();
    let mut bulk: Vec<BulkWriteEntry<'_>> = ids
        .iter()
        .map(|&id| BulkWriteEntry {
            id,
            address: 64,
            data: &on,
        })
        .collect();
    bulk.extend(ids.iter().map(|&id| BulkWriteEntry {
        id,
        address: 112,
        data: &speed,
    }));
    d.bulk_write(&bulk).expect("bulk write");
    let goals: Vec<i32> = (0..5).map(|k| 1850 + 100 * k).collect();
    let bytes: Vec<[u8; 4]> = goals.iter().map(|g| g.to_le_bytes()).collect();
    let entries: Vec<(u8, &[u8])> = ids
        .iter()
        .zip(&bytes)
        .map(|(&id, b)| (id, &b[..]))
        .collect();
    d.sync_write(116, &entries).expect("sync write");
    let reached = wait_positions(&mut d, &ids, &goals);
    assert_eq!(reached, goals);
    let fast: Vec<i32> = d
        .fast_sync_read(132, 4, &ids)
        .expect("fast sync read")
        .iter()
        .map(|b| xm430::PRESENT_POSITION.decode(b))
        .collect();
    assert_eq!(fast, goals);

    // Bulk read of mixed items.
    let got = d
        .bulk_read(&[
            BulkReadEntry {
                id: 11,
                address: 132,
                length: 4,
            },
            BulkReadEntry {
                id: 12,
                address: 146,
                length: 1,
            },
            BulkReadEntry {
                id: 13,
                address: 144,
                length: 2,
            },
        ])
        .expect("bulk read");
    assert_eq!(xm430::PRESENT_POSITION.decode(&got[0]), 1850);
    assert_eq!(got[1], vec![36]);
    assert_eq!(got[2], 120u16.to_le_bytes().to_vec());

    // Reboot: status, silence, then torque off.
    d.reboot(12).expect("reboot status");
    let deadline = Instant::now() + Duration::from_secs(3);
    while d.ping(12).is_err() {
        assert!(Instant::now() < deadline, "ID 12 back after reboot");
        std::thread::sleep(Duration::from_millis(30));
    }
    assert_eq!(d.read_item(12, &xm430::TORQUE_ENABLE).expect("read"), 0);

    // Missing ID: a typed timeout, and the bus still works.
    assert!(matches!(d.ping(1), Err(DriverError::Timeout { id: 1, .. })));
    assert!(matches!(
        d.read(1, 64, 1),
        Err(DriverError::Timeout { id: 1, .. })
    ));
    d.ping(11).expect("bus healthy after timeouts");
    for id in ids {
        d.write_item(id, &xm430::TORQUE_ENABLE, 0)
            .expect("torque off");
    }
}

#[test]
fn injected_hardware_error_raises_alert() {
    let Some((_peer, mut d)) = python_sim(&["--inject", "13:0x20"]) else {
        return;
    };
    match d.ping(13) {
        Err(DriverError::Alert { id: 13 }) => {}
        other => panic!("expected alert from ID 13, got {other:?}"),
    }
    assert_eq!(
        d.hardware_error(13).expect("Hardware Error Status"),
        HardwareError::OVERLOAD
    );
    let tq = d.read_status(13, 64, 1).expect("raw read");
    assert!(tq.error.alert());
    assert_eq!(tq.params, vec![0], "torque dropped by Shutdown");
    match d.write_item(13, &xm430::TORQUE_ENABLE, 1) {
        Err(DriverError::Status {
            id: 13,
            error: ErrorNumber::ResultFail,
            alert: true,
        }) => {}
        other => panic!("expected Result Fail, got {other:?}"),
    }
    d.ping(12).expect("other servos unaffected");
}

#[test]
fn peer_exit_is_a_disconnect() {
    let Some((mut peer, mut d)) = python_sim(&[]) else {
        return;
    };
    d.ping(11).expect("ping");
    peer.stop();
    let mut result = d.ping(11);
    // The first exchange after the hang-up may still just see silence.
    if matches!(result, Err(DriverError::Timeout { .. })) {
        result = d.ping(11);
    }
    assert!(
        matches!(result, Err(DriverError::Disconnected(_))),
        "got {result:?}"
    );
}
