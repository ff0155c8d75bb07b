//! Byte-exact vectors from `docs/robot.md` §1.7 (e-Manual Protocol 2.0 examples and this
//! robot's packets), decoder robustness, and encode/decode round trips.

use super::consts::{inst, BROADCAST_ID};
use super::*;
use alloc::vec;
use alloc::vec::Vec;
use hex_literal::hex;
use proptest::prelude::*;

fn enc(i: &Instruction<'_>) -> Vec<u8> {
    let mut out = [0u8; 512];
    let n = encode(i, &mut out).expect("encodes");
    out[..n].to_vec()
}

fn status(id: u8, err: u8, params: &[u8]) -> Vec<u8> {
    let mut out = [0u8; 512];
    let n = encode_status(id, StatusError(err), params, &mut out).expect("encodes");
    out[..n].to_vec()
}

/// (id, ERR byte, params) of a decoded status packet.
type Owned3 = (u8, u8, Vec<u8>);

/// Decode every status packet in `bytes`.
fn statuses(bytes: &[u8]) -> Vec<Result<Owned3, DecodeError>> {
    let mut d = Decoder::default();
    d.push(bytes);
    let mut v = Vec::new();
    while let Some(r) = d.poll_packet() {
        v.push(r.map(|p| (p.id, p.error.0, p.params.to_vec())));
    }
    v
}

fn instructions(bytes: &[u8]) -> Vec<Owned3> {
    let mut d = Decoder::default();
    d.push(bytes);
    let mut v = Vec::new();
    while let Some(r) = d.poll_instruction() {
        let p = r.expect("valid instruction");
        v.push((p.id, p.instruction, p.params.to_vec()));
    }
    v
}

// ---- manual examples (XM430-W210, model 1030, fw 38) ----

#[test]
fn manual_ping() {
    assert_eq!(
        enc(&Instruction::Ping { id: 1 }),
        hex!("FF FF FD 00 01 03 00 01 19 4E")
    );
    assert_eq!(
        enc(&Instruction::Ping { id: BROADCAST_ID }),
        hex!("FF FF FD 00 FE 03 00 01 31 42")
    );
    assert_eq!(
        status(1, 0, &hex!("06 04 26")),
        hex!("FF FF FD 00 01 07 00 55 00 06 04 26 65 5D")
    );
    assert_eq!(
        status(2, 0, &hex!("06 04 26")),
        hex!("FF FF FD 00 02 07 00 55 00 06 04 26 6F 6D")
    );
    assert_eq!(
        statuses(&hex!("FF FF FD 00 01 07 00 55 00 06 04 26 65 5D")),
        vec![Ok((1, 0, vec![0x06, 0x04, 0x26]))]
    );
}

#[test]
fn manual_read_write_reboot() {
    assert_eq!(
        enc(&Instruction::Read {
            id: 1,
            address: 132,
            length: 4
        }),
        hex!("FF FF FD 00 01 07 00 02 84 00 04 00 1D 15")
    );
    assert_eq!(
        statuses(&hex!("FF FF FD 00 01 08 00 55 00 A6 00 00 00 8C C0")),
        vec![Ok((1, 0, 166u32.to_le_bytes().to_vec()))]
    );
    assert_eq!(
        enc(&Instruction::Write {
            id: 1,
            address: 116,
            data: &512u32.to_le_bytes()
        }),
        hex!("FF FF FD 00 01 09 00 03 74 00 00 02 00 00 CA 89")
    );
    assert_eq!(status(1, 0, &[]), hex!("FF FF FD 00 01 04 00 55 00 A1 0C"));
    assert_eq!(
        statuses(&hex!("FF FF FD 00 01 04 00 55 00 A1 0C")),
        vec![Ok((1, 0, vec![]))]
    );
    assert_eq!(
        enc(&Instruction::Reboot { id: 1 }),
        hex!("FF FF FD 00 01 03 00 08 2F 4E")
    );
}

