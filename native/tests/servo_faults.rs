//! The driver on the in-process simulated bus, with injected transport faults: bad CRC,
//! dropped bytes, extra garbage, silence, alert bit, wrong ID, disconnect. Each must give
//! its typed error (or, for recoverable garbage, success) and never a panic.

use hrc_station::bus::driver;
use hrc_station::bus::serial;
use hrc_station::bus::sim_port;

use driver::{Driver, DriverError};
use hrc_core::servo::control_table::xm430;
use hrc_core::servo::sim::SimConfig;
use hrc_core::servo::{crc, BulkReadEntry, BulkWriteEntry, ErrorNumber, HardwareError};
use proptest::prelude::*;
use serial::{Port, PortError};
use sim_port::SimPort;
use std::io;
use std::time::{Duration, Instant};

/// Reboot silence: long, so "silent while rebooting" holds even if this thread is
/// descheduled for a while on a loaded machine.
const REBOOT_MS: u64 = 400;

/// What to do to the next reply.
#[derive(Debug, Clone, PartialEq)]
enum Fault {
    None,
    /// Flip a bit of the last CRC byte.
    FlipCrc,
    /// Lose the last `n` bytes.
    Drop(usize),
    /// Lose byte `k` in the middle.
    DropAt(usize),
    /// Garbage before and after the reply.
    Garbage(Vec<u8>),
    /// The reply never comes.
    Swallow,
    /// The reply claims another ID (with a valid CRC).
    ChangeId(u8),
    /// The device disappears.
    Disconnect,
    /// Arbitrary corruption: (position, xor) pairs.
    Mangle(Vec<(usize, u8)>),
}

/// A [`Port`] that damages replies of the simulated bus.
struct FaultyPort {
    inner: SimPort,
    fault: Fault,
    pending: Vec<u8>,
}

impl FaultyPort {
    fn new() -> FaultyPort {
        FaultyPort {
            inner: SimPort::new(SimConfig {
                reboot_ms: REBOOT_MS,
                ..SimConfig::default()
            })
            .with_margin(Duration::from_millis(3)),
            fault: Fault::None,
            pending: Vec::new(),
        }
    }
}

fn fix_crc(pkt: &mut [u8]) {
    let n = pkt.len() - 2;
    let c = crc::crc16(&pkt[..n]).to_le_bytes();
    pkt[n..].copy_from_slice(&c);
}

impl Port for FaultyPort {
    fn write_all(&mut self, bytes: &[u8]) -> Result<(), PortError> {
        self.inner.write_all(bytes)?;
        let mut reply = Vec::new();
        let mut buf = [0u8; 512];
        loop {
            let n = self.inner.read(&mut buf, Instant::now())?;
            if n == 0 {
                break;
            }
            reply.extend_from_slice(&buf[..n]);
        }
        match &self.fault {
            Fault::None | Fault::Disconnect => {}
            Fault::FlipCrc => {
                if let Some(b) = reply.last_mut() {
                    *b ^= 0x10;
                }
            }
            Fault::Drop(n) => reply.truncate(reply.len().saturating_sub(*n)),
            Fault::DropAt(k) => {
                if *k < reply.len() {
                    reply.remove(*k);
                }
            }
            Fault::Garbage(g) => {
                let mut v = g.clone();
                v.extend_from_slice(&reply);
                v.extend_from_slice(g);
                reply = v;
            }
            Fault::Swallow => reply.clear(),
            Fault::ChangeId(id) => {
                if reply.len() > 6 {
                    reply[4] = *id;
                    fix_crc(&mut reply);
                }
            }
            Fault::Mangle(edits) => {
                for &(pos, x) in edits {
                    if !reply.is_empty() {
                        let i = pos % reply.len();
                        reply[i] ^= x;
                    }
                }
            }
        }
        self.pending.extend_from_slice(&reply);
        Ok(())
    }

    fn read(&mut self, buf: &mut [u8], deadline: Instant) -> Result<usize, PortError> {
        if self.fault == Fault::Disconnect {
            return Err(PortError::Disconnected {
                path: "faulty".into(),
                reason: io::Error::from_raw_os_error(5),
            });
        }
        if self.pending.is_empty() {
            std::thread::sleep(deadline.saturating_duration_since(Instant::now()));
            return Ok(0);
        }
        // Deliver in small pieces, as a USB adapter does.
        let n = buf.len().min(self.pending.len()).min(7);
        buf[..n].copy_from_slice(&self.pending[..n]);
        self.pending.drain(..n);
        Ok(n)
    }

