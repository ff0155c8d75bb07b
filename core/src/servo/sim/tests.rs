//! The simulated bus against the manual's worked examples and the behaviour `docs/robot.md`
//! describes (access rules, Shutdown, Reboot, profiles).

use super::*;
use crate::servo::control_table::xm430;
use crate::servo::encode::{encode, Instruction, SyncWriteEntry};
use hex_literal::hex;
use proptest::prelude::*;

fn enc(i: &Instruction<'_>) -> Vec<u8> {
    let mut out = [0u8; 256];
    let n = encode(i, &mut out).expect("encodes");
    out[..n].to_vec()
}

fn send(bus: &mut SimBus, now: u64, bytes: &[u8]) -> Vec<u8> {
    let mut tx = Vec::new();
    bus.handle(Millis(now), bytes, &mut tx);
    tx
}

/// (id, ERR, params) of every status in `bytes`.
fn parse(bytes: &[u8]) -> Vec<(u8, u8, Vec<u8>)> {
    let mut d = Decoder::default();
    d.push(bytes);
    let mut v = Vec::new();
    while let Some(r) = d.poll_packet() {
        let p = r.expect("simulator sends valid packets");
        v.push((p.id, p.error.0, p.params.to_vec()));
    }
    v
}

fn manual_bus(ids: &[u8], positions: &[i32]) -> SimBus {
    let mut cfg = SimConfig::with_ids(ids);
    for (s, &p) in cfg.servos.iter_mut().zip(positions) {
        s.model = 1030;
        s.firmware = 38;
        s.start_position = p;
    }
    SimBus::new(cfg)
}

fn write(bus: &mut SimBus, now: u64, id: u8, address: u16, data: &[u8]) -> u8 {
    let r = parse(&send(
        bus,
        now,
        &enc(&Instruction::Write { id, address, data }),
    ));
    assert_eq!(r.len(), 1, "one status for write to {id}@{address}");
    r[0].1
}

fn read(bus: &mut SimBus, now: u64, id: u8, item: &xm430_item::Item) -> i32 {
    let r = parse(&send(
        bus,
        now,
        &enc(&Instruction::Read {
            id,
            address: item.address,
            length: u16::from(item.size),
        }),
    ));
    assert_eq!(r.len(), 1);
    assert_eq!(r[0].1 & 0x7F, 0, "read error");
    item.decode(&r[0].2)
}

mod xm430_item {
    pub(super) use crate::servo::control_table::Item;
}

#[test]
fn manual_examples_byte_for_byte() {
    let mut bus = manual_bus(&[1], &[166]);
    assert_eq!(
        send(&mut bus, 0, &hex!("FF FF FD 00 01 03 00 01 19 4E")),
        hex!("FF FF FD 00 01 07 00 55 00 06 04 26 65 5D")
    );
    assert_eq!(
        send(
            &mut bus,
            0,
            &hex!("FF FF FD 00 01 07 00 02 84 00 04 00 1D 15")
        ),
        hex!("FF FF FD 00 01 08 00 55 00 A6 00 00 00 8C C0")
    );
    assert_eq!(
        send(
            &mut bus,
            0,
            &hex!("FF FF FD 00 01 09 00 03 74 00 00 02 00 00 CA 89")
        ),
        hex!("FF FF FD 00 01 04 00 55 00 A1 0C")
    );
    assert_eq!(
        bus.servo(1).map(|s| s.get(&xm430::GOAL_POSITION)),
        Some(512)
    );

    let mut bus = manual_bus(&[1, 2], &[166, 2079]);
    let mut both = hex!("FF FF FD 00 01 07 00 55 00 06 04 26 65 5D").to_vec();
    both.extend_from_slice(&hex!("FF FF FD 00 02 07 00 55 00 06 04 26 6F 6D"));
    assert_eq!(
        send(&mut bus, 0, &hex!("FF FF FD 00 FE 03 00 01 31 42")),
        both
    );
    let mut sync = hex!("FF FF FD 00 01 08 00 55 00 A6 00 00 00 8C C0").to_vec();
    sync.extend_from_slice(&hex!("FF FF FD 00 02 08 00 55 00 1F 08 00 00 BA BE"));
    assert_eq!(
        send(
            &mut bus,
            0,
            &hex!("FF FF FD 00 FE 09 00 82 84 00 04 00 01 02 CE FA")
        ),
        sync
    );

    let mut bus = manual_bus(&[3, 7, 4], &[166, 2079, 1023]);
    assert_eq!(
        send(&mut bus, 0, &hex!("FF FF FD 00 FE 0A 00 8A 84 00 04 00 03 07 04 20 F2")),
        hex!("FF FF FD 00 FE 19 00 55 00 03 A6 00 00 00 84 08 00 07 1F 08 00 00 16 CA 00 04 FF 03 00 00 D1 9E")
    );
}