#[test]
fn manual_group_instructions() {
    assert_eq!(
        enc(&Instruction::SyncRead {
            address: 132,
            length: 4,
            ids: &[1, 2]
        }),
        hex!("FF FF FD 00 FE 09 00 82 84 00 04 00 01 02 CE FA")
    );
    assert_eq!(
        statuses(&hex!("FF FF FD 00 02 08 00 55 00 1F 08 00 00 BA BE")),
        vec![Ok((2, 0, 2079u32.to_le_bytes().to_vec()))]
    );
    let (a, b) = (150u32.to_le_bytes(), 170u32.to_le_bytes());
    assert_eq!(
        enc(&Instruction::SyncWrite {
            address: 116,
            length: 4,
            entries: &[
                SyncWriteEntry { id: 1, data: &a },
                SyncWriteEntry { id: 2, data: &b }
            ],
        }),
        hex!("FF FF FD 00 FE 11 00 83 74 00 04 00 01 96 00 00 00 02 AA 00 00 00 82 87")
    );
    assert_eq!(
        enc(&Instruction::BulkRead {
            entries: &[
                BulkReadEntry {
                    id: 1,
                    address: 144,
                    length: 2
                },
                BulkReadEntry {
                    id: 2,
                    address: 146,
                    length: 1
                },
            ],
        }),
        hex!("FF FF FD 00 FE 0D 00 92 01 90 00 02 00 02 92 00 01 00 1A 05")
    );
    assert_eq!(
        enc(&Instruction::FastSyncRead {
            address: 132,
            length: 4,
            ids: &[3, 7, 4]
        }),
        hex!("FF FF FD 00 FE 0A 00 8A 84 00 04 00 03 07 04 20 F2")
    );
}

#[test]
fn manual_fast_sync_read_reply() {
    let bytes = hex!(
        "FF FF FD 00 FE 19 00 55 00 03 A6 00 00 00 84 08 00 07 1F 08 00 00 16 CA 00 04 FF 03 00 00 D1 9E"
    );
    let mut d = Decoder::default();
    d.push(&bytes);
    let p = d.poll_packet().expect("complete").expect("valid");
    assert!(p.is_fast_read());
    let parts: Vec<_> = p
        .fast_read_entries([4, 4, 4])
        .map(|e| e.expect("entry"))
        .collect();
    let ids: Vec<_> = parts.iter().map(|e| e.id).collect();
    let values: Vec<_> = parts
        .iter()
        .map(|e| u32::from_le_bytes(e.data.try_into().expect("4 bytes")))
        .collect();
    assert_eq!(ids, [3, 7, 4]);
    assert_eq!(values, [166, 2079, 1023]);
    assert!(parts.iter().all(|e| e.error.is_ok()));

    let (v0, v1, v2) = (
        166u32.to_le_bytes(),
        2079u32.to_le_bytes(),
        1023u32.to_le_bytes(),
    );
    let entries = [
        FastReadEntry {
            id: 3,
            error: StatusError::OK,
            data: &v0,
        },
        FastReadEntry {
            id: 7,
            error: StatusError::OK,
            data: &v1,
        },
        FastReadEntry {
            id: 4,
            error: StatusError::OK,
            data: &v2,
        },
    ];
    let mut out = [0u8; 64];
    let n = encode_fast_status(&entries, &mut out).expect("fits");
    assert_eq!(&out[..n], &bytes[..]);
    assert_eq!(
        encode_fast_status(&entries, &mut out[..20]),
        Err(EncodeError::BufferTooSmall {
            needed: 32,
            capacity: 20
        })
    );
    // A reply shorter than the lengths asked for is reported, not indexed past.
    let short: Vec<_> = p.fast_read_entries([4, 4, 9]).collect();
    assert!(matches!(
        short.last(),
        Some(Err(DecodeError::FastReadTruncated { .. }))
    ));
}

#[test]
fn bulk_read_replies_from_sim_tests() {
    // dxl-peer test_sim_packets.py: voltage 119 from ID 1, temperature 36 from ID 2.
    assert_eq!(
        status(1, 0, &119u16.to_le_bytes()),
        hex!("FF FF FD 00 01 06 00 55 00 77 00 C3 69")
    );
    assert_eq!(
        status(2, 0, &[36]),
        hex!("FF FF FD 00 02 05 00 55 00 24 8B A9")
    );
}

// ---- this robot (IDs 11-15, model 1020, fw 48) ----

