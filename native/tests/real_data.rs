//! Accuracy floors on the real photos of ../shared/data, scored through the
//! `classify --json` contract, for the classical stage alone and with the learned second
//! stage (the landmark model of `scripts/fetch-model.sh`). Skips with a notice when the data
//! or the model is absent (a user's clone).
//! The floors sit a little below the figures measured when they were set, so that a change
//! that loses accuracy fails here; raise them as the recogniser improves.

use hrc_station::classify::iou;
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

/// Which recogniser a floor is for.
#[derive(Clone, Copy)]
enum Stage {
    Classical,
    Learned,
}

fn model_path() -> Option<PathBuf> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/hand_landmark_full.hrcnn");
    if p.is_file() {
        Some(p)
    } else {
        eprintln!(
            "skipped: {} not found (run scripts/fetch-model.sh for the learned floors)",
            p.display()
        );
        None
    }
}

fn classify(dir: &Path, stage: Stage) -> Vec<serde_json::Value> {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_hrc-station"));
    cmd.args(["classify", "--json"]);
    match stage {
        Stage::Classical => {
            cmd.arg("--no-model");
        }
        Stage::Learned => {
            cmd.arg("--model")
                .arg(model_path().expect("checked by the caller"));
        }
    }
    let out = cmd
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

/// Runs `classify --json` on one data set and scores each labelled image with `judge`,
/// which returns two pass/fail marks; returns the image count and the two pass fractions.
fn score(
    set: &str,
    stage: Stage,
    judge: impl Fn(&HashMap<String, String>, &serde_json::Value) -> [bool; 2],
) -> Option<(usize, [f64; 2])> {
    let d = data_dir()?.join(set);
    if matches!(stage, Stage::Learned) {
        model_path()?;
    }
    let out = classify(&d, stage);
    let got = by_file(&out);
    let mut pass = [0usize; 2];
    let rows = labels(&d);
    for l in &rows {
        let name = Path::new(&l["file"])
            .file_name()
            .unwrap()
            .to_string_lossy()
            .into_owned();
        let marks = judge(l, got[&name]);
        for (p, m) in pass.iter_mut().zip(marks) {
            *p += usize::from(m);
        }
    }
    let n = rows.len();
    Some((n, pass.map(|p| p as f64 / n as f64)))
}

fn asl_judge(l: &HashMap<String, String>, v: &serde_json::Value) -> [bool; 2] {
    [
        v["fingers"].as_u64() == l["extended_fingers"].parse::<u64>().ok(),
        v["thumb"].as_bool() == Some(l["thumb_extended"] == "1"),
    ]
}

fn webcam_judge(l: &HashMap<String, String>, v: &serde_json::Value) -> [bool; 2] {
    let truth = ["xmin", "ymin", "xmax", "ymax"].map(|k| l[k].parse::<u32>().unwrap());
    let located = v["hand_box"].as_array().is_some_and(|b| {
        let b = [0, 1, 2, 3].map(|i| b[i].as_u64().unwrap() as u32);
        iou(b, truth) >= 0.3
    });
    [
        located,
        v["fingers"].as_u64() == l["open_fingers"].parse::<u64>().ok(),
    ]
}

#[test]
fn asl_digits_floors_classical() {
    let Some((n, [f, t])) = score("asl-digits", Stage::Classical, asl_judge) else {
        return;
    };
    eprintln!(
        "asl-digits, classical: {n} images, finger count {:.1} %, thumb {:.1} %",
        f * 100.0,
        t * 100.0
    );
    // Measured when set: finger 91.2 %, thumb 94.6 % (a run as wide as two fingers counts two).
    assert!(f >= 0.89, "finger count {f}");
    assert!(t >= 0.92, "thumb flag {t}");
}

#[test]
fn webcam_scenes_floors_classical() {
    let Some((n, [loc, f])) = score("webcam-scenes", Stage::Classical, webcam_judge) else {
        return;
    };
    eprintln!(
        "webcam-scenes, classical: {n} images, located {:.1} %, finger count {:.1} %",
        loc * 100.0,
        f * 100.0
    );
    // Measured when set: located 69.1 %, finger 58.5 % (fingers counted on circles, 640×480
    // worked at a third; sleeve-cut forearm stubs, thumbs joined to the arm, the palm sought
    // again near a long protrusion's tip).
    assert!(loc >= 0.66, "located {loc}");
    assert!(f >= 0.56, "finger count {f}");
}

/// With the landmark model (measured when set: finger 98.6 %, thumb 99.5 %).
#[test]
fn asl_digits_floors_learned() {
    let Some((n, [f, t])) = score("asl-digits", Stage::Learned, asl_judge) else {
        return;
    };
    eprintln!(
        "asl-digits, learned: {n} images, finger count {:.1} %, thumb {:.1} %",
        f * 100.0,
        t * 100.0
    );
    assert!(f >= 0.96, "finger count {f}");
    assert!(t >= 0.97, "thumb flag {t}");
}

/// With the landmark model (measured when set: located 97.9 %, finger 94.4 %; since the
/// finger count on circles changed the classical proposals, 97.4 % and 93.8 %).
#[test]
fn webcam_scenes_floors_learned() {
    let Some((n, [loc, f])) = score("webcam-scenes", Stage::Learned, webcam_judge) else {
        return;
    };
    eprintln!(
        "webcam-scenes, learned: {n} images, located {:.1} %, finger count {:.1} %",
        loc * 100.0,
        f * 100.0
    );
    assert!(loc >= 0.95, "located {loc}");
    assert!(f >= 0.91, "finger count {f}");
}