#[test]
fn robot_examples_byte_for_byte() {
    let mut bus = SimBus::new(SimConfig::default());
    assert_eq!(
        send(&mut bus, 0, &hex!("FF FF FD 00 0B 03 00 01 19 C6")),
        hex!("FF FF FD 00 0B 07 00 55 00 FC 03 30 65 E3")
    );
    let r = send(
        &mut bus,
        0,
        &hex!("FF FF FD 00 FE 0C 00 82 84 00 04 00 0B 0C 0D 0E 0F 32 16"),
    );
    assert_eq!(
        &r[..15],
        hex!("FF FF FD 00 0B 08 00 55 00 00 08 00 00 DC 07")
    );
    assert_eq!(
        parse(&r).iter().map(|p| p.0).collect::<Vec<_>>(),
        [11, 12, 13, 14, 15]
    );
    // Sync write has no reply but lands.
    let goal = hex!("FF FF FD 00 FE 20 00 83 74 00 04 00 0B 00 08 00 00 0C 00 08 00 00 0D 00 08 00 00 0E 00 08 00 00 0F 00 08 00 00 DC F6");
    assert!(send(&mut bus, 0, &goal).is_empty());
    assert!(bus
        .servos()
        .iter()
        .all(|s| s.get(&xm430::GOAL_POSITION) == 2048));
}

#[test]
fn split_and_garbage_input() {
    let mut bus = SimBus::new(SimConfig::default());
    let mut bytes = hex!("00 FF 12 FF FF FD").to_vec();
    bytes.extend_from_slice(&hex!("FF FF FD 00 0B 03 00 01 19 C6"));
    let mut tx = Vec::new();
    for b in &bytes {
        bus.handle(Millis(0), &[*b], &mut tx);
    }
    assert_eq!(tx, hex!("FF FF FD 00 0B 07 00 55 00 FC 03 30 65 E3"));
}

#[test]
fn access_rules() {
    let mut bus = SimBus::new(SimConfig::default());
    // Read-only item, partial item, range, undefined address, EEPROM with torque on, limit.
    assert_eq!(write(&mut bus, 0, 11, 132, &[0, 0, 0, 0]), 0x07);
    assert_eq!(write(&mut bus, 0, 11, 116, &[0, 8]), 0x05);
    assert_eq!(write(&mut bus, 0, 11, 64, &[2]), 0x04);
    assert_eq!(write(&mut bus, 0, 11, 14, &[1]), 0x07);
    assert_eq!(write(&mut bus, 0, 11, 64, &[1]), 0x00);
    assert_eq!(write(&mut bus, 0, 11, 11, &[3]), 0x07);
    assert_eq!(write(&mut bus, 0, 11, 116, &5000i32.to_le_bytes()), 0x06);
    assert_eq!(write(&mut bus, 0, 11, 104, &300i32.to_le_bytes()), 0x06);
    // Nothing of a refused write lands (all or nothing): 112..=119 with a bad goal.
    let mut both = 100u32.to_le_bytes().to_vec();
    both.extend_from_slice(&5000i32.to_le_bytes());
    assert_eq!(write(&mut bus, 0, 11, 112, &both), 0x06);
    assert_eq!(read(&mut bus, 0, 11, &xm430::PROFILE_VELOCITY), 0);
    // Read past the table.
    let r = parse(&send(
        &mut bus,
        0,
        &enc(&Instruction::Read {
            id: 11,
            address: 660,
            length: 4,
        }),
    ));
    assert_eq!(r[0].1, 0x07);
    // Unknown instruction.
    let mut raw = hex!("FF FF FD 00 0B 03 00 77 00 00").to_vec();
    let n = raw.len() - 2;
    let c = crate::servo::crc::crc16(&raw[..n]).to_le_bytes();
    raw[n..].copy_from_slice(&c);
    assert_eq!(parse(&send(&mut bus, 0, &raw))[0].1, 0x02);
    // Action without Reg Write.
    assert_eq!(
        parse(&send(&mut bus, 0, &enc(&Instruction::Action { id: 11 })))[0].1,
        0x02
    );
}

