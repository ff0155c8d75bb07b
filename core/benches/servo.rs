//! Servo codec throughput: encoding the station's per-cycle Sync Write (5 servos × Goal
//! Position) and decoding a stream of status packets as they arrive from the bus.
//!
//! `cargo bench -p hrc-core --bench servo` prints time per iteration with MiB/s (bytes)
//! and elements/s (packets) for each case.

use criterion::{black_box, criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use hrc_core::servo::{encode, encode_status, Decoder, Instruction, StatusError, SyncWriteEntry};
use std::time::Duration;

fn sync_write_5(c: &mut Criterion) {
    let goals: Vec<[u8; 4]> = (0..5)
        .map(|k: i32| (1800 + 100 * k).to_le_bytes())
        .collect();
    let entries: Vec<SyncWriteEntry<'_>> = goals
        .iter()
        .zip(11u8..)
        .map(|(g, id)| SyncWriteEntry { id, data: g })
        .collect();
    let instruction = Instruction::SyncWrite {
        address: 116,
        length: 4,
        entries: &entries,
    };
    let mut out = [0u8; 64];
    let len = encode(&instruction, &mut out).unwrap_or(0);
    assert_eq!(len, 39, "robot.md §4.1: 39 bytes");

    let mut group = c.benchmark_group("encode_sync_write_5");
    for (name, throughput) in [
        ("bytes", Throughput::Bytes(len as u64)),
        ("packets", Throughput::Elements(1)),
    ] {
        group.throughput(throughput);
        group.bench_function(BenchmarkId::from_parameter(name), |b| {
            b.iter(|| encode(black_box(&instruction), black_box(&mut out)))
        });
    }
    group.finish();
}

/// 1000 status packets: position replies (15 bytes), current+velocity+position replies
/// (21 bytes) and some that need byte stuffing, concatenated as one byte stream.
fn status_stream() -> (Vec<u8>, u64) {
    let mut stream = Vec::new();
    let mut out = [0u8; 64];
    let mut count = 0;
    for k in 0..1000u32 {
        let id = 11 + (k % 5) as u8;
        let params: Vec<u8> = match k % 10 {
            0 => vec![0xFF, 0xFF, 0xFD, 0xFF],
            1..=3 => {
                let mut v = (k as i16).to_le_bytes().to_vec();
                v.extend_from_slice(&(k as i32).to_le_bytes());
                v.extend_from_slice(&(2048 + k as i32).to_le_bytes());
                v
            }
            _ => (2048 + k as i32).to_le_bytes().to_vec(),
        };
        if let Ok(n) = encode_status(id, StatusError::OK, &params, &mut out) {
            stream.extend_from_slice(&out[..n]);
            count += 1;
        }
    }
    (stream, count)
}

fn decode_stream(c: &mut Criterion) {
    let (stream, count) = status_stream();
    let mut group = c.benchmark_group("decode_status_stream_1000");
    for (name, throughput) in [
        ("bytes", Throughput::Bytes(stream.len() as u64)),
        ("packets", Throughput::Elements(count)),
    ] {
        group.throughput(throughput);
        group.bench_function(BenchmarkId::from_parameter(name), |b| {
            let mut decoder = Decoder::default();
            b.iter(|| {
                let mut seen = 0u64;
                // 64-byte reads, like a USB adapter's packets.
                for chunk in black_box(&stream).chunks(64) {
                    decoder.push(chunk);
                    while let Some(p) = decoder.poll_packet() {
                        seen += u64::from(p.is_ok());
                    }
                }
                assert_eq!(seen, count);
                seen
            })
        });
    }
    group.finish();
}

fn config() -> Criterion {
    Criterion::default()
        .measurement_time(Duration::from_secs(3))
        .warm_up_time(Duration::from_secs(1))
}

criterion_group! { name = benches; config = config(); targets = sync_write_5, decode_stream }
criterion_main!(benches);