    fn discard_input(&mut self) -> Result<(), PortError> {
        self.pending.clear();
        self.inner.discard_input()
    }

    fn baud(&self) -> u32 {
        self.inner.baud()
    }

    fn latency_margin(&self) -> Duration {
        self.inner.latency_margin()
    }

    fn name(&self) -> String {
        "faulty in-process bus".into()
    }
}

fn driver() -> Driver<FaultyPort> {
    Driver::new(FaultyPort::new())
}

fn set_fault(d: &mut Driver<FaultyPort>, f: Fault) {
    d.port_mut().fault = f;
}

#[test]
fn clean_bus_round_trips() {
    let mut d = driver();
    for id in 11..=15 {
        let p = d.ping(id).expect("ping");
        assert_eq!((p.model, p.firmware), (1020, 48));
    }
    d.write_item(11, &xm430::LED, 1).expect("write");
    assert_eq!(d.read_item(11, &xm430::LED).expect("read"), 1);
    let goal = 2100i32.to_le_bytes();
    d.sync_write(116, &[(12, &goal[..]), (13, &goal[..])])
        .expect("sync write");
    let got = d.sync_read(116, 4, &[12, 13]).expect("sync read");
    assert_eq!(got, vec![goal.to_vec(), goal.to_vec()]);
    let fast = d
        .fast_sync_read(116, 4, &[12, 13, 11])
        .expect("fast sync read");
    assert_eq!(
        fast,
        vec![goal.to_vec(), goal.to_vec(), 0i32.to_le_bytes().to_vec()]
    );
    d.bulk_write(&[
        BulkWriteEntry {
            id: 14,
            address: 65,
            data: &[1],
        },
        BulkWriteEntry {
            id: 15,
            address: 112,
            data: &[9, 0, 0, 0],
        },
    ])
    .expect("bulk write");
    let got = d
        .bulk_read(&[
            BulkReadEntry {
                id: 14,
                address: 65,
                length: 1,
            },
            BulkReadEntry {
                id: 15,
                address: 112,
                length: 4,
            },
        ])
        .expect("bulk read");
    assert_eq!(got, vec![vec![1], vec![9, 0, 0, 0]]);
    d.reboot(12).expect("reboot");
    assert!(
        matches!(d.ping(12), Err(DriverError::Timeout { id: 12, .. })),
        "silent while rebooting"
    );
    std::thread::sleep(Duration::from_millis(REBOOT_MS + 20));
    d.ping(12).expect("back after reboot");
}

#[test]
fn servo_error_status_is_typed() {
    let mut d = driver();
    d.write_item(11, &xm430::TORQUE_ENABLE, 1)
        .expect("torque on");
    match d.write_item(11, &xm430::OPERATING_MODE, 3) {
        Err(DriverError::Status {
            id: 11,
            error: ErrorNumber::Access,
            alert: false,
        }) => {}
        other => panic!("expected Access Error, got {other:?}"),
    }
    match d.write_item(11, &xm430::GOAL_POSITION, 9000) {
        Err(DriverError::Status {
            error: ErrorNumber::DataLimit,
            ..
        }) => {}
        other => panic!("expected Data Limit Error, got {other:?}"),
    }
}

#[test]
fn missing_id_times_out() {
    let mut d = driver();
    assert!(matches!(d.ping(1), Err(DriverError::Timeout { id: 1, .. })));
    assert!(matches!(
        d.read(7, 132, 4),
        Err(DriverError::Timeout { id: 7, .. })
    ));
    // A sync read stops at the first servo that does not answer.
    assert!(matches!(
        d.sync_read(132, 4, &[11, 3, 12]),
        Err(DriverError::Timeout { id: 3, .. })
    ));
    // A fast reply without the missing servo's part.
    assert!(matches!(
        d.fast_sync_read(132, 4, &[11, 12, 4]),
        Err(DriverError::Timeout { id: 4, .. })
    ));
    d.ping(11).expect("bus fine afterwards");
}

#[test]
fn bad_crc() {
    let mut d = driver();
    set_fault(&mut d, Fault::FlipCrc);
    match d.ping(11) {
        Err(DriverError::Crc { id: 11, .. }) => {}
        other => panic!("expected CRC error, got {other:?}"),
    }
    set_fault(&mut d, Fault::None);
    d.ping(11).expect("recovers");
}