#[test]
fn crc_error_reply_only_for_live_ids() {
    let mut bus = SimBus::new(SimConfig::default());
    let mut bad = enc(&Instruction::Ping { id: 12 });
    bad[9] ^= 0xFF;
    assert_eq!(parse(&send(&mut bus, 0, &bad)), vec![(12, 0x03, vec![])]);
    let mut bad = enc(&Instruction::Ping { id: 1 });
    bad[9] ^= 0xFF;
    assert!(send(&mut bus, 0, &bad).is_empty());
    assert_eq!(bus.stats().rejected, 2);
}

#[test]
fn sdk_unstuffed_write_and_stuffed_reply() {
    let mut bus = SimBus::new(SimConfig::with_ids(&[1]));
    // dynamixel-sdk 4.1.0's Homing Offset = 0xFFFDFFFF write, unstuffed.
    let r = send(
        &mut bus,
        0,
        &hex!("FF FF FD 00 01 09 00 03 14 00 FF FF FD FF AD 05"),
    );
    assert_eq!(parse(&r), vec![(1, 0, vec![])]);
    let r = send(
        &mut bus,
        0,
        &enc(&Instruction::Read {
            id: 1,
            address: 20,
            length: 4,
        }),
    );
    assert!(
        r.windows(5).any(|w| w == [0xFF, 0xFF, 0xFD, 0xFD, 0xFF]),
        "reply is stuffed"
    );
    assert_eq!(parse(&r), vec![(1, 0, vec![0xFF, 0xFF, 0xFD, 0xFF])]);
}

#[test]
fn broadcast_and_status_return_level() {
    let mut bus = SimBus::new(SimConfig::default());
    assert!(send(
        &mut bus,
        0,
        &enc(&Instruction::Write {
            id: BROADCAST_ID,
            address: 65,
            data: &[1]
        })
    )
    .is_empty());
    assert!(bus.servos().iter().all(|s| s.memory()[65] == 1));
    assert!(send(
        &mut bus,
        0,
        &enc(&Instruction::Read {
            id: BROADCAST_ID,
            address: 65,
            length: 1
        })
    )
    .is_empty());
    // The level applies to the very write that sets it (as dxl-peer's simulator does).
    assert!(send(
        &mut bus,
        0,
        &enc(&Instruction::Write {
            id: 12,
            address: 68,
            data: &[0]
        })
    )
    .is_empty());
    assert!(send(
        &mut bus,
        0,
        &enc(&Instruction::Read {
            id: 12,
            address: 65,
            length: 1
        })
    )
    .is_empty());
    assert!(send(
        &mut bus,
        0,
        &enc(&Instruction::Write {
            id: 12,
            address: 65,
            data: &[0]
        })
    )
    .is_empty());
    assert_eq!(
        parse(&send(&mut bus, 0, &enc(&Instruction::Ping { id: 12 }))).len(),
        1
    );
    // A sync read skips a missing ID and a level-0 servo.
    let r = send(
        &mut bus,
        0,
        &enc(&Instruction::SyncRead {
            address: 65,
            length: 1,
            ids: &[1, 11, 12, 13],
        }),
    );
    assert_eq!(parse(&r).iter().map(|p| p.0).collect::<Vec<_>>(), [11, 13]);
}

