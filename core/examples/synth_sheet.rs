//! Contact sheet of the synthetic hand renderer: the 14 poses and the fist at the three
//! difficulties, written as a binary PPM, plus the mean render time per frame.
//!
//! `cargo run --release -p hrc-core --example synth_sheet -- OUT.ppm [SEED] [WIDTH HEIGHT]`
//!
//! Layout: one block of 5 × 3 tiles per difficulty (Clean, Typical, Hard, top to bottom),
//! tiles in the order RA RB RC RD RE / 1 2 3 4 5 / 6 7 8 9 fist, each labelled in its corner.
//! With `--truth` the ground truth is drawn over each tile (hand box, palm circle, wrist
//! line, fingertips).

use std::io::Write;
use std::time::Instant;

use hrc_core::pose::Pose;
use hrc_core::synth::{render, Difficulty, GroundTruth, SceneSpec};

/// 3×5 pixel glyphs for the labels.
fn glyph(c: char) -> [u8; 5] {
    match c {
        '0' => [7, 5, 5, 5, 7],
        '1' => [2, 6, 2, 2, 7],
        '2' => [7, 1, 7, 4, 7],
        '3' => [7, 1, 7, 1, 7],
        '4' => [5, 5, 7, 1, 1],
        '5' => [7, 4, 7, 1, 7],
        '6' => [7, 4, 7, 5, 7],
        '7' => [7, 1, 1, 2, 2],
        '8' => [7, 5, 7, 5, 7],
        '9' => [7, 5, 7, 1, 7],
        'R' => [6, 5, 6, 5, 5],
        'A' => [2, 5, 7, 5, 5],
        'B' => [6, 5, 6, 5, 6],
        'C' => [7, 4, 4, 4, 7],
        'D' => [6, 5, 5, 5, 6],
        'E' => [7, 4, 6, 4, 7],
        'F' => [7, 4, 6, 4, 4],
        'T' => [7, 2, 2, 2, 2],
        'H' => [5, 5, 7, 5, 5],
        'I' => [7, 2, 2, 2, 7],
        'S' => [7, 4, 7, 1, 7],
        'L' => [4, 4, 4, 4, 7],
        'N' => [5, 7, 7, 7, 5],
        _ => [0, 0, 0, 0, 0],
    }
}

fn put(img: &mut [u8], w: usize, x: i64, y: i64, c: [u8; 3]) {
    if x < 0 || y < 0 || x as usize >= w {
        return;
    }
    let i = (y as usize * w + x as usize) * 3;
    if let Some(p) = img.get_mut(i..i + 3) {
        p.copy_from_slice(&c);
    }
}

fn label(img: &mut [u8], w: usize, x0: usize, y0: usize, text: &str, scale: usize) {
    let n = text.chars().count();
    for yy in 0..(7 * scale) {
        for xx in 0..((4 * n + 1) * scale) {
            put(img, w, (x0 + xx) as i64, (y0 + yy) as i64, [0, 0, 0]);
        }
    }
    for (k, ch) in text.chars().enumerate() {
        let g = glyph(ch);
        for (row, bits) in g.iter().enumerate() {
            for col in 0..3 {
                if bits & (4 >> col) != 0 {
                    for sy in 0..scale {
                        for sx in 0..scale {
                            let x = x0 + (1 + k * 4 + col) * scale + sx;
                            let y = y0 + (1 + row) * scale + sy;
                            put(img, w, x as i64, y as i64, [255, 255, 0]);
                        }
                    }
                }
            }
        }
    }
}

fn overlay(tile: &mut [u8], w: usize, h: usize, gt: &GroundTruth) {
    let b = gt.hand_box;
    for x in b[0]..=b[2] {
        put(tile, w, x as i64, b[1] as i64, [0, 255, 0]);
        put(tile, w, x as i64, b[3] as i64, [0, 255, 0]);
    }
    for y in b[1]..=b[3] {
        put(tile, w, b[0] as i64, y as i64, [0, 255, 0]);
        put(tile, w, b[2] as i64, y as i64, [0, 255, 0]);
    }
    let (cx, cy) = gt.palm_centre;
    for k in 0..360 {
        let a = (k as f32).to_radians();
        let x = cx + gt.palm_radius * a.cos();
        let y = cy + gt.palm_radius * a.sin();
        if y >= 0.0 && (y as usize) < h {
            put(tile, w, x as i64, y as i64, [0, 200, 255]);
        }
    }
    let [a, bb] = gt.wrist;
    for k in 0..=50 {
        let t = k as f32 / 50.0;
        let x = a.0 + (bb.0 - a.0) * t;
        let y = a.1 + (bb.1 - a.1) * t;
        if y >= 0.0 && (y as usize) < h {
            put(tile, w, x as i64, y as i64, [255, 0, 255]);
        }
    }
    for &(_, x, y) in &gt.fingertips {
        for d in -2i64..=2 {
            if y >= 2.0 && (y as usize) + 2 < h {
                put(tile, w, x as i64 + d, y as i64, [255, 0, 0]);
                put(tile, w, x as i64, y as i64 + d, [255, 0, 0]);
            }
        }
    }
}