#[test]
fn robot_packets() {
    assert_eq!(
        enc(&Instruction::Ping { id: 11 }),
        hex!("FF FF FD 00 0B 03 00 01 19 C6")
    );
    assert_eq!(
        status(11, 0, &hex!("FC 03 30")),
        hex!("FF FF FD 00 0B 07 00 55 00 FC 03 30 65 E3")
    );
    assert_eq!(
        enc(&Instruction::Write {
            id: 11,
            address: 64,
            data: &[1]
        }),
        hex!("FF FF FD 00 0B 06 00 03 40 00 01 7B 6C")
    );
    assert_eq!(
        enc(&Instruction::Write {
            id: 11,
            address: 116,
            data: &2048u32.to_le_bytes()
        }),
        hex!("FF FF FD 00 0B 09 00 03 74 00 00 08 00 00 C0 49")
    );
    assert_eq!(
        enc(&Instruction::SyncRead {
            address: 132,
            length: 4,
            ids: &[11, 12, 13, 14, 15]
        }),
        hex!("FF FF FD 00 FE 0C 00 82 84 00 04 00 0B 0C 0D 0E 0F 32 16")
    );
    assert_eq!(
        status(11, 0, &2048u32.to_le_bytes()),
        hex!("FF FF FD 00 0B 08 00 55 00 00 08 00 00 DC 07")
    );
    let v = 2048u32.to_le_bytes();
    let entries: Vec<_> = (11..=15)
        .map(|id| SyncWriteEntry { id, data: &v })
        .collect();
    assert_eq!(
        enc(&Instruction::SyncWrite { address: 116, length: 4, entries: &entries }),
        hex!("FF FF FD 00 FE 20 00 83 74 00 04 00 0B 00 08 00 00 0C 00 08 00 00 0D 00 08 00 00 0E 00 08 00 00 0F 00 08 00 00 DC F6")
    );
    assert_eq!(
        enc(&Instruction::Reboot { id: 12 }),
        hex!("FF FF FD 00 0C 03 00 08 2C 2A")
    );
}

#[test]
fn stuffed_write_and_sdk_unstuffed_write() {
    let value = 0xFFFD_FFFFu32.to_le_bytes();
    let stuffed = hex!("FF FF FD 00 01 0A 00 03 14 00 FF FF FD FD FF 23 83");
    assert_eq!(
        enc(&Instruction::Write {
            id: 1,
            address: 20,
            data: &value
        }),
        stuffed
    );
    let mut want = vec![0x14, 0x00];
    want.extend_from_slice(&value);
    assert_eq!(instructions(&stuffed), vec![(1, inst::WRITE, want.clone())]);
    // dynamixel-sdk 4.1.0 sends the same write unstuffed (README quirk 3): frame by LEN.
    let raw = hex!("FF FF FD 00 01 09 00 03 14 00 FF FF FD FF AD 05");
    assert_eq!(instructions(&raw), vec![(1, inst::WRITE, want)]);
    // A status carrying those bytes comes back stuffed and decodes to the value.
    let st = status(15, 0, &value);
    assert_eq!(
        st,
        hex!("FF FF FD 00 0F 09 00 55 00 FF FF FD FD FF 09 0C")
            .to_vec()
            .tap_crc()
    );
    assert_eq!(statuses(&st), vec![Ok((15, 0, value.to_vec()))]);
}

/// Recompute the CRC of a hand-written packet (the status above is not in the manual).
trait TapCrc {
    fn tap_crc(self) -> Vec<u8>;
}
impl TapCrc for Vec<u8> {
    fn tap_crc(mut self) -> Vec<u8> {
        let n = self.len() - 2;
        let c = crc::crc16(&self[..n]).to_le_bytes();
        self[n..].copy_from_slice(&c);
        self
    }
}

#[test]
fn status_error_is_typed() {
    let bytes = status(13, 0x87, &[]);
    let mut d = Decoder::default();
    d.push(&bytes);
    let p = d.poll_packet().expect("complete").expect("valid");
    assert!(p.error.alert());
    assert_eq!(p.error.number(), Some(ErrorNumber::Access));
}

// ---- decoder robustness ----

#[test]
fn resync_after_garbage() {
    let ping = hex!("FF FF FD 00 0B 07 00 55 00 FC 03 30 65 E3");
    let mut bytes = hex!("00 13 FF FD FF FF 37 FF FF FD").to_vec();
    bytes.extend_from_slice(&ping);
    bytes.extend_from_slice(&hex!("AA BB"));
    bytes.extend_from_slice(&ping);
    let got = statuses(&bytes);
    assert_eq!(
        got,
        vec![
            Ok((11, 0, vec![0xFC, 0x03, 0x30])),
            Ok((11, 0, vec![0xFC, 0x03, 0x30]))
        ]
    );
}