#[test]
fn reg_write_action_and_bulk() {
    let mut bus = SimBus::new(SimConfig::default());
    let r = send(
        &mut bus,
        0,
        &enc(&Instruction::RegWrite {
            id: 11,
            address: 65,
            data: &[1],
        }),
    );
    assert_eq!(parse(&r), vec![(11, 0, vec![])]);
    assert_eq!(read(&mut bus, 0, 11, &xm430::REGISTERED_INSTRUCTION), 1);
    assert_eq!(bus.servo(11).map(|s| s.memory()[65]), Some(0));
    assert!(send(&mut bus, 0, &enc(&Instruction::Action { id: BROADCAST_ID })).is_empty());
    assert_eq!(bus.servo(11).map(|s| s.memory()[65]), Some(1));
    assert_eq!(read(&mut bus, 0, 11, &xm430::REGISTERED_INSTRUCTION), 0);

    let entries = [
        BulkWriteEntryOwned(12, 65, vec![1]),
        BulkWriteEntryOwned(13, 112, 77u32.to_le_bytes().to_vec()),
    ];
    let b: Vec<_> = entries
        .iter()
        .map(|e| crate::servo::encode::BulkWriteEntry {
            id: e.0,
            address: e.1,
            data: &e.2,
        })
        .collect();
    assert!(send(&mut bus, 0, &enc(&Instruction::BulkWrite { entries: &b })).is_empty());
    let items = [
        BulkReadEntry {
            id: 12,
            address: 65,
            length: 1,
        },
        BulkReadEntry {
            id: 13,
            address: 112,
            length: 4,
        },
        BulkReadEntry {
            id: 14,
            address: 144,
            length: 2,
        },
    ];
    let r = parse(&send(
        &mut bus,
        0,
        &enc(&Instruction::BulkRead { entries: &items }),
    ));
    assert_eq!(
        r,
        vec![
            (12, 0, vec![1]),
            (13, 0, vec![77, 0, 0, 0]),
            (14, 0, vec![120, 0])
        ]
    );
    let r = send(
        &mut bus,
        0,
        &enc(&Instruction::FastBulkRead { entries: &items }),
    );
    let mut d = Decoder::default();
    d.push(&r);
    let p = d.poll_packet().expect("one packet").expect("valid");
    let parts: Vec<_> = p
        .fast_read_entries([1, 4, 2])
        .map(|e| e.map(|e| (e.id, e.data.to_vec())))
        .collect();
    assert_eq!(
        parts,
        vec![
            Ok((12, vec![1])),
            Ok((13, vec![77, 0, 0, 0])),
            Ok((14, vec![120, 0]))
        ]
    );
}

struct BulkWriteEntryOwned(u8, u16, Vec<u8>);

#[test]
fn trapezoidal_motion_reaches_goal_without_overshoot() {
    let mut bus = SimBus::new(SimConfig::default());
    assert_eq!(write(&mut bus, 0, 11, 108, &50u32.to_le_bytes()), 0);
    assert_eq!(write(&mut bus, 0, 11, 112, &200u32.to_le_bytes()), 0);
    assert_eq!(write(&mut bus, 0, 11, 64, &[1]), 0);
    assert_eq!(write(&mut bus, 0, 11, 116, &3048i32.to_le_bytes()), 0);
    let mut last = 2048.0;
    let mut peak_vel = 0;
    let mut done_at = None;
    for t in (10..=3000).step_by(10) {
        bus.advance(Millis(t));
        let s = bus.servo(11).expect("servo 11");
        let p = s.position();
        assert!(
            p >= last - 1e-9 && p <= 3048.0 + 1e-9,
            "monotonic, no overshoot at {t}: {p}"
        );
        last = p;
        peak_vel = peak_vel.max(s.get(&xm430::PRESENT_VELOCITY));
        if t == 100 {
            // 50 units = 10,729 rev/min²: after 0.1 s at most ~0.298 rev/s ~ 73 units.
            let v = s.get(&xm430::PRESENT_VELOCITY);
            assert!(v > 0 && v < 200, "still accelerating at 100 ms: {v}");
            assert_eq!(s.get(&xm430::MOVING), 1);
            assert_eq!(s.get(&xm430::MOVING_STATUS) & 0x32, 0x32);
        }
        if done_at.is_none()
            && s.get(&xm430::PRESENT_POSITION) == 3048
            && s.get(&xm430::MOVING) == 0
        {
            done_at = Some(t);
        }
    }
    assert!(
        (199..=201).contains(&peak_vel),
        "cruise at Profile Velocity: {peak_vel}"
    );
    // 1000 pulses at 200 units (3.127 rev/s = 12,807 pulses/s) plus ramps: ~0.3–0.9 s.
    let t = done_at.expect("reached");
    assert!((300..1200).contains(&t), "arrival time {t}");
    let s = bus.servo(11).expect("servo 11");
    assert_eq!(s.get(&xm430::MOVING_STATUS) & 0x01, 0x01, "in position");
}

