//! Accuracy floors on the real photos of ../shared/data, scored through the
//! `classify --json` contract. Skips with a notice when the data is absent (a user's clone).
//! The floors sit a little below the figures measured when they were set, so that a change
//! that loses accuracy fails here; raise them as the recogniser improves.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::Command;

fn data_dir() -> Option<PathBuf> {
    let d = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/data");
    if d.is_dir() {
        Some(d)
    } else {
        eprintln!(
            "skipped: {} not found (real-photo floors need ../shared/data)",
            d.display()
        );
        None
    }
}

fn classify(dir: &Path) -> Vec<serde_json::Value> {
    let out = Command::new(env!("CARGO_BIN_EXE_hrc-station"))
        .args(["classify", "--json"])
        .arg(dir.join("images"))
        .output()
        .expect("run hrc-station");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).expect("one JSON object per line"))
        .collect()
}

fn labels(dir: &Path) -> Vec<HashMap<String, String>> {
    let text = std::fs::read_to_string(dir.join("labels.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_owned)
        .collect();
    lines
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            header
                .iter()
                .cloned()
                .zip(l.split(',').map(str::to_owned))
                .collect()
        })
        .collect()
}

fn by_file(lines: &[serde_json::Value]) -> HashMap<String, &serde_json::Value> {
    lines
        .iter()
        .map(|v| {
            let f = v["file"].as_str().unwrap();
            (
                Path::new(f)
                    .file_name()
                    .unwrap()
                    .to_string_lossy()
                    .into_owned(),
                v,
            )
        })
        .collect()
}

fn iou(a: [i64; 4], b: [i64; 4]) -> f64 {
    let ix = (a[2].min(b[2]) - a[0].max(b[0]) + 1).max(0);
    let iy = (a[3].min(b[3]) - a[1].max(b[1]) + 1).max(0);
    let inter = (ix * iy) as f64;
    let area = |r: [i64; 4]| ((r[2] - r[0] + 1) * (r[3] - r[1] + 1)) as f64;
    inter / (area(a) + area(b) - inter)
}

#[test]
fn asl_digits_floors() {
    let Some(d) = data_dir() else { return };
    let d = d.join("asl-digits");
    let out = classify(&d);
    let got = by_file(&out);
    let (mut n, mut fingers, mut thumb) = (0, 0, 0);
    for l in labels(&d) {
        let name = Path::new(&l["file"])
            .file_name()
            .unwrap()
            .to_string_lossy()
            .into_owned();
        let v = got[&name];
        n += 1;
        fingers += usize::from(v["fingers"].as_u64() == l["extended_fingers"].parse::<u64>().ok());
        thumb += usize::from(v["thumb"].as_bool() == Some(l["thumb_extended"] == "1"));
    }
    let (f, t) = (fingers as f64 / n as f64, thumb as f64 / n as f64);
    eprintln!(
        "asl-digits: {n} images, finger count {:.1} %, thumb {:.1} %",
        f * 100.0,
        t * 100.0
    );
    assert!(f >= 0.80, "finger count {f}");
    assert!(t >= 0.88, "thumb flag {t}");
}

#[test]
fn webcam_scenes_floors() {
    let Some(d) = data_dir() else { return };
    let d = d.join("webcam-scenes");
    let out = classify(&d);
    let got = by_file(&out);
    let (mut n, mut fingers, mut located) = (0, 0, 0);
    for l in labels(&d) {
        let name = Path::new(&l["file"])
            .file_name()
            .unwrap()
            .to_string_lossy()
            .into_owned();
        let v = got[&name];
        n += 1;
        fingers += usize::from(v["fingers"].as_u64() == l["open_fingers"].parse::<u64>().ok());
        let truth = ["xmin", "ymin", "xmax", "ymax"].map(|k| l[k].parse::<i64>().unwrap());
        if let Some(b) = v["hand_box"].as_array() {
            let b = [0, 1, 2, 3].map(|i| b[i].as_i64().unwrap());
            located += usize::from(iou(b, truth) >= 0.3);
        }
    }
    let (f, loc) = (fingers as f64 / n as f64, located as f64 / n as f64);
    eprintln!(
        "webcam-scenes: {n} images, located {:.1} %, finger count {:.1} %",
        loc * 100.0,
        f * 100.0
    );
    assert!(loc >= 0.60, "located {loc}");
    assert!(f >= 0.37, "finger count {f}");
}