#[test]
fn byte_by_byte_and_header_split() {
    let ping = hex!("FF FF FD 00 0B 07 00 55 00 FC 03 30 65 E3");
    let mut d = Decoder::default();
    let mut seen = 0;
    for b in [0x12, 0xFF].iter().chain(ping.iter()) {
        d.push(&[*b]);
        while let Some(r) = d.poll_packet() {
            let p = r.expect("valid");
            assert_eq!(p.params, &[0xFC, 0x03, 0x30]);
            seen += 1;
        }
    }
    assert_eq!(seen, 1);
    assert_eq!(d.skipped_bytes(), 2);
}

#[test]
fn truncated_packet_waits() {
    let ping = hex!("FF FF FD 00 0B 07 00 55 00 FC 03 30 65 E3");
    for cut in 0..ping.len() {
        let mut d = Decoder::default();
        d.push(&ping[..cut]);
        assert!(d.poll_packet().is_none(), "cut at {cut}");
        d.push(&ping[cut..]);
        assert!(matches!(d.poll_packet(), Some(Ok(_))), "cut at {cut}");
        assert!(d.poll_packet().is_none());
    }
}

#[test]
fn bad_crc_then_good_packet() {
    let mut bad = hex!("FF FF FD 00 0B 07 00 55 00 FC 03 30 65 E3").to_vec();
    bad[13] ^= 0x01;
    let mut bytes = bad.clone();
    bytes.extend_from_slice(&hex!("FF FF FD 00 01 04 00 55 00 A1 0C"));
    let got = statuses(&bytes);
    assert_eq!(got.len(), 2);
    assert_eq!(
        got[0],
        Err(DecodeError::BadCrc {
            id: 11,
            expected: 0xE365,
            actual: 0xE265
        })
    );
    assert_eq!(got[1], Ok((1, 0, vec![])));
}

#[test]
fn bad_lengths_are_rejected_before_indexing() {
    // LEN 2 (too short for anything), LEN 0xFFFF (longer than the buffer), then a status
    // with LEN 3 (no ERR byte) and a good packet.
    let mut bytes = hex!("FF FF FD 00 01 02 00 55 00").to_vec();
    bytes.extend_from_slice(&hex!("FF FF FD 00 01 FF FF 55"));
    let short = hex!("FF FF FD 00 01 03 00 55 00 00").to_vec().tap_crc();
    bytes.extend_from_slice(&short);
    bytes.extend_from_slice(&hex!("FF FF FD 00 01 04 00 55 00 A1 0C"));
    let got = statuses(&bytes);
    let max = (Decoder::DEFAULT_CAPACITY - 7) as u16;
    assert_eq!(
        got,
        vec![
            Err(DecodeError::BadLength {
                id: 1,
                len: 2,
                min: 3,
                max
            }),
            Err(DecodeError::BadLength {
                id: 1,
                len: 0xFFFF,
                min: 3,
                max
            }),
            Err(DecodeError::BadLength {
                id: 1,
                len: 3,
                min: 4,
                max
            }),
            Ok((1, 0, vec![])),
        ]
    );
}

#[test]
fn buffer_full_drops_oldest_and_recovers() {
    let mut d = Decoder::new(32);
    d.push(&[0x11; 40]);
    assert_eq!(
        d.poll_packet(),
        Some(Err(DecodeError::BufferFull {
            dropped: 8,
            capacity: 32
        }))
    );
    assert!(d.poll_packet().is_none());
    d.push(&[0x22; 30]);
    d.push(&hex!("FF FF FD 00 01 04 00 55 00 A1 0C"));
    assert!(matches!(
        d.poll_packet(),
        Some(Err(DecodeError::BufferFull { .. }))
    ));
    let p = d.poll_packet().expect("complete").expect("valid");
    assert_eq!((p.id, p.params), (1, &[][..]));
    assert!(d.buffered() == 0);
}

#[test]
fn instruction_and_status_are_separated() {
    let mut bytes = enc(&Instruction::Ping { id: 11 });
    bytes.extend_from_slice(&status(11, 0, &hex!("FC 03 30")));
    assert_eq!(statuses(&bytes), vec![Ok((11, 0, vec![0xFC, 0x03, 0x30]))]);
    assert_eq!(instructions(&bytes), vec![(11, inst::PING, vec![])]);
}