/// This thread's time on a CPU in nanoseconds (Linux), so the figure is not inflated by
/// other processes sharing the cores; `None` elsewhere.
fn cpu_ns() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    s.split_whitespace().next()?.parse().ok()
}

fn main() -> std::io::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let truth = args.iter().any(|a| a == "--truth");
    let pos: Vec<&String> = args
        .iter()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .collect();
    let out = pos
        .first()
        .map_or("synth_sheet.ppm", |s| s.as_str())
        .to_string();
    let seed: u64 = pos.get(1).and_then(|s| s.parse().ok()).unwrap_or(1);
    let tw: usize = pos.get(2).and_then(|s| s.parse().ok()).unwrap_or(320);
    let th: usize = pos.get(3).and_then(|s| s.parse().ok()).unwrap_or(240);

    let mut poses: Vec<Option<Pose>> = Pose::ALL.iter().copied().map(Some).collect();
    poses.push(None);
    let diffs = [
        (Difficulty::Clean, "CLN"),
        (Difficulty::Typical, "TYP"),
        (Difficulty::Hard, "HRD"),
    ];
    let cols = 5;
    let rows_per = poses.len().div_ceil(cols);
    let sw = cols * tw;
    let sh = diffs.len() * rows_per * th;
    let mut sheet = vec![40u8; sw * sh * 3];
    let mut buf = Vec::new();
    let mut total = std::time::Duration::ZERO;
    let mut frames = 0u32;
    for (di, (d, dname)) in diffs.iter().enumerate() {
        for (pi, p) in poses.iter().enumerate() {
            let s = seed.wrapping_mul(1000).wrapping_add((di * 100 + pi) as u64);
            let spec = SceneSpec::sample(s, *p, tw as u32, th as u32, *d);
            let t0 = Instant::now();
            let gt = render(&spec, &mut buf);
            total += t0.elapsed();
            frames += 1;
            if truth {
                overlay(&mut buf, tw, th, &gt);
            }
            let name = p.map_or("FIST", |p| p.label());
            label(&mut buf, tw, 2, 2, &format!("{name} {dname}"), 2);
            let ox = (pi % cols) * tw;
            let oy = (di * rows_per + pi / cols) * th;
            for y in 0..th {
                let src = &buf[y * tw * 3..(y + 1) * tw * 3];
                let dst = ((oy + y) * sw + ox) * 3;
                sheet[dst..dst + tw * 3].copy_from_slice(src);
            }
        }
    }
    let mut f = std::fs::File::create(&out)?;
    write!(f, "P6\n{sw} {sh}\n255\n")?;
    f.write_all(&sheet)?;
    println!(
        "wrote {out} ({sw}x{sh}); sheet tiles {tw}x{th}: {:.2} ms/frame wall",
        total.as_secs_f64() * 1000.0 / f64::from(frames)
    );
    // Render time at 320×240 per difficulty over a fixed batch of sampled scenes (sampling
    // itself is not timed). Wall time suffers from other processes on shared cores; the CPU
    // time of this thread does not.
    let n = 150u32;
    for (d, dname) in diffs {
        let mut wall = std::time::Duration::ZERO;
        let mut cpu = Some(0u64);
        for i in 0..n {
            let p = poses[(i as usize) % poses.len()];
            let spec = SceneSpec::sample(u64::from(i) + 77, p, 320, 240, d);
            let c0 = cpu_ns();
            let t0 = Instant::now();
            let _ = render(&spec, &mut buf);
            wall += t0.elapsed();
            cpu = match (cpu, c0, cpu_ns()) {
                (Some(t), Some(a), Some(b)) => Some(t + (b - a)),
                _ => None,
            };
        }
        let cpu = cpu.map_or(String::new(), |t| {
            format!(", {:.2} ms CPU", t as f64 / 1e6 / f64::from(n))
        });
        println!(
            "320x240 {dname}: {:.2} ms/frame wall{cpu} (mean of {n})",
            wall.as_secs_f64() * 1000.0 / f64::from(n)
        );
    }
    Ok(())
}