#[test]
fn time_based_profile() {
    let mut bus = SimBus::new(SimConfig::default());
    assert_eq!(write(&mut bus, 0, 12, 10, &[4]), 0);
    assert_eq!(write(&mut bus, 0, 12, 108, &200u32.to_le_bytes()), 0);
    assert_eq!(write(&mut bus, 0, 12, 112, &1000u32.to_le_bytes()), 0);
    assert_eq!(write(&mut bus, 0, 12, 64, &[1]), 0);
    assert_eq!(write(&mut bus, 1000, 12, 116, &1048i32.to_le_bytes()), 0);
    bus.advance(Millis(1500));
    let mid = bus.servo(12).map(|s| s.position()).unwrap_or_default();
    assert!((mid - 1548.0).abs() < 1.0, "half way at half time: {mid}");
    bus.advance(Millis(2000));
    assert_eq!(
        bus.servo(12).map(|s| s.get(&xm430::PRESENT_POSITION)),
        Some(1048)
    );
}

#[test]
fn goal_without_torque_does_nothing_and_torque_on_reseeds() {
    let mut bus = SimBus::new(SimConfig::default());
    assert_eq!(write(&mut bus, 0, 13, 116, &1000i32.to_le_bytes()), 0);
    bus.advance(Millis(2000));
    assert_eq!(read(&mut bus, 2000, 13, &xm430::PRESENT_POSITION), 2048);
    assert_eq!(write(&mut bus, 2000, 13, 64, &[1]), 0);
    assert_eq!(read(&mut bus, 2000, 13, &xm430::GOAL_POSITION), 2048);
}

#[test]
fn injected_overload_shutdown_and_reboot() {
    let mut cfg = SimConfig::default();
    cfg.injections.push(Injection {
        id: 13,
        bits: HardwareError::OVERLOAD,
        at: Millis(500),
    });
    let mut bus = SimBus::new(cfg);
    assert_eq!(write(&mut bus, 0, 13, 64, &[1]), 0);
    bus.advance(Millis(499));
    assert_eq!(
        parse(&send(&mut bus, 499, &enc(&Instruction::Ping { id: 13 })))[0].1,
        0x00
    );
    let r = parse(&send(&mut bus, 500, &enc(&Instruction::Ping { id: 13 })));
    assert_eq!(r[0].1, 0x80, "alert bit");
    assert_eq!(read(&mut bus, 500, 13, &xm430::HARDWARE_ERROR_STATUS), 0x20);
    assert_eq!(read(&mut bus, 500, 13, &xm430::TORQUE_ENABLE), 0);
    assert_eq!(
        write(&mut bus, 500, 13, 64, &[1]),
        0x81,
        "Result Fail + alert"
    );
    // Reboot: status first (still with alert), then silence, then a clean servo.
    let r = parse(&send(&mut bus, 600, &enc(&Instruction::Reboot { id: 13 })));
    assert_eq!(r, vec![(13, 0x80, vec![])]);
    assert!(send(&mut bus, 650, &enc(&Instruction::Ping { id: 13 })).is_empty());
    assert_eq!(
        parse(&send(&mut bus, 700, &enc(&Instruction::Ping { id: 13 })))[0].1,
        0
    );
    assert_eq!(read(&mut bus, 700, 13, &xm430::HARDWARE_ERROR_STATUS), 0);
    assert_eq!(write(&mut bus, 700, 13, 64, &[1]), 0);
    // A non-shutdown bit (input voltage) alerts but keeps torque.
    assert!(bus.inject(13, HardwareError::INPUT_VOLTAGE));
    assert_eq!(read(&mut bus, 700, 13, &xm430::TORQUE_ENABLE), 1);
    assert!(!bus.inject(99, HardwareError::OVERLOAD));
}

#[test]
fn reboot_keeps_eeprom_and_resets_ram() {
    let mut bus = SimBus::new(SimConfig::default());
    assert_eq!(write(&mut bus, 0, 14, 9, &[0]), 0);
    assert_eq!(write(&mut bus, 0, 14, 112, &33u32.to_le_bytes()), 0);
    assert_eq!(
        parse(&send(&mut bus, 0, &enc(&Instruction::Reboot { id: 14 }))).len(),
        1
    );
    assert_eq!(read(&mut bus, 200, 14, &xm430::RETURN_DELAY_TIME), 0);
    assert_eq!(read(&mut bus, 200, 14, &xm430::PROFILE_VELOCITY), 0);
}