#[test]
fn encode_errors() {
    let mut small = [0u8; 9];
    assert_eq!(
        encode(&Instruction::Ping { id: 1 }, &mut small),
        Err(EncodeError::BufferTooSmall {
            needed: 10,
            capacity: 9
        })
    );
    let mut out = [0u8; 64];
    assert_eq!(
        encode(&Instruction::Ping { id: 253 }, &mut out),
        Err(EncodeError::InvalidId {
            id: 253,
            broadcast_ok: true
        })
    );
    assert_eq!(
        encode(
            &Instruction::SyncRead {
                address: 0,
                length: 1,
                ids: &[1, 0xFE]
            },
            &mut out
        ),
        Err(EncodeError::InvalidId {
            id: 0xFE,
            broadcast_ok: false
        })
    );
    assert_eq!(
        encode(
            &Instruction::SyncWrite {
                address: 116,
                length: 4,
                entries: &[SyncWriteEntry {
                    id: 1,
                    data: &[1, 2]
                }]
            },
            &mut out
        ),
        Err(EncodeError::LengthMismatch {
            id: 1,
            expected: 4,
            actual: 2
        })
    );
    let big = vec![0u8; 70_000];
    let mut huge = vec![0u8; 80_000];
    assert!(matches!(
        encode(
            &Instruction::Write {
                id: 1,
                address: 0,
                data: &big
            },
            &mut huge
        ),
        Err(EncodeError::TooLong { .. })
    ));
}

#[test]
fn request_parsing_rejects_bad_shapes() {
    let pkt = |instruction, params: &'static [u8]| InstructionPacket {
        id: 1,
        instruction,
        params,
    };
    assert!(matches!(
        pkt(inst::READ, &[1, 2, 3]).request(),
        Err(DecodeError::BadParams { len: 3, .. })
    ));
    assert!(matches!(
        pkt(inst::WRITE, &[1]).request(),
        Err(DecodeError::BadParams { .. })
    ));
    assert!(matches!(
        pkt(inst::SYNC_WRITE, &[116, 0, 4, 0, 11, 1]).request(),
        Err(DecodeError::BadParams { .. })
    ));
    assert!(matches!(
        pkt(inst::BULK_READ, &[1, 2, 3]).request(),
        Err(DecodeError::BadParams { .. })
    ));
    assert!(matches!(
        pkt(inst::BULK_WRITE, &[1, 116, 0, 4, 0, 1]).request(),
        Err(DecodeError::BadParams { .. })
    ));
    assert_eq!(
        pkt(0x77, &[]).request(),
        Ok(Request::Unknown { code: 0x77 })
    );
    assert_eq!(
        pkt(inst::FACTORY_RESET, &[]).request(),
        Ok(Request::FactoryReset { option: 0xFF })
    );
}

// ---- round trips ----

/// An owned instruction, so proptest can generate one and the test can borrow it.
#[derive(Debug, Clone)]
enum Owned {
    Ping(u8),
    Read(u8, u16, u16),
    Write(u8, u16, Vec<u8>),
    RegWrite(u8, u16, Vec<u8>),
    Action(u8),
    FactoryReset(u8, ResetMode),
    Reboot(u8),
    Clear(u8),
    SyncRead(u16, u16, Vec<u8>, bool),
    SyncWrite(u16, u16, Vec<(u8, Vec<u8>)>),
    BulkRead(Vec<BulkReadEntry>, bool),
    BulkWrite(Vec<(u8, u16, Vec<u8>)>),
}

fn stuffy_bytes(max: usize) -> impl Strategy<Value = Vec<u8>> {
    proptest::collection::vec(
        prop_oneof![Just(0xFFu8), Just(0xFD), Just(0x00), any::<u8>()],
        0..max,
    )
}

fn target() -> impl Strategy<Value = u8> {
    prop_oneof![0u8..=252, Just(BROADCAST_ID)]
}