#[test]
fn dropped_bytes_time_out() {
    let mut d = driver();
    set_fault(&mut d, Fault::Drop(3));
    assert!(matches!(
        d.read(11, 132, 4),
        Err(DriverError::Timeout { id: 11, .. })
    ));
    // A byte lost in the middle: the frame its LEN announces never completes.
    set_fault(&mut d, Fault::DropAt(9));
    assert!(matches!(
        d.read(11, 132, 4),
        Err(DriverError::Timeout { id: 11, .. })
    ));
    // A bit flipped in the ID byte: the CRC check catches it.
    set_fault(&mut d, Fault::Mangle(vec![(4, 0x01)]));
    assert!(matches!(
        d.read(11, 132, 4),
        Err(DriverError::Crc { id: 10, .. })
    ));
    set_fault(&mut d, Fault::None);
    assert_eq!(
        d.read_item(11, &xm430::PRESENT_POSITION).expect("recovers"),
        2048
    );
}

#[test]
fn garbage_is_skipped() {
    let mut d = driver();
    set_fault(
        &mut d,
        Fault::Garbage(vec![0x00, 0xFF, 0xFF, 0xFD, 0x13, 0xFF, 0x55]),
    );
    assert_eq!(
        d.read_item(13, &xm430::PRESENT_POSITION).expect("resyncs"),
        2048
    );
    assert_eq!(
        d.sync_read(132, 4, &[11, 12, 13]).expect("resyncs").len(),
        3
    );
}

#[test]
fn silence_times_out_with_computed_deadline() {
    let mut d = driver();
    set_fault(&mut d, Fault::Swallow);
    let t0 = Instant::now();
    match d.read(11, 132, 4) {
        Err(DriverError::Timeout { id: 11, timeout }) => {
            // 14 + 15 bytes at 1 Mbps = 0.29 ms, + 3 ms margin + 0.5 ms return delay.
            assert!(
                timeout >= Duration::from_micros(3_700) && timeout < Duration::from_millis(5),
                "{timeout:?}"
            );
        }
        other => panic!("expected timeout, got {other:?}"),
    }
    assert!(t0.elapsed() >= Duration::from_millis(3));
}

#[test]
fn alert_bit() {
    let mut d = driver();
    assert!(d
        .port_mut()
        .inner
        .bus_mut()
        .inject(13, HardwareError::OVERLOAD));
    match d.ping(13) {
        Err(DriverError::Alert { id: 13 }) => {}
        other => panic!("expected alert, got {other:?}"),
    }
    assert_eq!(
        d.hardware_error(13).expect("readable"),
        HardwareError::OVERLOAD
    );
    let st = d.ping_status(13).expect("raw status");
    assert!(st.error.alert());
    match d.write_item(13, &xm430::TORQUE_ENABLE, 1) {
        Err(DriverError::Status {
            id: 13,
            error: ErrorNumber::ResultFail,
            alert: true,
        }) => {}
        other => panic!("expected Result Fail with alert, got {other:?}"),
    }
    d.reboot(13).map_or_else(
        |e| assert!(matches!(e, DriverError::Alert { id: 13 })),
        |()| panic!("alert on reboot status"),
    );
    std::thread::sleep(Duration::from_millis(REBOOT_MS + 20));
    d.ping(13).expect("clean after reboot");
}

#[test]
fn wrong_id() {
    let mut d = driver();
    set_fault(&mut d, Fault::ChangeId(42));
    match d.ping(11) {
        Err(DriverError::WrongId {
            expected: 11,
            actual: 42,
        }) => {}
        other => panic!("expected wrong ID, got {other:?}"),
    }
}

#[test]
fn disconnect() {
    let mut d = driver();
    set_fault(&mut d, Fault::Disconnect);
    assert!(matches!(d.ping(11), Err(DriverError::Disconnected(_))));
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    /// Whatever happens to the reply bytes, the driver returns (data or a typed error).
    #[test]
    fn corrupted_replies_never_panic(edits in proptest::collection::vec((any::<usize>(), 1u8..=255), 1..6),
                                     garbage in proptest::collection::vec(any::<u8>(), 0..20),
                                     which in 0u8..4) {
        let mut d = driver();
        let fault = if garbage.is_empty() { Fault::Mangle(edits) } else { Fault::Garbage(garbage) };
        set_fault(&mut d, fault);
        let _ = match which {
            0 => d.ping(11).map(drop),
            1 => d.read(12, 132, 4).map(drop),
            2 => d.sync_read(132, 4, &[11, 12, 13]).map(drop),
            _ => d.bulk_read(&[BulkReadEntry { id: 14, address: 144, length: 2 }]).map(drop),
        };
        set_fault(&mut d, Fault::None);
        prop_assert!(d.ping(15).is_ok(), "a clean exchange works again");
    }
}