#[test]
fn factory_reset_and_clear() {
    let mut bus = SimBus::new(SimConfig::default());
    assert_eq!(write(&mut bus, 0, 15, 9, &[0]), 0);
    let r = parse(&send(
        &mut bus,
        0,
        &enc(&Instruction::FactoryReset {
            id: 15,
            mode: crate::servo::ResetMode::KeepId,
        }),
    ));
    assert_eq!(r, vec![(15, 0, vec![])]);
    assert_eq!(read(&mut bus, 0, 15, &xm430::RETURN_DELAY_TIME), 250);
    assert!(send(
        &mut bus,
        0,
        &enc(&Instruction::FactoryReset {
            id: BROADCAST_ID,
            mode: crate::servo::ResetMode::All
        })
    )
    .is_empty());
    assert_eq!(
        parse(&send(&mut bus, 0, &enc(&Instruction::Clear { id: 15 }))),
        vec![(15, 0, vec![])]
    );
}

#[test]
fn indirect_address_maps_data() {
    let mut bus = SimBus::new(SimConfig::default());
    // Indirect Address 1 -> Present Position low byte (132).
    assert_eq!(write(&mut bus, 0, 11, 168, &132u16.to_le_bytes()), 0);
    let r = parse(&send(
        &mut bus,
        0,
        &enc(&Instruction::Read {
            id: 11,
            address: 224,
            length: 1,
        }),
    ));
    assert_eq!(r, vec![(11, 0, vec![0x00])]);
    assert_eq!(write(&mut bus, 0, 11, 168, &65u16.to_le_bytes()), 0);
    assert_eq!(write(&mut bus, 0, 11, 224, &[1]), 0);
    assert_eq!(bus.servo(11).map(|s| s.memory()[65]), Some(1));
}

#[test]
fn sync_write_instruction_helper() {
    let mut bus = SimBus::new(SimConfig::default());
    let v = 1500i32.to_le_bytes();
    let e = [
        SyncWriteEntry { id: 11, data: &v },
        SyncWriteEntry { id: 99, data: &v },
    ];
    assert!(send(
        &mut bus,
        0,
        &enc(&Instruction::SyncWrite {
            address: 116,
            length: 4,
            entries: &e
        })
    )
    .is_empty());
    assert_eq!(
        bus.servo(11).map(|s| s.get(&xm430::GOAL_POSITION)),
        Some(1500)
    );
}

proptest! {
    #[test]
    fn arbitrary_input_never_panics_and_replies_decode(
        chunks in proptest::collection::vec(proptest::collection::vec(
            prop_oneof![Just(0xFFu8), Just(0xFD), Just(0x00), Just(0xFE), Just(0x0B), any::<u8>()], 0..64), 0..10),
        valid in proptest::collection::vec(0u8..6, 0..6),
    ) {
        let mut bus = SimBus::new(SimConfig::default());
        let mut tx = Vec::new();
        for (k, c) in chunks.iter().enumerate() {
            bus.handle(Millis(k as u64 * 7), c, &mut tx);
        }
        for (k, v) in valid.iter().enumerate() {
            let i = match v {
                0 => Instruction::Ping { id: 11 },
                1 => Instruction::Read { id: 12, address: 132, length: 4 },
                2 => Instruction::Write { id: 13, address: 65, data: &[1] },
                3 => Instruction::SyncRead { address: 132, length: 4, ids: &[11, 12] },
                4 => Instruction::FastSyncRead { address: 0, length: 3, ids: &[14, 15] },
                _ => Instruction::Reboot { id: 14 },
            };
            bus.handle(Millis(1000 + k as u64 * 500), &enc(&i), &mut tx);
        }
        let mut d = Decoder::new(8192);
        d.push(&tx);
        while let Some(r) = d.poll_packet() {
            prop_assert!(r.is_ok(), "{:?}", r);
        }
    }
}

#[test]
fn configured_operating_mode_and_model() {
    let mut cfg = SimConfig::default();
    if let Some(g) = cfg.servos.last_mut() {
        g.operating_mode = 5;
        g.start_position = 1000;
    }
    let mut bus = SimBus::new(cfg);
    assert_eq!(read(&mut bus, 0, 15, &xm430::OPERATING_MODE), 5);
    assert_eq!(read(&mut bus, 0, 15, &xm430::PRESENT_POSITION), 1000);
    assert_eq!(read(&mut bus, 0, 14, &xm430::OPERATING_MODE), 3);
    // Mode 5 is multi-turn: goals beyond 0..4095 are accepted.
    assert_eq!(write(&mut bus, 0, 15, 116, &5000i32.to_le_bytes()), 0);
}