fn owned() -> impl Strategy<Value = Owned> {
    let id = 0u8..=252;
    prop_oneof![
        target().prop_map(Owned::Ping),
        (target(), any::<u16>(), any::<u16>()).prop_map(|(i, a, l)| Owned::Read(i, a, l)),
        (target(), any::<u16>(), stuffy_bytes(40)).prop_map(|(i, a, d)| Owned::Write(i, a, d)),
        (target(), any::<u16>(), stuffy_bytes(40)).prop_map(|(i, a, d)| Owned::RegWrite(i, a, d)),
        target().prop_map(Owned::Action),
        (
            target(),
            prop_oneof![
                Just(ResetMode::All),
                Just(ResetMode::KeepId),
                Just(ResetMode::KeepIdAndBaud)
            ]
        )
            .prop_map(|(i, m)| Owned::FactoryReset(i, m)),
        target().prop_map(Owned::Reboot),
        target().prop_map(Owned::Clear),
        (
            any::<u16>(),
            any::<u16>(),
            proptest::collection::vec(id.clone(), 0..10),
            any::<bool>()
        )
            .prop_map(|(a, l, ids, f)| Owned::SyncRead(a, l, ids, f)),
        (any::<u16>(), 0u16..8).prop_flat_map(|(a, l)| {
            proptest::collection::vec(
                (
                    0u8..=252,
                    stuffy_bytes(1).prop_flat_map(move |_| {
                        proptest::collection::vec(
                            prop_oneof![Just(0xFFu8), Just(0xFD), any::<u8>()],
                            usize::from(l),
                        )
                    }),
                ),
                0..6,
            )
            .prop_map(move |e| Owned::SyncWrite(a, l, e))
        }),
        (
            proptest::collection::vec(
                (id.clone(), any::<u16>(), any::<u16>()).prop_map(|(id, address, length)| {
                    BulkReadEntry {
                        id,
                        address,
                        length,
                    }
                }),
                0..6
            ),
            any::<bool>()
        )
            .prop_map(|(e, f)| Owned::BulkRead(e, f)),
        proptest::collection::vec((id, any::<u16>(), stuffy_bytes(12)), 0..5)
            .prop_map(Owned::BulkWrite),
    ]
}

fn encode_owned(o: &Owned) -> Vec<u8> {
    let sync_entries: Vec<SyncWriteEntry<'_>>;
    let bulk_entries: Vec<BulkWriteEntry<'_>>;
    let i = match o {
        Owned::Ping(id) => Instruction::Ping { id: *id },
        Owned::Read(id, a, l) => Instruction::Read {
            id: *id,
            address: *a,
            length: *l,
        },
        Owned::Write(id, a, d) => Instruction::Write {
            id: *id,
            address: *a,
            data: d,
        },
        Owned::RegWrite(id, a, d) => Instruction::RegWrite {
            id: *id,
            address: *a,
            data: d,
        },
        Owned::Action(id) => Instruction::Action { id: *id },
        Owned::FactoryReset(id, m) => Instruction::FactoryReset { id: *id, mode: *m },
        Owned::Reboot(id) => Instruction::Reboot { id: *id },
        Owned::Clear(id) => Instruction::Clear { id: *id },
        Owned::SyncRead(a, l, ids, false) => Instruction::SyncRead {
            address: *a,
            length: *l,
            ids,
        },
        Owned::SyncRead(a, l, ids, true) => Instruction::FastSyncRead {
            address: *a,
            length: *l,
            ids,
        },
        Owned::SyncWrite(a, l, e) => {
            sync_entries = e
                .iter()
                .map(|(id, data)| SyncWriteEntry { id: *id, data })
                .collect();
            Instruction::SyncWrite {
                address: *a,
                length: *l,
                entries: &sync_entries,
            }
        }
        Owned::BulkRead(e, false) => Instruction::BulkRead { entries: e },
        Owned::BulkRead(e, true) => Instruction::FastBulkRead { entries: e },
        Owned::BulkWrite(e) => {
            bulk_entries = e
                .iter()
                .map(|(id, address, data)| BulkWriteEntry {
                    id: *id,
                    address: *address,
                    data,
                })
                .collect();
            Instruction::BulkWrite {
                entries: &bulk_entries,
            }
        }
    };
    enc(&i)
}

fn check_request(o: &Owned, id: u8, r: &Request<'_>) -> bool {
    match (o, r) {
        (Owned::Ping(i), Request::Ping)
        | (Owned::Action(i), Request::Action)
        | (Owned::Reboot(i), Request::Reboot) => *i == id,
        (Owned::Read(i, a, l), Request::Read { address, length }) => {
            (*i, *a, *l) == (id, *address, *length)
        }
        (Owned::Write(i, a, d), Request::Write { address, data })
        | (Owned::RegWrite(i, a, d), Request::RegWrite { address, data }) => {
            (*i, *a, &d[..]) == (id, *address, *data)
        }
        (Owned::FactoryReset(i, m), Request::FactoryReset { option }) => {
            *i == id && m.code() == *option
        }
        (Owned::Clear(i), Request::Clear { params }) => {
            *i == id && *params == consts::CLEAR_MULTI_TURN
        }
        (
            Owned::SyncRead(a, l, ids, false),
            Request::SyncRead {
                address,
                length,
                ids: got,
            },
        )
        | (
            Owned::SyncRead(a, l, ids, true),
            Request::FastSyncRead {
                address,
                length,
                ids: got,
            },
        ) => id == BROADCAST_ID && (*a, *l, &ids[..]) == (*address, *length, *got),
        (
            Owned::SyncWrite(a, l, e),
            Request::SyncWrite {
                address,
                length,
                entries,
            },
        ) => {
            let got: Vec<_> = entries.clone().map(|(i, d)| (i, d.to_vec())).collect();
            id == BROADCAST_ID && (*a, *l) == (*address, *length) && got == *e
        }
        (Owned::BulkRead(e, false), Request::BulkRead { entries })
        | (Owned::BulkRead(e, true), Request::FastBulkRead { entries }) => {
            entries.clone().collect::<Vec<_>>() == *e
        }
        (Owned::BulkWrite(e), Request::BulkWrite { entries }) => {
            let got: Vec<_> = entries
                .clone()
                .map(|b| (b.id, b.address, b.data.to_vec()))
                .collect();
            got == *e
        }
        _ => false,
    }
}

proptest! {
    #[test]
    fn instruction_round_trip(o in owned(), garbage in proptest::collection::vec(0u8..0xF0, 0..20)) {
        let bytes = encode_owned(&o);
        let mut d = Decoder::default();
        d.push(&garbage);
        d.push(&bytes);
        let p = d.poll_instruction().expect("complete").expect("valid");
        let r = p.request().expect("parses");
        prop_assert!(check_request(&o, p.id, &r), "{:?} vs {:?}", o, r);
        prop_assert!(d.poll_instruction().is_none());
    }

    #[test]
    fn status_round_trip(id in 0u8..=252, err in any::<u8>(), params in stuffy_bytes(60),
                         split in any::<prop::sample::Index>()) {
        let bytes = status(id, err, &params);
        let cut = split.index(bytes.len() + 1);
        let mut d = Decoder::default();
        d.push(&bytes[..cut]);
        let early = d.poll_packet().map(|r| r.map(|p| p.params.to_vec()));
        d.push(&bytes[cut..]);
        let got = match early {
            Some(r) => r,
            None => d.poll_packet().expect("complete").map(|p| p.params.to_vec()),
        };
        prop_assert_eq!(got, Ok(params));
    }

    #[test]
    fn arbitrary_bytes_never_panic(chunks in proptest::collection::vec(
        proptest::collection::vec(prop_oneof![Just(0xFFu8), Just(0xFD), Just(0x00), Just(0x55), any::<u8>()], 0..80), 0..12),
        cap in 16usize..300) {
        let mut d = Decoder::new(cap);
        for c in &chunks {
            d.push(c);
            while let Some(r) = d.poll_packet() {
                if let Ok(p) = r {
                    prop_assert!(p.params.len() + 11 <= cap);
                    for e in p.fast_read_entries(core::iter::repeat(4)) {
                        let _ = e;
                    }
                }
            }
            prop_assert!(d.buffered() <= d.capacity());
            while let Some(r) = d.poll_instruction() {
                if let Ok(p) = r {
                    let _ = p.request();
                }
            }
        }
    }

    #[test]
    fn garbage_without_headers_is_skipped(garbage in proptest::collection::vec(0u8..0xFD, 0..200)) {
        let mut bytes = garbage.clone();
        bytes.extend_from_slice(&hex!("FF FF FD 00 01 04 00 55 00 A1 0C"));
        prop_assert_eq!(statuses(&bytes), vec![Ok((1, 0, vec![]))]);
    }
}
